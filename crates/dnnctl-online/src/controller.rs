//! The controller a vehicle flies: a model file and [`Settings`] in, one [`NetController::step`]
//! per control period out. It keeps the error history that makes the nets' six inputs, turns a
//! measured and a reference state into heading-frame errors, refuses non-finite inputs, counts
//! the guards' events per step, and writes its learned weights as a model file.
//!
//! It is the one implementation that `dnnctl evaluate` (simulated flights and shadow mode), the
//! C library (`dnnctl-ffi`) and the Python module (`dnnctl-py`) call, so all of them command
//! the same numbers bit for bit.
//!
//! A step allocates nothing; making, resetting and saving do.

use std::fmt;
use std::path::Path;

use dnnctl_frames::rotation::world_to_heading;
use dnnctl_nn::inputs::InputHistory;
use dnnctl_nn::model::{LearnedTerms, ModelFile};
use dnnctl_nn::net::Net;

use crate::learner::{AxisSetup, Events, Inputs, StepInput};
use crate::settings::{axis_setups, Mode, Settings, SettingsError, AXES};
use crate::Controllers;

/// The measured state, world frame (z up), as the vehicle's estimator gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
    /// Heading, rad, counter-clockwise from the world x axis seen from above.
    pub yaw_rad: f64,
}

/// The reference state, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
    /// The reference's acceleration, m/s^2, now, when the trajectory has one: checked and
    /// otherwise ignored (the feed-forward learner reads the reference ahead instead,
    /// [`ReferenceAhead`]).
    pub acceleration_m_s2: Option<[f64; 3]>,
}

/// The reference ahead of a step, for the feed-forward learner (`evaluate --learner ff`):
/// its velocity and acceleration [`Settings::preview_s`] after the step's time, world frame
/// (z up) in [`NetController::step_ahead`], heading frame in
/// [`NetController::step_errors_ahead`]. A planned trajectory is known ahead: sample it at
/// `t + preview_s` as at `t`; with [`Settings::acceleration_window_s`] the acceleration is
/// the mean over that window ([`ReferenceAhead::read`] does both).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceAhead {
    pub velocity_m_s: [f64; 3],
    pub acceleration_m_s2: [f64; 3],
}

impl ReferenceAhead {
    /// The reference ahead of time `t_s` as `settings` read it from a planned trajectory
    /// whose velocity (m/s) and acceleration (m/s^2) at a time are `at(time_s)`: both at
    /// `t_s + preview_s`, the acceleration instead the mean over the window when one is set
    /// ([`crate::feedforward::mean_acceleration`]).
    pub fn read(
        settings: &Settings,
        t_s: f64,
        at: impl Fn(f64) -> ([f64; 3], [f64; 3]),
    ) -> ReferenceAhead {
        ReferenceAhead::at(
            t_s + settings.preview_s().unwrap_or(0.0),
            settings.acceleration_window_s(),
            at,
        )
    }

    /// The reference at `ahead_s` read from `at` as [`ReferenceAhead::read`] does, with the
    /// preview already added and the window given (`None`: the acceleration sampled); for a
    /// caller with its own preview and window (`dnnctl-lab`'s `PID tuned+FF` row).
    pub fn at(
        ahead_s: f64,
        acceleration_window_s: Option<f64>,
        at: impl Fn(f64) -> ([f64; 3], [f64; 3]),
    ) -> ReferenceAhead {
        let (velocity_m_s, sampled_m_s2) = at(ahead_s);
        let acceleration_m_s2 = match acceleration_window_s {
            Some(w) => crate::feedforward::mean_acceleration(
                at(ahead_s - w / 2.0).0,
                at(ahead_s + w / 2.0).0,
                w,
            ),
            None => sampled_m_s2,
        };
        ReferenceAhead {
            velocity_m_s,
            acceleration_m_s2,
        }
    }

    /// Rotated into the heading `yaw_rad` (the measured one, as the errors are).
    pub fn in_heading(&self, yaw_rad: f64) -> ReferenceAhead {
        ReferenceAhead {
            velocity_m_s: world_to_heading(self.velocity_m_s, yaw_rad),
            acceleration_m_s2: world_to_heading(self.acceleration_m_s2, yaw_rad),
        }
    }

    fn check(&self) -> Result<(), NonFiniteInput> {
        check("ahead_velocity_m_s", &self.velocity_m_s)?;
        check("ahead_acceleration_m_s2", &self.acceleration_m_s2)
    }
}

/// One step's result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Step {
    /// `[pitch rad, roll rad, vertical velocity m/s]`, each clamped to the axis's limit.
    pub commands: [f64; 3],
    /// The guards' events of this step, summed over the axes (0 to 3 each).
    pub events: Events,
}

/// An input a step refused: which, and on which axis (`None` for the yaw).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonFiniteInput {
    pub input: &'static str,
    pub axis: Option<&'static str>,
    pub value: f64,
}

impl fmt::Display for NonFiniteInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.axis {
            Some(axis) => write!(f, "{}[{axis}] is {}", self.input, self.value),
            None => write!(f, "{} is {}", self.input, self.value),
        }?;
        write!(
            f,
            ": every input must be finite (the step was not taken; nothing changed)"
        )
    }
}

impl std::error::Error for NonFiniteInput {}

fn check(input: &'static str, v: &[f64; 3]) -> Result<(), NonFiniteInput> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(NonFiniteInput {
            input,
            axis: Some(AXES[i]),
            value: v[i],
        }),
        None => Ok(()),
    }
}

/// DNN0 (frozen or learning) with its error history.
#[derive(Debug, Clone)]
pub struct NetController {
    model: ModelFile,
    nets: [Net; 3],
    setups: [AxisSetup; 3],
    settings: Settings,
    inner: Controllers,
    history: InputHistory,
}

impl NetController {
    /// The controller of a parsed model file (`path` only for messages).
    pub fn new(
        model: ModelFile,
        path: &Path,
        settings: Settings,
    ) -> Result<NetController, SettingsError> {
        settings.validate()?;
        if let Some(hz) = settings.control_rate_hz {
            dnnctl_nn::rate::check(path, model.control_rate(), "the caller's steps", hz)
                .map_err(SettingsError::Rate)?;
        }
        if let Some(z) = settings.z_command {
            crate::zcommand::check(&path.display().to_string(), &model, z)
                .map_err(SettingsError::ZCommand)?;
        }
        let (nets, mut setups) = axis_setups(&model, path)?;
        settings.apply(&mut setups);
        let inner = make(&model, &nets, &setups, &settings);
        Ok(NetController {
            model,
            nets,
            setups,
            settings,
            inner,
            history: InputHistory::new(),
        })
    }

    /// The controller of a model file on disk.
    pub fn load(path: &Path, settings: Settings) -> Result<NetController, SettingsError> {
        let model = ModelFile::load(path).map_err(SettingsError::Model)?;
        NetController::new(model, path, settings)
    }

    /// The controller of a model file's bytes (`name` for messages, e.g. `<buffer>`).
    pub fn from_slice(
        bytes: &[u8],
        name: &Path,
        settings: Settings,
    ) -> Result<NetController, SettingsError> {
        let model = ModelFile::from_slice(bytes, name).map_err(SettingsError::Model)?;
        NetController::new(model, name, settings)
    }

    /// The control rate the model was trained at, at which the caller steps the controller.
    pub fn control_rate(&self) -> dnnctl_nn::rate::RateOf {
        self.model.control_rate()
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The axes' setups in use (after the settings' scales and clamp).
    pub fn setups(&self) -> &[AxisSetup; 3] {
        &self.setups
    }

    /// The three axes without the history, for callers that build the inputs themselves.
    pub fn axes(&mut self) -> &mut Controllers {
        &mut self.inner
    }

    /// One step from the heading-frame errors `e = y* - y` (m) and their rates (m/s), not
    /// checked: a non-finite input reaches the nets, whose guard falls back to DNN0's command
    /// (the simulator's path, which never feeds one).
    pub fn step_errors(&mut self, error_m: &[f64; 3], error_rate_m_s: &[f64; 3]) -> Step {
        let inputs = self.history.push(error_m, error_rate_m_s);
        self.step_inputs(&inputs)
    }

    /// [`NetController::step_errors`] with the feed-forward learner's inputs: `input(axis,
    /// nets' inputs)` gives each axis's [`StepInput`] (the reference's acceleration and
    /// velocity ahead, heading frame).
    pub fn step_errors_with(
        &mut self,
        error_m: &[f64; 3],
        error_rate_m_s: &[f64; 3],
        input: impl Fn(usize, Inputs) -> StepInput,
    ) -> Step {
        let inputs = self.history.push(error_m, error_rate_m_s);
        let step = [0, 1, 2].map(|axis| input(axis, inputs[axis]));
        self.counted(|c| c.step_with(&step))
    }

    /// [`NetController::step_errors`] with the reference ahead in the heading frame (what
    /// the feed-forward learner reads; the paper's learner and a frozen DNN0 ignore it). Not
    /// checked, as `step_errors`.
    pub fn step_errors_ahead(
        &mut self,
        error_m: &[f64; 3],
        error_rate_m_s: &[f64; 3],
        ahead: &ReferenceAhead,
    ) -> Step {
        self.step_errors_with(error_m, error_rate_m_s, |axis, errors| StepInput {
            errors,
            reference_acceleration_m_s2: ahead.acceleration_m_s2[axis],
            reference_velocity_m_s: ahead.velocity_m_s[axis],
        })
    }

    /// Whether a step needs the reference ahead: the feed-forward learner online. Its
    /// steps without it ([`NetController::step`], [`NetController::checked_step_errors`])
    /// would learn from a reference at rest, so callers refuse them.
    pub fn reads_reference_ahead(&self) -> bool {
        self.settings.mode == Mode::Online && self.settings.learner.feedforward.is_some()
    }

    /// One step from the nets' inputs (the history is not touched).
    pub fn step_inputs(&mut self, inputs: &[Inputs; 3]) -> Step {
        self.counted(|c| c.step(inputs))
    }

    /// One step of `step`, with the events it raised.
    fn counted(&mut self, step: impl FnOnce(&mut Controllers) -> [f64; 3]) -> Step {
        let before = self.inner.events();
        let commands = step(&mut self.inner);
        let after = self.inner.events();
        Step {
            commands,
            events: Events {
                nan_fallback: after.nan_fallback - before.nan_fallback,
                rollback: after.rollback - before.rollback,
                saturated: after.saturated - before.saturated,
            },
        }
    }

    /// [`NetController::step_errors`], refusing a non-finite input (then nothing changes).
    pub fn checked_step_errors(
        &mut self,
        error_m: &[f64; 3],
        error_rate_m_s: &[f64; 3],
        reference_acceleration_m_s2: Option<&[f64; 3]>,
    ) -> Result<Step, NonFiniteInput> {
        check("error_m", error_m)?;
        check("error_rate_m_s", error_rate_m_s)?;
        if let Some(a) = reference_acceleration_m_s2 {
            check("reference_acceleration_m_s2", a)?;
        }
        Ok(self.step_errors(error_m, error_rate_m_s))
    }

    /// One step from the measured and reference states: the errors rotated into the
    /// measured heading, then [`NetController::checked_step_errors`].
    pub fn step(
        &mut self,
        measured: &Measured,
        reference: &Reference,
    ) -> Result<Step, NonFiniteInput> {
        let (e, edot) = errors(measured, reference)?;
        self.checked_step_errors(&e, &edot, reference.acceleration_m_s2.as_ref())
    }

    /// [`NetController::step`] with the reference ahead (world frame, rotated into the
    /// measured heading as the errors are): the step of the feed-forward learner, which
    /// `evaluate --learner ff` flies. A non-finite input is refused; then nothing changes.
    pub fn step_ahead(
        &mut self,
        measured: &Measured,
        reference: &Reference,
        ahead: &ReferenceAhead,
    ) -> Result<Step, NonFiniteInput> {
        let (e, edot) = errors(measured, reference)?;
        ahead.check()?;
        let heading = ahead.in_heading(measured.yaw_rad);
        Ok(self.step_errors_ahead(&e, &edot, &heading))
    }

    /// [`NetController::checked_step_errors`] with the reference ahead, heading frame.
    pub fn checked_step_errors_ahead(
        &mut self,
        error_m: &[f64; 3],
        error_rate_m_s: &[f64; 3],
        ahead: &ReferenceAhead,
    ) -> Result<Step, NonFiniteInput> {
        check("error_m", error_m)?;
        check("error_rate_m_s", error_rate_m_s)?;
        ahead.check()?;
        Ok(self.step_errors_ahead(error_m, error_rate_m_s, ahead))
    }

    /// Forgets the error history, keeping what was learnt: the next step starts as if it
    /// had been at its error for two steps (after a dropout of the measurements).
    pub fn restart(&mut self) {
        self.history = InputHistory::new();
    }

    /// Back to DNN0's weights, no history and no events: as made.
    pub fn reset(&mut self) {
        self.inner = make(&self.model, &self.nets, &self.setups, &self.settings);
        self.history = InputHistory::new();
    }

    /// The guards' counts since made or reset, summed over the axes.
    pub fn events(&self) -> Events {
        self.inner.events()
    }

    /// Largest weight drift from DNN0 over the axes.
    pub fn drift(&self) -> f64 {
        self.inner.drift()
    }

    /// The model file with the current weights in place of DNN0's, and the feed-forward
    /// weights and bias the learner has as its `learned` terms (everything else as loaded):
    /// loadable as DNN0 by `evaluate --model`, the C library and the Python module, and a
    /// learner with those terms starts from them.
    pub fn learned_model(&self) -> ModelFile {
        let mut model = self.model.clone();
        let params = self.inner.params();
        let terms = self.inner.learned_terms();
        for ((axis, p), t) in AXES.iter().zip(params).zip(terms) {
            if let Some(m) = model.axes.iter_mut().find(|m| m.axis == *axis) {
                // Same layout as loaded, so the lengths agree.
                if let Ok(updated) = m.with_params(p) {
                    *m = updated;
                }
                if let Some(t) = t {
                    m.learned = Some(merge_terms(m.learned, t));
                }
            }
        }
        model
    }
}

/// The heading-frame errors `reference - measured` and their rates, the states checked.
fn errors(
    measured: &Measured,
    reference: &Reference,
) -> Result<([f64; 3], [f64; 3]), NonFiniteInput> {
    check("position_m", &measured.position_m)?;
    check("velocity_m_s", &measured.velocity_m_s)?;
    check("reference_position_m", &reference.position_m)?;
    check("reference_velocity_m_s", &reference.velocity_m_s)?;
    if !measured.yaw_rad.is_finite() {
        return Err(NonFiniteInput {
            input: "yaw_rad",
            axis: None,
            value: measured.yaw_rad,
        });
    }
    let yaw = measured.yaw_rad;
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let e = world_to_heading(sub(reference.position_m, measured.position_m), yaw);
    let edot = world_to_heading(sub(reference.velocity_m_s, measured.velocity_m_s), yaw);
    Ok((e, edot))
}

/// The learner's terms over those loaded: a term the learner does not have keeps the
/// loaded one.
fn merge_terms(loaded: Option<LearnedTerms>, now: LearnedTerms) -> LearnedTerms {
    let loaded = loaded.unwrap_or_default();
    LearnedTerms {
        feedforward_weights: now.feedforward_weights.or(loaded.feedforward_weights),
        bias: now.bias.or(loaded.bias),
    }
}

/// The controllers of the settings' mode, the learning ones started from the terms saved
/// in the model file.
fn make(
    model: &ModelFile,
    nets: &[Net; 3],
    setups: &[AxisSetup; 3],
    settings: &Settings,
) -> Controllers {
    match settings.mode {
        Mode::Frozen => Controllers::frozen(nets.clone(), setups),
        Mode::Online => {
            let mut c = Controllers::online(nets.clone(), setups, settings.learner);
            c.start_from(&AXES.map(|a| model.axis(a).and_then(|m| m.learned)));
            c
        }
    }
}
