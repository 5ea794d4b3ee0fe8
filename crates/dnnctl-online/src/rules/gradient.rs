//! The gradient rule: up to `steps` plain gradient steps on the loss `(y_s - t_s)^2 / 2` of
//! the new sample alone, then the leak towards DNN0's weights.
//!
//! Reference: Algorithm 2 of Sarabakha & Kayacan (ICRA 2019), the update of DNN0 towards
//! `u + du` on the step's input; the authors' code takes up to 10 steps. The leak and the
//! bound are this project's (see [`crate::learner`]), and so is the optional normalized
//! rate ([`crate::LearnerConfig::normalize`]).
//!
//! Requirements: a learning rate in `[0, 1]` in scaled output units and `steps >= 1`
//! (checked by [`crate::LearnerConfig::validate`]); one gradient buffer of the net's size,
//! made in [`GradientRule::new`], so a step does not allocate.

use crate::config::{Bounding, LearnerConfig};
use crate::learner::Inputs;

use super::{project_and_check, pull, Rule, Weights};

/// Gradient steps on the new sample.
#[derive(Debug, Clone)]
pub struct GradientRule {
    steps: u32,
    learning_rate: f64,
    normalize: bool,
    leak: f64,
    weight_bound: f64,
    bounding: Bounding,
    grad: Vec<f64>,
}

impl GradientRule {
    /// `steps` steps per control step (at least 1) with `config`'s rate, leak and bound,
    /// for a net of `n_params` weights.
    pub fn new(config: &LearnerConfig, steps: u32, n_params: usize) -> GradientRule {
        GradientRule {
            steps: steps.max(1),
            learning_rate: config.learning_rate,
            normalize: config.normalize,
            leak: config.leak,
            weight_bound: config.weight_bound,
            bounding: config.bounding,
            grad: vec![0.0; n_params],
        }
    }

    fn gradient_steps(
        &mut self,
        weights: &mut Weights<'_>,
        x: &Inputs,
        mut ys: f64,
        target_s: f64,
    ) {
        let layout = weights.net.layout();
        let xs = weights.net.scale_input(x);
        let mut lr = self.learning_rate;
        if self.normalize {
            let reach = weights.input_reach.max(1.0);
            lr /= reach * reach;
        }
        for k in 0..self.steps {
            if k > 0 {
                ys = layout.forward(weights.params, &xs, weights.ws);
            }
            layout.backward(weights.params, weights.ws, ys - target_s, &mut self.grad);
            for (w, g) in weights.params.iter_mut().zip(&self.grad) {
                *w -= lr * g;
            }
        }
    }

    /// `w <- w - leak (w - w0)` (as [`Bounding`] says), then the bound: whether every weight
    /// is finite and within it of DNN0's.
    fn leak_and_check(&self, weights: &mut Weights<'_>) -> bool {
        let leak = self.leak * weights.leak_scale;
        if self.bounding == Bounding::Sigma {
            // The paper's row: one pass without a branch, so it vectorizes.
            let mut ok = true;
            for (w, w0) in weights.params.iter_mut().zip(weights.params0) {
                *w -= leak * (*w - *w0);
                ok &= w.is_finite() & ((*w - *w0).abs() <= self.weight_bound);
            }
            return ok;
        }
        for (w, w0) in weights.params.iter_mut().zip(weights.params0) {
            *w -= pull(self.bounding, leak, *w - *w0);
        }
        project_and_check(
            self.bounding,
            weights.params,
            weights.params0,
            self.weight_bound,
        )
    }
}

impl Rule for GradientRule {
    fn update(&mut self, weights: &mut Weights<'_>, x: &Inputs, ys: f64, target_s: f64) -> bool {
        self.gradient_steps(weights, x, ys, target_s);
        self.leak_and_check(weights)
    }

    /// Nothing to forget: each step uses the new sample only.
    fn reset(&mut self) {}
}
