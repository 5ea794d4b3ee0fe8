//! `ingest`'s tilt warning holds the pitch and roll commands to the vehicle's tilt limit when
//! `--vehicle FILE` gives one (its `max_tilt_rad`), else to the built-in vehicle's 25 degrees,
//! and says which limit it used and where it came from (issue 21). A bad `--vehicle` is
//! refused before any log is read, and nothing is written.

use std::fs;
use std::path::Path;

use crate::thrust_50hz::scaled_column;
use crate::util::identify::vehicle_file_from;
use crate::util::*;

/// The pitch command's column in `dnnctl fly`'s CSV.
const PITCH: &str = "cmd_pitch_rad";

/// The largest |value| of the column `name` of the CSV `log`.
fn column_max_abs(log: &Path, name: &str) -> f64 {
    let text = fs::read_to_string(log).unwrap();
    let mut lines = text.lines();
    let c = lines
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == name)
        .unwrap();
    lines
        .map(|l| l.split(',').nth(c).unwrap().parse::<f64>().unwrap().abs())
        .fold(0.0, f64::max)
}

/// `ingest`'s warnings (the manifest's) about the pitch or roll limit, for `log`, with
/// `extra` arguments.
fn tilt_warnings(log: &Path, dataset: &Path, extra: &[&str]) -> Vec<String> {
    let mut args = vec!["--samples-per-axis", "500"];
    args.extend_from_slice(extra);
    ok(&mut ingest_cmd(log, None, dataset, &args));
    manifest(dataset)["logs"][0]["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .filter(|w| w.contains("tilt limit"))
        .collect()
}

/// A Bebop vehicle file whose tilt limit is `deg` degrees.
fn vehicle_tilting(dir: &Path, deg: f64) -> std::path::PathBuf {
    let base = repo_root().join("data/vehicles/bebop2.toml");
    let name = format!("tilt{deg}");
    vehicle_file_from(&base, dir, &name, &[("max_tilt_rad", deg.to_radians())])
}

#[test]
fn a_30_degree_log_warns_with_the_built_in_limit_and_not_with_a_35_degree_vehicle() {
    let dir = tempdir();
    let d = dir.path();
    let flown = d.join("circle.csv");
    fly_to(&flown, &["--trajectory", "circle", "--speed", "1.5"]);
    // The pitch command scaled so that it reaches 30 degrees.
    let log = d.join("tilting.csv");
    let factor = 30f64.to_radians() / column_max_abs(&flown, PITCH);
    scaled_column(&flown, PITCH, factor, &log);
    assert!((column_max_abs(&log, PITCH).to_degrees() - 30.0).abs() < 1e-9);

    let w = tilt_warnings(&log, &d.join("default.parquet"), &[]);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("pitch (x axis) command reaches 0.524 rad (30.0 degrees)")
            && w[0].contains(
                "beyond the tilt limit of 0.436 rad (25.0 degrees, the built-in vehicle's"
            ),
        "{w:?}"
    );

    let v35 = vehicle_tilting(d, 35.0);
    let v35_arg = v35.to_str().unwrap();
    let w = tilt_warnings(&log, &d.join("v35.parquet"), &["--vehicle", v35_arg]);
    assert!(w.is_empty(), "{w:?}");

    // A vehicle below the log's tilt: the warning names its limit and its file.
    let v28 = vehicle_tilting(d, 28.0);
    let w = tilt_warnings(
        &log,
        &d.join("v28.parquet"),
        &["--vehicle", v28.to_str().unwrap()],
    );
    assert_eq!(w.len(), 1, "{w:?}");
    let from = format!(
        "0.489 rad (28.0 degrees, the vehicle file {}'s max_tilt_rad)",
        v28.display()
    );
    assert!(w[0].contains(&from), "{w:?}");
}

#[test]
fn a_bad_vehicle_is_refused_before_any_log_is_read() {
    let dir = tempdir();
    let d = dir.path();
    let log = d.join("circle.csv");
    fly_to(&log, &[]);
    let missing = d.join("missing.toml");
    let broken = write_file(d, "broken.toml", "max_tilt_rad = { value = \"steep\" }\n");
    let too_steep = vehicle_tilting(d, 80.0);
    for (vehicle, needle) in [
        (&missing, "missing.toml"),
        (&broken, "broken.toml"),
        (&too_steep, "max_tilt_rad"),
    ] {
        let ds = d.join("dataset.parquet");
        let out = ingest_cmd(&log, None, &ds, &["--vehicle", vehicle.to_str().unwrap()])
            .output()
            .unwrap();
        refused(&out, &[needle]);
        assert!(!ds.exists() && !d.join("dataset.json").exists());
    }
    // The vehicle file is an input: ingest does not write its dataset over it.
    let out = ingest_cmd(
        &log,
        None,
        &too_steep,
        &["--vehicle", too_steep.to_str().unwrap()],
    )
    .output()
    .unwrap();
    assert!(!out.status.success());
    assert!(fs::read_to_string(&too_steep)
        .unwrap()
        .contains("max_tilt_rad"));
}
