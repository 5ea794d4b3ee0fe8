//! An adaptive bias per axis: an offset added to the command, integrated from the fuzzy
//! correction and kept within a bound by projection, not pulled back by a leak.
//!
//! Why: a persistent disturbance (a heavier vehicle, a steady wind, a payload) needs a
//! persistent correction. The net's own output bias integrates the correction too, but the
//! leak that keeps the net's weights bounded (a sigma-modification) pulls it back towards
//! DNN0's with a time constant of `1 / leak` steps (30 s at the default), so under a steady
//! disturbance the error never leaves. The bias here has no leak: `b <- b + rate * du`, then
//! `b` clipped to `[-bound, bound]` times the axis's command limit (the discrete projection
//! onto a bounded set, Lavretsky & Wise, *Robust and Adaptive Control*, 2013, ch. 11). At a
//! steady error `e` with no rate the correction is `du = alpha * limit * sign * e / (2 E)`
//! (the fuzzy mapping's `s1 / 2`), so the bias is integral action with gain
//! `rate * alpha * limit / (2 E)` per step, which the bound keeps from winding up; it
//! learns nothing while the command is at its limit and the correction pushes it further
//! (anti-windup, as the feed-forward).

use serde::{Deserialize, Serialize};

/// Settings of the adaptive bias ([`crate::LearnerConfig::bias`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BiasConfig {
    /// Fraction of the step's fuzzy correction `du` added to the bias per step (0: the bias
    /// stays 0), 0 to [`MAX_BIAS_RATE`].
    pub rate: f64,
    /// Largest magnitude of the bias, as a fraction of the axis's command limit, in (0, 1].
    pub bound: f64,
    /// The bias integrates the running mean of the correction over about this many control
    /// steps (`m <- m + (du - m) / n`, then `b <- b + rate m`), 1 to [`MAX_SMOOTHING_STEPS`]
    /// (1: the correction itself). Why: a correction that changes sign with the reference
    /// (along the legs of a square, around a circle) averages out and leaves the bias alone,
    /// a persistent one does not.
    #[serde(default = "one")]
    pub smoothing_steps: f64,
    /// Which axes have the bias.
    #[serde(default)]
    pub axes: BiasAxes,
}

/// The axes with an adaptive bias.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BiasAxes {
    /// x, y and z.
    #[default]
    All,
    /// z only (vertical velocity): where a heavier vehicle or a payload needs a persistent
    /// offset; on the tilt axes a bias also integrates the along-track lag of a square's
    /// legs and overshoots at its corners (`docs/experiments.md`).
    Vertical,
}

impl BiasAxes {
    /// Whether axis `index` (0 x, 1 y, 2 z) has the bias.
    pub fn has(self, index: usize) -> bool {
        self == BiasAxes::All || index == 2
    }
}

fn one() -> f64 {
    1.0
}

/// Longest running mean of the bias, in control steps (10,000: 100 s at 100 Hz).
pub const MAX_SMOOTHING_STEPS: f64 = 10_000.0;

/// The learner beyond the paper's bias (`--learner ff`): rate 0.05, bound 0.8 of the
/// limit, no smoothing, z only; chosen on DNN0 seeds 0-4 (`docs/experiments.md`, issue 22).
impl Default for BiasConfig {
    fn default() -> Self {
        BiasConfig {
            rate: 0.05,
            bound: 0.8,
            smoothing_steps: 1.0,
            axes: BiasAxes::Vertical,
        }
    }
}

/// Largest bias rate: 1 adds the whole correction every step (an integrator 100 times as
/// fast as the net's learning at the default rate); more only winds up faster.
pub const MAX_BIAS_RATE: f64 = 1.0;

/// One axis's adaptive bias and its value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveBias {
    config: BiasConfig,
    /// The bias, in command units (rad or m/s).
    value: f64,
    /// The running mean of the correction, command units.
    mean: f64,
    /// Where the bias starts and a reset takes it: 0, or a saved bias.
    initial: f64,
}

impl AdaptiveBias {
    /// A bias of 0: the command is the net's until the correction has spoken.
    pub fn new(config: BiasConfig) -> AdaptiveBias {
        AdaptiveBias {
            config,
            value: 0.0,
            mean: 0.0,
            initial: 0.0,
        }
    }

    /// Starts (and resets) at `value`, e.g. saved at the end of an earlier flight, clipped
    /// to the bound of an axis with `command_limit`; the running mean starts at 0.
    pub fn start_at(&mut self, value: f64, command_limit: f64) {
        let bound = self.config.bound * command_limit;
        self.initial = value.clamp(-bound, bound);
        self.value = self.initial;
        self.mean = 0.0;
    }

    /// The bias, in command units.
    pub fn command(&self) -> f64 {
        self.value
    }

    /// One step: the running mean `m <- m + (du - m) / smoothing_steps`, `b <- b + rate * m`,
    /// then clipped to `bound * limit`. A non-finite correction leaves the bias as it is.
    pub fn update(&mut self, du: f64, command_limit: f64) {
        let mean = self.mean + (du - self.mean) / self.config.smoothing_steps;
        let b = self.value + self.config.rate * mean;
        if b.is_finite() {
            self.mean = mean;
            let bound = self.config.bound * command_limit;
            self.value = b.clamp(-bound, bound);
        }
    }

    /// Back to the start (0 unless [`AdaptiveBias::start_at`]).
    pub fn reset(&mut self) {
        self.value = self.initial;
        self.mean = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_the_correction_within_its_bound() {
        let mut b = AdaptiveBias::new(BiasConfig {
            rate: 0.5,
            bound: 0.25,
            ..BiasConfig::default()
        });
        b.update(0.1, 2.0);
        assert_eq!(b.command(), 0.05);
        for _ in 0..1000 {
            b.update(1.0, 2.0);
        }
        assert_eq!(b.command(), 0.5, "0.25 of a limit of 2");
        b.update(f64::NAN, 2.0);
        assert_eq!(b.command(), 0.5);
        for _ in 0..1000 {
            b.update(-1.0, 2.0);
        }
        assert_eq!(b.command(), -0.5);
        b.reset();
        assert_eq!(b.command(), 0.0);
    }

    /// A correction that alternates in sign every 200 steps swings the smoothed bias by a
    /// fraction of what it swings the unsmoothed one; a constant one still builds it up.
    #[test]
    fn smoothing_ignores_an_alternating_correction_not_a_constant_one() {
        let swing = |smoothing_steps| {
            let mut b = AdaptiveBias::new(BiasConfig {
                rate: 0.05,
                bound: 1.0,
                smoothing_steps,
                ..BiasConfig::default()
            });
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..20_000 {
                b.update(if (k / 200) % 2 == 0 { 0.01 } else { -0.01 }, 1.0);
                if k >= 10_000 {
                    (lo, hi) = (lo.min(b.command()), hi.max(b.command()));
                }
            }
            hi - lo
        };
        let (raw, smoothed) = (swing(1.0), swing(1000.0));
        assert!((raw - 0.1).abs() < 1e-9, "{raw}");
        assert!(smoothed < 0.25 * raw, "{smoothed} vs {raw} unsmoothed");
        let mut constant = AdaptiveBias::new(BiasConfig {
            rate: 0.05,
            bound: 1.0,
            smoothing_steps: 1000.0,
            ..BiasConfig::default()
        });
        for _ in 0..20_000 {
            constant.update(0.01, 1.0);
        }
        assert_eq!(
            constant.command(),
            1.0,
            "a constant correction reaches the bound"
        );
    }
}
