//! `dnnctl identify` on the real CSV layouts of `tests/interop/ingest_layouts.rs` (issue 21,
//! "what it must show", first bullet): a known vehicle's simulated flights (`util::identify`'s
//! [`TRUTH`]: latency 0.08 s, wn 12 rad/s, zeta 0.9, drag 0.3 N s/m, mass factor 1.2) rewritten
//! by pandas as a vector-cell CSV, as Euler attitude and setpoints in degrees, and as a NED
//! log with scalar-first quaternions and a quaternion setpoint (`tests/python/make_layouts.py
//! write LAYOUT OUT --from FLY.csv`), identified through the mapping docs/formats.md prints
//! for each layout, with no conversion script. Checked: the latency within one control step,
//! the attitude loop, vertical gain, mass factor, drag, position noise and the PID of each
//! axis within 10 % of the truth; nothing else written as identified; and every value the
//! one `identify` finds on `fly`'s own CSVs, so the layout loses nothing. (On main the
//! vertical gain came out 4.49 1/s for the true 4.0, biased by the position noise, and the
//! z PID ki 0.35, kp 0.89, kd 0.27 for 0.1, 1.0, 0.2: the fit integrated through the
//! saturated climbs, where the controller holds its integral.)

use std::path::PathBuf;
use std::sync::OnceLock;

use serde_json::Value;

use crate::ingest_layouts::{documented_mapping, layout_script};
use crate::util::identify::{identify, value, vehicle_file, FITTED, TRUTH};
use crate::util::{fly_seeded, tempdir, write_file};

/// The PID that flew (the built-in's kp, ki, kd): x and y, and z (whose integral is held
/// while the climbs saturate the command).
const PID_XY: [(&str, f64); 3] = [("kp", 0.12), ("ki", 0.02), ("kd", 0.38)];
const PID_Z: [(&str, f64); 3] = [("kp", 1.0), ("ki", 0.1), ("kd", 0.2)];

/// Largest relative difference between a layout's value and the one from `fly`'s own CSV
/// (the vector cells' numpy arrays carry 8 significant digits).
const SAME_REL: f64 = 1e-3;

struct Flights {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    /// `fly`'s CSVs of the true vehicle: the eight in xy and the circle in xz, 30 s each.
    fly: Vec<PathBuf>,
    /// `identify` on them.
    own: Value,
}

/// The known vehicle's two flights and their identification; made once for the file.
fn flights() -> &'static Flights {
    static FLIGHTS: OnceLock<Flights> = OnceLock::new();
    FLIGHTS.get_or_init(|| {
        let tmp = tempdir();
        let dir = tmp.path().to_path_buf();
        let truth = vehicle_file(&dir, "true", &TRUTH);
        let truth = truth.to_str().unwrap();
        let mut fly = Vec::new();
        for (shape, plane, seed) in [("eight", "xy", 1), ("circle", "xz", 2)] {
            let f = dir.join(format!("{shape}.csv"));
            let args = ["--trajectory", shape, "--plane", plane, "--hover", "2"];
            fly_seeded(&f, seed, &[&args[..], &["--vehicle", truth][..]].concat());
            fly.push(f);
        }
        let own_dir = dir.join("own");
        std::fs::create_dir(&own_dir).unwrap();
        let (_, own) = identify(&own_dir, &fly, &[]);
        Flights {
            _dir: tmp,
            dir,
            fly,
            own,
        }
    })
}

/// The flights written in `layout` by pandas and identified through its documented mapping.
fn identify_layout(layout: &str) -> Value {
    let f = flights();
    let dir = f.dir.join(layout);
    std::fs::create_dir(&dir).unwrap();
    let mut logs = Vec::new();
    for fly in &f.fly {
        let out = dir.join(fly.file_name().unwrap());
        layout_script(&[
            "write",
            layout,
            out.to_str().unwrap(),
            "--from",
            fly.to_str().unwrap(),
        ]);
        logs.push(out);
    }
    let map = write_file(&dir, "mapping.toml", &documented_mapping(layout));
    let (_, report) = identify(&dir, &logs, &["--mapping", map.to_str().unwrap()]);
    report
}

/// The report's identified keys, and each value the truth's (latency within one 100 Hz
/// step, the rest within 10 %), the PID's three axes too.
fn against_truth(report: &Value, layout: &str) {
    let mut identified: Vec<&str> = report["values"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["status"] == "identified")
        .map(|d| d["key"].as_str().unwrap())
        .collect();
    identified.sort_unstable();
    // The attitude, vertical and horizontal fits' keys and the position noise; the rest stay
    // the base's, or are seen (the control rate).
    let mut want = FITTED.to_vec();
    want.push("position_noise_std_m");
    want.sort_unstable();
    assert_eq!(identified, want, "{layout}: {report:#}");
    let truth = TRUTH.iter().chain(&[
        ("position_noise_std_m", 0.001),
        ("vertical_velocity_gain_1_s", 4.0),
    ]);
    for &(k, want) in truth {
        let (v, _) = value(report, k);
        eprintln!("identify {layout}: {k} {v} (true {want})");
        let tolerance = if k == "latency_s" { 0.01 } else { 0.1 * want };
        assert!((v - want).abs() <= tolerance + 1e-12, "{layout}: {k} {v}");
    }
    let pid = report["pid"].as_array().unwrap();
    assert_eq!(pid.len(), 3, "{layout}: {report:#}");
    for (axis, gains) in pid.iter().zip([PID_XY, PID_XY, PID_Z]) {
        assert!(axis["rejected"].is_null(), "{layout}: {axis}");
        for (g, want) in gains {
            let v = axis[g].as_f64().unwrap();
            eprintln!(
                "identify {layout}: pid.{} {g} {v} (true {want})",
                axis["axis"]
            );
            assert!((v - want).abs() <= 0.1 * want, "{layout}: {g} {v}: {axis}");
        }
    }
}

/// Every value and PID gain of `report` is the one from `fly`'s own CSVs.
fn same_as_own(report: &Value, layout: &str) {
    let own = &flights().own;
    let close = |what: &str, a: f64, b: f64| {
        assert!(
            (a - b).abs() <= SAME_REL * b.abs().max(1e-9),
            "{layout}: {what} {a}, from fly's CSV {b}"
        );
    };
    for d in own["values"].as_array().unwrap() {
        let k = d["key"].as_str().unwrap();
        let (v, status) = value(report, k);
        assert_eq!(status, d["status"].as_str().unwrap(), "{layout}: {k}");
        close(k, v, d["value"][0].as_f64().unwrap());
    }
    for (a, b) in report["pid"]
        .as_array()
        .unwrap()
        .iter()
        .zip(own["pid"].as_array().unwrap())
    {
        for g in ["kp", "ki", "kd"] {
            let what = format!("pid.{} {g}", a["axis"]);
            close(&what, a[g].as_f64().unwrap(), b[g].as_f64().unwrap());
        }
    }
    assert_eq!(report["control_steps"], own["control_steps"], "{layout}");
}

fn identifies(layout: &str) {
    let report = identify_layout(layout);
    against_truth(&report, layout);
    same_as_own(&report, layout);
}

#[test]
fn pandas_vector_cells_identify_the_true_vehicle() {
    identifies("pandas_vectors");
}

#[test]
fn euler_attitude_and_setpoints_in_degrees_identify_the_true_vehicle() {
    identifies("euler_deg");
}

#[test]
fn a_ned_log_with_scalar_first_quaternions_identifies_the_true_vehicle() {
    identifies("px4_quaternion");
}
