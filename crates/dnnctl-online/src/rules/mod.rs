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

use crate::config::{Bounding, LearnerConfig, UpdateRule};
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
    /// What the leak is multiplied by this step: 1, or with [`Bounding::EModification`] the
    /// step's error over the fuzzy error scale, at most 1.
    pub leak_scale: f64,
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

/// The leak's pull on a weight whose distance from DNN0's is `d` (what is subtracted from
/// it): `leak d`, or with a dead zone `leak` times the part of `d` beyond its radius.
fn pull(bounding: Bounding, leak: f64, d: f64) -> f64 {
    match bounding {
        Bounding::DeadZone { radius } => leak * (d - d.clamp(-radius, radius)),
        _ => leak * d,
    }
}

/// After an update: with [`Bounding::Projection`] every weight clipped into `bound` of
/// DNN0's; then whether every weight is finite and within the bound (max norm), in one pass
/// without early exit.
fn project_and_check(bounding: Bounding, params: &mut [f64], params0: &[f64], bound: f64) -> bool {
    let project = bounding == Bounding::Projection;
    let mut ok = true;
    for (w, w0) in params.iter_mut().zip(params0) {
        if project {
            // NaN stays NaN (and is caught below); the bound is finite (validated).
            *w = w.clamp(w0 - bound, w0 + bound);
        }
        ok &= w.is_finite() & ((*w - w0).abs() <= bound);
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dead_zone_pulls_only_the_excess_and_projection_clips() {
        let zone = Bounding::DeadZone { radius: 0.5 };
        assert_eq!(pull(zone, 0.1, 0.3), 0.0);
        assert!((pull(zone, 0.1, -2.5) + 0.2).abs() < 1e-15);
        assert_eq!(pull(Bounding::Sigma, 0.1, 0.3), 0.1 * 0.3);
        let w0 = [1.0, -1.0, 0.0];
        let mut w = [3.0, -1.5, f64::NAN];
        assert!(!project_and_check(Bounding::Projection, &mut w, &w0, 1.0));
        assert_eq!(&w[..2], &[2.0, -1.5]);
        let mut w = [3.0, -1.5];
        assert!(project_and_check(
            Bounding::Projection,
            &mut w,
            &w0[..2],
            1.0
        ));
        let mut w = [3.0, -1.5];
        assert!(!project_and_check(Bounding::Sigma, &mut w, &w0[..2], 1.0));
        assert_eq!(w, [3.0, -1.5], "no projection: the caller rolls back");
    }
}
