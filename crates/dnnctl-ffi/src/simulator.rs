//! dnnctl's simulator and its trajectories in C, stepped by the caller: the simulator node
//! of `ros/` publishes the motion-capture samples on a ROS graph, waits for the command a
//! controller node sends and flies on, so the closed loop runs over topics with the same
//! vehicle, sensors and scoring as `dnnctl evaluate`. Glue over `dnnctl_sim::sim::Stepper`.

use std::ffi::c_char;
use std::sync::Mutex;

use dnnctl_sim::controller::Observation;
use dnnctl_sim::paper::CENTRE_M;
use dnnctl_sim::reference_csv::{read_reference_csv, ReferenceError};
use dnnctl_sim::sim::{mean_position_error_m, Stepper, StopReason};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape, Trajectory};
use serde::Deserialize;

use crate::{fail, guard, lock, text, DnnctlStatus, Failure};

/// A reference trajectory: a built-in one, as `dnnctl fly --trajectory` flies it, or a
/// reference file's table, as `--reference FILE` flies it.
pub struct DnnctlTrajectory {
    inner: Box<dyn Trajectory>,
}

/// A simulated flight in progress.
pub struct DnnctlSim {
    inner: Mutex<SimFlight>,
}

pub(crate) struct SimFlight {
    stepper: Stepper,
    trajectory: BuiltIn,
    /// The current control step's observation; `None` once the flight has ended.
    pending: Option<Observation>,
}

/// The reference at one instant, world frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DnnctlReference {
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
    pub acceleration_m_s2: [f64; 3],
    pub yaw_rad: f64,
}

/// One motion-capture sample: time since the start of the flight, position (world, m),
/// `[roll, pitch, yaw]` (rad).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DnnctlMocapSample {
    pub t_s: f64,
    pub position_m: [f64; 3],
    pub euler_rad: [f64; 3],
}

/// Where a simulated flight is: the time of the control step waiting for its command,
/// whether the flight goes on (1) or has ended (0), the motion-capture samples so far.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DnnctlSimState {
    pub t_s: f64,
    pub running: u32,
    pub mocap_samples: usize,
}

/// The trajectory settings: the options of `dnnctl fly`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectorySpec {
    trajectory: String,
    #[serde(default)]
    plane: Option<String>,
    radius_m: Option<f64>,
    size_m: Option<f64>,
    side_m: Option<f64>,
    speed_m_s: Option<f64>,
    centre_m: Option<[f64; 3]>,
    hover_s: Option<f64>,
}

fn trajectory_failure(what: impl std::fmt::Display) -> Failure {
    Failure(DnnctlStatus::Settings, format!("trajectory_json: {what}"))
}

fn shape(spec: &TrajectorySpec) -> Result<Shape, Failure> {
    let speed_m_s = spec.speed_m_s.unwrap_or(1.0);
    Ok(match spec.trajectory.as_str() {
        "circle" => Shape::Circle {
            radius_m: spec.radius_m.unwrap_or(1.0),
            speed_m_s,
        },
        "eight" => Shape::Eight {
            size_m: spec.size_m.unwrap_or(1.0),
            speed_m_s,
        },
        "square" => Shape::Square {
            side_m: spec.side_m.unwrap_or(2.0),
            speed_m_s,
        },
        "hover" => Shape::Hover,
        other => {
            return Err(trajectory_failure(format!(
                "trajectory `{other}`: expected circle, eight, square or hover"
            )))
        }
    })
}

fn plane(name: Option<&str>) -> Result<Plane, Failure> {
    match name.unwrap_or("xy") {
        "xy" => Ok(Plane::Xy),
        "xz" => Ok(Plane::Xz),
        "yz" => Ok(Plane::Yz),
        other => Err(trajectory_failure(format!(
            "plane `{other}`: expected xy, xz or yz"
        ))),
    }
}

/// Parses `{"trajectory": "circle" | "eight" | "square" | "hover", "radius_m": 1,
/// "size_m": 1, "side_m": 2, "speed_m_s": 1, "plane": "xy", "centre_m": [0, 0, 2],
/// "hover_s": 5}` (every key but `trajectory` optional, the defaults `dnnctl fly`'s).
pub(crate) unsafe fn built_in(trajectory_json: *const c_char) -> Result<BuiltIn, Failure> {
    let spec: TrajectorySpec = serde_json::from_str(text(trajectory_json, "trajectory_json")?)
        .map_err(trajectory_failure)?;
    BuiltIn::new(
        shape(&spec)?,
        plane(spec.plane.as_deref())?,
        spec.centre_m.unwrap_or(CENTRE_M),
        spec.hover_s.unwrap_or(5.0),
    )
    .map_err(trajectory_failure)
}

/// Makes a built-in trajectory from `trajectory_json`: `{"trajectory": "circle" | "eight" |
/// "square" | "hover", "radius_m", "size_m", "side_m", "speed_m_s", "plane": "xy" | "xz" |
/// "yz", "centre_m": [x, y, z], "hover_s"}`, every key but `trajectory` optional (the
/// defaults of `dnnctl fly`: 1 m, 1 m, 2 m, 1 m/s, xy, [0, 0, 2], 5 s).
///
/// # Safety
/// `trajectory_json` must be a NUL-terminated string and `out` point to writable storage
/// for a pointer.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_trajectory_new(
    trajectory_json: *const c_char,
    out: *mut *mut DnnctlTrajectory,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let inner = Box::new(built_in(trajectory_json)?);
        *out = Box::into_raw(Box::new(DnnctlTrajectory { inner }));
        Ok(())
    })
}

/// An error's message and its cause's (the reason a file could not be opened, a number
/// could not be parsed).
fn with_cause(e: &dyn std::error::Error) -> String {
    match e.source() {
        Some(cause) => format!("{e}: {cause}"),
        None => e.to_string(),
    }
}

/// Reads a reference trajectory from the CSV file at `path`, the file `dnnctl fly
/// --reference` and `dnnctl evaluate --reference` take (columns `t_s, x_m, y_m, z_m`,
/// optionally `vx_m_s, vy_m_s, vz_m_s`; `dnnctl_sim::reference_csv`, the same reader), sampled
/// by `dnnctl_trajectory_sample` at the file's times. A file that cannot be opened is
/// `DNNCTL_STATUS_IO`; a file that is not such a table (a missing column, a cell that is not a
/// finite number, times not increasing) `DNNCTL_STATUS_INVALID_INPUT`, the message naming the
/// file, the row and the column.
///
/// # Safety
/// `path` must be a NUL-terminated string and `out` point to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_trajectory_from_file(
    path: *const c_char,
    out: *mut *mut DnnctlTrajectory,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let path = std::path::Path::new(text(path, "path")?);
        let table = read_reference_csv(path).map_err(|e| {
            let status = match e {
                ReferenceError::Open { .. } => DnnctlStatus::Io,
                _ => DnnctlStatus::InvalidInput,
            };
            Failure(status, with_cause(&e))
        })?;
        *out = Box::into_raw(Box::new(DnnctlTrajectory {
            inner: Box::new(table),
        }));
        Ok(())
    })
}

/// The reference `t_s` seconds after the start of the flight (the hover first).
///
/// # Safety
/// `h` must be a live handle and `out` point to a writable `DnnctlReference`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_trajectory_sample(
    h: *const DnnctlTrajectory,
    t_s: f64,
    out: *mut DnnctlReference,
) -> DnnctlStatus {
    guard(|| {
        let Some(h) = h.as_ref() else {
            return fail(DnnctlStatus::NullPointer, "the trajectory handle is NULL");
        };
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        if !t_s.is_finite() {
            return fail(DnnctlStatus::NonFiniteInput, format!("t_s is {t_s}"));
        }
        let r = h.inner.sample(t_s);
        *out = DnnctlReference {
            position_m: r.position_m,
            velocity_m_s: r.velocity_m_s,
            acceleration_m_s2: r.acceleration_m_s2,
            yaw_rad: r.yaw_rad,
        };
        Ok(())
    })
}

/// Releases a trajectory; NULL is ignored.
///
/// # Safety
/// `h` must be NULL or a handle not yet freed, used by no other thread.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_trajectory_free(h: *mut DnnctlTrajectory) {
    crate::free_box(h);
}

/// Starts a simulated flight: the vehicle file at `vehicle_path` (NULL: the built-in
/// vehicle), the trajectory of `trajectory_json` (as `dnnctl_trajectory_new`), `duration_s`
/// scored after the trajectory's hover, the noise `seed`: `dnnctl evaluate`'s flight with
/// the same options. The vehicle hovers at the start with the first motion-capture sample
/// taken, waiting for the command of the control step at t = 0.
///
/// # Safety
/// `vehicle_path` must be NULL or a NUL-terminated string, `trajectory_json` a
/// NUL-terminated string, `out` point to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_sim_new(
    vehicle_path: *const c_char,
    trajectory_json: *const c_char,
    duration_s: f64,
    seed: u64,
    out: *mut *mut DnnctlSim,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let trajectory = built_in(trajectory_json)?;
        let mut config = crate::station::vehicle_config(vehicle_path)?;
        config.duration_s = trajectory.hover_s + duration_s;
        config.seed = seed;
        let stepper = Stepper::new(&config, &trajectory)
            .map_err(|e| Failure(DnnctlStatus::Settings, e.to_string()))?;
        let pending = stepper.observe(&trajectory);
        *out = Box::into_raw(Box::new(DnnctlSim {
            inner: Mutex::new(SimFlight {
                stepper,
                trajectory,
                pending,
            }),
        }));
        Ok(())
    })
}

/// Where the flight is (`DnnctlSimState`).
///
/// # Safety
/// `h` must be a live handle and `out` point to a writable `DnnctlSimState`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_sim_state(
    h: *mut DnnctlSim,
    out: *mut DnnctlSimState,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let state = lock(h.as_ref().map(|h| &h.inner), "simulator", |f| {
            Ok(DnnctlSimState {
                t_s: f.pending.map_or(f64::NAN, |o| o.t_s),
                running: u32::from(f.pending.is_some()),
                mocap_samples: f.stepper.flight().mocap.len(),
            })
        })?;
        *out = state;
        Ok(())
    })
}

/// The motion-capture sample number `index` (0 to `mocap_samples - 1`).
///
/// # Safety
/// `h` must be a live handle and `out` point to a writable `DnnctlMocapSample`.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_sim_mocap(
    h: *mut DnnctlSim,
    index: usize,
    out: *mut DnnctlMocapSample,
) -> DnnctlStatus {
    guard(|| {
        if out.is_null() {
            return fail(DnnctlStatus::NullPointer, "out is NULL");
        }
        let sample = lock(h.as_ref().map(|h| &h.inner), "simulator", |f| {
            let mocap = &f.stepper.flight().mocap;
            match mocap.get(index) {
                Some(s) => Ok(DnnctlMocapSample {
                    t_s: s.t_s,
                    position_m: s.position_m,
                    euler_rad: s.euler_rad,
                }),
                None => fail(
                    DnnctlStatus::InvalidInput,
                    format!(
                        "mocap sample {index}: the flight has {} so far",
                        mocap.len()
                    ),
                ),
            }
        })?;
        *out = sample;
        Ok(())
    })
}

/// Sends `command` (`{pitch rad, roll rad, vertical velocity m/s}`, clamped to the
/// vehicle's limits, applied after its latency) for the control step waiting, with the
/// controller's time (recorded, microseconds), and flies to the next control step. After
/// the end of the flight it returns `DNNCTL_STATUS_INVALID_INPUT`; a non-finite command
/// `DNNCTL_STATUS_NON_FINITE_INPUT` (the flight waits).
///
/// # Safety
/// `h` must be a live handle and `command` point to 3 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_sim_step(
    h: *mut DnnctlSim,
    command: *const f64,
    controller_time_us: f64,
) -> DnnctlStatus {
    guard(|| {
        let u = crate::vec3(command, "command")?;
        crate::finite3(&u, "command")?;
        lock(h.as_ref().map(|h| &h.inner), "simulator", |f| {
            let Some(obs) = f.pending else {
                return fail(DnnctlStatus::InvalidInput, "the flight has ended");
            };
            f.stepper.send(&obs, u, controller_time_us);
            f.stepper.advance(&mut |_| {});
            f.pending = f.stepper.observe(&f.trajectory);
            Ok(())
        })
    })
}

/// The flight's mean tracking error (true position against the reference, after the
/// hover), m, as `evaluate` scores it. A flight that stopped before its end (crashed, left
/// the flight box) returns `DNNCTL_STATUS_INVALID_INPUT` with the reason.
///
/// # Safety
/// `h` must be a live handle and `mae_m` point to a writable double.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_sim_mae(h: *mut DnnctlSim, mae_m: *mut f64) -> DnnctlStatus {
    guard(|| {
        if mae_m.is_null() {
            return fail(DnnctlStatus::NullPointer, "mae_m is NULL");
        }
        let mae = lock(h.as_ref().map(|h| &h.inner), "simulator", |f| {
            let flight = f.stepper.flight();
            if flight.stop != StopReason::Finished {
                return fail(
                    DnnctlStatus::InvalidInput,
                    format!("the flight stopped: {}", flight.stop),
                );
            }
            mean_position_error_m(flight, f.trajectory.hover_s).map_or_else(
                || {
                    fail(
                        DnnctlStatus::InvalidInput,
                        "no control step after the hover",
                    )
                },
                Ok,
            )
        })?;
        *mae_m = mae;
        Ok(())
    })
}

/// Releases a simulated flight; NULL is ignored.
///
/// # Safety
/// `h` must be NULL or a handle not yet freed, used by no other thread.
#[no_mangle]
pub unsafe extern "C" fn dnnctl_sim_free(h: *mut DnnctlSim) {
    crate::free_box(h);
}
