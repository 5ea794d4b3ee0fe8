//! `dnnctl ingest` on CSV flights in the layouts real logs come in, each through the mapping
//! docs/formats.md prints for it (read from the docs, so the docs are what is tested): a
//! pandas `to_csv` of vector cells (quoted lists, numpy arrays, a 2x3 array over two lines,
//! elements named `p[0]`, `sp[1][2]`), Euler attitude and setpoints in degrees (with a BOM
//! and CRLF line ends), and a PX4-like NED log with scalar-first quaternions and an attitude
//! quaternion setpoint. The files are written by pandas and the dataset is checked against
//! an independent pandas / scipy computation (`tests/python/make_layouts.py`); the measured
//! orientation against scipy's.

use std::path::Path;

use serde_json::Value;

use crate::logs::assert_matches;
use crate::python::{python, python_script};
use crate::util::{ingest_cmd, ok, repo_root, stderr, tempdir, write_file};

const N: usize = 1000;

/// The ```toml block after `<!-- layout: NAME -->` in docs/formats.md.
pub(crate) fn documented_mapping(name: &str) -> String {
    let docs = std::fs::read_to_string(repo_root().join("docs/formats.md")).unwrap();
    let marker = format!("<!-- layout: {name} -->");
    let after = &docs[docs
        .find(&marker)
        .unwrap_or_else(|| panic!("no {marker} in the docs"))..];
    let start = after
        .find("```toml\n")
        .expect("a toml block after the marker")
        + 8;
    let end = start + after[start..].find("```").expect("the block's end");
    after[start..end].to_string()
}

/// `tests/python/make_layouts.py ARGS`: its output.
pub(crate) fn layout_script(args: &[&str]) -> Vec<u8> {
    ok(python().arg(python_script("make_layouts.py")).args(args)).stdout
}

/// Writes the layout's flight, ingests it through the documented mapping, and checks the
/// dataset against the independent computation; returns that computation's report.
fn ingest_layout(dir: &Path, layout: &str) -> Value {
    let log = dir.join(format!("{layout}.csv"));
    layout_script(&["write", layout, log.to_str().unwrap()]);
    let map = write_file(dir, &format!("{layout}.toml"), &documented_mapping(layout));
    let ds = dir.join(format!("{layout}.parquet"));
    let out = ok(&mut ingest_cmd(
        &log,
        Some(&map),
        &ds,
        &["--samples-per-axis", &N.to_string(), "--strict"],
    ));
    assert!(
        !stderr(&out).contains("no orientation columns"),
        "{}",
        stderr(&out)
    );
    let report: Value = serde_json::from_slice(&layout_script(&[
        "expected",
        layout,
        log.to_str().unwrap(),
        ds.to_str().unwrap(),
        "--n",
        &N.to_string(),
    ]))
    .expect("json from make_layouts.py");
    assert_matches(&report, N);
    report
}

/// The measured orientation dnnctl reads equals scipy's (up to the quaternion's sign).
fn same_orientation(dir: &Path, layout: &str, scipy: &Value) {
    let log = dir.join(format!("{layout}.csv"));
    let text = documented_mapping(layout);
    let map = dnnctl_ingest::Mapping::from_toml(Path::new("m.toml"), &text).unwrap();
    let bytes = std::fs::read(&log).unwrap();
    let series =
        dnnctl_ingest::read_csv_log("l", &log, &bytes, map.csv.as_ref().unwrap(), true).unwrap();
    let ours = series.pose.orientation_xyzw.expect("an orientation");
    let want = scipy.as_array().expect("scipy's quaternions");
    for (k, w) in want.iter().enumerate() {
        let w: Vec<f64> = w
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let n = ours[k].iter().map(|x| x * x).sum::<f64>().sqrt();
        let dot: f64 = ours[k].iter().zip(&w).map(|(a, b)| a * b / n).sum();
        assert!(
            (dot.abs() - 1.0).abs() < 1e-9,
            "row {k}: {:?} vs {w:?}",
            ours[k]
        );
    }
}

#[test]
fn pandas_vector_cells_ingest_through_the_documented_mapping() {
    let dir = tempdir();
    let report = ingest_layout(dir.path(), "pandas_vectors");
    same_orientation(dir.path(), "pandas_vectors", &report["orientation_xyzw"]);
}

#[test]
fn euler_attitude_and_setpoints_in_degrees_ingest_through_the_documented_mapping() {
    let dir = tempdir();
    let report = ingest_layout(dir.path(), "euler_deg");
    same_orientation(dir.path(), "euler_deg", &report["orientation_xyzw"]);
}

#[test]
fn a_ned_log_with_scalar_first_quaternions_and_a_quaternion_setpoint_ingests() {
    let dir = tempdir();
    let report = ingest_layout(dir.path(), "px4_quaternion");
    // The FRD body in NED, read as dnnctl's FLU body in ENU (identify's roll and pitch).
    same_orientation(dir.path(), "px4_quaternion", &report["orientation_xyzw"]);
}
