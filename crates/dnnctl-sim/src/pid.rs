//! One PID per axis, as the paper flies it: x -> pitch, y -> roll, z -> vertical velocity,
//! `u = kp e + ki int(e) + kd edot` with `e = y* - y`, `edot = ydot* - ydot`, in the heading
//! frame; integral anti-windup (clamped integral, no integration while the output saturates
//! in the direction of the error) and output limits.
//!
//! On a thrust-commanded vehicle ([`ZCommand::Thrust`]) the z axis commands what that vehicle
//! takes: `thrust = hover thrust + u`, in `[0, max_thrust_n]`, with z gains in N per m
//! ([`PidGains::for_vehicle`] gives the default ones).
//!
//! Control direction: with yaw 0, a positive pitch accelerates towards +x but a positive roll
//! towards -y (the paper's eq. 2: `vdot = (c_phi s_psi s_theta - c_psi s_phi) T / m`), so the roll
//! axis's output carries a minus sign ([`CONTROL_SIGN`]).

use serde::{Deserialize, Serialize};

use crate::controller::{Controller, Observation};
use crate::params::{VehicleParams, ZCommand};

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

/// Gains of the three axes. Commands: x and y in rad, z in m/s (N on a thrust-commanded
/// vehicle).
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

impl PidGains {
    /// The default gains for `vehicle`: [`PidGains::default`] on a vertical-velocity vehicle;
    /// on a thrust-commanded one the same x and y, and z gains in N that give the closed loop
    /// the built-in vehicle's own vertical-velocity loop (gain `K` = 4 1/s) gives its PID:
    /// there `a = K (u - w)` and `-w` is about `edot`, so `thrust - hover = m K (kp e + ki int(e)
    /// + (kd + 1) edot)`, with the integral limit scaled by `m K` too.
    pub fn for_vehicle(vehicle: &VehicleParams) -> PidGains {
        let mut gains = PidGains::default();
        if vehicle.z_command == ZCommand::Thrust {
            let scale = vehicle.mass_kg * BUILTIN_VERTICAL_GAIN_1_S;
            let z = gains.axes[2];
            gains.axes[2] = AxisGains {
                kp: scale * z.kp,
                ki: scale * z.ki,
                kd: scale * (z.kd + 1.0),
                integral_limit: scale * z.integral_limit,
            };
        }
        gains
    }
}

/// The built-in vehicle's vertical-velocity loop gain, 1/s ([`PidGains::for_vehicle`]).
const BUILTIN_VERTICAL_GAIN_1_S: f64 = 4.0;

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
    /// The range each axis's output is clamped to, in the vehicle's command units.
    limits: [(f64, f64); 3],
    /// Added to the z output before the limits: the hover thrust on a thrust-commanded
    /// vehicle, else `None` (nothing added, so a vertical-velocity vehicle flies the same bits).
    z_offset: Option<f64>,
    dt_s: f64,
    integral: [f64; 3],
    /// Adds the reference acceleration as feed-forward (tilt `atan(a / g)`) and the reference
    /// vertical velocity: a reference row, not the paper's PID.
    feedforward: Option<f64>,
}

impl Pid {
    /// A PID running every `dt_s` seconds with the vehicle's command limits.
    pub fn new(gains: PidGains, vehicle: &VehicleParams, dt_s: f64) -> Pid {
        let tilt = (-vehicle.max_tilt_rad, vehicle.max_tilt_rad);
        Pid {
            gains,
            limits: [tilt, tilt, vehicle.z_command_range()],
            z_offset: (vehicle.z_command == ZCommand::Thrust).then(|| vehicle.hover_thrust_n()),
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
    /// An axis's output `u` shifted by the hover thrust where there is one (z on a
    /// thrust-commanded vehicle).
    fn shifted(&self, axis: usize, u: f64) -> f64 {
        match self.z_offset {
            Some(hover) if axis == 2 => hover + u,
            _ => u,
        }
    }

    /// One control step with `feedforward_cmd` added to each axis's output before the limits
    /// (command units: rad for x and y, m/s for z; already in the control direction; on a
    /// thrust-commanded vehicle the z feed-forward is left out, the vertical loop is the
    /// PID's own). The
    /// caller decides what it is: [`Controller::command`] passes the current step's reference
    /// acceleration when [`Pid::with_feedforward`] is set, a caller that knows the reference
    /// ahead may pass a sample of it.
    pub fn command_with_feedforward(
        &mut self,
        obs: &Observation,
        feedforward_cmd: [f64; 3],
    ) -> [f64; 3] {
        let mut ff = feedforward_cmd;
        if self.z_offset.is_some() {
            ff[2] = 0.0;
        }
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
            let (lo, hi) = self.limits[axis];
            let u_new = self.shifted(axis, unsaturated(candidate));
            let towards = (sign * e).signum();
            let pushing_further = (u_new > hi && towards == 1.0) || (u_new < lo && towards == -1.0);
            if !pushing_further {
                self.integral[axis] = candidate;
            }
            out[axis] = self
                .shifted(axis, unsaturated(self.integral[axis]))
                .clamp(lo, hi);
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
