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

/// The motion-capture system and the velocity estimator.
pub struct Mocap {
    config: SensingConfig,
    position_noise: Normal<f64>,
    attitude_noise: Normal<f64>,
    previous: Option<MocapSample>,
    differences: VecDeque<Vec3>,
    estimate: Estimate,
}

impl Mocap {
    pub fn new(config: SensingConfig, initial: &State) -> Mocap {
        Mocap {
            config,
            // Standard deviations are validated in `SimConfig::validate`.
            position_noise: normal(config.position_noise_std_m),
            attitude_noise: normal(config.attitude_noise_std_rad),
            previous: None,
            differences: VecDeque::with_capacity(config.velocity_window + 1),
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
        if let Some(prev) = self.previous {
            let diff = scale(
                sub(sample.position_m, prev.position_m),
                1.0 / (t_s - prev.t_s),
            );
            self.differences.push_back(diff);
            if self.differences.len() > self.config.velocity_window.max(1) {
                self.differences.pop_front();
            }
        }
        self.previous = Some(sample);
        let n = self.differences.len().max(1) as f64;
        let sum = self
            .differences
            .iter()
            .fold([0.0; 3], |acc, d| crate::math::add(acc, *d));
        self.estimate = Estimate {
            t_s,
            position_m,
            euler_rad,
            velocity_m_s: scale(sum, 1.0 / n),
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
