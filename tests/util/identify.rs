//! Vehicle files and `dnnctl identify` runs, for `tests/identify.rs` and the third-party
//! logs of `tests/interop/identify.rs`.

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::{dnnctl, ok, repo_root};

/// The built-in vehicle file with some values replaced.
pub fn vehicle_file(dir: &Path, name: &str, values: &[(&str, f64)]) -> PathBuf {
    vehicle_file_from(
        &repo_root().join("data/vehicles/bebop2.toml"),
        dir,
        name,
        values,
    )
}

/// The vehicle file `base` with some values replaced, written as `dir/name.toml`.
pub fn vehicle_file_from(base: &Path, dir: &Path, name: &str, values: &[(&str, f64)]) -> PathBuf {
    let builtin = fs::read_to_string(base).unwrap();
    let mut text = String::new();
    for line in builtin.lines() {
        match values
            .iter()
            .find(|(k, _)| line.starts_with(&format!("{k} = ")))
        {
            Some((k, v)) => {
                text.push_str(&format!("{k} = {{ value = {v:?}, source = \"test\" }}\n"))
            }
            None => text.push_str(&format!("{line}\n")),
        }
    }
    let p = dir.join(format!("{name}.toml"));
    fs::write(&p, text).unwrap();
    p
}

/// `dnnctl identify --json LOGS -o DIR/identified.toml EXTRA`: the file and the report.
pub fn identify(dir: &Path, logs: &[PathBuf], extra: &[&str]) -> (PathBuf, Value) {
    let out = dir.join("identified.toml");
    let o = ok(dnnctl()
        .args(["--quiet", "identify", "--json"])
        .args(logs)
        .arg("-o")
        .arg(&out)
        .args(extra));
    (
        out,
        serde_json::from_slice(&o.stdout).expect("identify --json prints the report"),
    )
}

/// A value of an identify report and its status.
pub fn value(report: &Value, key: &str) -> (f64, String) {
    let d = report["values"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["key"] == key)
        .unwrap_or_else(|| panic!("{key} in the report"));
    (
        d["value"][0].as_f64().unwrap(),
        d["status"].as_str().unwrap().to_string(),
    )
}

/// The keys the attitude, vertical and horizontal fits write.
pub const FITTED: [&str; 6] = [
    "latency_s",
    "attitude_natural_frequency_rad_s",
    "attitude_damping_ratio",
    "vertical_velocity_gain_1_s",
    "mass_factor",
    "drag_n_s_per_m",
];

/// A vehicle inside the ranges identify recovers: latency 0.08 s, wn 12 rad/s, zeta 0.9,
/// drag 0.3 N s/m, mass factor 1.2.
pub const TRUTH: [(&str, f64); 5] = [
    ("latency_s", 0.08),
    ("attitude_natural_frequency_rad_s", 12.0),
    ("attitude_damping_ratio", 0.9),
    ("drag_n_s_per_m", 0.3),
    ("mass_factor", 1.2),
];
