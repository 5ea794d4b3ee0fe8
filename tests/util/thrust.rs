//! The thrust-commanded vehicle's flights, dataset and DNN0, for `tests/thrust.rs` (100 Hz)
//! and `tests/thrust_50hz.rs` (50 Hz, the rate the vehicle file says).

use std::path::{Path, PathBuf};

use super::{dnnctl, ok, repo_root};

/// The PX4 x500 base vehicle file.
pub fn x500() -> PathBuf {
    repo_root().join("data/vehicles/px4_x500.toml")
}

/// An eight in xy and a circle in xz at 1 m/s, and a circle in xy at 2 m/s (the fast
/// circle of the test set is otherwise beyond the nets' training range: DNN0 flew it at 2.5
/// m without), 60 s each, by the PID on `vehicle`, as `dir/{shape}_{plane}_{speed}.mcap`.
pub fn fly_logs(dir: &Path, vehicle: &Path) -> Vec<PathBuf> {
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
