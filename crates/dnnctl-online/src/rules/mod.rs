//! The update rules of the online learner, one type per family behind one trait
//! ([`Rule`]), as argmin keeps its solvers: each moves one axis's weights towards the
//! target `u + du` of the step; [`crate::learner::AxisLearner`] does the rest of
//! Algorithm 2 (the command, the fuzzy correction, the guards and the rollback).
//!
//! - [`gradient`]: plain gradient steps on the new sample, the paper's Algorithm 2;
//! - [`quasi_newton`]: one BFGS step on a window of recent samples (Nocedal & Wright).
//!
//! [`AnyRule`] is the rule a [`crate::LearnerConfig`] chooses, dispatched without a box so
//! that a learner stays `Clone` and a step stays free of allocation.

pub mod gradient;
pub mod quasi_newton;

use dnnctl_nn::net::{Net, Workspace};

use crate::config::{LearnerConfig, UpdateRule};
use crate::learner::Inputs;
pub use gradient::GradientRule;
pub use quasi_newton::QuasiNewtonRule;

/// What a rule updates: the net (for its layout and scaling), its current weights, DNN0's
/// weights (for the leak and the bound) and the forward/backward buffers.
pub struct Weights<'a> {
    pub net: &'a Net,
    pub params: &'a mut [f64],
    pub params0: &'a [f64],
    pub ws: &'a mut Workspace,
    /// The largest magnitude of the step's true inputs in scaled units, at least 1: what the
    /// normalized rate divides by, squared. The input a rule is given may be clamped to the
    /// training range ([`crate::BeyondRange`]); this is measured before the clamp.
    pub input_reach: f64,
}

/// One family of update of the learner's weights.
pub trait Rule {
    /// Moves `weights.params` towards the scaled target `target_s` on the (clamped) input
    /// `x`, `ys` being the net's scaled output on `x` at the current weights, with the leak
    /// towards DNN0's. Returns whether every weight is still finite and within the bound;
    /// when not, the caller restores the weights and calls [`Rule::reset`].
    fn update(&mut self, weights: &mut Weights<'_>, x: &Inputs, ys: f64, target_s: f64) -> bool;

    /// Forgets whatever the rule learnt of the weights it was updating (they were replaced).
    fn reset(&mut self);
}

/// The rule a [`LearnerConfig`] chooses.
#[derive(Debug, Clone)]
pub enum AnyRule {
    Gradient(GradientRule),
    QuasiNewton(QuasiNewtonRule),
}

impl AnyRule {
    /// The rule of `config`, for a net of `n_params` weights.
    pub fn new(config: &LearnerConfig, n_params: usize) -> AnyRule {
        match config.rule {
            UpdateRule::Gradient { steps } => {
                AnyRule::Gradient(GradientRule::new(config, steps, n_params))
            }
            UpdateRule::QuasiNewton { window } => {
                AnyRule::QuasiNewton(QuasiNewtonRule::new(config, window, n_params))
            }
        }
    }
}

impl Rule for AnyRule {
    fn update(&mut self, weights: &mut Weights<'_>, x: &Inputs, ys: f64, target_s: f64) -> bool {
        match self {
            AnyRule::Gradient(rule) => rule.update(weights, x, ys, target_s),
            AnyRule::QuasiNewton(rule) => rule.update(weights, x, ys, target_s),
        }
    }

    fn reset(&mut self) {
        match self {
            AnyRule::Gradient(rule) => rule.reset(),
            AnyRule::QuasiNewton(rule) => rule.reset(),
        }
    }
}

/// Whether every weight is finite and within `bound` (max norm) of DNN0's.
fn within_bound(params: &[f64], params0: &[f64], bound: f64) -> bool {
    params.iter().zip(params0).fold(true, |ok, (w, w0)| {
        ok & w.is_finite() & ((w - w0).abs() <= bound)
    })
}
