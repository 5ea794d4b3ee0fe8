//! The learner beyond the paper: feed-forward learnt by feedback-error learning (Kawato,
//! Furukawa & Suzuki, 1987), with the fuzzy correction as the teacher.
//!
//! The paper's rule can only raise the net's effective P and D gains: a net whose inputs are
//! errors cannot anticipate the reference, so on a circle some error always remains. Here each
//! axis adds a linear term `w . f` to the net's command, with features `f` from the reference
//! ahead of now, `f = [a*(t + preview) / g, v*(t + preview) / (1 m/s)]` (the reference's
//! acceleration and velocity along the axis, in the heading frame, supplied by the caller in
//! [`crate::learner::StepInput`]). By default the acceleration is the reference's mean over a
//! window centred there ([`FeedForwardConfig::acceleration_window_s`]): a square's corner, a
//! jump of the velocity that a sample of the acceleration never sees, becomes a pulse the
//! weight can pay in advance. The weights `w` start at zero, so at the start the command
//! is DNN0's exactly; every step they move by least mean squares towards the same correction
//! `du` the net is updated with: `w <- w + rate * (du / limit) * f`, then
//! `w <- w - leak * w`, each weight kept within `weight_bound`. Where the feedback has to
//! work against a predictable part of the reference, `du` correlates with the features and
//! `w` grows until that part is paid in advance: `w` converges to the plant's inverse
//! dynamics along the features, the feedback (the net) is left the rest.
//!
//! The velocity feature pays a drag in advance (a tilt along the motion, `c v / (m g)`: 0.041
//! rad per m/s at the scenarios' 0.2 N s/m and 0.5 kg), which an adaptive bias cannot: along
//! a circle the drag turns with the velocity. On a circle the velocity is also the
//! acceleration's derivative over `-omega^2`, so a weight of the other sign is a longer
//! preview, which the fast circle wants. By default its weight learns at a hundredth of the
//! acceleration's rate and only from small errors ([`FeedForwardConfig::velocity_small_m`]):
//! a square's corners leave large ones, and learnt from them the weight tilts the vehicle
//! forward along every leg. Two options were measured and are off: holding the weight to
//! the drag's side ([`FeedForwardConfig::drag_bound`], projected onto `[0, drag_bound]` times
//! the axis's control sign) and weighting by the error's rate
//! ([`FeedForwardConfig::velocity_still_m_s`]) (`docs/experiments.md`, issue 22, the drag).
//!
//! Why linear: it is linear in its parameters, so the update is a stochastic gradient step on
//! a convex loss; with a rate below `2 / |f|^2` it cannot diverge on its own, the bound caps
//! it whatever the teacher does, and it costs two multiply-adds per axis.

use serde::{Deserialize, Serialize};

use crate::bias::gate_weight;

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
    /// With a value, the velocity weight is projected onto `[0, drag_bound]` times the axis's
    /// control sign: a drag paid in advance, in command units per m/s (rad s/m on the tilt
    /// axes), never the opposite sign (see the module docs). `None`: within `weight_bound`
    /// either way, as the acceleration weight.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drag_bound: Option<f64>,
    /// The velocity weight learns from each step's correction weighted by `1 / (1 + (edot /
    /// s)^2)`, `edot` the error's rate (m/s) and `s` this, in (0, 100]: a drag's lag stays,
    /// a square's corner is a jump of the error's rate. `None`: no weighting.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_still_m_s: Option<f64>,
    /// The velocity weight learns from each step's correction weighted by `1 / (1 + (e /
    /// s)^2)`, `e` the error (m) and `s` this, in (0, 100]: a drag's lag is small and
    /// steady, a square's corner leaves a large one. `None`: no weighting.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_small_m: Option<f64>,
    /// With a value `w`, in (0, 2] s, the acceleration feature is the reference's mean
    /// acceleration over `w` centred `preview_s` ahead: `(v(t + preview_s + w/2) - v(t +
    /// preview_s - w/2)) / w` ([`mean_acceleration`]). A smooth reference's acceleration is
    /// nearly unchanged by it; a velocity jump (a square's corner) is a pulse of width `w`.
    /// `None`: the acceleration sampled at `t + preview_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acceleration_window_s: Option<f64>,
}

/// The reference's mean acceleration over `window_s` from its velocities at the window's
/// ends, m/s^2 per axis: what the caller passes as the acceleration ahead when
/// [`FeedForwardConfig::acceleration_window_s`] is set (`early` sampled at `t + preview_s -
/// window_s / 2`, `late` at `t + preview_s + window_s / 2`).
pub fn mean_acceleration(early_m_s: [f64; 3], late_m_s: [f64; 3], window_s: f64) -> [f64; 3] {
    [0, 1, 2].map(|i| (late_m_s[i] - early_m_s[i]) / window_s)
}

impl Default for FeedForwardConfig {
    fn default() -> Self {
        FeedForwardConfig {
            acceleration_rate: 0.2,
            velocity_rate: DEFAULT_VELOCITY_RATE,
            preview_s: 0.15,
            leak: 0.0,
            weight_bound: 2.0,
            drag_bound: None,
            velocity_still_m_s: None,
            velocity_small_m: Some(DEFAULT_VELOCITY_SMALL_M),
            acceleration_window_s: Some(DEFAULT_ACCELERATION_WINDOW_S),
        }
    }
}

/// The default [`FeedForwardConfig::acceleration_window_s`], s. Why: with the acceleration
/// sampled, the square had nothing to learn (its acceleration is zero but at the corners) and
/// flew 0.226 m in its second minute (DNN0 seeds 0-4); over windows of 0.2 / 0.4 / 0.5 / 0.6
/// / 0.7 / 0.8 s it flew 0.205 / 0.120 / 0.066 / 0.072 / 0.090 / 0.104 m (first minute 0.231
/// / 0.175 / 0.142 / 0.119 / 0.110 / 0.111), the circles unchanged (0.016 / 0.040 m); 0.6 is
/// the best whole flight (`docs/experiments.md`, issue 22, the square's corners).
pub const DEFAULT_ACCELERATION_WINDOW_S: f64 = 0.6;

/// The default LMS rate of the velocity feature, a hundredth of the acceleration's. Why: the
/// feature is 10-20 times as large (1-2 m/s against `a / g` = 0.1-0.4 on the test set) and
/// its weight a twentieth (0.04 rad per m/s pays the scenarios' drag, 1 rad per g the
/// acceleration), so at the same rate it moved 100-400 times as fast, laps the fast circle at
/// 0.003 and more; at 0.002 with the gate below it paid the drag on the slow circle (0.112 m
/// to 0.026 in the second minute) and the lag of the fast one (0.173 to 0.040)
/// (`docs/experiments.md`, issue 22, the drag).
pub const DEFAULT_VELOCITY_RATE: f64 = 0.002;

/// The default [`FeedForwardConfig::velocity_small_m`], m. Why: without it the velocity
/// weight learnt a square's corners too (the lag after each turn), a forward tilt along every
/// leg that the nominal vehicle does not need (square 0.278-0.302 m against 0.222); learning
/// from the small errors alone it cost the square 0.001 m (0.005 over 300 s; 0.003 and 0.008
/// at 0.05 m, which learns the drag a little faster).
pub const DEFAULT_VELOCITY_SMALL_M: f64 = 0.04;

/// Largest LMS rate: features are O(1), so a rate of 10 already moves the term by more than
/// the correction in one step.
pub const MAX_FEEDFORWARD_RATE: f64 = 10.0;
/// Longest preview, s.
pub const MAX_PREVIEW_S: f64 = 2.0;

/// One axis's feed-forward term and its weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedForward {
    config: FeedForwardConfig,
    /// The sign of the axis's command that accelerates it along +feature (its control sign):
    /// the side of the drag for [`FeedForwardConfig::drag_bound`].
    sign: f64,
    weights: [f64; FEATURES],
    /// Where the weights start and a reset takes them: zero, or saved weights.
    initial: [f64; FEATURES],
}

impl FeedForward {
    /// Weights at zero: the term is 0 until the teacher has spoken. The axis's control sign
    /// is +1 (see [`FeedForward::for_axis`]).
    pub fn new(config: FeedForwardConfig) -> FeedForward {
        FeedForward::for_axis(config, 1.0)
    }

    /// Weights at zero on an axis whose command accelerates it along `control_sign` (the
    /// dataset's control sign; only its sign is used).
    pub fn for_axis(config: FeedForwardConfig, control_sign: f64) -> FeedForward {
        FeedForward {
            config,
            sign: if control_sign < 0.0 { -1.0 } else { 1.0 },
            weights: [0.0; FEATURES],
            initial: [0.0; FEATURES],
        }
    }

    /// Starts (and resets) from `weights`, e.g. saved at the end of an earlier flight, each
    /// clipped to its range.
    pub fn start_at(&mut self, weights: [f64; FEATURES]) {
        self.initial = [0, 1].map(|i| self.within_range(i, weights[i]));
        self.weights = self.initial;
    }

    /// Weight `i` projected onto its range: within `weight_bound`, and the velocity weight
    /// on the drag's side within `drag_bound` when set.
    fn within_range(&self, i: usize, w: f64) -> f64 {
        let b = self.config.weight_bound;
        let w = w.clamp(-b, b);
        match self.config.drag_bound {
            Some(d) if i == 1 => self.sign * (self.sign * w).clamp(0.0, d.min(b)),
            _ => w,
        }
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
        self.update_at(features, du_fraction, 0.0, 0.0);
    }

    /// [`FeedForward::update`] at error `e_m` and error rate `edot_m_s`, which weight the
    /// velocity weight's step when [`FeedForwardConfig::velocity_small_m`] and
    /// [`FeedForwardConfig::velocity_still_m_s`] are set.
    pub fn update_at(
        &mut self,
        features: &[f64; FEATURES],
        du_fraction: f64,
        e_m: f64,
        edot_m_s: f64,
    ) {
        let c = &self.config;
        let weight =
            gate_weight(c.velocity_still_m_s, edot_m_s) * gate_weight(c.velocity_small_m, e_m);
        let rates = [c.acceleration_rate, c.velocity_rate * weight];
        for i in 0..FEATURES {
            let w = self.weights[i] + rates[i] * du_fraction * features[i];
            if w.is_finite() {
                self.weights[i] = self.within_range(i, w - c.leak * w);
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
        assert_eq!(ff.weights()[1], 0.0, "no velocity, nothing learnt on it");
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

    /// With a drag bound the velocity weight learns a drag (the axis's sign) up to the bound
    /// and never the other sign; on an axis of sign -1 the same, mirrored.
    #[test]
    fn the_drag_bound_keeps_the_velocity_weight_on_the_drag_side() {
        let config = FeedForwardConfig {
            velocity_rate: 0.5,
            drag_bound: Some(0.05),
            ..FeedForwardConfig::default()
        };
        for sign in [1.0, -1.0] {
            let mut ff = FeedForward::for_axis(config, sign);
            // A plant with drag 0.03 per m/s: the residual says `0.03 v` in the axis's sign.
            for step in 0..20_000 {
                let v = (step as f64 * 0.02).sin();
                let f = FeedForward::features(0.0, v);
                ff.update(&f, sign * 0.03 * v - ff.command(&f));
            }
            assert!(
                (ff.weights()[1] - sign * 0.03).abs() < 1e-3,
                "{:?}",
                ff.weights()
            );
            for _ in 0..10_000 {
                ff.update(&[0.0, 1.0], sign);
            }
            assert_eq!(ff.weights()[1], sign * 0.05, "held at the drag bound");
            for _ in 0..10_000 {
                ff.update(&[0.0, 1.0], -sign);
            }
            assert_eq!(ff.weights()[1], 0.0, "never the other side");
            ff.start_at([0.1, -sign * 0.2]);
            assert_eq!(ff.weights(), [0.1, 0.0], "a saved weight is projected too");
        }
        let mut free = FeedForward::for_axis(
            FeedForwardConfig {
                drag_bound: None,
                ..config
            },
            1.0,
        );
        for _ in 0..10_000 {
            free.update(&[0.0, 1.0], -1.0);
        }
        assert_eq!(
            free.weights()[1],
            -2.0,
            "without it: the weight bound either way"
        );
    }

    /// The still gate weights the velocity weight's step by the error's rate; the
    /// acceleration weight learns at its rate whatever the error's rate.
    #[test]
    fn the_still_gate_slows_the_velocity_weight_on_a_moving_error() {
        let config = FeedForwardConfig {
            velocity_rate: 0.5,
            velocity_still_m_s: Some(0.1),
            ..FeedForwardConfig::default()
        };
        let (mut still, mut moving) = (FeedForward::new(config), FeedForward::new(config));
        still.update_at(&[1.0, 1.0], 0.01, 0.0, 0.0);
        moving.update_at(&[1.0, 1.0], 0.01, 0.0, 1.0);
        assert_eq!(still.weights(), [0.2 * 0.01, 0.5 * 0.01]);
        assert_eq!(moving.weights()[0], still.weights()[0]);
        assert!((moving.weights()[1] - 0.5 * 0.01 / 101.0).abs() < 1e-15);
        moving.update_at(&[1.0, 1.0], 0.01, 0.0, f64::NAN);
        assert!(moving.weights()[1].is_finite());
        let small = FeedForwardConfig {
            velocity_still_m_s: None,
            velocity_small_m: Some(0.1),
            ..config
        };
        let mut large = FeedForward::new(small);
        large.update_at(&[1.0, 1.0], 0.01, -1.0, 0.0);
        assert!((large.weights()[1] - 0.5 * 0.01 / 101.0).abs() < 1e-15);
    }
}
