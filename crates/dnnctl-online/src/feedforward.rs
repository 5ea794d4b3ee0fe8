//! The learner beyond the paper: feed-forward learnt by feedback-error learning (Kawato,
//! Furukawa & Suzuki, 1987), with the fuzzy correction as the teacher.
//!
//! The paper's rule can only raise the net's effective P and D gains: a net whose inputs are
//! errors cannot anticipate the reference, so on a circle some error always remains. Here each
//! axis adds a linear term `w . f` to the net's command, with features `f` from the reference
//! ahead of now, `f = [a*(t + preview) / g, v*(t + preview) / (1 m/s)]` (the reference's
//! acceleration and velocity along the axis, in the heading frame, supplied by the caller in
//! [`crate::learner::StepInput`]). The weights `w` start at zero, so at the start the command
//! is DNN0's exactly; every step they move by least mean squares towards the same correction
//! `du` the net is updated with: `w <- w + rate * (du / limit) * f`, then
//! `w <- w - leak * w`, each weight kept within `weight_bound`. Where the feedback has to
//! work against a predictable part of the reference, `du` correlates with the features and
//! `w` grows until that part is paid in advance: `w` converges to the plant's inverse
//! dynamics along the features, the feedback (the net) is left the rest.
//!
//! Why linear: it is linear in its parameters, so the update is a stochastic gradient step on
//! a convex loss; with a rate below `2 / |f|^2` it cannot diverge on its own, the bound caps
//! it whatever the teacher does, and it costs two multiply-adds per axis.

use serde::{Deserialize, Serialize};

/// Number of feed-forward features per axis: reference acceleration, reference velocity.
pub const FEATURES: usize = 2;

/// Acceleration that normalizes the acceleration feature, m/s^2: standard gravity (a tilt of
/// `a / g` rad gives an acceleration of about `a` in hover; CGPM 1901).
pub const GRAVITY_M_S2: f64 = 9.80665;

/// Settings of the feed-forward part of the learner (see the module docs). Read from JSON
/// (the C ABI's and the Python module's settings, key `feedforward`), a missing field takes
/// its default, the `--ff-*` option's; an unknown one is refused.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeedForwardConfig {
    /// LMS rate of the acceleration feature's weight, per step, in command-limit fractions of
    /// `du` times the feature (0: the feature is not learnt).
    pub acceleration_rate: f64,
    /// LMS rate of the velocity feature's weight, likewise.
    pub velocity_rate: f64,
    /// How far ahead of the control step the caller samples the reference for the features,
    /// s: about the command latency plus the attitude loop's lag.
    pub preview_s: f64,
    /// Leak of the feed-forward weights towards zero per step (0: none).
    pub leak: f64,
    /// Largest magnitude of a feed-forward weight, in command units per feature unit (rad per
    /// g for the tilt axes).
    pub weight_bound: f64,
}

impl Default for FeedForwardConfig {
    fn default() -> Self {
        FeedForwardConfig {
            acceleration_rate: 0.2,
            velocity_rate: 0.0,
            preview_s: 0.15,
            leak: 0.0,
            weight_bound: 2.0,
        }
    }
}

/// Largest LMS rate: features are O(1), so a rate of 10 already moves the term by more than
/// the correction in one step.
pub const MAX_FEEDFORWARD_RATE: f64 = 10.0;
/// Longest preview, s.
pub const MAX_PREVIEW_S: f64 = 2.0;

/// One axis's feed-forward term and its weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedForward {
    config: FeedForwardConfig,
    weights: [f64; FEATURES],
    /// Where the weights start and a reset takes them: zero, or saved weights.
    initial: [f64; FEATURES],
}

impl FeedForward {
    /// Weights at zero: the term is 0 until the teacher has spoken.
    pub fn new(config: FeedForwardConfig) -> FeedForward {
        FeedForward {
            config,
            weights: [0.0; FEATURES],
            initial: [0.0; FEATURES],
        }
    }

    /// Starts (and resets) from `weights`, e.g. saved at the end of an earlier flight, each
    /// clipped to the bound.
    pub fn start_at(&mut self, weights: [f64; FEATURES]) {
        let b = self.config.weight_bound;
        self.initial = weights.map(|w| w.clamp(-b, b));
        self.weights = self.initial;
    }

    /// The features of a step: `[a / g, v / (1 m/s)]`.
    pub fn features(acceleration_m_s2: f64, velocity_m_s: f64) -> [f64; FEATURES] {
        [acceleration_m_s2 / GRAVITY_M_S2, velocity_m_s]
    }

    /// The term `w . f`, in command units.
    pub fn command(&self, features: &[f64; FEATURES]) -> f64 {
        self.weights[0] * features[0] + self.weights[1] * features[1]
    }

    /// One LMS step towards the correction `du_fraction` (the fuzzy correction divided by the
    /// axis's command limit), then the leak and the bound. Non-finite features or correction
    /// leave the weights as they are.
    pub fn update(&mut self, features: &[f64; FEATURES], du_fraction: f64) {
        let c = &self.config;
        let rates = [c.acceleration_rate, c.velocity_rate];
        for i in 0..FEATURES {
            let w = self.weights[i] + rates[i] * du_fraction * features[i];
            if w.is_finite() {
                self.weights[i] = (w - c.leak * w).clamp(-c.weight_bound, c.weight_bound);
            }
        }
    }

    /// The current weights, `[acceleration, velocity]`.
    pub fn weights(&self) -> [f64; FEATURES] {
        self.weights
    }

    /// Back to the starting weights (zero unless [`FeedForward::start_at`]).
    pub fn reset(&mut self) {
        self.weights = self.initial;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plant that needs `u = k a` to follow and a teacher that says the residual: the weight
    /// converges to `k`, and the bound holds against a teacher that never stops.
    #[test]
    fn lms_converges_to_the_inverse_gain_and_the_bound_holds() {
        let mut ff = FeedForward::new(FeedForwardConfig {
            acceleration_rate: 0.5,
            ..FeedForwardConfig::default()
        });
        let k = 0.8;
        for step in 0..20_000 {
            let a = 4.0 * (step as f64 * 0.02).sin();
            let f = FeedForward::features(a, 0.0);
            let residual = k * f[0] - ff.command(&f);
            ff.update(&f, residual);
        }
        assert!((ff.weights()[0] - k).abs() < 1e-3, "{:?}", ff.weights());
        assert_eq!(ff.weights()[1], 0.0, "a zero rate learns nothing");
        let mut stubborn = FeedForward::new(FeedForwardConfig::default());
        for _ in 0..100_000 {
            stubborn.update(&[1.0, 1.0], 1.0);
        }
        assert_eq!(
            stubborn.weights()[0],
            FeedForwardConfig::default().weight_bound
        );
        stubborn.update(&[f64::NAN, 0.0], 1.0);
        assert!(stubborn.weights()[0].is_finite());
    }
}
