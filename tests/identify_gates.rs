//! Tests of `dnnctl identify`'s gates (`dnnctl_ident::gates`): weak data (a hover, a bench
//! log, 1 % of the excitation) leaves each affected value at the base vehicle's, with the gate's reason in the report, the vehicle file and
//! the summary line; a value at a bound of its scan is never written as identified; a
//! rejected PID axis keeps the base's gains for that axis only; a validation flight that
//! does not finish is "not validated", not a number.

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::identify::{identify, value, vehicle_file, FITTED};
use crate::util::*;

/// A 30 s log (2 s of hover first) flown with `args` into `dir/name`.
fn log(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let p = dir.join(name);
    fly_to(&p, &[&["--hover", "2"], args].concat());
    p
}

/// Why the report left `key` at the base's.
fn reason(report: &Value, key: &str) -> String {
    report["not_identified"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r[0] == key)
        .map(|r| r[1].as_str().unwrap().to_string())
        .unwrap_or_else(|| panic!("{key} not identified, with a reason: {report:#}"))
}

/// `key` is the base's (with the base's value), the report's reason contains `why`, and the
/// vehicle file's source of `key` says the same.
fn at_base(report: &Value, toml: &str, key: &str, base: f64, why: &str) {
    let (v, status) = value(report, key);
    assert_eq!(status, "base", "{key}: {report:#}");
    assert_eq!(v, base, "{key}");
    let r = reason(report, key);
    assert!(r.contains(why), "{key}: {r}");
    let line = toml
        .lines()
        .find(|l| l.starts_with(&format!("{key} = ")))
        .unwrap();
    assert!(
        line.contains("not identified") && line.contains(why),
        "{line}"
    );
}

/// The built-in vehicle's value of `key`.
fn builtin(key: &str) -> f64 {
    let text = fs::read_to_string(repo_root().join("data/vehicles/bebop2.toml")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("{key} = ")))
        .unwrap();
    let v = line
        .split("value = ")
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap();
    v.trim().parse().unwrap()
}

/// A hover: the PID's answer to the position noise is all the commands there are. Every
/// fitted value stays at the base's for too little excitation (on main: latency, loops and
/// vertical gain "identified", the gain 56 1/s); the PID, which the errors do determine, is
/// identified; the summary line marks each value with its reason.
#[test]
fn a_hover_only_log_leaves_every_fitted_value_at_the_base() {
    let dir = tempdir();
    let hover = log(dir.path(), "hover.mcap", &["--trajectory", "hover"]);
    let out_file = dir.path().join("v.toml");
    let out = ok(dnnctl()
        .args(["identify", "--json"])
        .arg(&hover)
        .arg("-o")
        .arg(&out_file));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let toml = fs::read_to_string(&out_file).unwrap();
    for key in FITTED {
        at_base(&report, &toml, key, builtin(key), "too little excitation");
    }
    assert!(
        toml.contains("\n[pid]\n") && toml.contains("x identified"),
        "{toml}"
    );
    let e = stderr(&out);
    let summary = e.lines().find(|l| l.contains("v.toml: latency")).unwrap();
    assert!(
        summary.contains("latency 0.050 s (base: too little excitation")
            && summary.contains("drag 0.000 N s/m (base: too little excitation"),
        "{summary}"
    );
    let md = fs::read_to_string(dir.path().join("v.identify.md")).unwrap();
    assert!(
        md.contains("`latency_s` not written (the base's value stands): too little excitation"),
        "{md}"
    );
}

/// A 1 cm circle at 1 cm/s without position noise: about 1 % of the tilt and velocity of
/// the 1 m, 1 m/s flights the fits are measured on. The loops and the drag stay at the
/// base's for too little excitation; 3 cm of position noise on a full eight: the drag fit
/// explains nothing (R^2 0.0003 on 2026-12-20) and the vertical gain is implausible.
#[test]
fn weak_excitation_and_a_poor_fit_leave_the_values_at_the_base() {
    let dir = tempdir();
    let weak = log(
        dir.path(),
        "weak.mcap",
        &[
            "--radius",
            "0.01",
            "--speed",
            "0.01",
            "--position-noise",
            "0",
        ],
    );
    let (out, report) = identify(dir.path(), &[weak], &[]);
    let toml = fs::read_to_string(&out).unwrap();
    for key in ["latency_s", "attitude_damping_ratio", "drag_n_s_per_m"] {
        at_base(&report, &toml, key, builtin(key), "too little excitation");
    }
    let noisy_dir = tempdir();
    let noisy = log(
        noisy_dir.path(),
        "noisy.mcap",
        &["--trajectory", "eight", "--position-noise", "0.03"],
    );
    let (out, report) = identify(noisy_dir.path(), &[noisy], &[]);
    let toml = fs::read_to_string(&out).unwrap();
    at_base(
        &report,
        &toml,
        "drag_n_s_per_m",
        0.0,
        "explains too little of the data",
    );
    for key in ["vertical_velocity_gain_1_s", "mass_factor"] {
        at_base(
            &report,
            &toml,
            key,
            builtin(key),
            "not physically plausible",
        );
    }
    // The attitude is measured without noise: its fits stand.
    assert_eq!(value(&report, "latency_s").1, "identified", "{report:#}");
}

/// No latency at a bound of its scan (0 to 0.3 s) is written as identified: a vehicle with
/// none gives the bottom (the loops stand), one with 0.35 s the top (the loops, fitted with
/// too short a delay, are refused too; on main: wn 7.6 for 10 rad/s "identified"). A PID
/// flown without an integral term gives the integral gain's least: that axis keeps the
/// base's gains, the other two are identified.
#[test]
fn no_value_at_a_bound_of_its_scan_is_written_as_identified() {
    let dir = tempdir();
    let none = vehicle_file(dir.path(), "none", &[("latency_s", 0.0)]);
    let late = vehicle_file(dir.path(), "late", &[("latency_s", 0.35)]);
    for (i, (vehicle, loops_stand)) in [(none, true), (late, false)].into_iter().enumerate() {
        let d = tempdir();
        let v = vehicle.to_str().unwrap();
        let l = log(
            d.path(),
            "eight.mcap",
            &["--trajectory", "eight", "--vehicle", v],
        );
        let (out, report) = identify(d.path(), &[l], &[]);
        let toml = fs::read_to_string(&out).unwrap();
        at_base(&report, &toml, "latency_s", 0.05, "at a bound of the scan");
        let (wn, status) = value(&report, "attitude_natural_frequency_rad_s");
        if loops_stand {
            assert_eq!(status, "identified", "case {i}: {report:#}");
            assert!((wn - 10.0).abs() <= 1.0, "case {i}: wn {wn}");
        } else {
            for key in ["attitude_natural_frequency_rad_s", "attitude_damping_ratio"] {
                at_base(&report, &toml, key, builtin(key), "at the top of its scan");
            }
        }
    }
    let d = tempdir();
    let l = log(
        d.path(),
        "kiz.mcap",
        &["--trajectory", "eight", "--pid-z", "1,0,0.2"],
    );
    let (out, report) = identify(d.path(), &[l], &[]);
    assert!(
        reason(&report, "pid.z").contains("at a bound of the scan"),
        "{report:#}"
    );
    let toml = fs::read_to_string(&out).unwrap();
    let pid_line = |axis: &str| {
        toml.lines()
            .find(|l| l.starts_with(&format!("{axis} = {{ kp")))
            .unwrap_or_else(|| panic!("pid.{axis} in {toml}"))
            .to_string()
    };
    // The base (built-in) vehicle has no [pid]: its PID is the default one.
    assert!(
        pid_line("z").starts_with("z = { kp = 1.0, ki = 0.1, kd = 0.2,"),
        "{toml}"
    );
    assert!(pid_line("x").contains("kp = 0.12"), "{toml}");
    let source = toml
        .lines()
        .find(|l| l.starts_with("source = \"u = kp"))
        .unwrap();
    assert!(
        source.contains("x identified") && source.contains("z the base's (at a bound of the scan"),
        "{source}"
    );
}

/// A base vehicle whose inner loop assumes half its true mass (a mass factor the logs,
/// without vertical excitation, cannot correct): the validation flight crashes, and the
/// report, the JSON and the summary line say so and give no simulated error (on main: an
/// MAE as if validated).
#[test]
fn a_validation_flight_that_does_not_finish_is_not_validated() {
    let dir = tempdir();
    let log = dir.path().join("f.csv");
    fly_to(&log, &["--trajectory", "eight", "--hover", "2"]);
    let mapping = write_file(
        dir.path(),
        "no_attitude.toml",
        "[csv]\ntime = \"t_s\"\nposition = [\"x_m\", \"y_m\", \"z_m\"]\nvelocity = [\"vx_m_s\", \"vy_m_s\", \"vz_m_s\"]\n\
         reference_position = [\"ref_x_m\", \"ref_y_m\", \"ref_z_m\"]\ncommand = [\"cmd_pitch_rad\", \"cmd_roll_rad\", \"cmd_vz_m_s\"]\n",
    );
    // A base whose inner loop assumes half the true mass (the log does not excite the
    // vertical loop, so the mass factor stays the base's): the validation flight sinks and
    // crashes. (A base whose thrust cannot lift it, max_thrust_n 4 N for 0.5 kg, was used
    // here until identify refused such a base: tests/thrust.rs.)
    let base = vehicle_file(dir.path(), "weak", &[("mass_factor", 1.9)]);
    let out = ok(dnnctl()
        .args(["identify", "--json", "--validate"])
        .arg(&log)
        .arg("--mapping")
        .arg(&mapping)
        .arg("--base")
        .arg(&base)
        .arg("-o")
        .arg(dir.path().join("v.toml")));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let v = &report["validation"][0];
    assert_eq!(v["validated"], false, "{v:#}");
    assert!(v["simulated_mae_m"].is_null(), "{v:#}");
    let stop = v["stop"].as_str().unwrap();
    assert!(stop.contains(" at t = "), "{stop}");
    let e = stderr(&out);
    assert!(
        e.lines().any(
            |l| l.starts_with("validate f.csv: not validated: the simulated flight")
                && l.contains(stop)
        ),
        "{e}"
    );
    let md = fs::read_to_string(dir.path().join("v.identify.md")).unwrap();
    assert!(md.contains("| not validated |"), "{md}");
}

/// A bench log: the commands of a flown eight while the vehicle is held still (the hover's
/// pose with about 1 mm of position noise, no motion). Nothing about the vehicle can be had
/// from it: `identify` exits non-zero, gives each value's reason (the attitude does not
/// move; the vertical command too small) and writes no vehicle file. On main the reason
/// was "the pitch command does not vary", while it varies by 0.095 rad.
#[test]
fn a_bench_log_identifies_no_vehicle_value_and_says_the_attitude_does_not_move() {
    let dir = tempdir();
    let flown = dir.path().join("flown.csv");
    fly_to(&flown, &["--trajectory", "eight", "--hover", "2"]);
    let bench = dir.path().join("bench.csv");
    fs::write(&bench, held_still(&fs::read_to_string(&flown).unwrap())).unwrap();
    let vehicle = dir.path().join("bench.toml");
    let out = fails(dnnctl().arg("identify").arg(&bench).arg("-o").arg(&vehicle));
    let e = stderr(&out);
    assert!(
        e.contains("nothing could be identified from the logs"),
        "{e}"
    );
    let reason = |key: &str| {
        e.lines()
            .find(|l| l.trim_start().starts_with(&format!("{key}: ")))
            .unwrap_or_else(|| panic!("{key}: {e}"))
            .to_string()
    };
    for key in [
        "latency_s",
        "attitude_natural_frequency_rad_s",
        "attitude_damping_ratio",
        "drag_n_s_per_m",
    ] {
        assert!(
            reason(key).contains("attitude does not vary in the logs"),
            "{e}"
        );
    }
    for key in ["mass_factor", "vertical_velocity_gain_1_s"] {
        assert!(reason(key).contains("too little excitation"), "{e}");
    }
    assert!(!vehicle.exists());
}

/// `fly`'s CSV with the vehicle held at the origin, 2 m up, level: position (measured and
/// true) the hover's plus a seeded noise of about 1 mm, every velocity and rate zero; the
/// reference and the commands as flown.
fn held_still(csv: &str) -> String {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut noise_m = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % 2001) as f64 * 1e-6 - 1e-3
    };
    let mut out = header.join(",") + "\n";
    for line in lines {
        let cells: Vec<String> = line
            .split(',')
            .zip(&header)
            .map(|(cell, name)| {
                let measured = name.strip_prefix("true_").unwrap_or(name);
                match measured {
                    "x_m" | "y_m" => noise_m().to_string(),
                    "z_m" => (2.0 + noise_m()).to_string(),
                    "qw" => "1.0".to_string(),
                    "qx" | "qy" | "qz" | "vx_m_s" | "vy_m_s" | "vz_m_s" | "p_rad_s" | "q_rad_s"
                    | "r_rad_s" => "0.0".to_string(),
                    _ => cell.to_string(),
                }
            })
            .collect();
        out += &(cells.join(",") + "\n");
    }
    out
}
