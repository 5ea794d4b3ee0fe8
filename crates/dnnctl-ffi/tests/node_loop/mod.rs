//! The loop a node runs around the C library, shared by the tests that fly through it
//! (`station.rs` with the ABI's PID, `abi_ahead.rs` with the learner beyond the paper): the
//! simulator stepped by the caller, each control step's new motion-capture samples into the
//! velocity estimator, the trajectory handed to the caller's controller with the latest
//! sample and the estimate, its command into the simulator.

use std::ffi::{c_char, CString};
use std::ptr::null_mut;

use dnnctl_ffi::simulator::*;
use dnnctl_ffi::station::*;
use dnnctl_ffi::DnnctlStatus;
use dnnctl_sim::sim::Flight;

/// What one control step's controller is given.
pub struct Tick<'a> {
    /// The step's time, s (the trajectory's clock).
    pub t_s: f64,
    /// The latest motion-capture sample.
    pub latest: &'a DnnctlMocapSample,
    /// The velocity estimated from the samples so far, m/s.
    pub velocity_m_s: [f64; 3],
    /// The reference, to be sampled at `t_s` (and ahead of it).
    pub trajectory: *mut DnnctlTrajectory,
}

/// A flight through the ABI: the simulator's MAE, every step's command, and the handle of
/// the finished simulator (for the caller's checks; freed on drop).
pub struct NodeFlight {
    pub mae_m: f64,
    pub commands: Vec<[f64; 3]>,
    pub sim: *mut DnnctlSim,
}

impl Drop for NodeFlight {
    fn drop(&mut self) {
        // SAFETY: the handle came from dnnctl_sim_new and is freed once, here.
        unsafe { dnnctl_sim_free(self.sim) };
    }
}

// Each test binary uses a part of this module (station_thrust.rs not this function,
// abi_ahead.rs not the PID's): dead code in the others.
#[allow(dead_code)]
/// Flies `trajectory_json` for `duration_s` (seed `seed`, the built-in vehicle) with the
/// command `controller` gives at each control step.
///
/// # Safety
/// `controller` must only pass the tick's trajectory to the ABI's trajectory calls.
pub unsafe fn fly_as_a_node(
    trajectory_json: &str,
    duration_s: f64,
    seed: u64,
    controller: impl FnMut(&Tick) -> [f64; 3],
) -> NodeFlight {
    fly_vehicle_as_a_node(
        std::ptr::null(),
        trajectory_json,
        duration_s,
        seed,
        controller,
    )
}

/// As [`fly_as_a_node`], on the vehicle file at `vehicle_path` (NULL: the built-in one),
/// at its control rate.
///
/// # Safety
/// `vehicle_path` must be NULL or a NUL-terminated string; otherwise as [`fly_as_a_node`].
pub unsafe fn fly_vehicle_as_a_node(
    vehicle_path: *const c_char,
    trajectory_json: &str,
    duration_s: f64,
    seed: u64,
    mut controller: impl FnMut(&Tick) -> [f64; 3],
) -> NodeFlight {
    let spec = CString::new(trajectory_json).unwrap();
    let (mut sim, mut vel, mut traj) = (null_mut(), null_mut(), null_mut());
    assert_eq!(
        dnnctl_sim_new(vehicle_path, spec.as_ptr(), duration_s, seed, &mut sim),
        DnnctlStatus::Ok
    );
    assert_eq!(dnnctl_velocity_new(10, &mut vel), DnnctlStatus::Ok);
    assert_eq!(
        dnnctl_trajectory_new(spec.as_ptr(), &mut traj),
        DnnctlStatus::Ok
    );
    let (mut used, mut v, mut commands) = (0, [0.0; 3], Vec::new());
    let mut latest = DnnctlMocapSample::default();
    let mut state = DnnctlSimState::default();
    assert_eq!(dnnctl_sim_state(sim, &mut state), DnnctlStatus::Ok);
    while state.running == 1 {
        for i in used..state.mocap_samples {
            assert_eq!(dnnctl_sim_mocap(sim, i, &mut latest), DnnctlStatus::Ok);
            let p = latest.position_m.as_ptr();
            let s = dnnctl_velocity_push(vel, latest.t_s, p, v.as_mut_ptr());
            assert_eq!(s, DnnctlStatus::Ok);
        }
        used = state.mocap_samples;
        let u = controller(&Tick {
            t_s: state.t_s,
            latest: &latest,
            velocity_m_s: v,
            trajectory: traj,
        });
        commands.push(u);
        assert_eq!(dnnctl_sim_step(sim, u.as_ptr(), 0.0), DnnctlStatus::Ok);
        assert_eq!(dnnctl_sim_state(sim, &mut state), DnnctlStatus::Ok);
    }
    let mut mae_m = f64::NAN;
    assert_eq!(dnnctl_sim_mae(sim, &mut mae_m), DnnctlStatus::Ok);
    dnnctl_velocity_free(vel);
    dnnctl_trajectory_free(traj);
    NodeFlight {
        mae_m,
        commands,
        sim,
    }
}

/// The reference at `t_s`.
///
/// # Safety
/// `trajectory` must be a live handle.
pub unsafe fn sample(trajectory: *mut DnnctlTrajectory, t_s: f64) -> DnnctlReference {
    let mut r = DnnctlReference::default();
    assert_eq!(
        dnnctl_trajectory_sample(trajectory, t_s, &mut r),
        DnnctlStatus::Ok
    );
    r
}

#[allow(dead_code)]
/// The command of the ABI's PID `pid` for `tick`: the latest sample's position and yaw, the
/// estimated velocity and the reference at the tick's time.
///
/// # Safety
/// `pid` must be a live handle; `tick` as [`fly_as_a_node`] gives it.
pub unsafe fn pid_command(pid: *mut DnnctlPid, tick: &Tick) -> [f64; 3] {
    let r = sample(tick.trajectory, tick.t_s);
    let mut u = [0.0; 3];
    let s = dnnctl_pid_step(
        pid,
        tick.latest.position_m.as_ptr(),
        tick.velocity_m_s.as_ptr(),
        tick.latest.euler_rad[2],
        r.position_m.as_ptr(),
        r.velocity_m_s.as_ptr(),
        u.as_mut_ptr(),
    );
    assert_eq!(s, DnnctlStatus::Ok);
    u
}

#[allow(dead_code)]
/// The first control step whose command through the ABI (`commands`) is not, to the bit,
/// the one `simulate` recorded in `flight` (the clamped command; the PID's are within the
/// limits); `None` when every one is and there are as many.
pub fn first_differing_step(commands: &[[f64; 3]], flight: &Flight) -> Option<usize> {
    let recorded = flight.steps.iter().map(|s| {
        let c = s.command;
        [c.pitch_rad, c.roll_rad, c.vertical_velocity_m_s].map(f64::to_bits)
    });
    let mut k = 0;
    for (u, r) in commands.iter().zip(recorded) {
        if u.map(f64::to_bits) != r {
            return Some(k);
        }
        k += 1;
    }
    (commands.len() != flight.steps.len()).then_some(k)
}
