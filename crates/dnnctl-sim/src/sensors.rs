//! Sensing as flown in the paper: motion capture gives the pose at 240 Hz with Gaussian
//! noise; the velocity is estimated from it by finite differences and a moving average (the
//! authors' ground-station code: a 10-sample moving average).

use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::dynamics::State;
use crate::math::{scale, sub, Vec3};

/// Motion-capture and estimator settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensingConfig {
    /// Motion-capture rate, Hz (paper: 240 Hz).
    pub mocap_rate_hz: f64,
    /// Standard deviation of the position noise per axis, m. Assumption: 1 mm, typical of a
    /// room-scale motion-capture system.
    pub position_noise_std_m: f64,
    /// Standard deviation of the attitude noise per angle, rad. Assumption: 0.1 degree.
    pub attitude_noise_std_rad: f64,
    /// Samples in the moving average of finite differences (authors' code: 10).
    pub velocity_window: usize,
}

impl Default for SensingConfig {
    fn default() -> Self {
        SensingConfig {
            mocap_rate_hz: 240.0,
            position_noise_std_m: 1e-3,
            attitude_noise_std_rad: 0.1f64.to_radians(),
            velocity_window: 10,
        }
    }
}

/// One motion-capture measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    pub t_s: f64,
    pub position_m: Vec3,
    /// Measured `[phi, theta, psi]`.
    pub euler_rad: Vec3,
}

/// What the ground station knows at a control step: the latest pose and the estimated
/// velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// Time of the motion-capture sample this estimate is based on.
    pub t_s: f64,
    pub position_m: Vec3,
    pub euler_rad: Vec3,
    /// World-frame velocity estimate.
    pub velocity_m_s: Vec3,
}

/// The velocity estimator of the ground station: the finite differences of successive
/// positions, averaged over the last `window` of them. One type for the simulator's
/// [`Mocap`] and a vehicle's node (the C library exposes it), so both estimate the same
/// velocity from the same poses.
#[derive(Debug, Clone)]
pub struct VelocityEstimator {
    window: usize,
    previous: Option<(f64, Vec3)>,
    differences: VecDeque<Vec3>,
}

impl VelocityEstimator {
    /// An estimator averaging `window` differences (0 is taken as 1).
    pub fn new(window: usize) -> VelocityEstimator {
        VelocityEstimator {
            window: window.max(1),
            previous: None,
            differences: VecDeque::with_capacity(window.max(1) + 1),
        }
    }

    /// Adds the position measured at `t_s` and returns the velocity estimate, m/s (zero
    /// until a second position arrives). The caller passes increasing, finite times.
    pub fn push(&mut self, t_s: f64, position_m: Vec3) -> Vec3 {
        if let Some((prev_t_s, prev_m)) = self.previous {
            let diff = scale(sub(position_m, prev_m), 1.0 / (t_s - prev_t_s));
            self.differences.push_back(diff);
            if self.differences.len() > self.window {
                self.differences.pop_front();
            }
        }
        self.previous = Some((t_s, position_m));
        let n = self.differences.len().max(1) as f64;
        let sum = self
            .differences
            .iter()
            .fold([0.0; 3], |acc, d| crate::math::add(acc, *d));
        scale(sum, 1.0 / n)
    }

    /// Time of the last position pushed, s.
    pub fn last_time_s(&self) -> Option<f64> {
        self.previous.map(|(t_s, _)| t_s)
    }

    /// Forgets every position (after a dropout: the next one starts again from zero).
    pub fn clear(&mut self) {
        self.previous = None;
        self.differences.clear();
    }
}

/// The motion-capture system and the velocity estimator.
pub struct Mocap {
    config: SensingConfig,
    position_noise: Normal<f64>,
    attitude_noise: Normal<f64>,
    velocity: VelocityEstimator,
    estimate: Estimate,
}

impl Mocap {
    pub fn new(config: SensingConfig, initial: &State) -> Mocap {
        Mocap {
            config,
            // Standard deviations are validated in `SimConfig::validate`.
            position_noise: normal(config.position_noise_std_m),
            attitude_noise: normal(config.attitude_noise_std_rad),
            velocity: VelocityEstimator::new(config.velocity_window),
            estimate: Estimate {
                t_s: 0.0,
                position_m: initial.position_m,
                euler_rad: initial.euler_rad,
                velocity_m_s: [0.0; 3],
            },
        }
    }

    pub fn period_s(&self) -> f64 {
        1.0 / self.config.mocap_rate_hz
    }

    /// Measures the true state at time `t_s` and updates the estimate.
    pub fn measure(&mut self, t_s: f64, truth: &State, rng: &mut ChaCha8Rng) -> MocapSample {
        let noise = |d: &Normal<f64>, rng: &mut ChaCha8Rng| d.sample(rng);
        let position_m = [
            truth.position_m[0] + noise(&self.position_noise, rng),
            truth.position_m[1] + noise(&self.position_noise, rng),
            truth.position_m[2] + noise(&self.position_noise, rng),
        ];
        let euler_rad = [
            truth.euler_rad[0] + noise(&self.attitude_noise, rng),
            truth.euler_rad[1] + noise(&self.attitude_noise, rng),
            truth.euler_rad[2] + noise(&self.attitude_noise, rng),
        ];
        let sample = MocapSample {
            t_s,
            position_m,
            euler_rad,
        };
        let velocity_m_s = self.velocity.push(t_s, position_m);
        self.estimate = Estimate {
            t_s,
            position_m,
            euler_rad,
            velocity_m_s,
        };
        sample
    }

    pub fn estimate(&self) -> Estimate {
        self.estimate
    }
}

/// A zero-mean normal distribution; a negative or non-finite deviation (rejected earlier by
/// `SimConfig::validate`) is taken as no noise.
pub(crate) fn normal(std: f64) -> Normal<f64> {
    let std = if std.is_finite() && std > 0.0 {
        std
    } else {
        0.0
    };
    Normal::new(0.0, std).expect("a finite non-negative standard deviation is valid")
}
