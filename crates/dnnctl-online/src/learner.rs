//! Algorithm 2 of the paper, per axis and per control step: the error history in, the net's
//! command out, the fuzzy correction `du`, then an update of the net towards `u + du` on that
//! same input.
//!
//! Why the extra machinery: the rule only ever raises the gains (the weights on the error
//! inputs grow while any error remains, see `shared/notes/prototype.md`), so left alone the
//! net drifts until it oscillates and diverges. Each step therefore also leaks the weights
//! back towards DNN0's (`w <- w - leak (w - w0)`), optionally bounds their distance from
//! DNN0, and guards the command: a non-finite command falls back to DNN0's; a non-finite or
//! out-of-bound update is rolled back; a command beyond the axis limit is clamped. Every
//! such event is counted.
//!
//! Nothing in [`AxisLearner::step`] allocates: all buffers are made in [`AxisLearner::new`].
//!
//! [`LearnerConfig::validate`] checks the settings before a flight: the guards catch what a
//! flight does to the weights, not a learning rate of NaN or a window of zero samples.

use std::fmt;

use dnnctl_nn::net::{Net, Workspace};
use serde::{Deserialize, Serialize};

use crate::fuzzy;

/// The 6 inputs of a net: `[e_k, e_k-1, e_k-2, edot_k, edot_k-1, edot_k-2]`.
pub type Inputs = [f64; 6];

/// How the net is updated at each step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum UpdateRule {
    /// Plain gradient steps on the new sample (the authors' code: up to 10).
    Gradient { steps: u32 },
    /// A quasi-Newton (BFGS) step on the loss over a short window of the most recent
    /// samples, its inverse-Hessian estimate kept across control steps.
    QuasiNewton { window: usize },
}

/// Settings of the online learner, shared by the three axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
    /// input squared: inside the training range (`|x_s| <= 1` with min-max scaling) nothing
    /// changes; beyond it the step's effect on the output, which grows with the input
    /// squared, stays what it is at the edge of the range (normalized LMS).
    pub normalize: bool,
}

impl Default for LearnerConfig {
    fn default() -> Self {
        LearnerConfig {
            alpha: 0.1,
            learning_rate: 3e-4,
            rule: UpdateRule::Gradient { steps: 1 },
            leak: 3e-4,
            weight_bound: 10.0,
            normalize: false,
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
        }
    }

    /// The value given, as text.
    pub fn value(&self) -> String {
        match *self {
            LearnerConfigError::Alpha(v)
            | LearnerConfigError::LearningRate(v)
            | LearnerConfigError::Leak(v)
            | LearnerConfigError::WeightBound(v) => v.to_string(),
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

/// DNN0 frozen: the command only.
#[derive(Debug, Clone)]
pub struct FrozenAxis {
    net: Net,
    ws: Workspace,
    setup: AxisSetup,
}

impl FrozenAxis {
    pub fn new(net: Net, setup: &AxisSetup) -> FrozenAxis {
        let ws = net.workspace();
        FrozenAxis {
            net,
            ws,
            setup: *setup,
        }
    }

    pub fn command(&mut self, x: &Inputs) -> f64 {
        let limit = self.setup.command_limit;
        let u = self.net.predict(&self.setup.net_inputs(x), &mut self.ws);
        if u.is_finite() {
            u.clamp(-limit, limit)
        } else {
            0.0
        }
    }
}

/// The online learner of one axis.
#[derive(Debug, Clone)]
pub struct AxisLearner {
    net: Net,
    setup: AxisSetup,
    config: LearnerConfig,
    params: Vec<f64>,
    params0: Vec<f64>,
    backup: Vec<f64>,
    grad: Vec<f64>,
    grad_sample: Vec<f64>,
    ws: Workspace,
    // Quasi-Newton state: inverse Hessian (row-major), previous gradient, step, window, and
    // each window sample's gradient at the current weights (`window * n`), valid when
    // `window_grads_valid`.
    h_inv: Vec<f64>,
    grad_prev: Vec<f64>,
    step: Vec<f64>,
    window_x: Vec<Inputs>,
    window_t: Vec<f64>,
    window_grads: Vec<f64>,
    window_grads_valid: bool,
    window_len: usize,
    window_next: usize,
    pub events: Events,
}

impl AxisLearner {
    pub fn new(net: Net, setup: AxisSetup, config: LearnerConfig) -> AxisLearner {
        let params = net.params().to_vec();
        let n = params.len();
        let window = match config.rule {
            UpdateRule::QuasiNewton { window } => window.max(1),
            UpdateRule::Gradient { .. } => 0,
        };
        let qn = window > 0;
        let mut h_inv = vec![0.0; if qn { n * n } else { 0 }];
        for i in 0..if qn { n } else { 0 } {
            h_inv[i * n + i] = config.learning_rate;
        }
        AxisLearner {
            ws: net.workspace(),
            setup,
            config,
            params0: params.clone(),
            backup: params.clone(),
            grad: vec![0.0; n],
            grad_sample: vec![0.0; n],
            h_inv,
            grad_prev: vec![0.0; if qn { n } else { 0 }],
            step: vec![0.0; if qn { n } else { 0 }],
            window_x: vec![[0.0; 6]; window],
            window_t: vec![0.0; window],
            window_grads: vec![0.0; window * n],
            window_grads_valid: false,
            window_len: 0,
            window_next: 0,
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

    /// The fuzzy correction for this step's error and error rate (command units).
    pub fn correction(&self, x: &Inputs) -> f64 {
        let s = &self.setup;
        let phi = fuzzy::mapping(x[0] / s.error_scale_m, x[3] / s.error_rate_scale_m_s);
        self.config.alpha * s.command_limit * s.control_sign * phi
    }

    /// One control step: returns the command to send and updates the net towards
    /// `u + du` on this input.
    pub fn step(&mut self, x_true: &Inputs) -> f64 {
        let limit = self.setup.command_limit;
        let x = &self.setup.net_inputs(x_true);
        let ys = self
            .net
            .layout()
            .forward(&self.params, &self.net.scale_input(x), &mut self.ws);
        let mut u = self.net.unscale_output(ys);
        if !u.is_finite() {
            self.events.nan_fallback += 1;
            u = self.net.predict_with(&self.params0, x, &mut self.ws);
            if !u.is_finite() {
                u = 0.0;
            }
            // The current weights produced garbage: start again from DNN0's.
            self.params.copy_from_slice(&self.params0);
            self.reset_curvature();
            return u.clamp(-limit, limit);
        }
        let du = self.correction(x_true);
        let saturated = u.abs() >= limit;
        if saturated {
            self.events.saturated += 1;
        }
        // No anti-windup on the update: blocking updates that push a saturated command
        // further was measured to lap the fast circle (MAE 0.95 m instead of 0.46 m).
        self.backup.copy_from_slice(&self.params);
        let target_s = self.net.scale_output(u + du);
        let ok = match self.config.rule {
            UpdateRule::Gradient { steps } => {
                self.gradient_steps(x, ys, target_s, steps.max(1));
                self.leak_and_check()
            }
            // The leak is part of the quasi-Newton step (its curvature pair spans it).
            UpdateRule::QuasiNewton { .. } => {
                self.quasi_newton_step(x, target_s);
                self.check()
            }
        };
        if !ok {
            self.events.rollback += 1;
            self.params.copy_from_slice(&self.backup);
            self.reset_curvature();
        }
        u.clamp(-limit, limit)
    }

    /// `w <- w - leak (w - w0)`, and whether every weight is finite and within the bound of
    /// DNN0's, in one pass (no early exit, so it vectorizes).
    fn leak_and_check(&mut self) -> bool {
        let (leak, bound) = (self.config.leak, self.config.weight_bound);
        let mut ok = true;
        for (w, w0) in self.params.iter_mut().zip(&self.params0) {
            *w -= leak * (*w - *w0);
            ok &= w.is_finite() & ((*w - *w0).abs() <= bound);
        }
        ok
    }

    /// Whether every weight is finite and within the bound of DNN0's.
    fn check(&self) -> bool {
        let bound = self.config.weight_bound;
        self.params
            .iter()
            .zip(&self.params0)
            .fold(true, |ok, (w, w0)| {
                ok & w.is_finite() & ((w - w0).abs() <= bound)
            })
    }

    fn gradient_steps(&mut self, x: &Inputs, mut ys: f64, target_s: f64, steps: u32) {
        let layout = self.net.layout();
        let xs = self.net.scale_input(x);
        let mut lr = self.config.learning_rate;
        if self.config.normalize {
            let reach = xs.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            lr /= reach * reach;
        }
        for k in 0..steps {
            if k > 0 {
                ys = layout.forward(&self.params, &xs, &mut self.ws);
            }
            layout.backward(&self.params, &mut self.ws, ys - target_s, &mut self.grad);
            for (w, g) in self.params.iter_mut().zip(&self.grad) {
                *w -= lr * g;
            }
        }
    }

    /// Gradient of `(y_s - t_s)^2 / 2` of window sample `k` at the current weights, into
    /// its slot of `window_grads`.
    fn sample_gradient(&mut self, k: usize) {
        let layout = self.net.layout();
        let n = self.params.len();
        let xs = self.net.scale_input(&self.window_x[k]);
        let ys = layout.forward(&self.params, &xs, &mut self.ws);
        let slot = &mut self.window_grads[k * n..(k + 1) * n];
        layout.backward(&self.params, &mut self.ws, ys - self.window_t[k], slot);
    }

    /// The window's gradient `sum_k (y_s - t_s)^2 / 2` from the per-sample ones, into
    /// `self.grad` (always summed in slot order, so the result does not depend on which
    /// slots were recomputed).
    fn sum_window_gradients(&mut self) {
        let n = self.params.len();
        self.grad.fill(0.0);
        for g_k in self.window_grads[..self.window_len * n].chunks_exact(n) {
            for (g, gk) in self.grad.iter_mut().zip(g_k) {
                *g += gk;
            }
        }
    }

    /// Forgets the quasi-Newton curvature (back to `learning_rate * I`).
    fn reset_curvature(&mut self) {
        let n = self.params.len();
        if self.h_inv.is_empty() {
            return;
        }
        self.h_inv.fill(0.0);
        for i in 0..n {
            self.h_inv[i * n + i] = self.config.learning_rate;
        }
        self.window_grads_valid = false;
    }

    /// One BFGS step on the window's loss, then the leak; the curvature pair is the whole
    /// move `s = w_new - w` and `y = g(w_new) - g(w)` on the same window. The gradient at
    /// `w_new` is kept per sample, so the next step needs only its new sample's gradient:
    /// one window pass per step, not two.
    fn quasi_newton_step(&mut self, x: &Inputs, target_s: f64) {
        let cap = self.window_x.len();
        let slot = self.window_next;
        self.window_x[slot] = *x;
        self.window_t[slot] = target_s;
        self.window_next = (slot + 1) % cap;
        self.window_len = (self.window_len + 1).min(cap);
        let n = self.params.len();
        if self.window_grads_valid {
            self.sample_gradient(slot);
        } else {
            for k in 0..self.window_len {
                self.sample_gradient(k);
            }
        }
        self.sum_window_gradients();
        // Direction d = -H g, step s = d; then BFGS update of H with (s, y = g_new - g).
        for (step_i, row) in self.step.iter_mut().zip(self.h_inv.chunks_exact(n)) {
            *step_i = -dot(row, &self.grad);
        }
        // Trust radius: the window's curvature is poorly conditioned (its samples are nearly
        // the same), so a BFGS step can be huge along flat directions; cap its length at what
        // a plain gradient step on the whole window would take (measured: ten times that
        // flies worse and can leave the flight box).
        let grad_norm = self.grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        let step_norm = self.step.iter().map(|s| s * s).sum::<f64>().sqrt();
        let radius = self.config.learning_rate * grad_norm;
        if step_norm > radius && step_norm > 0.0 {
            let k = radius / step_norm;
            self.step.iter_mut().for_each(|s| *s *= k);
        }
        self.grad_prev.copy_from_slice(&self.grad);
        for (w, s) in self.params.iter_mut().zip(&self.step) {
            *w += s;
        }
        let leak = self.config.leak;
        if leak > 0.0 {
            for ((w, w0), s) in self
                .params
                .iter_mut()
                .zip(&self.params0)
                .zip(&mut self.step)
            {
                let pull = leak * (*w - *w0);
                *w -= pull;
                *s -= pull;
            }
        }
        for k in 0..self.window_len {
            self.sample_gradient(k);
        }
        self.window_grads_valid = true;
        self.sum_window_gradients();
        // y = g_new - g_old, kept in grad_prev.
        for (y, g) in self.grad_prev.iter_mut().zip(&self.grad) {
            *y = g - *y;
        }
        let sy: f64 = self
            .step
            .iter()
            .zip(&self.grad_prev)
            .map(|(s, y)| s * y)
            .sum();
        let s_norm = self.step.iter().map(|s| s * s).sum::<f64>().sqrt();
        let y_norm = self.grad_prev.iter().map(|y| y * y).sum::<f64>().sqrt();
        // Keep the estimate positive definite: update only on positive curvature.
        if sy > 1e-10 * s_norm * y_norm && sy > 0.0 {
            bfgs_inverse_update(
                &mut self.h_inv,
                &self.step,
                &self.grad_prev,
                sy,
                &mut self.grad_sample,
            );
        }
    }
}

/// `H <- (I - rho s y^T) H (I - rho y s^T) + rho s s^T` with `rho = 1 / (y^T s)`, in place;
/// `hy` is scratch of length n.
fn bfgs_inverse_update(h: &mut [f64], s: &[f64], y: &[f64], sy: f64, hy: &mut [f64]) {
    let n = s.len();
    let rho = 1.0 / sy;
    for (hy_i, row) in hy.iter_mut().zip(h.chunks_exact(n)) {
        *hy_i = dot(row, y);
    }
    let c = (1.0 + rho * dot(y, hy)) * rho;
    // h_ij += (c s_i - rho hy_i) s_j - rho s_i hy_j, row by row (no reduction: vectorizes).
    for ((row, &s_i), &hy_i) in h.chunks_exact_mut(n).zip(s).zip(hy.iter()) {
        let (a, b) = (c * s_i - rho * hy_i, -rho * s_i);
        for ((h_ij, &s_j), &hy_j) in row.iter_mut().zip(s).zip(hy.iter()) {
            *h_ij += a * s_j + b * hy_j;
        }
    }
}

/// Dot product with four independent accumulators, so that the compiler can vectorize it
/// (a plain `sum` of products must keep the sequential rounding order).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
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
        for (c, setting) in cases {
            let e = c.validate().unwrap_err();
            assert_eq!(e.setting(), setting, "{c:?}");
            let msg = e.to_string();
            assert!(msg.starts_with(setting) && msg.contains("must be"), "{msg}");
            assert!(msg.contains(e.valid_range()), "{msg}");
        }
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
        assert!(l.window_grads_valid);
        l.sum_window_gradients();
        let kept = l.grad.clone();
        for k in 0..l.window_len {
            l.sample_gradient(k);
        }
        l.sum_window_gradients();
        for (a, b) in kept.iter().zip(&l.grad) {
            assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} vs {b}");
        }
        assert!(l.drift() > 0.0);
    }
}
