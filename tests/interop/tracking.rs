//! A Crazyflie tracking log: pose and reference, no commands, in crazyflie-suite's
//! FileLogger layout (`timeTick` in ms, `roll, pitch, yaw` in degrees with the legacy pitch
//! sign, `stateX..stateVZ`, `targetX..targetVZ`, cells separated by ", "), written by pandas
//! (`tests/python/fly_to_tracking.py`) from simulated flights of a known vehicle, read
//! through the mapping docs/formats.md prints for it. `identify` takes what pose and
//! reference give (the rate, the drag, the logged tracking) and leaves the rest at the base
//! with the reason; `evaluate --log` flies the log's reference for its own duration with
//! every controller; `ingest` and shadow mode refuse it, naming the file.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::ingest_layouts::documented_mapping;
use crate::python::{python, python_script};
use crate::util::identify::{identify, value, vehicle_file};
use crate::util::*;

/// The flown vehicle's values away from the built-in bebop2's (latency 0.05 s, wn 10 rad/s,
/// drag 0).
const LATENCY_S: f64 = 0.08;
const WN_RAD_S: f64 = 12.0;
const DRAG_N_S_PER_M: f64 = 0.3;
const HOVER_S: f64 = 2.0;

struct Logs {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    /// The fly CSVs (the truth) and their tracking logs, eight then circle.
    fly: Vec<PathBuf>,
    tracking: Vec<PathBuf>,
    mapping: PathBuf,
}

/// The known vehicle's eight (xy) and circle (xz), 60 s each, as tracking logs; made once.
fn logs() -> &'static Logs {
    static LOGS: OnceLock<Logs> = OnceLock::new();
    LOGS.get_or_init(|| {
        let tmp = tempdir();
        let dir = tmp.path().to_path_buf();
        let truth = vehicle_file(
            &dir,
            "true",
            &[
                ("latency_s", LATENCY_S),
                ("attitude_natural_frequency_rad_s", WN_RAD_S),
                ("drag_n_s_per_m", DRAG_N_S_PER_M),
            ],
        );
        let (mut fly, mut tracking) = (Vec::new(), Vec::new());
        for (shape, plane, seed) in [("eight", "xy", "1"), ("circle", "xz", "2")] {
            let f = dir.join(format!("{shape}.csv"));
            ok(dnnctl()
                .args(["--quiet", "fly", "--trajectory", shape, "--plane", plane])
                .args(["--duration", "60", "--hover", "2", "--seed", seed])
                .arg("--vehicle")
                .arg(&truth)
                .arg("-o")
                .arg(&f));
            let t = dir.join(format!("cf_{shape}.csv"));
            ok(python()
                .arg(python_script("fly_to_tracking.py"))
                .arg(&f)
                .arg(&t));
            fly.push(f);
            tracking.push(t);
        }
        let mapping = write_file(
            &dir,
            "crazyflie_tracking.toml",
            &documented_mapping("crazyflie_tracking"),
        );
        Logs {
            _dir: tmp,
            dir,
            fly,
            tracking,
            mapping,
        }
    })
}

/// A fresh directory under the shared one.
fn sub(name: &str) -> PathBuf {
    let d = logs().dir.join(name);
    fs::create_dir(&d).unwrap();
    d
}

/// The columns of a `dnnctl fly` CSV by name.
pub fn fly_columns(path: &Path) -> std::collections::BTreeMap<String, Vec<f64>> {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut cols: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for line in lines {
        for (h, v) in head.iter().zip(line.split(',')) {
            cols.entry(h.to_string())
                .or_default()
                .push(v.parse().unwrap());
        }
    }
    cols
}

/// The flights' mean |reference - pose| per axis in the heading frame (yaw of the
/// quaternion), from the fly CSVs: the logged tracking error, computed apart from dnnctl.
#[allow(clippy::needless_range_loop)]
pub fn tracking_mae_m(fly: &[PathBuf]) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut n = 0.0;
    for f in fly {
        let c = fly_columns(f);
        for k in 0..c["t_s"].len() {
            let q = |s: &str| c[s][k];
            let (x, y, z, w) = (q("qx"), q("qy"), q("qz"), q("qw"));
            let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
            let d = [
                q("ref_x_m") - q("x_m"),
                q("ref_y_m") - q("y_m"),
                q("ref_z_m") - q("z_m"),
            ];
            let (s, cy) = yaw.sin_cos();
            let e = [cy * d[0] + s * d[1], -s * d[0] + cy * d[1], d[2]];
            for i in 0..3 {
                sum[i] += e[i].abs();
            }
            n += 1.0;
        }
    }
    sum.map(|s| s / n)
}

/// An identify report of tracking logs flown with drag `drag_n_s_per_m` (the fly CSVs
/// `fly`): every value fitted from the commands at the base's with the reason "log has no
/// commands", no PID; the control rate seen, the drag within 10 % and the logged tracking
/// MAE within 1 % of [`tracking_mae_m`].
pub fn assert_gives_what_a_tracking_log_gives(
    report: &Value,
    fly: &[PathBuf],
    drag_n_s_per_m: f64,
) {
    assert_eq!(report["no_commands"], true, "{report:#}");
    // Fitted from the commands: the base's, with the reason, never the truth's.
    for k in [
        "latency_s",
        "attitude_natural_frequency_rad_s",
        "attitude_damping_ratio",
        "vertical_velocity_gain_1_s",
        "mass_factor",
        "max_tilt_rad",
        "max_vertical_speed_m_s",
    ] {
        let (_, status) = value(report, k);
        assert_eq!(status, "base", "{k}");
        let why = report["not_identified"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p[0] == k)
            .unwrap_or_else(|| panic!("{k} noted"));
        assert!(
            why[1].as_str().unwrap().starts_with("log has no commands"),
            "{why}"
        );
    }
    assert_eq!(value(report, "latency_s").0, 0.05);
    assert_eq!(value(report, "attitude_natural_frequency_rad_s").0, 10.0);
    assert!(report["pid"].as_array().unwrap().is_empty());
    // Had from pose and reference: the rate, the drag (tilt and velocity), the tracking.
    assert_eq!(value(report, "control_rate_hz"), (100.0, "seen".into()));
    let (drag, status) = value(report, "drag_n_s_per_m");
    assert_eq!(status, "identified", "{report:#}");
    assert!(
        (drag - drag_n_s_per_m).abs() <= 0.1 * drag_n_s_per_m,
        "drag {drag}"
    );
    let got = &report["logged_tracking_mae_m"];
    for (i, want) in tracking_mae_m(fly).iter().enumerate() {
        let g = got[i].as_f64().unwrap();
        assert!(
            (g - want).abs() <= 0.01 * want + 1e-5,
            "axis {i}: {g} vs {want}"
        );
    }
}

#[test]
fn identify_takes_from_a_tracking_log_what_pose_and_reference_give() {
    let l = logs();
    let d = sub("identify");
    let m = l.mapping.to_str().unwrap();
    let (toml, report) = identify(&d, &l.tracking, &["--mapping", m]);
    assert_gives_what_a_tracking_log_gives(&report, &l.fly, DRAG_N_S_PER_M);
    // The vehicle file marks them, and has no PID of the logs.
    let text = fs::read_to_string(&toml).unwrap();
    let latency = text
        .lines()
        .find(|l| l.starts_with("latency_s = "))
        .unwrap();
    assert!(
        latency.contains("not identified: log has no commands"),
        "{latency}"
    );
    assert!(!text.contains("[pid]"), "{text}");
    let md = fs::read_to_string(d.join("identified.identify.md")).unwrap();
    assert!(md.contains("The logs have no commands") && md.contains("log has no commands"));
    // The summary line says so too.
    let out = ok(dnnctl()
        .arg("identify")
        .args(&l.tracking)
        .args(["--mapping", m, "--force", "-o"])
        .arg(&toml));
    let err = stderr(&out);
    assert!(
        err.contains("latency 0.050 s (base: log has no commands")
            && err.contains("logged tracking MAE x/y/z")
            && err.contains("pid.x: the base's gains (log has no commands"),
        "{err}"
    );
}

/// `dnnctl evaluate --model M --log LOG [--mapping MAP] --reports DIR` (the test model).
pub fn evaluate_log(log: &Path, mapping: Option<&Path>, reports: &Path) -> std::process::Command {
    let mut c = dnnctl();
    c.args(["evaluate", "--model"])
        .arg(model())
        .arg("--log")
        .arg(log);
    if let Some(m) = mapping {
        c.arg("--mapping").arg(m);
    }
    c.arg("--reports").arg(reports);
    c
}

/// An `evaluate --log --json` report `r` of a tracking log replayed after a hover of
/// `hover_s`: every controller's row, each on the log's reference (`trajectory...`), scored
/// for the log's own duration (that of its fly CSV `fly`) less the hover.
pub fn assert_flies_every_row(r: &Value, trajectory: &str, fly: &Path, hover_s: f64) {
    let groups = r["groups"].as_array().unwrap();
    let mut controllers: Vec<&str> = groups
        .iter()
        .map(|g| g["controller"].as_str().unwrap())
        .collect();
    controllers.sort();
    let mut every = ["PID", "DNN0", "DNN", "PID tuned", "PID+FF", "PID tuned+FF"];
    every.sort();
    assert_eq!(controllers, every, "{r:#}");
    for g in groups {
        assert!(g["trajectory"].as_str().unwrap().starts_with(trajectory));
        assert!(g["mae_m"]["mean"].as_f64().unwrap() < 1.0, "{g}");
    }
    // The log's reference (the rows in flight: 60 s and the hover, 10 ms apart) less the
    // hover flown first.
    let t = &fly_columns(fly)["t_s"];
    let want = t[t.len() - 1] - t[0] - hover_s;
    let scored = number(&r["spec"]["settings"]["scored_duration_s"]);
    assert!((scored - want).abs() < 0.011, "{scored} vs {want}");
}

#[test]
fn evaluate_log_flies_a_tracking_logs_reference_for_its_own_duration() {
    let l = logs();
    let d = sub("evaluate");
    let out = ok(evaluate_log(&l.tracking[0], Some(&l.mapping), &d)
        .args(["--quiet", "--json", "--repetitions", "1"])
        .args(["--hover", &HOVER_S.to_string()]));
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_flies_every_row(&r, "replay of cf_eight", &l.fly[0], HOVER_S);
}

#[test]
fn ingest_and_shadow_mode_refuse_a_tracking_log_naming_it() {
    let l = logs();
    let d = sub("refused");
    let log = &l.tracking[0];
    let name = log.display().to_string();
    let ds = d.join("ds.parquet");
    let out = fails(&mut ingest_cmd(log, Some(&l.mapping), &ds, &[]));
    refused(
        &out,
        &[&name, "the log has no commands", "csv.command = [x, y, z]"],
    );
    assert!(!ds.exists());
    let reports = d.join("reports");
    let out = fails(evaluate_log(log, Some(&l.mapping), &reports).arg("--open-loop"));
    refused(
        &out,
        &[&name, "the log has no commands", "without --open-loop"],
    );
    assert!(!reports.join("evaluate").exists());
}

#[test]
fn bad_tracking_mappings_and_logs_are_refused_with_the_place() {
    let l = logs();
    let d = sub("bad");
    let good = fs::read_to_string(&l.mapping).unwrap();
    let out_toml = d.join("v.toml");
    let run = |map: &Path, log: &Path| {
        fails(
            dnnctl()
                .arg("identify")
                .arg(log)
                .arg("--mapping")
                .arg(map)
                .arg("-o")
                .arg(&out_toml),
        )
    };
    // A column the log does not have: the file, the line, the column and the header.
    let missing = write_file(
        &d,
        "missing.toml",
        &good.replace("\"targetVX\"", "\"ctrltarget.vx\""),
    );
    refused(
        &run(&missing, &l.tracking[0]),
        &[
            &l.tracking[0].display().to_string(),
            "line 1",
            "ctrltarget.vx",
            "no such column",
            "targetVX",
        ],
    );
    // Two command columns are neither a command nor none.
    let two = write_file(
        &d,
        "two.toml",
        &good.replace(
            "[csv.fields]",
            "command = [\"roll\", \"pitch\"]\n\n[csv.fields]",
        ),
    );
    refused(
        &run(&two, &l.tracking[0]),
        &[
            "two.toml",
            "expected 3 column names",
            "found 2",
            "tracking log",
        ],
    );
    // Too short a tracking log: 150 rows in flight.
    let text = fs::read_to_string(&l.tracking[0]).unwrap();
    let short: Vec<&str> = text.lines().take(251).collect();
    let short_log = write_file(&d, "short.csv", &(short.join("\n") + "\n"));
    refused(
        &run(&l.mapping, &short_log),
        &["short.csv", "150 reference samples", "at least 200"],
    );
    assert!(!out_toml.exists());
}
