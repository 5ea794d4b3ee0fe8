//! The learner's settings ([`LearnerConfig`], with its choice of [`UpdateRule`]) and their
//! check before a flight ([`LearnerConfig::validate`]): the guards in
//! [`crate::learner::AxisLearner`] catch what a flight does to the weights, not a learning
//! rate of NaN or a window of zero samples.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::bias::gate_scale_in_range;
pub use crate::bias::{BiasConfig, MAX_BIAS_RATE, MAX_SMOOTHING_STEPS, MAX_STILL_M_S};
pub use crate::feedforward::{FeedForwardConfig, MAX_FEEDFORWARD_RATE, MAX_PREVIEW_S};

/// How the net is updated at each step; each variant is a rule of [`crate::rules`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
pub enum UpdateRule {
    /// Plain gradient steps on the new sample (the authors' code: up to 10); see
    /// [`crate::rules::gradient`].
    Gradient { steps: u32 },
    /// A quasi-Newton (BFGS) step on the loss over a short window of the most recent
    /// samples, its inverse-Hessian estimate kept across control steps; see
    /// [`crate::rules::quasi_newton`].
    QuasiNewton { window: usize },
}

/// How the leak and the bound keep the net's weights near DNN0's (applied by both rules of
/// [`crate::rules`] after each update). With `w0` DNN0's weight and `d = w - w0`:
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Bounding {
    /// The sigma-modification: `d <- d - leak d` every step, an update that leaves
    /// `weight_bound` rolled back. It pulls every correction back to DNN0 with a time
    /// constant of `1 / leak` steps, a persistent one too (the default: the paper's row).
    #[default]
    Sigma,
    /// The leak on the part of `d` beyond `radius` only (`d <- d - leak (d - clip(d,
    /// radius))`): a correction within `radius` of DNN0 (same units as `weight_bound`) is
    /// kept, one beyond it is pulled back to `radius`.
    DeadZone { radius: f64 },
    /// The e-modification (Narendra & Annaswamy, 1987): the leak scaled by
    /// `min(1, |e| / E)`, the step's error over the axis's fuzzy error scale, so the pull
    /// fades as the error does and a correction that cancelled the error is kept.
    EModification,
    /// Projection onto the box `|d| <= weight_bound` instead of a rollback (the discrete
    /// form of Lavretsky & Wise's projection operator): an update that leaves the bound is
    /// clipped to it, and a leak of 0 is meant (it needs a finite `weight_bound`).
    Projection,
}

/// Settings of the online learner, shared by the three axes (a missing field, when read,
/// takes its default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LearnerConfig {
    /// Size of the fuzzy correction, as a fraction of the axis's command limit.
    pub alpha: f64,
    /// Learning rate of the update, on the loss `(y_s - t_s)^2 / 2` in scaled output units.
    pub learning_rate: f64,
    pub rule: UpdateRule,
    /// Leak towards DNN0's weights per step (0: none).
    pub leak: f64,
    /// Largest distance (max norm) of any weight from DNN0's; an update beyond it is rolled
    /// back (infinite: no bound).
    pub weight_bound: f64,
    /// Divide the gradient step's rate by `max(1, max_i |x_s,i|)^2`, the largest scaled
    /// true input squared (measured before any clamp of [`crate::BeyondRange`]): inside the
    /// training range (`|x_s| <= 1` with min-max scaling) nothing changes; beyond it the
    /// step shrinks as the error leaves the range (normalized LMS: on an unclamped input
    /// the step's effect on the output grows with the input squared). On by default: across
    /// ten DNN0 pretraining seeds it turned 7 wins into 9 with the inputs as they are, and
    /// with the linear extension it keeps the quick start's DNN0 from lapping the fast
    /// circle (0.816 m without it, 0.557 m with it; `docs/experiments.md`).
    pub normalize: bool,
    /// How the leak and the bound act on the net's weights (see [`Bounding`]).
    pub bounding: Bounding,
    /// An adaptive bias per axis added to the command ([`crate::bias`]); `None`: none (the
    /// paper's learner).
    #[serde(default)]
    pub bias: Option<BiasConfig>,
    /// The learner beyond the paper: a feed-forward term learnt alongside the net from the
    /// same correction ([`crate::feedforward`]); `None`: the paper's learner alone.
    #[serde(default)]
    pub feedforward: Option<FeedForwardConfig>,
}

/// The net's rate in the learner beyond the paper, a tenth of the paper's 3e-4. Why: at the
/// paper's rate the paper's rule, learning beside the feed-forward from the same correction,
/// took over the square's corners with some DNN0s and the feed-forward weight of that axis
/// stayed at a fifth of its value elsewhere: over 300 s the square rose to 0.24-0.32 m with 5
/// of 10 DNN0s pretrained with seeds 20-29 (the PID 0.25) and to 0.11-0.25 m with 4 of seeds
/// 10-19; at 3e-5 every one of those 20 ended at 0.087-0.089 m (and each of seeds 0-9 and
/// 30-39, the last flown only after the choice), the circles the same, gusts 0.05 m worse,
/// and the fast circle in 3 m/s wind slower to learn (seeds 20-29: second minute 0.32 m
/// against 0.23, the PID's 0.94) and better after (fifth 0.042 against 0.175)
/// (`docs/experiments.md`, issue 22, the net's rate beside the feed-forward).
pub const BEYOND_PAPER_LEARNING_RATE: f64 = 3e-5;

impl Default for LearnerConfig {
    fn default() -> Self {
        LearnerConfig {
            alpha: 0.1,
            learning_rate: 3e-4,
            rule: UpdateRule::Gradient { steps: 1 },
            leak: 3e-4,
            weight_bound: 10.0,
            normalize: true,
            bounding: Bounding::Sigma,
            bias: None,
            feedforward: None,
        }
    }
}

/// Largest `alpha`: a correction of the whole command limit per step.
pub const MAX_ALPHA: f64 = 1.0;
/// Largest learning rate: in scaled output units a rate of 1 already moves the output by
/// the whole error in one step; beyond it every update overshoots.
pub const MAX_LEARNING_RATE: f64 = 1.0;
/// Most gradient steps per control step (the authors' code: up to 10).
pub const MAX_GRADIENT_STEPS: u32 = 100;
/// Most samples in the quasi-Newton window (each costs a gradient pass per control step).
pub const MAX_WINDOW: usize = 1000;

/// A [`LearnerConfig`] setting outside its valid range: which, the value given, and the
/// range (see [`LearnerConfigError::valid_range`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearnerConfigError {
    Alpha(f64),
    LearningRate(f64),
    Leak(f64),
    WeightBound(f64),
    GradientSteps(u32),
    Window(usize),
    FfAccelerationRate(f64),
    FfVelocityRate(f64),
    FfPreview(f64),
    FfLeak(f64),
    FfWeightBound(f64),
    FfDragBound(f64),
    FfVelocityStill(f64),
    FfVelocitySmall(f64),
    FfAccelerationWindow(f64),
    DeadZone(f64),
    /// Projection with an infinite `weight_bound`: nothing to project onto.
    ProjectionBound(f64),
    BiasRate(f64),
    BiasBound(f64),
    BiasSmoothing(f64),
    BiasTiltRate(f64),
    BiasTiltStill(f64),
}

impl LearnerConfigError {
    /// The name of the setting, as the field of [`LearnerConfig`] (or of its rule) is named.
    pub fn setting(&self) -> &'static str {
        match self {
            LearnerConfigError::Alpha(_) => "alpha",
            LearnerConfigError::LearningRate(_) => "learning_rate",
            LearnerConfigError::Leak(_) => "leak",
            LearnerConfigError::WeightBound(_) => "weight_bound",
            LearnerConfigError::GradientSteps(_) => "gradient_steps",
            LearnerConfigError::Window(_) => "window",
            LearnerConfigError::FfAccelerationRate(_) => "ff_acceleration_rate",
            LearnerConfigError::FfVelocityRate(_) => "ff_velocity_rate",
            LearnerConfigError::FfPreview(_) => "ff_preview",
            LearnerConfigError::FfLeak(_) => "ff_leak",
            LearnerConfigError::FfWeightBound(_) => "ff_weight_bound",
            LearnerConfigError::FfDragBound(_) => "ff_drag_bound",
            LearnerConfigError::FfVelocityStill(_) => "ff_velocity_still_m_s",
            LearnerConfigError::FfVelocitySmall(_) => "ff_velocity_small_m",
            LearnerConfigError::FfAccelerationWindow(_) => "ff_acceleration_window_s",
            LearnerConfigError::DeadZone(_) => "dead_zone",
            LearnerConfigError::ProjectionBound(_) => "weight_bound",
            LearnerConfigError::BiasRate(_) => "bias_rate",
            LearnerConfigError::BiasBound(_) => "bias_bound",
            LearnerConfigError::BiasSmoothing(_) => "bias_smoothing_steps",
            LearnerConfigError::BiasTiltRate(_) => "bias_tilt_rate",
            LearnerConfigError::BiasTiltStill(_) => "bias_tilt_still_m_s",
        }
    }

    /// The valid range, in words.
    pub fn valid_range(&self) -> &'static str {
        match self {
            LearnerConfigError::Alpha(_) => "0 to 1 (a fraction of the command limit)",
            LearnerConfigError::LearningRate(_) => "0 to 1 (0: no learning)",
            LearnerConfigError::Leak(_) => "0 to 1 (0: no leak; 1: back to DNN0 every step)",
            LearnerConfigError::WeightBound(_) => {
                "greater than 0 (infinite: no bound), a distance of a weight from DNN0's"
            }
            LearnerConfigError::GradientSteps(_) => "1 to 100",
            LearnerConfigError::Window(_) => "1 to 1000 samples",
            LearnerConfigError::FfAccelerationRate(_) | LearnerConfigError::FfVelocityRate(_) => {
                "0 to 10 (0: the feature is not learnt)"
            }
            LearnerConfigError::FfPreview(_) => "0 to 2 s",
            LearnerConfigError::FfLeak(_) => "0 to 1 (0: no leak)",
            LearnerConfigError::FfWeightBound(_) => "greater than 0 and finite",
            LearnerConfigError::FfDragBound(_) => {
                "greater than 0 and finite, in command units per m/s (rad s/m on x and y)"
            }
            LearnerConfigError::DeadZone(_) => {
                "0 or more and finite, a distance of a weight from DNN0's"
            }
            LearnerConfigError::ProjectionBound(_) => {
                "finite with the projection bounding (the box it projects onto)"
            }
            LearnerConfigError::BiasRate(_) | LearnerConfigError::BiasTiltRate(_) => {
                "0 to 1 (a fraction of the correction per step)"
            }
            LearnerConfigError::BiasBound(_) => {
                "greater than 0 and at most 1 (a fraction of the command limit)"
            }
            LearnerConfigError::BiasSmoothing(_) => "1 to 10000 control steps",
            LearnerConfigError::BiasTiltStill(_) | LearnerConfigError::FfVelocityStill(_) => {
                "greater than 0 and at most 100 m/s"
            }
            LearnerConfigError::FfVelocitySmall(_) => "greater than 0 and at most 100 m",
            LearnerConfigError::FfAccelerationWindow(_) => "greater than 0 and at most 2 s",
        }
    }

    /// The value given, as text.
    pub fn value(&self) -> String {
        match *self {
            LearnerConfigError::Alpha(v)
            | LearnerConfigError::LearningRate(v)
            | LearnerConfigError::Leak(v)
            | LearnerConfigError::WeightBound(v)
            | LearnerConfigError::FfAccelerationRate(v)
            | LearnerConfigError::FfVelocityRate(v)
            | LearnerConfigError::FfPreview(v)
            | LearnerConfigError::FfLeak(v)
            | LearnerConfigError::FfWeightBound(v)
            | LearnerConfigError::FfDragBound(v)
            | LearnerConfigError::FfVelocityStill(v)
            | LearnerConfigError::FfVelocitySmall(v)
            | LearnerConfigError::FfAccelerationWindow(v)
            | LearnerConfigError::DeadZone(v)
            | LearnerConfigError::ProjectionBound(v)
            | LearnerConfigError::BiasRate(v)
            | LearnerConfigError::BiasBound(v)
            | LearnerConfigError::BiasSmoothing(v)
            | LearnerConfigError::BiasTiltRate(v)
            | LearnerConfigError::BiasTiltStill(v) => v.to_string(),
            LearnerConfigError::GradientSteps(n) => n.to_string(),
            LearnerConfigError::Window(n) => n.to_string(),
        }
    }
}

impl fmt::Display for LearnerConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {} is out of range: it must be {}",
            self.setting(),
            self.value(),
            self.valid_range()
        )
    }
}

impl std::error::Error for LearnerConfigError {}

impl LearnerConfig {
    /// The defaults of the learner beyond the paper (`--learner ff`): the paper's learner's
    /// with the feed-forward and the adaptive bias, and the net's rate a tenth of the paper's
    /// ([`BEYOND_PAPER_LEARNING_RATE`]) (measured in `docs/experiments.md`).
    pub fn beyond_paper() -> LearnerConfig {
        LearnerConfig {
            learning_rate: BEYOND_PAPER_LEARNING_RATE,
            feedforward: Some(FeedForwardConfig::default()),
            bias: Some(BiasConfig::default()),
            ..LearnerConfig::default()
        }
    }

    /// Checks every setting before anything flies: a NaN rate rolls back every update, a
    /// negative one climbs the loss, a zero window divides by nothing. Infinite
    /// `weight_bound` is allowed (no bound); nothing else may be non-finite.
    pub fn validate(&self) -> Result<(), LearnerConfigError> {
        let within = |v: f64, hi: f64| (0.0..=hi).contains(&v);
        if !within(self.alpha, MAX_ALPHA) {
            return Err(LearnerConfigError::Alpha(self.alpha));
        }
        if !within(self.learning_rate, MAX_LEARNING_RATE) {
            return Err(LearnerConfigError::LearningRate(self.learning_rate));
        }
        if !within(self.leak, 1.0) {
            return Err(LearnerConfigError::Leak(self.leak));
        }
        if self.weight_bound.is_nan() || self.weight_bound <= 0.0 {
            return Err(LearnerConfigError::WeightBound(self.weight_bound));
        }
        self.validate_bounding()?;
        if let Some(ff) = &self.feedforward {
            if !within(ff.acceleration_rate, MAX_FEEDFORWARD_RATE) {
                return Err(LearnerConfigError::FfAccelerationRate(ff.acceleration_rate));
            }
            if !within(ff.velocity_rate, MAX_FEEDFORWARD_RATE) {
                return Err(LearnerConfigError::FfVelocityRate(ff.velocity_rate));
            }
            if !within(ff.preview_s, MAX_PREVIEW_S) {
                return Err(LearnerConfigError::FfPreview(ff.preview_s));
            }
            if !within(ff.leak, 1.0) {
                return Err(LearnerConfigError::FfLeak(ff.leak));
            }
            if !(ff.weight_bound.is_finite() && ff.weight_bound > 0.0) {
                return Err(LearnerConfigError::FfWeightBound(ff.weight_bound));
            }
            if let Some(d) = ff.drag_bound.filter(|d| !(d.is_finite() && *d > 0.0)) {
                return Err(LearnerConfigError::FfDragBound(d));
            }
            if let Some(s) = ff.velocity_still_m_s.filter(|s| !gate_scale_in_range(*s)) {
                return Err(LearnerConfigError::FfVelocityStill(s));
            }
            if let Some(s) = ff.velocity_small_m.filter(|s| !gate_scale_in_range(*s)) {
                return Err(LearnerConfigError::FfVelocitySmall(s));
            }
            if let Some(w) = ff
                .acceleration_window_s
                .filter(|w| !(*w > 0.0 && *w <= MAX_PREVIEW_S))
            {
                return Err(LearnerConfigError::FfAccelerationWindow(w));
            }
        }
        match self.rule {
            UpdateRule::Gradient { steps } if !(1..=MAX_GRADIENT_STEPS).contains(&steps) => {
                Err(LearnerConfigError::GradientSteps(steps))
            }
            UpdateRule::QuasiNewton { window } if !(1..=MAX_WINDOW).contains(&window) => {
                Err(LearnerConfigError::Window(window))
            }
            _ => Ok(()),
        }
    }

    /// The checks of [`Bounding`] and of the adaptive bias.
    fn validate_bounding(&self) -> Result<(), LearnerConfigError> {
        match self.bounding {
            Bounding::DeadZone { radius } if !(radius.is_finite() && radius >= 0.0) => {
                return Err(LearnerConfigError::DeadZone(radius));
            }
            Bounding::Projection if !self.weight_bound.is_finite() => {
                return Err(LearnerConfigError::ProjectionBound(self.weight_bound));
            }
            _ => {}
        }
        if let Some(b) = &self.bias {
            if !(0.0..=MAX_BIAS_RATE).contains(&b.rate) {
                return Err(LearnerConfigError::BiasRate(b.rate));
            }
            if !(b.bound > 0.0 && b.bound <= 1.0) {
                return Err(LearnerConfigError::BiasBound(b.bound));
            }
            if !(1.0..=MAX_SMOOTHING_STEPS).contains(&b.smoothing_steps) {
                return Err(LearnerConfigError::BiasSmoothing(b.smoothing_steps));
            }
            if let Some(r) = b.tilt_rate.filter(|r| !(0.0..=MAX_BIAS_RATE).contains(r)) {
                return Err(LearnerConfigError::BiasTiltRate(r));
            }
            if let Some(s) = b.tilt_still_m_s.filter(|s| !gate_scale_in_range(*s)) {
                return Err(LearnerConfigError::BiasTiltStill(s));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_accepts_the_defaults_and_the_edges() {
        assert_eq!(LearnerConfig::default().validate(), Ok(()));
        let ok = [
            LearnerConfig {
                alpha: 0.0,
                learning_rate: 0.0,
                leak: 0.0,
                weight_bound: f64::INFINITY,
                ..LearnerConfig::default()
            },
            LearnerConfig {
                alpha: 1.0,
                learning_rate: 1.0,
                leak: 1.0,
                rule: UpdateRule::QuasiNewton { window: 1000 },
                ..LearnerConfig::default()
            },
            LearnerConfig {
                rule: UpdateRule::Gradient { steps: 100 },
                ..LearnerConfig::default()
            },
        ];
        for c in ok {
            assert_eq!(c.validate(), Ok(()), "{c:?}");
        }
    }

    #[test]
    fn validate_refuses_each_bad_setting_by_name() {
        let d = LearnerConfig::default;
        let cases = [
            (
                LearnerConfig {
                    alpha: f64::NAN,
                    ..d()
                },
                "alpha",
            ),
            (LearnerConfig { alpha: -1.0, ..d() }, "alpha"),
            (LearnerConfig { alpha: 1e9, ..d() }, "alpha"),
            (
                LearnerConfig {
                    learning_rate: f64::NAN,
                    ..d()
                },
                "learning_rate",
            ),
            (
                LearnerConfig {
                    learning_rate: -1.0,
                    ..d()
                },
                "learning_rate",
            ),
            (
                LearnerConfig {
                    learning_rate: f64::INFINITY,
                    ..d()
                },
                "learning_rate",
            ),
            (LearnerConfig { leak: 2.0, ..d() }, "leak"),
            (LearnerConfig { leak: -1e-9, ..d() }, "leak"),
            (
                LearnerConfig {
                    weight_bound: 0.0,
                    ..d()
                },
                "weight_bound",
            ),
            (
                LearnerConfig {
                    weight_bound: -1.0,
                    ..d()
                },
                "weight_bound",
            ),
            (
                LearnerConfig {
                    weight_bound: f64::NAN,
                    ..d()
                },
                "weight_bound",
            ),
            (
                LearnerConfig {
                    rule: UpdateRule::Gradient { steps: 0 },
                    ..d()
                },
                "gradient_steps",
            ),
            (
                LearnerConfig {
                    rule: UpdateRule::Gradient { steps: 101 },
                    ..d()
                },
                "gradient_steps",
            ),
            (
                LearnerConfig {
                    rule: UpdateRule::QuasiNewton { window: 0 },
                    ..d()
                },
                "window",
            ),
            (
                LearnerConfig {
                    rule: UpdateRule::QuasiNewton { window: 1001 },
                    ..d()
                },
                "window",
            ),
        ];
        let ff = |f: FeedForwardConfig| LearnerConfig {
            feedforward: Some(f),
            ..d()
        };
        let f = FeedForwardConfig::default;
        let ff_cases = [
            (
                ff(FeedForwardConfig {
                    acceleration_rate: f64::NAN,
                    ..f()
                }),
                "ff_acceleration_rate",
            ),
            (
                ff(FeedForwardConfig {
                    velocity_rate: -1.0,
                    ..f()
                }),
                "ff_velocity_rate",
            ),
            (
                ff(FeedForwardConfig {
                    preview_s: 3.0,
                    ..f()
                }),
                "ff_preview",
            ),
            (ff(FeedForwardConfig { leak: 2.0, ..f() }), "ff_leak"),
            (
                ff(FeedForwardConfig {
                    weight_bound: f64::INFINITY,
                    ..f()
                }),
                "ff_weight_bound",
            ),
            (
                ff(FeedForwardConfig {
                    drag_bound: Some(0.0),
                    ..f()
                }),
                "ff_drag_bound",
            ),
            (
                ff(FeedForwardConfig {
                    drag_bound: Some(f64::NAN),
                    ..f()
                }),
                "ff_drag_bound",
            ),
            (
                ff(FeedForwardConfig {
                    velocity_still_m_s: Some(0.0),
                    ..f()
                }),
                "ff_velocity_still_m_s",
            ),
            (
                ff(FeedForwardConfig {
                    velocity_small_m: Some(f64::INFINITY),
                    ..f()
                }),
                "ff_velocity_small_m",
            ),
            (
                ff(FeedForwardConfig {
                    acceleration_window_s: Some(0.0),
                    ..f()
                }),
                "ff_acceleration_window_s",
            ),
            (
                ff(FeedForwardConfig {
                    acceleration_window_s: Some(2.5),
                    ..f()
                }),
                "ff_acceleration_window_s",
            ),
        ];
        assert_eq!(ff(f()).validate(), Ok(()));
        for (c, setting) in cases.into_iter().chain(ff_cases) {
            let e = c.validate().unwrap_err();
            assert_eq!(e.setting(), setting, "{c:?}");
            let msg = e.to_string();
            assert!(msg.starts_with(setting) && msg.contains("must be"), "{msg}");
            assert!(msg.contains(e.valid_range()), "{msg}");
        }
    }
}
