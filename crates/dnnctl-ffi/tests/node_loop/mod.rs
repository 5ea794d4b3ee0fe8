//! The loop a node runs around the C library, shared by the tests that fly through it
//! (`station.rs` with the ABI's PID, `abi_ahead.rs` with the learner beyond the paper): the
//! simulator stepped by the caller, each control step's new motion-capture samples into the
//! velocity estimator, the trajectory handed to the caller's controller with the latest
//! sample and the estimate, its command into the simulator.

use std::ffi::CString;
use std::ptr::null_mut;

use dnnctl_ffi::simulator::*;
use dnnctl_ffi::station::*;
use dnnctl_ffi::DnnctlStatus;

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

/// Flies `trajectory_json` for `duration_s` (seed `seed`, the built-in vehicle) with the
/// command `controller` gives at each control step.
///
/// # Safety
/// `controller` must only pass the tick's trajectory to the ABI's trajectory calls.
pub unsafe fn fly_as_a_node(
    trajectory_json: &str,
    duration_s: f64,
    seed: u64,
    mut controller: impl FnMut(&Tick) -> [f64; 3],
) -> NodeFlight {
    let spec = CString::new(trajectory_json).unwrap();
    let (mut sim, mut vel, mut traj) = (null_mut(), null_mut(), null_mut());
    assert_eq!(
        dnnctl_sim_new(std::ptr::null(), spec.as_ptr(), duration_s, seed, &mut sim),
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
