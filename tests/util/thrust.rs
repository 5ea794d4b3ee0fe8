//! The thrust-commanded vehicle's flights, dataset and DNN0, for `tests/thrust.rs` (100 Hz)
//! and `tests/thrust_50hz.rs` (50 Hz, the rate the vehicle file says).

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::identify::value;
use super::{dnnctl, ok, repo_root};

/// The PX4 x500 base vehicle file.
pub fn x500() -> PathBuf {
    repo_root().join("data/vehicles/px4_x500.toml")
}

/// An eight in xy and a circle in xz at 1 m/s, and a circle in xy at 2 m/s (the fast
/// circle of the test set is otherwise beyond the nets' training range: DNN0 flew it at 2.5
/// m without), 60 s each, by the PID on `vehicle`, as `dir/{shape}_{plane}_{speed}.mcap`.
pub fn fly_logs(dir: &Path, vehicle: &Path) -> Vec<PathBuf> {
    fly_logs_as(dir, vehicle, "mcap")
}

/// [`fly_logs`] written as `ext` (`mcap` or `csv`).
pub fn fly_logs_as(dir: &Path, vehicle: &Path, ext: &str) -> Vec<PathBuf> {
    let mut logs = Vec::new();
    let flights = [
        ("eight", "xy", "1", "1"),
        ("circle", "xz", "1", "2"),
        ("circle", "xy", "2", "3"),
    ];
    for (shape, plane, speed, seed) in flights {
        let out = dir.join(format!("{shape}_{plane}_{speed}.{ext}"));
        ok(dnnctl()
            .args(["--quiet", "fly", "--trajectory", shape, "--plane", plane])
            .args(["--speed", speed, "--duration", "60", "--hover", "2"])
            .args(["--seed", seed, "--vehicle"])
            .arg(vehicle)
            .arg("-o")
            .arg(&out));
        logs.push(out);
    }
    logs
}

/// `ingest` of `logs` into `dir/dataset.parquet` (`samples_per_axis`), then `pretrain` on
/// the defaults with `--vehicle` (the command limits: the z limit is `max_thrust_n`) into
/// `dir/dnn0.json`: the dataset and the model.
pub fn ingest_and_pretrain(
    dir: &Path,
    logs: &[PathBuf],
    samples_per_axis: usize,
    vehicle: &Path,
) -> (PathBuf, PathBuf) {
    let dataset = dir.join("dataset.parquet");
    ok(dnnctl()
        .args(["--quiet", "ingest", "--samples-per-axis"])
        .arg(samples_per_axis.to_string())
        .arg("-o")
        .arg(&dataset)
        .args(logs));
    let model = dir.join("dnn0.json");
    ok(dnnctl()
        .args(["--quiet", "pretrain", "--dataset"])
        .arg(&dataset)
        .arg("-o")
        .arg(&model)
        .arg("--vehicle")
        .arg(vehicle));
    (dataset, model)
}

/// Asserts that the `identify --json` report marks the latency and each of `want`'s values
/// identified, the latency within `latency.1` s of `latency.0` and the others within 10 %;
/// `what` names the run in the test's log.
pub fn assert_identified(report: &Value, what: &str, latency: (f64, f64), want: &[(&str, f64)]) {
    let got = |k: &str| {
        let (v, status) = value(report, k);
        eprintln!("identify {what}: {k} {v} ({status})");
        assert_eq!(status, "identified", "{k}: {report:#}");
        v
    };
    let l = got("latency_s");
    assert!((l - latency.0).abs() <= latency.1, "latency {l}");
    for &(k, want) in want {
        let v = got(k);
        assert!((v - want).abs() <= 0.1 * want, "{k} {v}, true {want}");
    }
}
