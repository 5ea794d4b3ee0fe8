//! A thrust-commanded vehicle end to end (issue 21 item 2): the PX4 x500 base file with a
//! heavier true mass and some drag flies the training flights (the PID's z loop commanding
//! thrust in newtons), which ingest, pretrain and evaluate take as they are, and `identify
//! --base data/vehicles/px4_x500.toml` recovers the vehicle; a base whose thrust cannot lift
//! it is refused, naming both numbers. At 100 Hz: the control rate does not yet travel
//! through the dataset and the model (issue 21 item 3).

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::identify::{value, vehicle_file_from};
use crate::util::*;

fn base() -> PathBuf {
    repo_root().join("data/vehicles/px4_x500.toml")
}

/// The x500 base file with some values replaced.
fn x500_with(dir: &Path, name: &str, values: &[(&str, f64)]) -> PathBuf {
    vehicle_file_from(&base(), dir, name, values)
}

/// An eight in xy and a circle in xz at 1 m/s, and a circle in xy at 2 m/s (the fast
/// circle of the test set is otherwise beyond the nets' training range: DNN0 flew it at 2.5
/// m without), 60 s each, by the PID on `vehicle`.
fn fly_logs(dir: &Path, vehicle: &Path) -> Vec<PathBuf> {
    let mut logs = Vec::new();
    let flights = [
        ("eight", "xy", "1", "1"),
        ("circle", "xz", "1", "2"),
        ("circle", "xy", "2", "3"),
    ];
    for (shape, plane, speed, seed) in flights {
        let out = dir.join(format!("{shape}_{plane}_{speed}.mcap"));
        ok(dnnctl()
            .args(["--quiet", "fly", "--trajectory", shape, "--plane", plane])
            .args(["--speed", speed])
            .args([
                "--duration",
                "60",
                "--hover",
                "2",
                "--seed",
                seed,
                "--vehicle",
            ])
            .arg(vehicle)
            .arg("-o")
            .arg(&out));
        logs.push(out);
    }
    logs
}

/// The mean MAE per (controller, trajectory) of an `evaluate --json` run.
fn maes(out: &std::process::Output) -> Vec<(String, String, f64)> {
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    v["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            (
                g["controller"].as_str().unwrap().to_string(),
                g["trajectory"].as_str().unwrap().to_string(),
                g["mae_m"]["mean"].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect()
}

#[test]
fn a_thrust_commanded_vehicle_flies_ingests_pretrains_evaluates_and_is_identified() {
    let dir = tempdir();
    let d = dir.path();
    let truth = x500_with(d, "truth", &[("mass_kg", 2.3), ("drag_n_s_per_m", 0.2)]);
    let logs = fly_logs(d, &truth);
    let dataset = d.join("dataset.parquet");
    ok(dnnctl()
        .args(["--quiet", "ingest", "--samples-per-axis", "6000", "-o"])
        .arg(&dataset)
        .args(&logs));
    let model = d.join("dnn0.json");
    ok(dnnctl()
        .args(["--quiet", "pretrain", "--dataset"])
        .arg(&dataset)
        .arg("-o")
        .arg(&model)
        .arg("--vehicle")
        .arg(&truth));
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
    let rows = maes(&out);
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
