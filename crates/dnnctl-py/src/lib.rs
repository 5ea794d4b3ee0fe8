//! The online controller as a Python module (`import dnnctl`), built with maturin: a thin
//! PyO3 layer over [`dnnctl_online::NetController`], the controller `dnnctl evaluate` and the
//! C library fly, so a Python control loop commands the same numbers bit for bit. Glue only.
//!
//! Settings are the keyword arguments of `OnlineController(model, **settings)`, turned into
//! JSON by Python's `json` and read by [`dnnctl_online::Settings::from_json`]: the same keys
//! as the C ABI's settings and `evaluate`'s flags. The type stubs are `dnnctl.pyi`.

use std::path::PathBuf;

use dnnctl_nn::error::NnError;
use dnnctl_online::controller::{Measured, NonFiniteInput, Reference, ReferenceAhead, Step};
use dnnctl_online::learner::Events;
use dnnctl_online::settings::SettingsError;
use dnnctl_online::{NetController, Settings};
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn settings_err(e: SettingsError) -> PyErr {
    match &e {
        SettingsError::Model(NnError::Io { .. }) => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

fn input_err(e: NonFiniteInput) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn events_dict<'py>(py: Python<'py>, e: &Events) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, count) in e.counts() {
        d.set_item(name, count)?;
    }
    Ok(d)
}

/// The settings keywords as JSON, by Python's `json` (floats printed shortest-round-trip).
fn settings_of(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Settings> {
    let text: String = match kwargs {
        None => "{}".into(),
        Some(k) => py.import("json")?.call_method1("dumps", (k,))?.extract()?,
    };
    Settings::from_json(&text).map_err(settings_err)
}

/// A `(n, 3)` float64 array's rows, from anything numpy can make one of.
fn rows(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; 3]>> {
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array = np.call_method("ascontiguousarray", (obj,), Some(&kwargs))?;
    let buffer = PyBuffer::<f64>::get(&array)?;
    let shape = buffer.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected an array of shape (n, 3), got shape {shape:?}"
        )));
    }
    let flat = buffer.to_vec(py)?;
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// The measured and reference states from `[position_m, velocity_m_s, ref_position_m,
/// ref_velocity_m_s]`, no reference acceleration.
fn states(
    [position_m, velocity_m_s, ref_position_m, ref_velocity_m_s]: [[f64; 3]; 4],
    yaw_rad: f64,
) -> (Measured, Reference) {
    let measured = Measured {
        position_m,
        velocity_m_s,
        yaw_rad,
    };
    let reference = Reference {
        position_m: ref_position_m,
        velocity_m_s: ref_velocity_m_s,
        acceleration_m_s2: None,
    };
    (measured, reference)
}

/// Refuses a step without the reference ahead on the online feed-forward learner.
fn needs_no_reference_ahead(ctl: &NetController, method: &str) -> PyResult<()> {
    if ctl.reads_reference_ahead() {
        return Err(PyValueError::new_err(format!(
            "{method}: the learner is \"ff\" (online), which reads the reference ahead of each \
             step: call {method}_ahead with the reference's velocity and acceleration at t + \
             preview_s"
        )));
    }
    Ok(())
}

/// DNN0, frozen or learning online, with its error history: one `step` per control period.
#[pyclass(name = "OnlineController", module = "dnnctl")]
struct OnlineController {
    inner: NetController,
    last: Step,
}

impl OnlineController {
    /// Keeps a step's result for `step_events` and returns its commands.
    fn record(&mut self, step: Result<Step, NonFiniteInput>) -> PyResult<(f64, f64, f64)> {
        self.last = step.map_err(input_err)?;
        let [a, b, c] = self.last.commands;
        Ok((a, b, c))
    }
}

#[pymethods]
impl OnlineController {
    #[new]
    #[pyo3(signature = (model, **settings))]
    fn new(
        py: Python<'_>,
        model: PathBuf,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<OnlineController> {
        let settings = settings_of(py, settings)?;
        let inner = NetController::load(&model, settings).map_err(settings_err)?;
        Ok(OnlineController {
            inner,
            last: Step::default(),
        })
    }

    /// A controller from a model file's JSON text.
    #[staticmethod]
    #[pyo3(signature = (text, **settings))]
    fn from_json(
        py: Python<'_>,
        text: &str,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<OnlineController> {
        let settings = settings_of(py, settings)?;
        let inner = NetController::from_slice(
            text.as_bytes(),
            std::path::Path::new("<model text>"),
            settings,
        )
        .map_err(settings_err)?;
        Ok(OnlineController {
            inner,
            last: Step::default(),
        })
    }

    /// One step from the measured and reference states (world frame, z up).
    #[pyo3(signature = (position_m, velocity_m_s, yaw_rad, ref_position_m, ref_velocity_m_s, ref_acceleration_m_s2=None))]
    fn step(
        &mut self,
        position_m: [f64; 3],
        velocity_m_s: [f64; 3],
        yaw_rad: f64,
        ref_position_m: [f64; 3],
        ref_velocity_m_s: [f64; 3],
        ref_acceleration_m_s2: Option<[f64; 3]>,
    ) -> PyResult<(f64, f64, f64)> {
        let (measured, mut reference) = states(
            [position_m, velocity_m_s, ref_position_m, ref_velocity_m_s],
            yaw_rad,
        );
        reference.acceleration_m_s2 = ref_acceleration_m_s2;
        needs_no_reference_ahead(&self.inner, "step")?;
        let step = self.inner.step(&measured, &reference);
        self.record(step)
    }

    /// One step with the reference ahead: as `step`, plus the reference's velocity and
    /// acceleration at t + `preview_s` (the mean over `acceleration_window_s` when that is
    /// not 0), world frame (the ff learner's step; every learner
    /// takes it).
    #[allow(clippy::too_many_arguments)]
    fn step_ahead(
        &mut self,
        position_m: [f64; 3],
        velocity_m_s: [f64; 3],
        yaw_rad: f64,
        ref_position_m: [f64; 3],
        ref_velocity_m_s: [f64; 3],
        ahead_velocity_m_s: [f64; 3],
        ahead_acceleration_m_s2: [f64; 3],
    ) -> PyResult<(f64, f64, f64)> {
        let (measured, reference) = states(
            [position_m, velocity_m_s, ref_position_m, ref_velocity_m_s],
            yaw_rad,
        );
        let ahead = ReferenceAhead {
            velocity_m_s: ahead_velocity_m_s,
            acceleration_m_s2: ahead_acceleration_m_s2,
        };
        let step = self.inner.step_ahead(&measured, &reference, &ahead);
        self.record(step)
    }

    /// As `step_errors`, with the reference's velocity and acceleration at t + `preview_s`
    /// in the errors' heading frame.
    fn step_errors_ahead(
        &mut self,
        error_m: [f64; 3],
        error_rate_m_s: [f64; 3],
        ahead_velocity_m_s: [f64; 3],
        ahead_acceleration_m_s2: [f64; 3],
    ) -> PyResult<(f64, f64, f64)> {
        let ahead = ReferenceAhead {
            velocity_m_s: ahead_velocity_m_s,
            acceleration_m_s2: ahead_acceleration_m_s2,
        };
        let step = self
            .inner
            .checked_step_errors_ahead(&error_m, &error_rate_m_s, &ahead);
        self.record(step)
    }

    /// One step from the heading-frame errors and their rates.
    #[pyo3(signature = (error_m, error_rate_m_s, ref_acceleration_m_s2=None))]
    fn step_errors(
        &mut self,
        error_m: [f64; 3],
        error_rate_m_s: [f64; 3],
        ref_acceleration_m_s2: Option<[f64; 3]>,
    ) -> PyResult<(f64, f64, f64)> {
        needs_no_reference_ahead(&self.inner, "step_errors")?;
        let step = self.inner.checked_step_errors(
            &error_m,
            &error_rate_m_s,
            ref_acceleration_m_s2.as_ref(),
        );
        self.record(step)
    }

    /// Steps through `n` rows of errors and rates (arrays of shape (n, 3)); returns the
    /// commands as a float64 array of shape (n, 3). `segments` (n integers) restarts the
    /// history where it changes, as shadow mode does at a log's dropouts.
    #[pyo3(signature = (errors_m, error_rates_m_s, segments=None))]
    fn replay<'py>(
        &mut self,
        py: Python<'py>,
        errors_m: &Bound<'py, PyAny>,
        error_rates_m_s: &Bound<'py, PyAny>,
        segments: Option<Vec<i64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        needs_no_reference_ahead(&self.inner, "replay")?;
        let e = rows(py, errors_m, "errors_m")?;
        let edot = rows(py, error_rates_m_s, "error_rates_m_s")?;
        if e.len() != edot.len() || segments.as_ref().is_some_and(|s| s.len() != e.len()) {
            return Err(PyValueError::new_err(format!(
                "errors_m has {} rows, error_rates_m_s {}, segments {}: they must agree",
                e.len(),
                edot.len(),
                segments
                    .as_ref()
                    .map_or("none".into(), |s| s.len().to_string())
            )));
        }
        let mut out = Vec::with_capacity(e.len() * 3);
        for k in 0..e.len() {
            if let Some(s) = &segments {
                if k > 0 && s[k] != s[k - 1] {
                    self.inner.restart();
                }
            }
            self.last = self
                .inner
                .checked_step_errors(&e[k], &edot[k], None)
                .map_err(|err| PyValueError::new_err(format!("row {k}: {err}")))?;
            out.extend_from_slice(&self.last.commands);
        }
        let np = py.import("numpy")?;
        let array = np.call_method1("empty", ((e.len(), 3),))?;
        let buffer = PyBuffer::<f64>::get(&array)?;
        buffer.copy_from_slice(py, &out)?;
        Ok(array)
    }

    /// Forgets the error history, keeping what was learnt (after a dropout).
    fn restart(&mut self) {
        self.inner.restart();
    }

    /// Back to DNN0's weights, no history, no events.
    fn reset(&mut self) {
        self.inner.reset();
        self.last = Step::default();
    }

    /// Writes the current weights as a model file (atomically).
    fn save_weights(&self, path: PathBuf) -> PyResult<()> {
        self.inner
            .learned_model()
            .save(&path)
            .map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// The guards' counts since made or reset, summed over the axes.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        events_dict(py, &self.inner.events())
    }

    /// The guards' events of the last step (0 to 3 each).
    #[getter]
    fn step_events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        events_dict(py, &self.last.events)
    }

    /// Each axis's command limit (rad, rad, m/s).
    #[getter]
    fn command_limits(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.inner.setups().map(|s| s.command_limit);
        (a, b, c)
    }

    /// How far ahead of each step the learner reads the reference, s (0 without
    /// feed-forward): sample the trajectory at t + `preview_s` for `step_ahead`.
    #[getter]
    fn preview_s(&self) -> f64 {
        self.inner.settings().preview_s().unwrap_or(0.0)
    }

    /// The window the acceleration ahead is the mean over, s (0: sampled at t +
    /// `preview_s`): with `w`, pass `step_ahead` `(v(t + preview_s + w/2) - v(t + preview_s
    /// - w/2)) / w` from the trajectory's velocities.
    #[getter]
    fn acceleration_window_s(&self) -> f64 {
        self.inner.settings().acceleration_window_s().unwrap_or(0.0)
    }

    /// Largest distance of a weight from DNN0's.
    #[getter]
    fn drift(&self) -> f64 {
        self.inner.drift()
    }
}

/// The learned controller of dnnctl: `OnlineController(model, **settings)`.
#[pymodule]
#[pyo3(name = "dnnctl")]
fn dnnctl_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<OnlineController>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
