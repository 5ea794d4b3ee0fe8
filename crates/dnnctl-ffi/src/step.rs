//! The control steps of the C ABI: from states or from errors, without and with the
//! reference ahead (the learner beyond the paper reads it), and the preview that says how
//! far ahead. Apart from `lib.rs` (the handle, its making, saving and the error contract)
//! because these are the calls a control loop makes every period.

use dnnctl_online::controller::{ReferenceAhead, Step};
use dnnctl_online::NetController;

use super::{
    fail, guard, optional_vec3, states, step_into, vec3, with, DnnctlController, DnnctlStatus,
    DnnctlStep, Failure,
};

/// A step the controller refused for a NaN or infinite input.
fn non_finite(e: impl std::fmt::Display) -> Result<Step, Failure> {
    fail(DnnctlStatus::NonFiniteInput, e.to_string())
}

/// One control step from the measured and reference states, world frame (x, y horizontal,
/// z up), at the model's control rate (100 Hz for the paper's). The errors `reference -
/// measured` are rotated into the measured heading (`yaw_rad`), as the simulator does.
///
/// `position_m`, `velocity_m_s`, `ref_position_m`, `ref_velocity_m_s`: 3 doubles each.
/// `ref_acceleration_m_s2`: 3 doubles or NULL; checked and otherwise ignored. A NaN or
/// infinite input returns `DNNCTL_STATUS_NON_FINITE_INPUT` and changes nothing. The online
/// feed-forward learner (`"learner": "ff"`) is refused here (`DNNCTL_STATUS_INVALID_INPUT`):
/// it reads the reference ahead, `dnnctl_step_ahead`.
///
/// # Safety
/// `h` must be a live handle; each non-NULL pointer must point to 3 readable doubles and
/// `out` to a writable `DnnctlStep`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_step(
    h: *mut DnnctlController,
    position_m: *const f64,
    velocity_m_s: *const f64,
    yaw_rad: f64,
    ref_position_m: *const f64,
    ref_velocity_m_s: *const f64,
    ref_acceleration_m_s2: *const f64,
    out: *mut DnnctlStep,
) -> DnnctlStatus {
    guard(|| {
        let (measured, mut reference) = states(
            [position_m, velocity_m_s, ref_position_m, ref_velocity_m_s],
            yaw_rad,
        )?;
        reference.acceleration_m_s2 =
            optional_vec3(ref_acceleration_m_s2, "ref_acceleration_m_s2")?;
        step_into(h, out, |ctl| {
            needs_no_reference_ahead(ctl, "dnnctl_step")?;
            ctl.step(&measured, &reference).or_else(non_finite)
        })
    })
}

/// One control step from the errors directly: `error_m = y* - y` and `error_rate_m_s =
/// ydot* - ydot` in the heading frame (x forward, y left, z up), 3 doubles each;
/// `ref_acceleration_m_s2` 3 doubles or NULL (checked, ignored). Otherwise as `dnnctl_step`
/// (the ff learner: `dnnctl_step_errors_ahead`).
///
/// # Safety
/// As `dnnctl_step`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_step_errors(
    h: *mut DnnctlController,
    error_m: *const f64,
    error_rate_m_s: *const f64,
    ref_acceleration_m_s2: *const f64,
    out: *mut DnnctlStep,
) -> DnnctlStatus {
    guard(|| {
        let e = vec3(error_m, "error_m")?;
        let edot = vec3(error_rate_m_s, "error_rate_m_s")?;
        let acc = optional_vec3(ref_acceleration_m_s2, "ref_acceleration_m_s2")?;
        step_into(h, out, |ctl| {
            needs_no_reference_ahead(ctl, "dnnctl_step_errors")?;
            ctl.checked_step_errors(&e, &edot, acc.as_ref())
                .or_else(non_finite)
        })
    })
}

/// Refuses a step without the reference ahead on the feed-forward learner: it would learn
/// from a reference at rest.
fn needs_no_reference_ahead(ctl: &NetController, call: &str) -> Result<(), Failure> {
    if ctl.reads_reference_ahead() {
        return fail(
            DnnctlStatus::InvalidInput,
            format!(
                "{call}: the learner is \"ff\" (online), which reads the reference ahead of \
                 each step: call {call}_ahead with the reference's velocity and acceleration \
                 at t + dnnctl_preview_s"
            ),
        );
    }
    Ok(())
}

/// The frame a caller gives the reference ahead in, for the messages that name its inputs.
#[derive(Clone, Copy)]
enum AheadFrame {
    World,
    Heading,
}

impl AheadFrame {
    /// The names of the velocity and acceleration inputs. Fixed strings, not formatted:
    /// a `format!` here cost two allocations on every step (the ff C step was 1.16-1.18x
    /// the Rust one in criterion, 2026-12-21).
    fn input_names(self) -> [&'static str; 2] {
        match self {
            AheadFrame::World => [
                "ahead_velocity_m_s (world frame)",
                "ahead_acceleration_m_s2 (world frame)",
            ],
            AheadFrame::Heading => [
                "ahead_velocity_m_s (heading frame)",
                "ahead_acceleration_m_s2 (heading frame)",
            ],
        }
    }
}

/// The reference ahead from two pointers to 3 doubles each, required.
unsafe fn ahead(
    velocity_m_s: *const f64,
    acceleration_m_s2: *const f64,
    frame: AheadFrame,
) -> Result<ReferenceAhead, Failure> {
    let [velocity_name, acceleration_name] = frame.input_names();
    Ok(ReferenceAhead {
        velocity_m_s: vec3(velocity_m_s, velocity_name)?,
        acceleration_m_s2: vec3(acceleration_m_s2, acceleration_name)?,
    })
}

/// How far ahead of each step the learner reads the reference, s: the settings'
/// `feedforward.preview_s` (0.15 s by default with `"learner": "ff"`), 0 for a learner
/// without feed-forward. Sample the trajectory at `t + *preview_s` for `dnnctl_step_ahead`.
///
/// # Safety
/// `h` must be a live handle and `preview_s` point to a writable double.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_preview_s(
    h: *mut DnnctlController,
    preview_s: *mut f64,
) -> DnnctlStatus {
    guard(|| {
        if preview_s.is_null() {
            return fail(DnnctlStatus::NullPointer, "preview_s is NULL");
        }
        let p = with(h, |ctl| Ok(ctl.settings().preview_s()))?;
        *preview_s = p.unwrap_or(0.0);
        Ok(())
    })
}

/// The window the acceleration ahead is the mean over, s: the settings'
/// `feedforward.acceleration_window_s` (0.6 s by default with `"learner": "ff"`), 0 when the
/// acceleration is sampled at `t + preview_s` or the learner has no feed-forward. With a
/// window `w`, pass `dnnctl_step_ahead` the acceleration `(v(t + preview_s + w/2) - v(t +
/// preview_s - w/2)) / w` from the trajectory's velocities: a square's corner, a jump of the
/// velocity, is then a pulse the feed-forward learns to pay in advance.
///
/// # Safety
/// `h` must be a live handle and `window_s` point to a writable double.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_acceleration_window_s(
    h: *mut DnnctlController,
    window_s: *mut f64,
) -> DnnctlStatus {
    guard(|| {
        if window_s.is_null() {
            return fail(DnnctlStatus::NullPointer, "window_s is NULL");
        }
        let w = with(h, |ctl| Ok(ctl.settings().acceleration_window_s()))?;
        *window_s = w.unwrap_or(0.0);
        Ok(())
    })
}

/// One control step with the reference ahead: as `dnnctl_step`, plus the reference's
/// velocity (m/s) and acceleration (m/s^2) at `t + preview_s` (`dnnctl_preview_s`; the
/// acceleration the mean over `dnnctl_acceleration_window_s` when that is not 0), world
/// frame like the other inputs (rotated into the measured heading here), 3 doubles each,
/// required. The step of the learner beyond the paper (`"learner": "ff"`, `dnnctl evaluate
/// --learner ff`); every other learner ignores the reference ahead, so a loop may always call
/// this one. A NaN or infinite input returns `DNNCTL_STATUS_NON_FINITE_INPUT` and changes
/// nothing.
///
/// # Safety
/// As `dnnctl_step`; `ahead_velocity_m_s` and `ahead_acceleration_m_s2` must point to 3
/// readable doubles each.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_step_ahead(
    h: *mut DnnctlController,
    position_m: *const f64,
    velocity_m_s: *const f64,
    yaw_rad: f64,
    ref_position_m: *const f64,
    ref_velocity_m_s: *const f64,
    ahead_velocity_m_s: *const f64,
    ahead_acceleration_m_s2: *const f64,
    out: *mut DnnctlStep,
) -> DnnctlStatus {
    guard(|| {
        let (measured, reference) = states(
            [position_m, velocity_m_s, ref_position_m, ref_velocity_m_s],
            yaw_rad,
        )?;
        let ahead = ahead(
            ahead_velocity_m_s,
            ahead_acceleration_m_s2,
            AheadFrame::World,
        )?;
        step_into(h, out, |ctl| {
            ctl.step_ahead(&measured, &reference, &ahead)
                .or_else(non_finite)
        })
    })
}

/// As `dnnctl_step_errors`, with the reference's velocity and acceleration at `t +
/// preview_s` in the heading frame of the errors (x forward, y left, z up), 3 doubles each,
/// required. Otherwise as `dnnctl_step_ahead`.
///
/// # Safety
/// As `dnnctl_step_ahead`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_step_errors_ahead(
    h: *mut DnnctlController,
    error_m: *const f64,
    error_rate_m_s: *const f64,
    ahead_velocity_m_s: *const f64,
    ahead_acceleration_m_s2: *const f64,
    out: *mut DnnctlStep,
) -> DnnctlStatus {
    guard(|| {
        let e = vec3(error_m, "error_m")?;
        let edot = vec3(error_rate_m_s, "error_rate_m_s")?;
        let ahead = ahead(
            ahead_velocity_m_s,
            ahead_acceleration_m_s2,
            AheadFrame::Heading,
        )?;
        step_into(h, out, |ctl| {
            ctl.checked_step_errors_ahead(&e, &edot, &ahead)
                .or_else(non_finite)
        })
    })
}
