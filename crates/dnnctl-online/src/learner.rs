//! Algorithm 2 of the paper, per axis and per control step: the error history in, the net's
//! command out, the fuzzy correction `du`, then an update of the net towards `u + du` on that
//! same input by the configured rule of [`crate::rules`].
//!
//! Why the extra machinery: the rule only ever raises the gains (the weights on the error
//! inputs grow while any error remains, as the prototype found: see `docs/experiments.md`),
//! so left alone the net drifts until it oscillates and diverges. Each step therefore also
//! leaks the weights back towards DNN0's (`w <- w - leak (w - w0)`), optionally bounds their
//! distance from DNN0, and guards the command: a non-finite command falls back to DNN0's; a
//! non-finite or out-of-bound update is rolled back; a command beyond the axis limit is
//! clamped. Every such event is counted ([`Events`]).
//!
//! Beyond the training data's range of errors the net is by default not extrapolated but
//! extended linearly from the edge ([`crate::BeyondRange::Linear`]): its output at the
//! clamped input plus its slope there times the excess, so a DNN0 mimicking a PID keeps the
//! PID's gain out there instead of whatever its tanh units do; the update then moves the net
//! at the clamped input.
//!
//! Nothing in [`AxisLearner::step`] allocates: all buffers are made in [`AxisLearner::new`].
//!
//! The settings and their check are in [`crate::config`], re-exported here.

use std::fmt;

use dnnctl_nn::model::LearnedTerms;
use dnnctl_nn::net::{Net, Workspace};
use serde::{Deserialize, Serialize};

use crate::bias::AdaptiveBias;
use crate::config::Bounding;
pub use crate::config::{
    LearnerConfig, LearnerConfigError, UpdateRule, MAX_ALPHA, MAX_GRADIENT_STEPS,
    MAX_LEARNING_RATE, MAX_WINDOW,
};
use crate::feedforward::FeedForward;
use crate::fuzzy;
use crate::rules::{AnyRule, Rule, Weights};

/// The 6 inputs of a net: `[e_k, e_k-1, e_k-2, edot_k, edot_k-1, edot_k-2]`.
pub type Inputs = [f64; 6];

/// What one axis's learner is given at a control step. The frame is the heading frame (the
/// world frame rotated by the measured yaw), the axis one of x (pitch), y (roll), z (vertical
/// velocity).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StepInput {
    /// The net's inputs `[e_k, e_k-1, e_k-2, edot_k, edot_k-1, edot_k-2]`: the tracking error
    /// `y* - y` along the axis (m) now and at the two previous steps, then its rate (m/s).
    pub errors: Inputs,
    /// The reference's acceleration along the axis, m/s^2, sampled
    /// [`crate::FeedForwardConfig::preview_s`] ahead of this step. Read only by the learner
    /// with feed-forward; 0 when not known.
    pub reference_acceleration_m_s2: f64,
    /// The reference's velocity along the axis, m/s, sampled likewise.
    pub reference_velocity_m_s: f64,
}

impl StepInput {
    /// Errors only (the reference's derivatives unknown: 0).
    pub fn errors(errors: Inputs) -> StepInput {
        StepInput {
            errors,
            ..StepInput::default()
        }
    }
}

/// What the guards did, counted over a flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Events {
    /// Steps whose command was not finite: DNN0's command was sent instead.
    pub nan_fallback: u64,
    /// Updates undone because a weight became non-finite or left the bound.
    pub rollback: u64,
    /// Commands at or beyond the axis's limit (clamped).
    pub saturated: u64,
}

impl Events {
    /// Each count with its name (as the field is named), in a fixed order.
    pub fn counts(&self) -> [(&'static str, u64); 3] {
        [
            ("nan_fallback", self.nan_fallback),
            ("rollback", self.rollback),
            ("saturated", self.saturated),
        ]
    }
}

/// `nan_fallback 0, rollback 2, saturated 15`.
impl fmt::Display for Events {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, (name, count)) in self.counts().iter().enumerate() {
            let separator = if i == 0 { "" } else { ", " };
            write!(f, "{separator}{name} {count}")?;
        }
        Ok(())
    }
}

/// Per-axis facts the learner needs besides the net.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisSetup {
    /// Sign of d(acceleration)/d(command) on this axis (the dataset's control sign).
    pub control_sign: f64,
    /// Largest command magnitude (rad or m/s).
    pub command_limit: f64,
    /// Error that normalizes to 1 in the fuzzy mapping, m.
    pub error_scale_m: f64,
    /// Error rate that normalizes to 1 in the fuzzy mapping, m/s.
    pub error_rate_scale_m_s: f64,
    /// When set, the net's error inputs are clamped to this range (the training data's) and
    /// its error-rate inputs to `error_rate_range_m_s`, so the net never extrapolates; the
    /// fuzzy correction still sees the true error.
    pub error_range_m: Option<[f64; 2]>,
    pub error_rate_range_m_s: Option<[f64; 2]>,
    /// With the ranges set: add the part of the input beyond them linearly, with the net's
    /// slope at the clamped input (`f(c) + f'(c) (x - c)`), instead of dropping it.
    pub linear_beyond_range: bool,
}

impl AxisSetup {
    /// The net's inputs for `x`: `x` itself, or clamped to the ranges when they are set.
    pub fn net_inputs(&self, x: &Inputs) -> Inputs {
        let mut out = *x;
        if let Some([lo, hi]) = self.error_range_m {
            out[..3].iter_mut().for_each(|v| *v = v.clamp(lo, hi));
        }
        if let Some([lo, hi]) = self.error_rate_range_m_s {
            out[3..].iter_mut().for_each(|v| *v = v.clamp(lo, hi));
        }
        out
    }
}

/// The scaled output of `net` with `params` on the true input `x_true`: the net at the
/// input clamped to `setup`'s ranges (`x`, returned), plus, when
/// [`AxisSetup::linear_beyond_range`], its slope there times the excess. Returns `(x, the
/// net's scaled output at x, the linear term)`; without ranges `x` is `x_true` and the term 0.
fn output_s(
    net: &Net,
    params: &[f64],
    setup: &AxisSetup,
    x_true: &Inputs,
    ws: &mut Workspace,
) -> (Inputs, f64, f64) {
    let x = setup.net_inputs(x_true);
    let xs = net.scale_input(&x);
    if setup.linear_beyond_range && x != *x_true {
        let xt = net.scale_input(x_true);
        let dxs = std::array::from_fn(|i| xt[i] - xs[i]);
        let (y, t) = net.layout().forward_tangent(params, &xs, &dxs, ws);
        (x, y, t)
    } else {
        (x, net.layout().forward(params, &xs, ws), 0.0)
    }
}

/// Largest magnitude of an error (m) or error rate (m/s) the nets are given; beyond it the
/// input is held there, sign kept. Why: a finite error near `f64::MAX` overflowed in the
/// scaling layer to infinity and gave a command of 0 (issue 20); any error this large is
/// far beyond every training range, so the command is at its limit either way.
pub const MAX_INPUT_MAGNITUDE: f64 = 1e6;

/// `x` with every entry held within [`MAX_INPUT_MAGNITUDE`] (NaN stays NaN, for the
/// fallback guard).
fn bounded(x: &Inputs) -> Inputs {
    x.map(|v| v.clamp(-MAX_INPUT_MAGNITUDE, MAX_INPUT_MAGNITUDE))
}

/// DNN0 frozen: the command only, with the same counts as the learner of the commands at
/// the limit and of non-finite outputs (there is nothing to roll back).
#[derive(Debug, Clone)]
pub struct FrozenAxis {
    net: Net,
    ws: Workspace,
    setup: AxisSetup,
    pub events: Events,
}

impl FrozenAxis {
    pub fn new(net: Net, setup: &AxisSetup) -> FrozenAxis {
        let ws = net.workspace();
        FrozenAxis {
            net,
            ws,
            setup: *setup,
            events: Events::default(),
        }
    }

    /// DNN0's weights.
    pub fn params(&self) -> &[f64] {
        self.net.params()
    }

    pub fn command(&mut self, x: &Inputs) -> f64 {
        let limit = self.setup.command_limit;
        let x = bounded(x);
        let (_, ys, linear) = output_s(&self.net, self.net.params(), &self.setup, &x, &mut self.ws);
        let u = self.net.unscale_output(ys + linear);
        if !u.is_finite() {
            self.events.nan_fallback += 1;
            return 0.0;
        }
        if u.abs() >= limit {
            self.events.saturated += 1;
        }
        u.clamp(-limit, limit)
    }
}

/// The online learner of one axis.
#[derive(Debug, Clone)]
pub struct AxisLearner {
    net: Net,
    setup: AxisSetup,
    alpha: f64,
    params: Vec<f64>,
    params0: Vec<f64>,
    backup: Vec<f64>,
    ws: Workspace,
    rule: AnyRule,
    feedforward: Option<FeedForward>,
    bias: Option<AdaptiveBias>,
    bounding: Bounding,
    pub events: Events,
}

impl AxisLearner {
    pub fn new(net: Net, setup: AxisSetup, config: LearnerConfig) -> AxisLearner {
        let params = net.params().to_vec();
        AxisLearner {
            ws: net.workspace(),
            setup,
            alpha: config.alpha,
            rule: AnyRule::new(&config, params.len()),
            feedforward: config
                .feedforward
                .map(|c| FeedForward::for_axis(c, setup.control_sign)),
            bias: config.bias.map(AdaptiveBias::new),
            bounding: config.bounding,
            params0: params.clone(),
            backup: params.clone(),
            params,
            net,
            events: Events::default(),
        }
    }

    /// Current weights (for inspection and tests).
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// Largest distance of any weight from DNN0's.
    pub fn drift(&self) -> f64 {
        self.params
            .iter()
            .zip(&self.params0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }

    /// The feed-forward weights `[acceleration, velocity]`, when the learner has them.
    pub fn feedforward_weights(&self) -> Option<[f64; 2]> {
        self.feedforward.map(|f| f.weights())
    }

    /// The adaptive bias (command units), when the learner has one.
    pub fn bias(&self) -> Option<f64> {
        self.bias.map(|b| b.command())
    }

    /// Starts the feed-forward and the bias, those this learner has, from terms saved with
    /// a model ([`dnnctl_nn::model::LearnedTerms`]); a term it does not have is ignored.
    pub fn start_from(&mut self, terms: &LearnedTerms) {
        if let (Some(ff), Some(w)) = (&mut self.feedforward, terms.feedforward_weights) {
            ff.start_at(w);
        }
        if let (Some(b), Some(v)) = (&mut self.bias, terms.bias) {
            b.start_at(v, self.setup.command_limit);
        }
    }

    /// The terms learnt beside the net, to save with its weights (`None`: it has none).
    pub fn learned_terms(&self) -> Option<LearnedTerms> {
        let terms = LearnedTerms {
            feedforward_weights: self.feedforward_weights(),
            bias: self.bias(),
        };
        (terms.feedforward_weights.is_some() || terms.bias.is_some()).then_some(terms)
    }

    /// What the leak is multiplied by at this step: `min(1, |e| / E)` with the
    /// e-modification, else 1.
    fn leak_scale(&self, x: &Inputs) -> f64 {
        match self.bounding {
            Bounding::EModification => (x[0] / self.setup.error_scale_m).abs().min(1.0),
            _ => 1.0,
        }
    }

    /// The fuzzy correction for this step's error and error rate (command units).
    pub fn correction(&self, x: &Inputs) -> f64 {
        let s = &self.setup;
        let phi = fuzzy::mapping(x[0] / s.error_scale_m, x[3] / s.error_rate_scale_m_s);
        self.alpha * s.command_limit * s.control_sign * phi
    }

    /// One control step on the errors alone: [`AxisLearner::step_with`] with the reference's
    /// derivatives unknown (0).
    pub fn step(&mut self, x_true: &Inputs) -> f64 {
        self.step_with(&StepInput::errors(*x_true))
    }

    /// One control step: returns the command to send (the net's, plus the feed-forward term
    /// when configured) and updates the net towards `u + du` on this input, `u` the net's
    /// command, and the feed-forward weights towards `du`.
    pub fn step_with(&mut self, input: &StepInput) -> f64 {
        let x_true = &bounded(&input.errors);
        let limit = self.setup.command_limit;
        let (x, ys, linear) = output_s(&self.net, &self.params, &self.setup, x_true, &mut self.ws);
        let x = &x;
        let mut u = self.net.unscale_output(ys + linear);
        if !u.is_finite() {
            self.events.nan_fallback += 1;
            let (_, ys0, linear0) =
                output_s(&self.net, &self.params0, &self.setup, x_true, &mut self.ws);
            u = self.net.unscale_output(ys0 + linear0);
            if !u.is_finite() {
                u = 0.0;
            }
            // The current weights produced garbage: start again from DNN0's.
            self.params.copy_from_slice(&self.params0);
            self.rule.reset();
            if let Some(ff) = &mut self.feedforward {
                ff.reset();
            }
            if let Some(b) = &mut self.bias {
                b.reset();
            }
            return u.clamp(-limit, limit);
        }
        let du = self.correction(x_true);
        let features = FeedForward::features(
            input.reference_acceleration_m_s2,
            input.reference_velocity_m_s,
        );
        let u_ff = self.feedforward.map_or(0.0, |ff| ff.command(&features));
        let u_net = u;
        let u_bias = self.bias.map_or(0.0, |b| b.command());
        let u = u_net + u_bias + if u_ff.is_finite() { u_ff } else { 0.0 };
        // Anti-windup: a command at the limit cannot follow a correction pushing it
        // further, so neither the feed-forward nor the bias learns from it.
        if u.abs() < limit || du * u < 0.0 {
            if let Some(ff) = &mut self.feedforward {
                ff.update_at(&features, du / limit, x_true[0], x_true[3]);
            }
            if let Some(b) = &mut self.bias {
                b.update(du, x_true[3], limit);
            }
        }
        let saturated = u.abs() >= limit;
        if saturated {
            self.events.saturated += 1;
        }
        // No anti-windup on the update: blocking updates that push a saturated command
        // further was measured to lap the fast circle (MAE 0.95 m instead of 0.46 m).
        self.backup.copy_from_slice(&self.params);
        // The update moves the net at the clamped input; the linear term is held fixed, so
        // the target of the net's own output is the target less that term.
        let target_s = self.net.scale_output(u_net + du) - linear;
        let input_reach = self
            .net
            .scale_input(x_true)
            .iter()
            .fold(1.0f64, |m, v| m.max(v.abs()));
        let leak_scale = self.leak_scale(x_true);
        let mut weights = Weights {
            net: &self.net,
            params: &mut self.params,
            params0: &self.params0,
            ws: &mut self.ws,
            input_reach,
            leak_scale,
        };
        if !self.rule.update(&mut weights, x, ys, target_s) {
            self.events.rollback += 1;
            self.params.copy_from_slice(&self.backup);
            self.rule.reset();
        }
        u.clamp(-limit, limit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dnnctl_nn::net::Layout;
    use dnnctl_nn::scaling::{Scaling, ScalingMethod};

    fn net() -> Net {
        let layout = Layout::new(&[6, 6]).unwrap();
        let params = (0..layout.n_params())
            .map(|i| ((i * 7919 % 113) as f64 / 113.0 - 0.5) * 0.8)
            .collect();
        let grid = |r: usize, c: usize| ((r * 31 + c * 17) % 200) as f64 / 100.0 - 1.0;
        let input = Scaling::fit(ScalingMethod::MinimumMaximum, 500, 6, grid);
        let output = Scaling::fit(ScalingMethod::MinimumMaximum, 500, 1, |r, _| grid(r, 0));
        Net::new(layout, params, input, output).unwrap()
    }

    #[test]
    fn events_display_names_every_count() {
        let e = Events {
            nan_fallback: 0,
            rollback: 2,
            saturated: 15,
        };
        assert_eq!(e.to_string(), "nan_fallback 0, rollback 2, saturated 15");
    }

    /// The quasi-Newton step keeps each window sample's gradient and recomputes only the
    /// new one; after many steps (the window full and wrapped) their sum equals the window
    /// gradient computed afresh at the current weights.
    #[test]
    fn kept_window_gradients_equal_a_fresh_window_pass() {
        let setup = AxisSetup {
            control_sign: 1.0,
            command_limit: 0.44,
            error_scale_m: 0.5,
            error_rate_scale_m_s: 1.0,
            error_range_m: None,
            error_rate_range_m_s: None,
            linear_beyond_range: false,
        };
        let config = LearnerConfig {
            learning_rate: 1e-3,
            rule: UpdateRule::QuasiNewton { window: 10 },
            ..LearnerConfig::default()
        };
        let mut l = AxisLearner::new(net(), setup, config);
        for k in 0..37 {
            let e = 0.3 * (k as f64 * 0.2).sin();
            let de = 0.5 * (k as f64 * 0.2).cos();
            l.step(&[e, e, e, de, de, de]);
        }
        assert_eq!(l.events.rollback, 0);
        let AnyRule::QuasiNewton(rule) = &mut l.rule else {
            panic!("the quasi-Newton rule was configured");
        };
        let mut weights = Weights {
            net: &l.net,
            params: &mut l.params,
            params0: &l.params0,
            ws: &mut l.ws,
            input_reach: 1.0,
            leak_scale: 1.0,
        };
        assert!(rule.window_grads_valid);
        rule.sum_window_gradients();
        let kept = rule.grad.clone();
        for k in 0..rule.window_len {
            rule.sample_gradient(&mut weights, k);
        }
        rule.sum_window_gradients();
        for (a, b) in kept.iter().zip(&rule.grad) {
            assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} vs {b}");
        }
        assert!(l.drift() > 0.0);
    }
}
