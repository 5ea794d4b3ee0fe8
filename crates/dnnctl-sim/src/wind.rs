//! Disturbances: linear drag on the air-relative velocity, a constant wind with gusts (an
//! Ornstein-Uhlenbeck process per axis), a true mass different from the nominal one, and a
//! payload picked up at a given time and, optionally, dropped again later (the controller is
//! not told of either). All off by default.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::math::{scale, sub, Vec3};

/// Which disturbances act, and how strongly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Disturbances {
    /// Linear drag coefficient on the air-relative velocity, N s/m (0: off). The prototype
    /// used 0.2 N s/m for a Bebop-class vehicle (assumption).
    pub drag_n_s_per_m: f64,
    /// Mean wind, m/s, world frame.
    pub wind_mean_m_s: Vec3,
    /// Standard deviation of the gusts per axis, m/s (0: no gusts).
    pub gust_std_m_s: f64,
    /// Correlation time of the gusts, s.
    pub gust_time_constant_s: f64,
    /// True mass over the nominal mass the inner loop assumes (1: no mismatch).
    pub mass_factor: f64,
    /// A payload added during the flight: `(time_s, added_mass_kg)`.
    pub payload: Option<(f64, f64)>,
    /// When the payload is dropped again, s (after its pick-up; `None`: it stays on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload_drop_s: Option<f64>,
}

impl Default for Disturbances {
    fn default() -> Self {
        Disturbances {
            drag_n_s_per_m: 0.0,
            wind_mean_m_s: [0.0; 3],
            gust_std_m_s: 0.0,
            gust_time_constant_s: 5.0,
            mass_factor: 1.0,
            payload: None,
            payload_drop_s: None,
        }
    }
}

impl Disturbances {
    /// The payload's mass on board at time `t_s`, kg: from its pick-up time until it is
    /// dropped (or the end), 0 otherwise.
    pub fn payload_kg_at(&self, t_s: f64) -> f64 {
        match self.payload {
            Some((picked_up_s, kg))
                if t_s >= picked_up_s && self.payload_drop_s.is_none_or(|d| t_s < d) =>
            {
                kg
            }
            _ => 0.0,
        }
    }
}

/// The wind field's state (the gusts).
pub struct Wind {
    config: Disturbances,
    gust_m_s: Vec3,
    /// The step length, decay factor and innovation law of the last step.
    law: Option<(f64, f64, Normal<f64>)>,
}

impl Wind {
    pub fn new(config: Disturbances) -> Wind {
        Wind {
            config,
            gust_m_s: [0.0; 3],
            law: None,
        }
    }

    /// Advances the gusts by `dt_s` (exact discretization of the Ornstein-Uhlenbeck process).
    pub fn advance(&mut self, dt_s: f64, rng: &mut ChaCha8Rng) {
        if self.config.gust_std_m_s <= 0.0 {
            return;
        }
        let (a, n) = self.step_law(dt_s);
        for g in &mut self.gust_m_s {
            *g = a * *g + n.sample(rng);
        }
    }

    /// The decay factor and the innovation's law over a step of `dt_s`, computed again only
    /// when the step length changes (it does not in a flight).
    fn step_law(&mut self, dt_s: f64) -> (f64, Normal<f64>) {
        match self.law {
            Some((dt, a, n)) if dt.to_bits() == dt_s.to_bits() => (a, n),
            _ => {
                let a = (-dt_s / self.config.gust_time_constant_s).exp();
                let std = self.config.gust_std_m_s * (1.0 - a * a).sqrt();
                let n = crate::sensors::normal(std);
                self.law = Some((dt_s, a, n));
                (a, n)
            }
        }
    }

    pub fn velocity_m_s(&self) -> Vec3 {
        crate::math::add(self.config.wind_mean_m_s, self.gust_m_s)
    }

    /// Drag force on a vehicle moving at `velocity_m_s`, N.
    pub fn drag_force_n(&self, velocity_m_s: Vec3) -> Vec3 {
        scale(
            sub(velocity_m_s, self.velocity_m_s()),
            -self.config.drag_n_s_per_m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_payload_is_on_board_from_its_pick_up_until_its_drop() {
        let mut d = Disturbances {
            payload: Some((60.0, 0.15)),
            ..Disturbances::default()
        };
        assert_eq!(d.payload_kg_at(59.99), 0.0);
        assert_eq!(d.payload_kg_at(60.0), 0.15);
        assert_eq!(d.payload_kg_at(1e3), 0.15);
        d.payload_drop_s = Some(120.0);
        assert_eq!(d.payload_kg_at(119.99), 0.15);
        assert_eq!(d.payload_kg_at(120.0), 0.0);
        assert_eq!(Disturbances::default().payload_kg_at(100.0), 0.0);
    }
}
