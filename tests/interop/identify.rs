//! `dnnctl identify` on a known vehicle's flights rewritten by third-party writers (a PX4
//! ULog and a Crazyflie-style CSV, `tests/python/fly_to_px4.py`).

use std::fs;

use crate::python::{python, python_script};
use crate::util::identify::{identify, value, vehicle_file};
use crate::util::*;

/// The Crazyflie-style CSV mapping of `fly_to_px4.py crazyflie`: ms ticks, degrees, pitch
/// nose-up positive, the Kalman estimator's quaternion, on-ground rows dropped.
const CRAZYFLIE_MAPPING: &str = r#"[csv]
time = "timeTick"
time_unit = "ms"
position = ["stateX", "stateY", "stateZ"]
velocity = ["stateVX", "stateVY", "stateVZ"]
quaternion = ["stateQX", "stateQY", "stateQZ", "stateQW"]
reference_position = ["target_x", "target_y", "target_z"]
reference_velocity = ["target_vx", "target_vy", "target_vz"]
command = ["ctrl_pitch", "ctrl_roll", "ctrl_vz"]
where = "target_z > 0.2"

[csv.fields]
ctrl_pitch = { unit = "deg", sign = -1 }
ctrl_roll = { unit = "deg" }
"#;

/// A known vehicle's simulated flights rewritten by third-party writers: a PX4 ULog by
/// pyulog's `write_ulog` (vehicle_local_position, vehicle_attitude, vehicle_attitude_setpoint,
/// vehicle_local_position_setpoint, trajectory_setpoint, in NED/FRD) and a Crazyflie-style
/// CSV read through a mapping (`tests/python/fly_to_px4.py`). `identify` on each finds the
/// vehicle as on `fly`'s own logs: latency within one control step, the others within 10 %,
/// and the x/y PID that flew.
#[test]
fn identify_finds_the_vehicle_in_a_px4_ulog_and_a_crazyflie_csv() {
    let dir = tempdir();
    let d = dir.path();
    let (lat, wn, zeta, drag, mf) = (0.08, 12.0, 0.9, 0.3, 1.2);
    let truth = vehicle_file(
        d,
        "true",
        &[
            ("latency_s", lat),
            ("attitude_natural_frequency_rad_s", wn),
            ("attitude_damping_ratio", zeta),
            ("drag_n_s_per_m", drag),
            ("mass_factor", mf),
        ],
    );
    let mut ulogs = Vec::new();
    let mut cfs = Vec::new();
    for (shape, plane, seed) in [("eight", "xy", "1"), ("circle", "xz", "2")] {
        let fly_csv = d.join(format!("{shape}.csv"));
        ok(dnnctl()
            .args(["--quiet", "fly", "--trajectory", shape, "--plane", plane])
            .args([
                "--duration",
                "60",
                "--hover",
                "2",
                "--seed",
                seed,
                "--vehicle",
            ])
            .arg(&truth)
            .arg("-o")
            .arg(&fly_csv));
        for (kind, out, list) in [
            ("ulog", d.join(format!("{shape}.ulg")), &mut ulogs),
            ("crazyflie", d.join(format!("cf_{shape}.csv")), &mut cfs),
        ] {
            ok(python()
                .arg(python_script("fly_to_px4.py"))
                .arg(kind)
                .arg(&fly_csv)
                .arg(&out));
            list.push(out);
        }
    }
    let mapping = d.join("crazyflie.toml");
    fs::write(&mapping, CRAZYFLIE_MAPPING).unwrap();
    let m = mapping.to_string_lossy().into_owned();
    for (what, logs, extra) in [
        ("PX4 ULog", &ulogs, vec![]),
        ("Crazyflie CSV", &cfs, vec!["--mapping", m.as_str()]),
    ] {
        let sub = d.join(what.replace(' ', "_"));
        fs::create_dir(&sub).unwrap();
        let (_, report) = identify(&sub, logs, &extra);
        let got = |k: &str| {
            let (v, status) = value(&report, k);
            assert_eq!(status, "identified", "{what}: {k}: {report:#}");
            v
        };
        let l = got("latency_s");
        assert!((l - lat).abs() <= 0.01 + 1e-9, "{what}: latency {l}");
        for (k, want) in [
            ("attitude_natural_frequency_rad_s", wn),
            ("attitude_damping_ratio", zeta),
            ("mass_factor", mf),
            ("drag_n_s_per_m", drag),
        ] {
            let v = got(k);
            assert!((v - want).abs() <= 0.1 * want, "{what}: {k} {v}");
        }
        // The PID that flew (the built-in's x and y gains: kp 0.12, ki 0.02, kd 0.38).
        for axis in &report["pid"].as_array().unwrap()[..2] {
            for (g, want) in [("kp", 0.12), ("ki", 0.02), ("kd", 0.38)] {
                let v = axis[g].as_f64().unwrap();
                assert!((v - want).abs() <= 0.1 * want, "{what}: {g} {v}: {axis}");
            }
        }
        assert_eq!(report["control_steps"], 12000, "{what}");
    }
}
