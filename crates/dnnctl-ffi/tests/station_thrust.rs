//! The ABI's simulator, velocity estimator and PID on a thrust-commanded vehicle at 50 Hz
//! (issue 21): the PX4 x500 file with `control_rate_hz` 50, flown through the C functions as
//! a node does (`dnnctl_sim_new` and `dnnctl_pid_new` with the file), is `simulate` with
//! `Pid` on the same file bit for bit, every z command a thrust in N; the PID of the same
//! vehicle at 100 Hz in the same loop is not (the check can fail).

use crate::node_loop;

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::ptr::null_mut;

use dnnctl_ffi::station::*;
use dnnctl_ffi::DnnctlStatus;
use dnnctl_sim::paper::CENTRE_M;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape};
use dnnctl_sim::vehicle::Vehicle;

const CIRCLE: &str = r#"{"trajectory": "circle", "radius_m": 1, "speed_m_s": 1, "hover_s": 2}"#;
const DURATION_S: f64 = 8.0;
const SEED: u64 = 5;

/// The x500 base file (100 Hz).
fn base_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/vehicles/px4_x500.toml")
}

/// The x500 base file at 50 Hz, written into `dir`.
fn x500_at_50_hz(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(base_file()).unwrap();
    let line = "control_rate_hz = { value = 100.0,";
    assert!(text.contains(line));
    let path = dir.join("x500_50hz.toml");
    std::fs::write(
        &path,
        text.replace(line, "control_rate_hz = { value = 50.0,"),
    )
    .unwrap();
    path
}

/// The circle flown through the ABI on `vehicle`, by the ABI's PID for the vehicle file
/// `pid_vehicle`: the MAE and every command.
fn fly_through_the_abi(vehicle: &CString, pid_vehicle: &CString) -> (f64, Vec<[f64; 3]>) {
    unsafe {
        let mut pid = null_mut();
        assert_eq!(
            dnnctl_pid_new(pid_vehicle.as_ptr(), &mut pid),
            DnnctlStatus::Ok
        );
        let mut flight =
            node_loop::fly_vehicle_as_a_node(vehicle.as_ptr(), CIRCLE, DURATION_S, SEED, |tick| {
                node_loop::pid_command(pid, tick)
            });
        dnnctl_pid_free(pid);
        (flight.mae_m, std::mem::take(&mut flight.commands))
    }
}

#[test]
fn a_thrust_vehicle_at_50_hz_stepped_through_the_abi_is_simulate_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = x500_at_50_hz(dir.path());
    let vehicle = CString::new(path.to_str().unwrap()).unwrap();
    let (mae, commands) = fly_through_the_abi(&vehicle, &vehicle);

    let mut config = SimConfig::default();
    Vehicle::read(&path).unwrap().apply(&mut config);
    config.duration_s = 2.0 + DURATION_S;
    config.seed = SEED;
    assert_eq!(config.control_rate_hz, 50.0);
    let shape = Shape::Circle {
        radius_m: 1.0,
        speed_m_s: 1.0,
    };
    let trajectory = BuiltIn::new(shape, Plane::Xy, CENTRE_M, 2.0).unwrap();
    let gains = PidGains::for_vehicle(&config.vehicle);
    let mut pid = Pid::new(gains, &config.vehicle, 1.0 / config.control_rate_hz);
    let flight = simulate(&config, &trajectory, &mut pid, &mut |_| {}).unwrap();
    // 10 s at 50 Hz.
    assert_eq!(flight.steps.len(), 500);
    assert_eq!(node_loop::first_differing_step(&commands, &flight), None);
    let expected = mean_position_error_m(&flight, 2.0).unwrap();
    assert_eq!(
        mae.to_bits(),
        expected.to_bits(),
        "{mae} against {expected}"
    );
    // The z command is the thrust, about the 2 kg hover's 19.6 N, within [0, 34.19] N.
    let hover_n = 2.0 * 9.80665;
    for (k, u) in commands.iter().enumerate() {
        assert!((u[2] - hover_n).abs() < 0.25 * hover_n, "step {k}: {u:?}");
    }

    // The PID of the same vehicle at its file's 100 Hz (its integral and derivative steps
    // 0.01 s) in the same loop: not simulate's.
    let base = CString::new(base_file().to_str().unwrap()).unwrap();
    let (_, at_100) = fly_through_the_abi(&vehicle, &base);
    let first = node_loop::first_differing_step(&at_100, &flight);
    eprintln!("the 100 Hz PID differs from step {first:?}");
    assert!(first.is_some());
}
