//! The rest of a ground station's control loop in C, so that a node around the library (the
//! ROS node `ros/dnnctl_node`) computes what the simulator computes instead of a copy of it:
//! the velocity estimator (finite differences of the poses, a moving average; the one the
//! simulator's motion capture uses) and the PID the `PID` row of `evaluate` flies (the
//! fallback a node switches to). Glue only: the rules live in `dnnctl-sim`.

use std::ffi::c_char;
use std::path::Path;
use std::sync::Mutex;

use dnnctl_frames::rotation::world_to_heading;
use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::math::sub;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sensors::{Estimate, VelocityEstimator};
use dnnctl_sim::sim::SimConfig;
use dnnctl_sim::trajectory::ReferenceSample;
use dnnctl_sim::vehicle::Vehicle;

use crate::{fail, finite3, guard, lock, text, vec3, DnnctlStatus, Failure};

/// Longest moving-average window of the velocity estimator, samples.
pub const MAX_VELOCITY_WINDOW: usize = 1000;

/// The velocity estimator of the simulator's motion capture.
pub struct DnnctlVelocityEstimator {
    inner: Mutex<VelocityEstimator>,
}

/// The PID of `evaluate`'s `PID` row (the default gains; a vehicle file's limits and rate).
pub struct DnnctlPid {
    inner: Mutex<Pid>,
}

/// The simulator's configuration with a vehicle file applied (NULL: the built-in vehicle,
/// as `dnnctl fly` and `evaluate` fly without `--vehicle`).
pub(crate) unsafe fn vehicle_config(vehicle_path: *const c_char) -> Result<SimConfig, Failure> {
    let mut config = SimConfig::default();
    if !vehicle_path.is_null() {
        let path = text(vehicle_path, "vehicle_path")?;
        let vehicle =
            Vehicle::read(Path::new(path)).map_err(|e| Failure(DnnctlStatus::Io, e.to_string()))?;
        vehicle.apply(&mut config);
    }
    Ok(config)
}

/// Makes a velocity estimator averaging `window` finite differences (1 to 1000; the
/// simulator's and the paper's: 10).
///
/// # Safety
/// `out` must point to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_velocity_new(
    window: usize,
    out: *mut *mut DnnctlVelocityEstimator,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        if !(1..=MAX_VELOCITY_WINDOW).contains(&window) {
            return fail(
                DnnctlStatus::InvalidInput,
                format!("window {window}: expected 1 to {MAX_VELOCITY_WINDOW} samples"),
            );
        }
        *out = Box::into_raw(Box::new(DnnctlVelocityEstimator {
            inner: Mutex::new(VelocityEstimator::new(window)),
        }));
        Ok(())
    })
}

/// Adds the position measured at `t_s` (world frame, m) and writes the velocity estimate
/// (m/s, 3 doubles; zero until the second position). A non-finite input returns
/// `DNNCTL_STATUS_NON_FINITE_INPUT`, a time not after the last one
/// `DNNCTL_STATUS_INVALID_INPUT`; neither changes the estimator.
///
/// # Safety
/// `h` must be a live handle, `position_m` point to 3 readable doubles and `velocity_m_s`
/// to 3 writable ones.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_velocity_push(
    h: *mut DnnctlVelocityEstimator,
    t_s: f64,
    position_m: *const f64,
    velocity_m_s: *mut f64,
) -> DnnctlStatus {
    guard(|| {
        let p = vec3(position_m, "position_m")?;
        if velocity_m_s.is_null() {
            return fail(DnnctlStatus::NullPointer, "velocity_m_s is NULL");
        }
        finite3(&p, "position_m")?;
        if !t_s.is_finite() {
            return fail(DnnctlStatus::NonFiniteInput, format!("t_s is {t_s}"));
        }
        let v = lock(h.as_ref().map(|h| &h.inner), "velocity estimator", |est| {
            if let Some(last) = est.last_time_s().filter(|last| t_s <= *last) {
                return fail(
                    DnnctlStatus::InvalidInput,
                    format!("t_s {t_s} s: expected a time after the last one, {last} s"),
                );
            }
            Ok(est.push(t_s, p))
        })?;
        std::ptr::copy_nonoverlapping(v.as_ptr(), velocity_m_s, 3);
        Ok(())
    })
}

/// Forgets every position (after a dropout).
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_velocity_clear(h: *mut DnnctlVelocityEstimator) -> DnnctlStatus {
    guard(|| {
        lock(h.as_ref().map(|h| &h.inner), "velocity estimator", |est| {
            est.clear();
            Ok(())
        })
    })
}

/// Releases a velocity estimator; NULL is ignored.
///
/// # Safety
/// `h` must be NULL or a handle not yet freed, used by no other thread.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_velocity_free(h: *mut DnnctlVelocityEstimator) {
    crate::free_box(h);
}

/// Makes the PID of `evaluate`'s `PID` row: the default gains, the command limits and
/// control rate of the vehicle file at `vehicle_path` (NULL: the built-in vehicle).
///
/// # Safety
/// `vehicle_path` must be NULL or a NUL-terminated string; `out` must point to writable
/// storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_pid_new(
    vehicle_path: *const c_char,
    out: *mut *mut DnnctlPid,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let config = vehicle_config(vehicle_path)?;
        let pid = Pid::new(
            PidGains::for_vehicle(&config.vehicle),
            &config.vehicle,
            1.0 / config.control_rate_hz,
        );
        *out = Box::into_raw(Box::new(DnnctlPid {
            inner: Mutex::new(pid),
        }));
        Ok(())
    })
}

/// One PID step from the measured and reference states (as `dnnctl_step`: world frame,
/// errors rotated into the measured heading); writes `{pitch rad, roll rad, vertical
/// velocity m/s}` to `command` (3 doubles). A non-finite input changes nothing.
///
/// # Safety
/// `h` must be a live handle; the inputs must point to 3 readable doubles each and
/// `command` to 3 writable ones.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_pid_step(
    h: *mut DnnctlPid,
    position_m: *const f64,
    velocity_m_s: *const f64,
    yaw_rad: f64,
    ref_position_m: *const f64,
    ref_velocity_m_s: *const f64,
    command: *mut f64,
) -> DnnctlStatus {
    guard(|| {
        let p = vec3(position_m, "position_m")?;
        let v = vec3(velocity_m_s, "velocity_m_s")?;
        let rp = vec3(ref_position_m, "ref_position_m")?;
        let rv = vec3(ref_velocity_m_s, "ref_velocity_m_s")?;
        if command.is_null() {
            return fail(DnnctlStatus::NullPointer, "command is NULL");
        }
        for (x, what) in [(&p, "position_m"), (&v, "velocity_m_s")] {
            finite3(x, what)?;
        }
        for (x, what) in [(&rp, "ref_position_m"), (&rv, "ref_velocity_m_s")] {
            finite3(x, what)?;
        }
        finite3(&[yaw_rad; 3], "yaw_rad")?;
        let obs = Observation {
            t_s: 0.0,
            error_m: world_to_heading(sub(rp, p), yaw_rad),
            error_rate_m_s: world_to_heading(sub(rv, v), yaw_rad),
            reference: ReferenceSample {
                position_m: rp,
                velocity_m_s: rv,
                ..ReferenceSample::default()
            },
            estimate: Estimate {
                position_m: p,
                velocity_m_s: v,
                euler_rad: [0.0, 0.0, yaw_rad],
                t_s: 0.0,
            },
        };
        let u = lock(h.as_ref().map(|h| &h.inner), "PID", |pid| {
            Ok(pid.command(&obs))
        })?;
        std::ptr::copy_nonoverlapping(u.as_ptr(), command, 3);
        Ok(())
    })
}

/// Releases a PID; NULL is ignored.
///
/// # Safety
/// `h` must be NULL or a handle not yet freed, used by no other thread.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_pid_free(h: *mut DnnctlPid) {
    crate::free_box(h);
}
