//! The online controller as a C library: a C ABI over [`dnnctl_online::NetController`], the
//! controller `dnnctl evaluate` flies, so a vehicle's C or C++ control loop commands the same
//! numbers bit for bit. Glue only: every rule of the controller lives in `dnnctl-online`.
//!
//! The header `include/dnnctl.h` is generated from this file by cbindgen (see
//! `cbindgen.toml`); `tests/header.rs` fails when the committed one is stale.
//!
//! Contract of every function: it returns a [`DnnctlStatus`] (never panics across the
//! boundary: a panic is caught and returned as `DNNCTL_STATUS_PANIC`), leaves its outputs
//! untouched on failure and keeps the failure's message for [`dnnctl_last_error`] on the
//! calling thread. Nothing the library allocates is handed to the caller except the handle,
//! which [`dnnctl_free`] releases. A handle may be used from any thread; calls on one handle
//! are serialized by a lock inside it. A step allocates nothing.
//!
//! Beside the controller, what a node around it needs from the same code as the simulator:
//! the velocity estimator and the PID ([`station`]), and the simulator itself, stepped by the
//! caller ([`simulator`]), which the ROS nodes under `ros/` use. The control steps themselves
//! are in [`step`].

pub mod simulator;
pub mod station;
pub mod step;

pub use step::{
    dnnctl_acceleration_window_s, dnnctl_preview_s, dnnctl_step, dnnctl_step_ahead,
    dnnctl_step_errors, dnnctl_step_errors_ahead,
};

use std::cell::RefCell;
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Mutex;

use dnnctl_nn::error::NnError;
use dnnctl_online::controller::{Measured, Reference, Step};
use dnnctl_online::settings::SettingsError;
use dnnctl_online::{NetController, Settings};

/// What a call did. Every failure also leaves a message for `dnnctl_last_error`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DnnctlStatus {
    /// Success.
    Ok = 0,
    /// A required pointer (handle, input or output) was NULL.
    NullPointer = 1,
    /// A string argument is not UTF-8.
    InvalidUtf8 = 2,
    /// The model file could not be read (missing, unreadable), or a file could not be
    /// written.
    Io = 3,
    /// The model is not a DNN0 model: not JSON, wrong shape, unusable numbers.
    Model = 4,
    /// The model file is of a format version this library does not read.
    FormatVersion = 5,
    /// The settings JSON is malformed, has an unknown key or a value out of range.
    Settings = 6,
    /// An input of a step is NaN or infinite: the step was not taken, nothing changed.
    NonFiniteInput = 7,
    /// A bug inside the library (a caught panic); the handle should be freed.
    Panic = 8,
    /// An argument out of its range: a window, a time not after the last one, a sample
    /// that does not exist, a step after the end of a simulated flight.
    InvalidInput = 9,
}

/// One step's result.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DnnctlStep {
    /// `{pitch rad, roll rad, vertical velocity m/s}`, each clamped to its axis's command
    /// limit (the model's `command_limit`).
    pub command: [f64; 3],
    /// Axes whose command was not finite this step: DNN0's was sent instead (0 to 3).
    pub nan_fallback: u32,
    /// Axes whose update was undone this step (non-finite or beyond the weight bound).
    pub rollback: u32,
    /// Axes whose command was at or beyond its limit this step.
    pub saturated: u32,
}

/// The guards' counts since the handle was made or reset, summed over the axes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DnnctlEvents {
    pub nan_fallback: u64,
    pub rollback: u64,
    pub saturated: u64,
}

/// An opaque controller: DNN0 (frozen or learning online) with its error history.
pub struct DnnctlController {
    inner: Mutex<NetController>,
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

pub(crate) struct Failure(pub(crate) DnnctlStatus, pub(crate) String);

pub(crate) fn fail<T>(status: DnnctlStatus, message: impl Into<String>) -> Result<T, Failure> {
    Err(Failure(status, message.into()))
}

fn settings_failure(e: SettingsError) -> Failure {
    let status = match &e {
        SettingsError::Json(_)
        | SettingsError::UnknownKey { .. }
        | SettingsError::Learner(_)
        | SettingsError::Scale(_)
        | SettingsError::RateRange(_)
        | SettingsError::Rate(_)
        | SettingsError::ZCommand(_) => DnnctlStatus::Settings,
        SettingsError::Model(NnError::Io { .. }) => DnnctlStatus::Io,
        SettingsError::Model(NnError::FormatVersion { .. }) => DnnctlStatus::FormatVersion,
        SettingsError::Model(_)
        | SettingsError::MissingAxis { .. }
        | SettingsError::Control { .. } => DnnctlStatus::Model,
    };
    Failure(status, e.to_string())
}

/// Runs `body`, catching a panic; records a failure's message.
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Failure>) -> DnnctlStatus {
    let result = catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        fail(
            DnnctlStatus::Panic,
            format!("internal error (panic): {what}"),
        )
    });
    match result {
        Ok(()) => DnnctlStatus::Ok,
        Err(Failure(status, message)) => {
            LAST_ERROR.with(|e| *e.borrow_mut() = message);
            status
        }
    }
}

pub(crate) unsafe fn text<'a>(p: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if p.is_null() {
        return fail(DnnctlStatus::NullPointer, format!("{what} is NULL"));
    }
    CStr::from_ptr(p).to_str().or_else(|e| {
        fail(
            DnnctlStatus::InvalidUtf8,
            format!("{what} is not UTF-8: {e}"),
        )
    })
}

unsafe fn settings(p: *const c_char) -> Result<Settings, Failure> {
    if p.is_null() {
        return Ok(Settings::default());
    }
    Settings::from_json(text(p, "settings_json")?).map_err(settings_failure)
}

pub(crate) unsafe fn vec3(p: *const f64, what: &str) -> Result<[f64; 3], Failure> {
    if p.is_null() {
        return fail(DnnctlStatus::NullPointer, format!("{what} is NULL"));
    }
    Ok([*p, *p.add(1), *p.add(2)])
}

unsafe fn optional_vec3(p: *const f64, what: &str) -> Result<Option<[f64; 3]>, Failure> {
    if p.is_null() {
        Ok(None)
    } else {
        vec3(p, what).map(Some)
    }
}

/// Refuses a non-finite input, naming it.
pub(crate) fn finite3(x: &[f64; 3], what: &str) -> Result<(), Failure> {
    match x.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(axis) => fail(
            DnnctlStatus::NonFiniteInput,
            format!("{what}[{axis}] is {}: expected a finite number", x[axis]),
        ),
    }
}

/// Runs `body` on the value behind a handle's lock (`what` names the handle in messages).
pub(crate) fn lock<T, R>(
    inner: Option<&Mutex<T>>,
    what: &str,
    body: impl FnOnce(&mut T) -> Result<R, Failure>,
) -> Result<R, Failure> {
    let Some(inner) = inner else {
        return fail(
            DnnctlStatus::NullPointer,
            format!("the {what} handle is NULL"),
        );
    };
    let mut value = inner.lock().or_else(|_| {
        fail(
            DnnctlStatus::Panic,
            format!("the {what} was left inconsistent by an earlier internal error; free it"),
        )
    })?;
    body(&mut value)
}

/// Releases a handle made by `Box::into_raw`; NULL is ignored, a panic in a drop is caught.
pub(crate) unsafe fn free_box<T>(h: *mut T) {
    if !h.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(h))));
    }
}

unsafe fn with<T>(
    h: *mut DnnctlController,
    body: impl FnOnce(&mut NetController) -> Result<T, Failure>,
) -> Result<T, Failure> {
    lock(h.as_ref().map(|h| &h.inner), "controller", body)
}

unsafe fn put(out: *mut *mut DnnctlController, ctl: NetController) -> Result<(), Failure> {
    if out.is_null() {
        return fail(DnnctlStatus::NullPointer, "out is NULL");
    }
    *out = Box::into_raw(Box::new(DnnctlController {
        inner: Mutex::new(ctl),
    }));
    Ok(())
}

/// The measured and reference states of a step from `[position_m, velocity_m_s,
/// ref_position_m, ref_velocity_m_s]` (3 doubles each, required); no reference acceleration.
unsafe fn states(
    [position_m, velocity_m_s, ref_position_m, ref_velocity_m_s]: [*const f64; 4],
    yaw_rad: f64,
) -> Result<(Measured, Reference), Failure> {
    let measured = Measured {
        position_m: vec3(position_m, "position_m")?,
        velocity_m_s: vec3(velocity_m_s, "velocity_m_s")?,
        yaw_rad,
    };
    let reference = Reference {
        position_m: vec3(ref_position_m, "ref_position_m")?,
        velocity_m_s: vec3(ref_velocity_m_s, "ref_velocity_m_s")?,
        acceleration_m_s2: None,
    };
    Ok((measured, reference))
}

/// Runs one step on the handle's controller and writes it to `out` (checked first).
unsafe fn step_into(
    h: *mut DnnctlController,
    out: *mut DnnctlStep,
    body: impl FnOnce(&mut NetController) -> Result<Step, Failure>,
) -> Result<(), Failure> {
    if out.is_null() {
        return fail(DnnctlStatus::NullPointer, "out is NULL");
    }
    let step = with(h, body)?;
    write_step(out, step);
    Ok(())
}

unsafe fn write_step(out: *mut DnnctlStep, step: Step) {
    let e = step.events;
    *out = DnnctlStep {
        command: step.commands,
        nan_fallback: e.nan_fallback as u32,
        rollback: e.rollback as u32,
        saturated: e.saturated as u32,
    };
}

/// Makes a controller from a model file (as `dnnctl pretrain` wrote it, or
/// `dnnctl_save_weights`) and settings.
///
/// `settings_json`: NULL for the defaults, or a JSON object of settings, every key optional:
/// `{"mode": "online" | "frozen", "alpha": 0.1, "learning_rate": 3e-4, "leak": 3e-4,
/// "weight_bound": 10 (or "inf"), "rule": {"rule": "gradient", "steps": 1} or
/// {"rule": "quasi_newton", "window": 10}, "normalize": true, "scales": [E_m, Ed_m_s] or
/// null (the model's), "beyond_range": "linear" | "clamp" | "extrapolate", "learner":
/// "paper" | "ff", "feedforward": {"acceleration_rate": 0.2, "velocity_rate": 0.002,
/// "preview_s": 0.15, "leak": 0, "weight_bound": 2, "velocity_small_m": 0.04,
/// "acceleration_window_s": 0.6, "drag_bound": null, "velocity_still_m_s": null} (with "ff"
/// only), "bias": {...},
/// "bounding": {...}}` (the options of `dnnctl evaluate`; docs/controller.md). With
/// `"learner": "ff"` the online controller steps by `dnnctl_step_ahead`.
/// The key `"control_rate_hz"`: the rate the caller steps the controller at,
/// refused (`DNNCTL_STATUS_SETTINGS`, the message naming both rates) when it differs by
/// more than 5 % from the rate the model was trained at (its `control_rate_hz`; 100 Hz for a
/// model file that states none).
/// The key `"z_command"` (`"vertical_velocity"` or `"thrust"`): the vehicle's z command,
/// refused (`DNNCTL_STATUS_SETTINGS`) when the model's z net commands the other (its
/// `z_command`; in a file that states none, read off its training z commands: a thrust is
/// never below 0, and the message says the kind was inferred).
/// On success `*out` is the new handle, to be released with `dnnctl_free`.
///
/// # Safety
/// `model_path` and a non-NULL `settings_json` must be NUL-terminated strings; `out` must
/// point to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_new(
    model_path: *const c_char,
    settings_json: *const c_char,
    out: *mut *mut DnnctlController,
) -> DnnctlStatus {
    guard(|| {
        // Every pointer first: nothing is read or parsed for a call that cannot return it.
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let path = text(model_path, "model_path")?;
        let settings = settings(settings_json)?;
        let ctl = NetController::load(Path::new(path), settings).map_err(settings_failure)?;
        put(out, ctl)
    })
}

/// As `dnnctl_new`, from the model file's bytes (`model_len` bytes at `model_json`, no NUL
/// needed), e.g. a model embedded in the vehicle's firmware.
///
/// # Safety
/// `model_json` must point to `model_len` readable bytes; otherwise as `dnnctl_new`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_new_from_buffer(
    model_json: *const u8,
    model_len: usize,
    settings_json: *const c_char,
    out: *mut *mut DnnctlController,
) -> DnnctlStatus {
    guard(|| {
        if model_json.is_null() {
            return fail(DnnctlStatus::NullPointer, "model_json is NULL");
        }
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let bytes = std::slice::from_raw_parts(model_json, model_len);
        let settings = settings(settings_json)?;
        let ctl = NetController::from_slice(bytes, Path::new("<model buffer>"), settings)
            .map_err(settings_failure)?;
        put(out, ctl)
    })
}

/// The guards' counts since the handle was made or reset.
///
/// # Safety
/// `h` must be a live handle and `out` point to a writable `DnnctlEvents`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_events(
    h: *mut DnnctlController,
    out: *mut DnnctlEvents,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let e = with(h, |ctl| Ok(ctl.events()))?;
        *out = DnnctlEvents {
            nan_fallback: e.nan_fallback,
            rollback: e.rollback,
            saturated: e.saturated,
        };
        Ok(())
    })
}

/// Forgets the error history, keeping the learnt weights: call it after a dropout of the
/// measurements (the next step starts as if it had been at its error for two steps).
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_restart(h: *mut DnnctlController) -> DnnctlStatus {
    guard(|| {
        with(h, |ctl| {
            ctl.restart();
            Ok(())
        })
    })
}

/// Back to DNN0's weights, no history, no events: as made.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_reset(h: *mut DnnctlController) -> DnnctlStatus {
    guard(|| {
        with(h, |ctl| {
            ctl.reset();
            Ok(())
        })
    })
}

/// Writes the current weights as a model file at `path` (atomically: a temporary file
/// beside it, then renamed), loadable by `dnnctl_new`, `dnnctl evaluate --model` and the
/// Python module.
///
/// # Safety
/// `h` must be a live handle and `path` a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_save_weights(
    h: *mut DnnctlController,
    path: *const c_char,
) -> DnnctlStatus {
    guard(|| {
        let path = Path::new(text(path, "path")?);
        let model = with(h, |ctl| Ok(ctl.learned_model()))?;
        dnnctl_io::check_output_file(path, &[])
            .map_err(|e| Failure(DnnctlStatus::Io, e.to_string()))?;
        model
            .save(path)
            .map_err(|e| Failure(DnnctlStatus::Io, e.to_string()))
    })
}

/// Releases a handle; NULL is ignored.
///
/// # Safety
/// `h` must be NULL or a handle not yet freed, used by no other thread.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_free(h: *mut DnnctlController) {
    free_box(h);
}

/// Copies the message of this thread's last failure into `buf` (at most `len` bytes with
/// the NUL; truncated if longer) and returns the message's full length without the NUL, as
/// `snprintf` does; `buf` may be NULL when `len` is 0. The message names the file, the
/// setting or the input, and what was expected.
///
/// # Safety
/// `buf` must be NULL or point to `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_last_error(buf: *mut c_char, len: usize) -> usize {
    catch_unwind(|| {
        LAST_ERROR.with(|e| {
            let e = e.borrow();
            let bytes = e.as_bytes();
            if !buf.is_null() && len > 0 {
                let n = bytes.len().min(len - 1);
                std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf.cast::<u8>(), n);
                *buf.add(n) = 0;
            }
            bytes.len()
        })
    })
    .unwrap_or(0)
}

/// The library's version, e.g. `"0.1.0"` (a static string).
#[no_mangle]
pub extern "C" fn dnnctl_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}
