//! The quasi-Newton rule: one BFGS step per control step on the loss
//! `sum_k (y_s,k - t_s,k)^2 / 2` over a window of the most recent samples, its
//! inverse-Hessian estimate kept across control steps, then the leak towards DNN0's
//! weights (inside the step, so that the curvature pair spans it).
//!
//! Reference: the BFGS update of the inverse Hessian, Nocedal & Wright, *Numerical
//! Optimization* (2nd ed., 2006), eq. 6.17, here on a sliding window instead of a fixed
//! loss and with a trust radius instead of a line search. It is this project's variant of
//! the paper's Algorithm 2, not the paper's rule (that is [`super::gradient`]).
//!
//! Requirements: a window of 1 to [`crate::config::MAX_WINDOW`] samples and a learning rate
//! in `[0, 1]` (checked by [`crate::LearnerConfig::validate`]): the rate is both the initial
//! inverse Hessian (`learning_rate * I`) and the trust radius (`learning_rate * |g|`, what
//! a plain gradient step on the window would move). The estimate is updated only on
//! positive curvature, so it stays positive definite. Its `n * n` matrix and the window's
//! per-sample gradients (`window * n`) are made in [`QuasiNewtonRule::new`]: a step does not
//! allocate, but costs a forward and backward pass per window sample.

use crate::config::{Bounding, LearnerConfig};
use crate::learner::Inputs;

use super::{project_and_check, pull, Rule, Weights};

/// BFGS on a window of recent samples.
#[derive(Debug, Clone)]
pub struct QuasiNewtonRule {
    learning_rate: f64,
    leak: f64,
    weight_bound: f64,
    bounding: Bounding,
    /// Inverse Hessian estimate, row-major `n * n`.
    h_inv: Vec<f64>,
    /// The window's gradient at the current weights.
    pub(crate) grad: Vec<f64>,
    /// The previous gradient, then `y = g_new - g_old`.
    grad_prev: Vec<f64>,
    step: Vec<f64>,
    /// Scratch of length n for the BFGS update.
    h_times_y: Vec<f64>,
    window_x: Vec<Inputs>,
    window_t: Vec<f64>,
    /// Each window sample's gradient at the current weights (`window * n`), valid when
    /// `window_grads_valid`.
    window_grads: Vec<f64>,
    pub(crate) window_grads_valid: bool,
    pub(crate) window_len: usize,
    window_next: usize,
}

impl QuasiNewtonRule {
    /// A window of `window` samples (at least 1) with `config`'s rate, leak and bound, for a
    /// net of `n_params` weights.
    pub fn new(config: &LearnerConfig, window: usize, n_params: usize) -> QuasiNewtonRule {
        let n = n_params;
        let window = window.max(1);
        let mut h_inv = vec![0.0; n * n];
        for i in 0..n {
            h_inv[i * n + i] = config.learning_rate;
        }
        QuasiNewtonRule {
            learning_rate: config.learning_rate,
            leak: config.leak,
            weight_bound: config.weight_bound,
            bounding: config.bounding,
            h_inv,
            grad: vec![0.0; n],
            grad_prev: vec![0.0; n],
            step: vec![0.0; n],
            h_times_y: vec![0.0; n],
            window_x: vec![[0.0; 6]; window],
            window_t: vec![0.0; window],
            window_grads: vec![0.0; window * n],
            window_grads_valid: false,
            window_len: 0,
            window_next: 0,
        }
    }

    /// Gradient of `(y_s - t_s)^2 / 2` of window sample `k` at the current weights, into
    /// its slot of `window_grads`.
    pub(crate) fn sample_gradient(&mut self, weights: &mut Weights<'_>, k: usize) {
        let layout = weights.net.layout();
        let n = weights.params.len();
        let xs = weights.net.scale_input(&self.window_x[k]);
        let ys = layout.forward(weights.params, &xs, weights.ws);
        let slot = &mut self.window_grads[k * n..(k + 1) * n];
        layout.backward(weights.params, weights.ws, ys - self.window_t[k], slot);
    }

    /// The window's gradient `sum_k (y_s - t_s)^2 / 2` from the per-sample ones, into
    /// `self.grad` (always summed in slot order, so the result does not depend on which
    /// slots were recomputed).
    pub(crate) fn sum_window_gradients(&mut self) {
        let n = self.grad.len();
        self.grad.fill(0.0);
        for g_k in self.window_grads[..self.window_len * n].chunks_exact(n) {
            for (g, gk) in self.grad.iter_mut().zip(g_k) {
                *g += gk;
            }
        }
    }

    /// One BFGS step on the window's loss, then the leak; the curvature pair is the whole
    /// move `s = w_new - w` and `y = g(w_new) - g(w)` on the same window. The gradient at
    /// `w_new` is kept per sample, so the next step needs only its new sample's gradient:
    /// one window pass per step, not two.
    fn quasi_newton_step(&mut self, weights: &mut Weights<'_>, x: &Inputs, target_s: f64) {
        let cap = self.window_x.len();
        let slot = self.window_next;
        self.window_x[slot] = *x;
        self.window_t[slot] = target_s;
        self.window_next = (slot + 1) % cap;
        self.window_len = (self.window_len + 1).min(cap);
        let n = weights.params.len();
        if self.window_grads_valid {
            self.sample_gradient(weights, slot);
        } else {
            for k in 0..self.window_len {
                self.sample_gradient(weights, k);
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
        let radius = self.learning_rate * grad_norm;
        if step_norm > radius && step_norm > 0.0 {
            let k = radius / step_norm;
            self.step.iter_mut().for_each(|s| *s *= k);
        }
        self.grad_prev.copy_from_slice(&self.grad);
        for (w, s) in weights.params.iter_mut().zip(&self.step) {
            *w += s;
        }
        let leak = self.leak * weights.leak_scale;
        if leak > 0.0 {
            for ((w, w0), s) in weights
                .params
                .iter_mut()
                .zip(weights.params0)
                .zip(&mut self.step)
            {
                let pull = pull(self.bounding, leak, *w - *w0);
                *w -= pull;
                *s -= pull;
            }
        }
        for k in 0..self.window_len {
            self.sample_gradient(weights, k);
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
                &mut self.h_times_y,
            );
        }
    }
}

impl Rule for QuasiNewtonRule {
    fn update(&mut self, weights: &mut Weights<'_>, x: &Inputs, _ys: f64, target_s: f64) -> bool {
        self.quasi_newton_step(weights, x, target_s);
        project_and_check(
            self.bounding,
            weights.params,
            weights.params0,
            self.weight_bound,
        )
    }

    /// Forgets the curvature (back to `learning_rate * I`) and the kept window gradients.
    fn reset(&mut self) {
        let n = self.grad.len();
        self.h_inv.fill(0.0);
        for i in 0..n {
            self.h_inv[i * n + i] = self.learning_rate;
        }
        self.window_grads_valid = false;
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
