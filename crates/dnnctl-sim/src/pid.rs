//! One PID per axis, as the paper flies it: x -> pitch, y -> roll, z -> vertical velocity,
//! `u = kp e + ki int(e) + kd edot` with `e = y* - y`, `edot = ydot* - ydot`, in the heading
//! frame; integral anti-windup (clamped integral, no integration while the output saturates
//! in the direction of the error) and output limits.
//!
//! Control direction: with yaw 0, a positive pitch accelerates towards +x but a positive roll
//! towards -y (the paper's eq. 2: `vdot = (c_phi s_psi s_theta - c_psi s_phi) T / m`), so the roll
//! axis's output carries a minus sign ([`CONTROL_SIGN`]).

use serde::{Deserialize, Serialize};

use crate::controller::{Controller, Observation};
use crate::params::VehicleParams;

/// Sign of the control direction per axis: the sign of d(acceleration)/d(command).
pub const CONTROL_SIGN: [f64; 3] = [1.0, -1.0, 1.0];

/// Gains and limits of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisGains {
    /// Proportional gain, command unit per m.
    pub kp: f64,
    /// Integral gain, command unit per (m s).
    pub ki: f64,
    /// Derivative gain, command unit per (m/s).
    pub kd: f64,
    /// Largest magnitude of the integral term `ki int(e)`, command unit.
    pub integral_limit: f64,
}

/// Gains of the three axes. Commands: x and y in rad, z in m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidGains {
    pub axes: [AxisGains; 3],
}

impl Default for PidGains {
    /// The calibrated default: a conservatively tuned PID with gain to spare, as a Bebop 2
    /// is flown over Wi-Fi; with the default vehicle its MAE on the paper's three test
    /// trajectories is close to the paper's PID row (see the README for how it was chosen).
    fn default() -> Self {
        let xy = AxisGains {
            kp: 0.12,
            ki: 0.02,
            kd: 0.38,
            integral_limit: 0.05,
        };
        PidGains {
            axes: [
                xy,
                xy,
                AxisGains {
                    kp: 1.0,
                    ki: 0.1,
                    kd: 0.2,
                    integral_limit: 0.3,
                },
            ],
        }
    }
}

/// Largest PID gain accepted (any unit): the default gains are below 1.2, and a gain a
/// thousand times that saturates the command at a millimetre of error.
pub const MAX_GAIN: f64 = 1000.0;

impl PidGains {
    /// Checks that every gain is finite and in `[0, MAX_GAIN]` and every integral limit
    /// finite and `>= 0`; the error names the axis (`pid_gains.x`, `.y`, `.z`).
    pub fn validate(&self) -> Result<(), crate::sim::ConfigError> {
        for (axis, g) in ["pid_gains.x", "pid_gains.y", "pid_gains.z"]
            .into_iter()
            .zip(&self.axes)
        {
            let gains = [g.kp, g.ki, g.kd];
            let ok = gains
                .iter()
                .all(|v| v.is_finite() && (0.0..=MAX_GAIN).contains(v))
                && g.integral_limit.is_finite()
                && g.integral_limit >= 0.0;
            if !ok {
                return Err(crate::sim::ConfigError {
                    setting: axis,
                    value: format!("{gains:?} (integral limit {})", g.integral_limit),
                    requirement: format!(
                        "be three gains kp,ki,kd each in [0, {MAX_GAIN}] with a finite \
                         integral limit >= 0"
                    ),
                });
            }
        }
        Ok(())
    }
}

/// The PID controller of the three axes.
#[derive(Debug, Clone)]
pub struct Pid {
    gains: PidGains,
    limits: [f64; 3],
    dt_s: f64,
    integral: [f64; 3],
    /// Adds the reference acceleration as feed-forward (tilt `atan(a / g)`) and the reference
    /// vertical velocity: a reference row, not the paper's PID.
    feedforward: Option<f64>,
}

impl Pid {
    /// A PID running every `dt_s` seconds with the vehicle's command limits.
    pub fn new(gains: PidGains, vehicle: &VehicleParams, dt_s: f64) -> Pid {
        Pid {
            gains,
            limits: [
                vehicle.max_tilt_rad,
                vehicle.max_tilt_rad,
                vehicle.max_vertical_speed_m_s,
            ],
            dt_s,
            integral: [0.0; 3],
            feedforward: None,
        }
    }

    /// The same PID with acceleration feed-forward from the reference.
    pub fn with_feedforward(mut self, gravity_m_s2: f64) -> Pid {
        self.feedforward = Some(gravity_m_s2);
        self
    }

    pub fn gains(&self) -> &PidGains {
        &self.gains
    }
}

impl Pid {
    /// One control step with `feedforward_cmd` added to each axis's output before the limits
    /// (command units: rad for x and y, m/s for z; already in the control direction). The
    /// caller decides what it is: [`Controller::command`] passes the current step's reference
    /// acceleration when [`Pid::with_feedforward`] is set, a caller that knows the reference
    /// ahead may pass a sample of it.
    pub fn command_with_feedforward(
        &mut self,
        obs: &Observation,
        feedforward_cmd: [f64; 3],
    ) -> [f64; 3] {
        let ff = feedforward_cmd;
        let mut out = [0.0; 3];
        for axis in 0..3 {
            let g = &self.gains.axes[axis];
            let e = obs.error_m[axis];
            let sign = CONTROL_SIGN[axis];
            let unsaturated = |integral: f64| {
                sign * (g.kp * e + g.ki * integral + g.kd * obs.error_rate_m_s[axis]) + ff[axis]
            };
            let candidate = self.integral[axis] + e * self.dt_s;
            let limit_integral = if g.ki > 0.0 {
                g.integral_limit / g.ki
            } else {
                0.0
            };
            let candidate = candidate.clamp(-limit_integral, limit_integral);
            // Conditional integration: keep the old integral when the output saturates and the
            // error would drive it further into saturation.
            let u_new = unsaturated(candidate);
            let pushing_further =
                u_new.abs() > self.limits[axis] && (u_new.signum() == (sign * e).signum());
            if !pushing_further {
                self.integral[axis] = candidate;
            }
            out[axis] =
                unsaturated(self.integral[axis]).clamp(-self.limits[axis], self.limits[axis]);
        }
        out
    }
}

/// The feed-forward command of a reference sample's acceleration and velocity in the heading
/// frame: tilt `acceleration_gain * atan(a / g) + velocity_gain * v` along x and y (with the
/// control sign), and `v_z` for the vertical-velocity axis.
pub fn feedforward_cmd(
    acceleration_heading_m_s2: [f64; 3],
    velocity_heading_m_s: [f64; 3],
    gravity_m_s2: f64,
    acceleration_gain: f64,
    velocity_gain: f64,
) -> [f64; 3] {
    let tilt = |axis: usize| {
        CONTROL_SIGN[axis]
            * (acceleration_gain * (acceleration_heading_m_s2[axis] / gravity_m_s2).atan()
                + velocity_gain * velocity_heading_m_s[axis])
    };
    [tilt(0), tilt(1), velocity_heading_m_s[2]]
}

impl Controller for Pid {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        let ff = match self.feedforward {
            Some(g) => {
                let a = dnnctl_frames::rotation::world_to_heading(
                    obs.reference.acceleration_m_s2,
                    obs.estimate.euler_rad[2],
                );
                // Only the vertical velocity: the current-step row has no velocity term.
                let mut v = [0.0; 3];
                v[2] = obs.reference.velocity_m_s[2];
                feedforward_cmd(a, v, g, 1.0, 0.0)
            }
            None => [0.0; 3],
        };
        self.command_with_feedforward(obs, ff)
    }
}
