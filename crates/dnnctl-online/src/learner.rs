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
}

impl Default for LearnerConfig {
    fn default() -> Self {
        LearnerConfig {
            alpha: 0.1,
            learning_rate: 3e-4,
            rule: UpdateRule::Gradient { steps: 1 },
            leak: 3e-4,
            weight_bound: 10.0,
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
}

/// DNN0 frozen: the command only.
#[derive(Debug, Clone)]
pub struct FrozenAxis {
    net: Net,
    ws: Workspace,
    limit: f64,
}

impl FrozenAxis {
    pub fn new(net: Net, setup: &AxisSetup) -> FrozenAxis {
        let ws = net.workspace();
        FrozenAxis {
            net,
            ws,
            limit: setup.command_limit,
        }
    }

    pub fn command(&mut self, x: &Inputs) -> f64 {
        let u = self.net.predict(x, &mut self.ws);
        if u.is_finite() {
            u.clamp(-self.limit, self.limit)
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
    // Quasi-Newton state: inverse Hessian (row-major), previous gradient, step, window.
    h_inv: Vec<f64>,
    grad_prev: Vec<f64>,
    step: Vec<f64>,
    window_x: Vec<Inputs>,
    window_t: Vec<f64>,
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
    pub fn step(&mut self, x: &Inputs) -> f64 {
        let limit = self.setup.command_limit;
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
            return u.clamp(-limit, limit);
        }
        let du = self.correction(x);
        let saturated = u.abs() >= limit;
        if saturated {
            self.events.saturated += 1;
        }
        // No anti-windup on the update: blocking updates that push a saturated command
        // further was measured to lap the fast circle (MAE 0.95 m instead of 0.46 m).
        self.backup.copy_from_slice(&self.params);
        let target_s = self.net.scale_output(u + du);
        match self.config.rule {
            UpdateRule::Gradient { steps } => self.gradient_steps(x, ys, target_s, steps.max(1)),
            UpdateRule::QuasiNewton { .. } => self.quasi_newton_step(x, target_s),
        }
        let leak = self.config.leak;
        if leak > 0.0 {
            for (w, w0) in self.params.iter_mut().zip(&self.params0) {
                *w -= leak * (*w - *w0);
            }
        }
        let ok = self
            .params
            .iter()
            .zip(&self.params0)
            .all(|(w, w0)| w.is_finite() && (w - w0).abs() <= self.config.weight_bound);
        if !ok {
            self.events.rollback += 1;
            self.params.copy_from_slice(&self.backup);
            self.reset_curvature();
        }
        u.clamp(-limit, limit)
    }

    fn gradient_steps(&mut self, x: &Inputs, mut ys: f64, target_s: f64, steps: u32) {
        let layout = self.net.layout();
        let xs = self.net.scale_input(x);
        let lr = self.config.learning_rate;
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

    /// Gradient of `sum (y_s - t_s)^2 / 2` over the window at the current weights, into
    /// `self.grad`.
    fn window_gradient(&mut self) {
        self.grad.fill(0.0);
        let layout = self.net.layout();
        for k in 0..self.window_len {
            let xs = self.net.scale_input(&self.window_x[k]);
            let ys = layout.forward(&self.params, &xs, &mut self.ws);
            layout.backward(
                &self.params,
                &mut self.ws,
                ys - self.window_t[k],
                &mut self.grad_sample,
            );
            for (g, gs) in self.grad.iter_mut().zip(&self.grad_sample) {
                *g += gs;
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
    }

    fn quasi_newton_step(&mut self, x: &Inputs, target_s: f64) {
        let cap = self.window_x.len();
        self.window_x[self.window_next] = *x;
        self.window_t[self.window_next] = target_s;
        self.window_next = (self.window_next + 1) % cap;
        self.window_len = (self.window_len + 1).min(cap);
        let n = self.params.len();
        self.window_gradient();
        // Direction d = -H g, step s = d; then BFGS update of H with (s, y = g_new - g).
        for (step_i, row) in self.step.iter_mut().zip(self.h_inv.chunks_exact(n)) {
            *step_i = -dot(row, &self.grad);
        }
        // Trust radius: the window's curvature is poorly conditioned (its samples are nearly
        // the same), so a BFGS step can be huge along flat directions; cap its length at what
        // a plain gradient step of the whole window would take, times ten.
        let grad_norm = self.grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        let step_norm = self.step.iter().map(|s| s * s).sum::<f64>().sqrt();
        let radius = 10.0 * self.config.learning_rate * grad_norm;
        if step_norm > radius && step_norm > 0.0 {
            let k = radius / step_norm;
            self.step.iter_mut().for_each(|s| *s *= k);
        }
        self.grad_prev.copy_from_slice(&self.grad);
        for (w, s) in self.params.iter_mut().zip(&self.step) {
            *w += s;
        }
        self.window_gradient();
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
