//! `dnnctl identify --validate`'s open-loop prediction on simulated flights whose vehicle is
//! known: the recorded commands through the identified vehicle follow the logged positions
//! closely (after 0.5 s and 2 s, per axis), and clearly closer than through a deliberately
//! wrong base vehicle; the report, the JSON and the summary say both.

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::identify::{vehicle_file, TRUTH};
use crate::util::{dnnctl, ok, stderr, tempdir};

/// The eight in xy (CSV) and the circle in xz (MCAP), 40 s each, with `vehicle`.
fn fly_logs(dir: &Path, vehicle: &Path) -> Vec<PathBuf> {
    let mut logs = Vec::new();
    for (name, shape, plane) in [
        ("eight.csv", "eight", "xy"),
        ("circle.mcap", "circle", "xz"),
    ] {
        let out = dir.join(name);
        ok(dnnctl()
            .args(["--quiet", "fly", "--trajectory", shape, "--plane", plane])
            .args(["--duration", "40", "--hover", "2", "--vehicle"])
            .arg(vehicle)
            .arg("-o")
            .arg(&out));
        logs.push(out);
    }
    logs
}

/// The median |error| per axis at horizon `k` of one log's prediction with one vehicle.
fn median(open_loop: &Value, k: usize) -> [f64; 3] {
    let h = &open_loop["horizons"][k];
    assert_eq!(h["failed"], 0, "{open_loop:#}");
    std::array::from_fn(|a| h["median_m"][a].as_f64().expect("a median"))
}

#[test]
fn the_identified_vehicle_predicts_the_log_open_loop_and_a_wrong_one_does_not() {
    let dir = tempdir();
    let d = dir.path();
    let truth = vehicle_file(d, "true", &TRUTH);
    // Every value identify fits, wrong in the base.
    let wrong = vehicle_file(
        d,
        "wrong",
        &[
            ("latency_s", 0.02),
            ("attitude_natural_frequency_rad_s", 5.0),
            ("attitude_damping_ratio", 0.5),
            ("drag_n_s_per_m", 0.0),
            ("mass_factor", 0.8),
        ],
    );
    let logs = fly_logs(d, &truth);
    let out = d.join("identified.toml");
    let run = ok(dnnctl()
        .args(["identify", "--json", "--validate", "--base"])
        .arg(&wrong)
        .args(&logs)
        .arg("-o")
        .arg(&out));
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    let rows = report["validation"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{report:#}");
    for r in rows {
        let ol = r["open_loop"].as_array().unwrap();
        assert_eq!(ol[0]["vehicle"], "identified");
        assert_eq!(ol[1]["vehicle"], "base");
        let windows = ol[0]["windows"].as_u64().unwrap();
        assert!(windows >= 30, "{r:#}");
        let [short, long] = [median(&ol[0], 0), median(&ol[0], 1)];
        let base_long = median(&ol[1], 1);
        for a in 0..3 {
            assert!(short[a] < 0.015, "axis {a} after 0.5 s: {r:#}");
            assert!(long[a] < 0.05, "axis {a} after 2 s: {r:#}");
        }
        // The wrong vehicle is off by ten times more (measured: 0.7-1.8 m against 0.01 m).
        let worst = |m: [f64; 3]| m.into_iter().fold(0.0, f64::max);
        assert!(worst(base_long) > 10.0 * worst(long), "{r:#}");
    }
    let md = fs::read_to_string(d.join("identified.identify.md")).unwrap();
    assert!(md.contains("## Open-loop prediction"), "{md}");
    assert!(md.contains("| eight.csv | identified | 0.5 s |"), "{md}");
    assert!(md.contains("| circle.mcap | base | 2 s |"), "{md}");
    let said = stderr(&run);
    for needle in [
        "open loop eight.csv, identified: after 0.5 s x/y/z median",
        "open loop circle.mcap, base: after 0.5 s",
        "validate eight.csv: MAE",
    ] {
        assert!(said.contains(needle), "{needle}: {said}");
    }
}
