//! The ABI's simulator, velocity estimator and PID (issue 24: what `ros/dnnctl_node` and
//! `ros/dnnctl_sim_node` are made of) against the simulator's own loop: a flight stepped
//! through the C functions, with the velocity estimated from the published motion-capture
//! samples and the PID of the ABI, is `simulate` with `Pid` bit for bit; every bad input is
//! refused with its status and a message.

use crate::node_loop;

use std::ffi::CString;
use std::ptr::null_mut;

use dnnctl_ffi::simulator::*;
use dnnctl_ffi::station::*;
use dnnctl_ffi::{dnnctl_last_error, DnnctlStatus};
use dnnctl_sim::paper::CENTRE_M;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape};

const FAST_CIRCLE: &str =
    r#"{"trajectory": "circle", "radius_m": 1, "speed_m_s": 2, "hover_s": 2}"#;

fn message() -> String {
    let mut buf = vec![0u8; 512];
    let n = unsafe { dnnctl_last_error(buf.as_mut_ptr().cast(), buf.len()) };
    String::from_utf8_lossy(&buf[..n.min(511)]).into_owned()
}

/// Flies `duration_s` through the ABI as a node does: each control step, the samples taken
/// so far into the velocity estimator, the latest one's pose and the reference into the
/// PID, its command into the simulator. Returns the MAE and the commands.
fn fly_through_the_abi(duration_s: f64) -> (f64, Vec<[f64; 3]>) {
    unsafe {
        let mut pid = null_mut();
        assert_eq!(dnnctl_pid_new(std::ptr::null(), &mut pid), DnnctlStatus::Ok);
        let mut flight = node_loop::fly_as_a_node(FAST_CIRCLE, duration_s, 3, |tick| {
            node_loop::pid_command(pid, tick)
        });
        // After the end: refused, nothing flown.
        assert_eq!(
            dnnctl_sim_step(flight.sim, [0.0; 3].as_ptr(), 0.0),
            DnnctlStatus::InvalidInput
        );
        assert!(message().contains("ended"), "{}", message());
        dnnctl_pid_free(pid);
        (flight.mae_m, std::mem::take(&mut flight.commands))
    }
}

#[test]
fn a_flight_stepped_through_the_abi_is_simulate_bit_for_bit() {
    let duration_s = 8.0;
    let (mae, commands) = fly_through_the_abi(duration_s);
    let shape = Shape::Circle {
        radius_m: 1.0,
        speed_m_s: 2.0,
    };
    let trajectory = BuiltIn::new(shape, Plane::Xy, CENTRE_M, 2.0).unwrap();
    let config = SimConfig {
        duration_s: 2.0 + duration_s,
        seed: 3,
        ..SimConfig::default()
    };
    let mut pid = Pid::new(
        PidGains::default(),
        &config.vehicle,
        1.0 / config.control_rate_hz,
    );
    let flight = simulate(&config, &trajectory, &mut pid, &mut |_| {}).unwrap();
    let expected = mean_position_error_m(&flight, 2.0).unwrap();
    assert_eq!(node_loop::first_differing_step(&commands, &flight), None);
    assert_eq!(
        mae.to_bits(),
        expected.to_bits(),
        "{mae} against {expected}"
    );
}

#[test]
fn bad_inputs_are_refused_with_a_status_and_a_message() {
    unsafe {
        let mut vel = null_mut();
        assert_eq!(dnnctl_velocity_new(0, &mut vel), DnnctlStatus::InvalidInput);
        assert!(message().contains("window 0"), "{}", message());
        assert_eq!(dnnctl_velocity_new(10, &mut vel), DnnctlStatus::Ok);
        let mut v = [7.0; 3];
        let p = [1.0, 2.0, 3.0];
        assert_eq!(
            dnnctl_velocity_push(vel, 1.0, p.as_ptr(), v.as_mut_ptr()),
            DnnctlStatus::Ok
        );
        assert_eq!(v, [0.0; 3], "no velocity from one position");
        let nan = [f64::NAN, 0.0, 0.0];
        assert_eq!(
            dnnctl_velocity_push(vel, 2.0, nan.as_ptr(), v.as_mut_ptr()),
            DnnctlStatus::NonFiniteInput
        );
        assert!(message().contains("position_m[0] is NaN"), "{}", message());
        assert_eq!(
            dnnctl_velocity_push(vel, 1.0, p.as_ptr(), v.as_mut_ptr()),
            DnnctlStatus::InvalidInput
        );
        assert!(message().contains("after the last one"), "{}", message());
        let q = [1.5, 2.0, 3.0];
        assert_eq!(
            dnnctl_velocity_push(vel, 1.5, q.as_ptr(), v.as_mut_ptr()),
            DnnctlStatus::Ok
        );
        assert_eq!(v, [1.0, 0.0, 0.0], "the refused positions changed nothing");
        dnnctl_velocity_free(vel);

        let mut traj = null_mut();
        for (spec, says) in [
            (
                r#"{"trajectory": "circle", "radius": 1}"#,
                "unknown field `radius`",
            ),
            (r#"{"trajectory": "spiral"}"#, "trajectory `spiral`"),
            (r#"{"trajectory": "circle", "plane": "xw"}"#, "plane `xw`"),
            (r#"{"trajectory": "circle", "speed_m_s": -1}"#, "speed_m_s"),
            ("not json", "trajectory_json"),
        ] {
            let c = CString::new(spec).unwrap();
            assert_eq!(
                dnnctl_trajectory_new(c.as_ptr(), &mut traj),
                DnnctlStatus::Settings,
                "{spec}"
            );
            assert!(message().contains(says), "{spec}: {}", message());
        }
        assert!(traj.is_null(), "nothing made");

        let mut sim = null_mut();
        let spec = CString::new(FAST_CIRCLE).unwrap();
        let vehicle = CString::new("/nonexistent/vehicle.toml").unwrap();
        assert_eq!(
            dnnctl_sim_new(vehicle.as_ptr(), spec.as_ptr(), 1.0, 1, &mut sim),
            DnnctlStatus::Io
        );
        assert!(
            message().contains("/nonexistent/vehicle.toml"),
            "{}",
            message()
        );
        assert_eq!(
            dnnctl_sim_new(std::ptr::null(), spec.as_ptr(), 1e9, 1, &mut sim),
            DnnctlStatus::Settings
        );
        assert!(message().contains("duration_s"), "{}", message());
        assert_eq!(
            dnnctl_sim_new(std::ptr::null(), spec.as_ptr(), 1.0, 1, &mut sim),
            DnnctlStatus::Ok
        );
        let mut sample = DnnctlMocapSample::default();
        assert_eq!(
            dnnctl_sim_mocap(sim, 5, &mut sample),
            DnnctlStatus::InvalidInput
        );
        assert!(message().contains("mocap sample 5"), "{}", message());
        let bad = [0.0, f64::INFINITY, 0.0];
        assert_eq!(
            dnnctl_sim_step(sim, bad.as_ptr(), 0.0),
            DnnctlStatus::NonFiniteInput
        );
        let mut state = DnnctlSimState::default();
        assert_eq!(dnnctl_sim_state(sim, &mut state), DnnctlStatus::Ok);
        assert_eq!(
            (state.t_s, state.running, state.mocap_samples),
            (0.0, 1, 1),
            "the flight waits"
        );
        dnnctl_sim_free(sim);

        let mut pid = null_mut();
        assert_eq!(dnnctl_pid_new(std::ptr::null(), &mut pid), DnnctlStatus::Ok);
        let mut u = [9.0; 3];
        let z = [0.0; 3];
        let s = dnnctl_pid_step(
            pid,
            nan.as_ptr(),
            z.as_ptr(),
            0.0,
            z.as_ptr(),
            z.as_ptr(),
            u.as_mut_ptr(),
        );
        assert_eq!(s, DnnctlStatus::NonFiniteInput);
        assert_eq!(u, [9.0; 3], "outputs untouched on failure");
        dnnctl_pid_free(pid);
    }
}

/// Opens `csv` written to a scratch file through `dnnctl_trajectory_from_file`.
fn trajectory_from_csv(
    csv: &str,
) -> (
    tempfile::TempDir,
    std::path::PathBuf,
    DnnctlStatus,
    *mut DnnctlTrajectory,
) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ref.csv");
    std::fs::write(&path, csv).unwrap();
    let c = CString::new(path.to_str().unwrap()).unwrap();
    let mut traj = null_mut();
    let status = unsafe { dnnctl_trajectory_from_file(c.as_ptr(), &mut traj) };
    (dir, path, status, traj)
}

#[test]
fn a_reference_file_is_sampled_as_fly_reference_reads_it() {
    use dnnctl_sim::reference_csv::read_reference_csv;
    use dnnctl_sim::trajectory::Trajectory;
    let csv = "t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s\n0,0,0,2,0.5,0,0\n1,0.5,0.25,2,0.5,0.5,0\n3,1.5,1.25,2.5,0.5,0.5,0.25\n";
    let (_dir, path, status, traj) = trajectory_from_csv(csv);
    assert_eq!(status, DnnctlStatus::Ok, "{}", message());
    let table = read_reference_csv(&path).unwrap();
    for t_s in [0.0, 0.3, 1.0, 1.7, 2.999, 3.0, 10.0] {
        let mut r = DnnctlReference::default();
        assert_eq!(
            unsafe { dnnctl_trajectory_sample(traj, t_s, &mut r) },
            DnnctlStatus::Ok
        );
        let want = table.sample(t_s);
        assert_eq!(r.position_m, want.position_m, "t = {t_s} s");
        assert_eq!(r.velocity_m_s, want.velocity_m_s, "t = {t_s} s");
    }
    let mut r = DnnctlReference::default();
    unsafe { dnnctl_trajectory_sample(traj, 0.5, &mut r) };
    assert_eq!(
        r.position_m,
        [0.25, 0.125, 2.0],
        "interpolated between the rows"
    );
    unsafe { dnnctl_trajectory_free(traj) };
}

#[test]
fn a_bad_reference_file_names_the_file_the_row_and_the_column() {
    let (_dir, path, status, traj) = trajectory_from_csv("t_s,x_m,y_m,z_m\n0,0,0,2\n1,abc,0,2\n");
    assert_eq!(status, DnnctlStatus::InvalidInput);
    assert!(traj.is_null(), "nothing handed out on failure");
    let m = message();
    assert!(m.contains(path.to_str().unwrap()), "{m}");
    assert!(
        m.contains("row 3, column x_m: \"abc\" is not a number"),
        "{m}"
    );

    let (_dir, _path, status, _) = trajectory_from_csv("t_s,x_m,y_m\n0,0,0\n");
    assert_eq!(status, DnnctlStatus::InvalidInput);
    assert!(message().contains("missing column z_m"), "{}", message());

    let missing = CString::new("/nonexistent/ref.csv").unwrap();
    let mut traj = null_mut();
    let status = unsafe { dnnctl_trajectory_from_file(missing.as_ptr(), &mut traj) };
    assert_eq!(status, DnnctlStatus::Io);
    assert!(message().contains("/nonexistent/ref.csv"), "{}", message());
    let status = unsafe { dnnctl_trajectory_from_file(missing.as_ptr(), std::ptr::null_mut()) };
    assert_eq!(status, DnnctlStatus::NullPointer);
    let status = unsafe { dnnctl_trajectory_from_file(std::ptr::null(), &mut traj) };
    assert_eq!(status, DnnctlStatus::NullPointer);
}

/// The C ABI's PID on a thrust-commanded vehicle file (`data/vehicles/px4_x500.toml`)
/// commands what that vehicle takes: on the reference, the hover thrust in N (2 kg * g);
/// 0.1 m below it, more, by its z gain in N per m (for_vehicle: 2 kg * 4 1/s * 1 = 8 N/m).
#[test]
fn the_abi_pid_commands_thrust_on_a_thrust_commanded_vehicle() {
    let path = CString::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/vehicles/px4_x500.toml"
    ))
    .unwrap();
    let hover_n = 2.0 * 9.80665;
    for (below_m, want_n) in [(0.0, hover_n), (0.1, hover_n + 0.8 + 0.1 * 0.8 * 0.01)] {
        // SAFETY: every pointer is a live local of the right length; the handle is freed.
        unsafe {
            let mut pid = null_mut();
            assert_eq!(
                dnnctl_pid_new(path.as_ptr(), &mut pid),
                DnnctlStatus::Ok,
                "{}",
                message()
            );
            let (p, zero, r) = ([0.0, 0.0, 2.0 - below_m], [0.0; 3], [0.0, 0.0, 2.0]);
            let mut u = [0.0; 3];
            let s = dnnctl_pid_step(
                pid,
                p.as_ptr(),
                zero.as_ptr(),
                0.0,
                r.as_ptr(),
                zero.as_ptr(),
                u.as_mut_ptr(),
            );
            assert_eq!(s, DnnctlStatus::Ok);
            assert!(
                (u[2] - want_n).abs() < 1e-9,
                "{below_m} m below: {} N, want {want_n} N",
                u[2]
            );
            dnnctl_pid_free(pid);
        }
    }
}
