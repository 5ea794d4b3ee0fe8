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
//!
//! The tilt axes (x, y) may have a rate of their own and a gate on the error's rate
//! ([`BiasConfig::tilt_rate`], [`BiasConfig::tilt_still_m_s`]). Why: in a steady wind the
//! vehicle needs a persistent tilt (13.8 degrees at 6 m/s with the default drag), which a
//! net mimicking a PD holds only by standing off downwind (1.6-2.9 m at 6 m/s); on the
//! nominal vehicle a tilt bias instead integrates the transients at a square's corners and
//! overshoots the next leg. A wind's offset is an error that does not change; a corner's is
//! one that does, so the tilt bias learns from each step's correction weighted by
//! `1 / (1 + (edot / still)^2)` (`docs/experiments.md`, issue 22 wind).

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
    /// The rate on the tilt axes (x, y), 0 to [`MAX_BIAS_RATE`]; `None`: [`BiasConfig::rate`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_rate: Option<f64>,
    /// On the tilt axes, each step's correction is weighted by `1 / (1 + (edot / s)^2)`
    /// before the bias integrates it, `edot` the error's rate (m/s) and `s` this, in (0,
    /// [`MAX_STILL_M_S`]]: an error that stays (a wind's offset) is learnt at the full
    /// rate, one that moves (a corner's transient) hardly. `None`: no weighting.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_still_m_s: Option<f64>,
}

/// The axes with an adaptive bias.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BiasAxes {
    /// x, y and z.
    #[default]
    All,
    /// z only (vertical velocity): where a heavier vehicle or a payload needs a persistent
    /// offset; on the tilt axes a bias at z's rate also integrates a square's corners and
    /// overshoots the next leg (`docs/experiments.md`). The default before the tilt rate.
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

/// Largest [`BiasConfig::tilt_still_m_s`], m/s: beyond it the weight is 1 for any error
/// rate a flight has.
pub const MAX_STILL_M_S: f64 = 100.0;

/// The tilt axes: x (pitch) and y (roll).
fn is_tilt(index: usize) -> bool {
    index < 2
}

impl BiasConfig {
    /// The settings of axis `index` (0 x, 1 y, 2 z), `None` when it has no bias: on the
    /// tilt axes `rate` is the tilt rate; on z the tilt settings are dropped, so the
    /// returned config's `rate` and `tilt_still_m_s` are the axis's own.
    pub fn for_axis(self, index: usize) -> Option<BiasConfig> {
        if !self.axes.has(index) {
            return None;
        }
        Some(if is_tilt(index) {
            BiasConfig {
                rate: self.tilt_rate.unwrap_or(self.rate),
                tilt_rate: None,
                ..self
            }
        } else {
            BiasConfig {
                tilt_rate: None,
                tilt_still_m_s: None,
                ..self
            }
        })
    }

    /// The weight of a step's correction at error rate `edot_m_s` (see
    /// [`BiasConfig::tilt_still_m_s`]); 1 without the gate.
    pub fn weight(&self, edot_m_s: f64) -> f64 {
        gate_weight(self.tilt_still_m_s, edot_m_s)
    }
}

/// The weight `1 / (1 + (x / s)^2)` a gate of scale `s` gives a step at `x` (an error or its
/// rate); 1 without a gate. The bias's tilt gate and the feed-forward's velocity gates.
pub(crate) fn gate_weight(scale: Option<f64>, x: f64) -> f64 {
    match scale {
        Some(s) => 1.0 / (1.0 + (x / s).powi(2)),
        None => 1.0,
    }
}

/// Whether `s` is a gate scale [`gate_weight`] takes: greater than 0 and at most
/// [`MAX_STILL_M_S`] (in m/s or m, as the gate's input).
pub(crate) fn gate_scale_in_range(s: f64) -> bool {
    s > 0.0 && s <= MAX_STILL_M_S
}

/// Longest running mean of the bias, in control steps (10,000: 100 s at 100 Hz).
pub const MAX_SMOOTHING_STEPS: f64 = 10_000.0;

/// The learner beyond the paper's bias (`--learner ff`): [`DEFAULT_Z_RATE`] on z and
/// [`DEFAULT_TILT_RATE`] on the tilt axes, bound [`DEFAULT_BOUND`] of the limit, no smoothing,
/// no gate; chosen on DNN0 seeds 0-9 (`docs/experiments.md`, issue 22).
impl Default for BiasConfig {
    fn default() -> Self {
        BiasConfig {
            rate: DEFAULT_Z_RATE,
            bound: DEFAULT_BOUND,
            smoothing_steps: 1.0,
            axes: BiasAxes::All,
            tilt_rate: Some(DEFAULT_TILT_RATE),
            tilt_still_m_s: None,
        }
    }
}

/// The default rate of the bias on z. Why: a payload picked up needs its thrust back within
/// seconds; at 0.05 the slow circle's loaded minute was 0.055 m against 0.035 nominal
/// (back within 1.25x after 4.5 s), at 0.5 0.038 (1 s), the nominal the same to the
/// millimetre: z has no corners to overshoot (`docs/experiments.md`, issue 22, the drag).
pub const DEFAULT_Z_RATE: f64 = 0.5;

/// The default rate of the bias on the tilt axes, a 25th of z's. Why: a steady wind needs a
/// persistent tilt, but a tilt bias also integrates a square's corners. While the
/// feed-forward sampled the acceleration, the corners' errors were large, and at z's rate the
/// bias overshot the next leg (nominal square 0.282 m against 0.220 without), so the rate was
/// 0.002, and the fast circle in 6 m/s of wind stayed at 2.3 m. Since the feed-forward reads
/// the acceleration over a window the corners leave little: at 0.02 the nominal square is
/// 0.080 m against 0.079, gusts are halved (0.17 against 0.31 m) and the fast circle at 6 m/s
/// is 0.88 m; at 0.05 the nominal fast circle of one DNN0 in 40 diverged (1.27 m), at 0.1
/// its mean over ten rose to 0.28 m (`docs/experiments.md`, issue 22, the tilt bias beside
/// the window).
pub const DEFAULT_TILT_RATE: f64 = 0.02;

/// The default bound of the bias, as a fraction of the axis's command limit: all of it. Why:
/// in 6 m/s of wind the fast circle needs a mean tilt of 0.24 rad while its own swing takes the
/// pitch to the 0.44 rad limit for part of each lap; the clipped swing lowers the mean, so the
/// bias must exceed the tilt the wind needs. At 0.8 (0.35 rad) one DNN0 in 20 was carried
/// downwind (6.5 m in the second minute; 0.66 m at 1.0); no other flight reaches 0.8.
pub const DEFAULT_BOUND: f64 = 1.0;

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

    /// One step at error rate `edot_m_s`: the correction weighted
    /// ([`BiasConfig::weight`]), the running mean `m <- m + (w du - m) / smoothing_steps`,
    /// `b <- b + rate * m`, then clipped to `bound * limit`. A non-finite correction or rate
    /// leaves the bias as it is.
    pub fn update(&mut self, du: f64, edot_m_s: f64, command_limit: f64) {
        let du = du * self.config.weight(edot_m_s);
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
        b.update(0.1, 0.0, 2.0);
        assert_eq!(b.command(), 0.05);
        for _ in 0..1000 {
            b.update(1.0, 0.0, 2.0);
        }
        assert_eq!(b.command(), 0.5, "0.25 of a limit of 2");
        b.update(f64::NAN, 0.0, 2.0);
        assert_eq!(b.command(), 0.5);
        for _ in 0..1000 {
            b.update(-1.0, 0.0, 2.0);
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
                b.update(if (k / 200) % 2 == 0 { 0.01 } else { -0.01 }, 0.0, 1.0);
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
            constant.update(0.01, 0.0, 1.0);
        }
        assert_eq!(
            constant.command(),
            1.0,
            "a constant correction reaches the bound"
        );
    }

    /// The tilt gate: a still error's correction is learnt whole, a moving one's less; z
    /// keeps its rate and has no gate, the tilt axes take the tilt rate.
    #[test]
    fn the_tilt_gate_weights_by_the_error_rate_and_only_on_x_and_y() {
        let c = BiasConfig {
            rate: 0.05,
            axes: BiasAxes::All,
            tilt_rate: Some(0.02),
            tilt_still_m_s: Some(0.1),
            ..BiasConfig::default()
        };
        let (x, z) = (c.for_axis(0).unwrap(), c.for_axis(2).unwrap());
        assert_eq!((x.rate, x.tilt_still_m_s), (0.02, Some(0.1)));
        assert_eq!((z.rate, z.tilt_still_m_s), (0.05, None));
        assert_eq!(x.weight(0.0), 1.0);
        assert!((x.weight(0.1) - 0.5).abs() < 1e-15);
        assert!(x.weight(1.0) < 0.01);
        assert_eq!(z.weight(1.0), 1.0);
        let vertical = BiasConfig {
            axes: BiasAxes::Vertical,
            ..c
        };
        assert!(vertical.for_axis(0).is_none() && vertical.for_axis(2).is_some());
        let (mut still, mut moving) = (AdaptiveBias::new(x), AdaptiveBias::new(x));
        for _ in 0..100 {
            still.update(0.01, 0.0, 1.0);
            moving.update(0.01, 0.5, 1.0);
        }
        assert!((still.command() - 100.0 * 0.02 * 0.01).abs() < 1e-12);
        assert!(
            moving.command() < 0.04 * still.command(),
            "{}",
            moving.command()
        );
        moving.update(0.01, f64::NAN, 1.0);
        assert!(moving.command().is_finite());
    }
}
