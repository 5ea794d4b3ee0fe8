//! A thrust-commanded vehicle end to end (issue 21 item 2): the PX4 x500 base file with a
//! heavier true mass and some drag flies the training flights (the PID's z loop commanding
//! thrust in newtons), which ingest, pretrain and evaluate take as they are, and `identify
//! --base data/vehicles/px4_x500.toml` recovers the vehicle; a base whose thrust cannot lift
//! it is refused, naming both numbers. At 100 Hz; at 50 Hz, with shadow mode and the C ABI:
//! `tests/thrust_50hz.rs`. The flights and the training: `tests/util/thrust.rs`.

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::identify::{value, vehicle_file_from};
use crate::util::thrust::{fly_logs, ingest_and_pretrain, x500 as base};
use crate::util::*;

/// The x500 base file with some values replaced.
fn x500_with(dir: &Path, name: &str, values: &[(&str, f64)]) -> PathBuf {
    vehicle_file_from(&base(), dir, name, values)
}

#[test]
fn a_thrust_commanded_vehicle_flies_ingests_pretrains_evaluates_and_is_identified() {
    let dir = tempdir();
    let d = dir.path();
    let truth = x500_with(d, "truth", &[("mass_kg", 2.3), ("drag_n_s_per_m", 0.2)]);
    let logs = fly_logs(d, &truth);
    let (_, model) = ingest_and_pretrain(d, &logs, 6000, &truth);
    // The model's z command limit is the vehicle's maximum thrust, in N.
    let m: Value = serde_json::from_str(&fs::read_to_string(&model).unwrap()).unwrap();
    let text = m.to_string();
    assert!(
        text.contains("34.19432"),
        "the z limit is max_thrust_n: {text:.400}"
    );
    let out = ok(dnnctl()
        .args([
            "--quiet",
            "evaluate",
            "--json",
            "--duration",
            "30",
            "--repetitions",
            "1",
        ])
        .args(["--name", "x500", "--model"])
        .arg(&model)
        .arg("--reports")
        .arg(d.join("reports"))
        .arg("--vehicle")
        .arg(&truth));
    let rows = evaluate_maes(&out);
    for (c, t, mae) in &rows {
        eprintln!("evaluate on the thrust-commanded x500: {c} {t}: MAE {mae:.4} m");
    }
    for c in ["PID", "DNN0", "DNN"] {
        let mine: Vec<_> = rows.iter().filter(|r| r.0 == c).collect();
        assert_eq!(mine.len(), 3, "{c}: {rows:?}");
        for (_, t, mae) in mine {
            // The built-in Bebop flies these at 0.22-0.60 m (README).
            assert!(mae.is_finite() && *mae < 1.0, "{c} on {t}: MAE {mae}");
        }
    }

    let out = ok(dnnctl()
        .args(["--quiet", "identify", "--json"])
        .args(&logs)
        .arg("-o")
        .arg(d.join("identified.toml"))
        .arg("--base")
        .arg(base()));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let got = |k: &str| {
        let (v, status) = value(&report, k);
        eprintln!("identify on the thrust-commanded x500: {k} {v} ({status})");
        (v, status)
    };
    let (latency, status) = got("latency_s");
    assert_eq!(status, "identified", "{report:#}");
    assert!((latency - 0.02).abs() <= 0.01 + 1e-9, "latency {latency}");
    for (k, want) in [
        ("mass_kg", 2.3),
        ("attitude_natural_frequency_rad_s", 8.0),
        ("attitude_damping_ratio", 0.8),
        ("drag_n_s_per_m", 0.2),
    ] {
        let (v, status) = got(k);
        assert_eq!(status, "identified", "{k}: {report:#}");
        assert!((v - want).abs() <= 0.1 * want, "{k} {v}, true {want}");
    }
    let written = fs::read_to_string(d.join("identified.toml")).unwrap();
    assert!(
        written.contains("z_command = { value = \"thrust\""),
        "{written}"
    );
}

#[test]
fn identify_refuses_a_base_whose_thrust_cannot_lift_it() {
    let dir = tempdir();
    let d = dir.path();
    let log = d.join("hover.csv");
    ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--trajectory",
            "circle",
            "--duration",
            "5",
            "--vehicle",
        ])
        .arg(base())
        .arg("-o")
        .arg(&log));
    let weak = x500_with(d, "weak", &[("max_thrust_n", 15.0)]);
    let out = d.join("v.toml");
    let o = fails(
        dnnctl()
            .arg("identify")
            .arg(&log)
            .arg("-o")
            .arg(&out)
            .arg("--base")
            .arg(&weak),
    );
    refused(&o, &["max_thrust_n 15 N", "mass_kg 2 kg", "19.6133 N"]);
    assert!(!out.exists());
}
