//! The third-party logs of the interop tests and the independent computation they are checked
//! against: `tests/python/make_logs.py` writes a log with another library's writer,
//! `tests/python/expected_dataset.py` computes the dataset from it with numpy.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::python::{python, python_script};
use crate::util::ok;

/// Writes a third-party log with `tests/python/make_logs.py`.
pub fn make_log(dir: &Path, kind: &str, name: &str) -> PathBuf {
    make_log_args(dir, kind, name, &[])
}

/// [`make_log`] with the writer's extra arguments (compression, ...).
pub fn make_log_args(dir: &Path, kind: &str, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(name);
    ok(python()
        .arg(python_script("make_logs.py"))
        .arg(kind)
        .arg(&out)
        .args(args));
    out
}

/// Runs the independent computation and returns its comparison report.
pub fn expected(log: &Path, ds: &Path, roles: [&str; 3], time: &str, n: usize) -> Value {
    let out = ok(python()
        .arg(python_script("expected_dataset.py"))
        .arg(log)
        .arg(ds)
        .args([
            "--pose",
            roles[0],
            "--reference",
            roles[1],
            "--command",
            roles[2],
        ])
        .args(["--time", time, "--n", &n.to_string()]));
    serde_json::from_slice(&out.stdout).expect("json from expected_dataset.py")
}

/// The dataset equals the independent computation to rounding, on every column and row.
pub fn assert_matches(report: &Value, n: usize) {
    assert_eq!(report["rows"].as_u64().unwrap() as usize, 3 * n, "{report}");
    assert_eq!(report["same_axis"], true, "{report}");
    assert_eq!(report["same_segment"], true, "{report}");
    for (col, d) in report["max_abs_diff"].as_object().unwrap() {
        let tol = if col == "t" { 1e-6 } else { 1e-9 };
        assert!(
            d.as_f64().unwrap() <= tol,
            "column {col} differs by {d}: {report}"
        );
    }
}

/// [`expected`] and [`assert_matches`]: the dataset `ds` ingested from `log` with `n` samples
/// per axis equals the independent computation; returns its report.
pub fn matches_independent(log: &Path, ds: &Path, roles: [&str; 3], time: &str, n: usize) -> Value {
    let rep = expected(log, ds, roles, time, n);
    assert_matches(&rep, n);
    rep
}

/// Byte offsets of the top-level chunk records of a bag (header field `op=\x05`).
pub fn chunk_offsets(b: &[u8]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut pos = 13usize;
    while pos + 8 <= b.len() {
        let hlen = u32::from_le_bytes(b[pos..pos + 4].try_into().unwrap()) as usize;
        let h = &b[pos + 4..(pos + 4 + hlen).min(b.len())];
        if pos + 8 + hlen > b.len() {
            break;
        }
        let dlen =
            u32::from_le_bytes(b[pos + 4 + hlen..pos + 8 + hlen].try_into().unwrap()) as usize;
        if h.windows(4).any(|w| w == b"op=\x05") {
            out.push(pos);
        }
        pos += 8 + hlen + dlen;
    }
    out
}
