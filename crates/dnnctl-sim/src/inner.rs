//! The inner loop the paper leaves to the vehicle: a geometric attitude controller on SO(3)
//! (Lee, Leok & McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)", CDC 2010)
//! that tracks `[phi*, theta*, psi*]`, and on the z channel either a vertical-velocity loop
//! that tracks `w*` with thrust (the Bebop's) or the commanded thrust itself, clamped to
//! `[0, max_thrust_n]` (a thrust-commanded vehicle, [`ZCommand::Thrust`]); then the rotors'
//! first-order lag.
//!
//! The thrust loop knows only the *nominal* mass: a different true mass (a disturbance option)
//! shows up as a vertical error that the outer controller must remove.

use serde::{Deserialize, Serialize};

use crate::dynamics::State;
use crate::math::{
    cross, mat_t_mat, mat_t_vec, norm, scale, sub, transpose, vee, EulerTrig, Mat3, Memo, Vec3,
};
use crate::params::{VehicleParams, ZCommand};

/// Gains of the inner loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InnerLoopGains {
    /// Natural frequency of the attitude response, rad/s; `k_R = J wn^2`,
    /// `k_Omega = 2 zeta wn J`. Assumption: 10 rad/s (about 1.6 Hz), a consumer vehicle's
    /// sluggish attitude loop; chosen with the PID gains so that the PID's MAE matches the
    /// paper's PID row (the README says how). The prototype's 6 rad/s laps the fast circle.
    pub attitude_natural_frequency_rad_s: f64,
    /// Damping ratio of the attitude response.
    pub attitude_damping_ratio: f64,
    /// Vertical-velocity loop gain, 1/s: commanded vertical acceleration = gain (w* - w).
    pub vertical_velocity_gain_1_s: f64,
}

impl Default for InnerLoopGains {
    fn default() -> Self {
        InnerLoopGains {
            attitude_natural_frequency_rad_s: 10.0,
            attitude_damping_ratio: 0.8,
            vertical_velocity_gain_1_s: 4.0,
        }
    }
}

/// The high-level command the vehicle accepts (what `/cmd_vel` carries).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HighLevelCommand {
    pub pitch_rad: f64,
    pub roll_rad: f64,
    /// The z command in the vehicle's unit ([`VehicleParams::z_command`]): vertical velocity,
    /// m/s, or on a thrust-commanded vehicle the collective thrust, N.
    pub vertical_velocity_m_s: f64,
    pub yaw_rate_rad_s: f64,
}

impl HighLevelCommand {
    /// The command that holds a hover: level, no yaw rate, no vertical speed or the hover
    /// thrust. What the vehicle flies until the first command arrives.
    pub fn hover(p: &VehicleParams) -> HighLevelCommand {
        HighLevelCommand {
            vertical_velocity_m_s: match p.z_command {
                ZCommand::VerticalVelocity => 0.0,
                ZCommand::Thrust => p.hover_thrust_n(),
            },
            ..HighLevelCommand::default()
        }
    }

    /// The command limited to what the vehicle accepts.
    pub fn clamped(&self, p: &VehicleParams) -> HighLevelCommand {
        let c = |v: f64, lim: f64| {
            if v.is_finite() {
                v.clamp(-lim, lim)
            } else {
                0.0
            }
        };
        HighLevelCommand {
            pitch_rad: c(self.pitch_rad, p.max_tilt_rad),
            roll_rad: c(self.roll_rad, p.max_tilt_rad),
            vertical_velocity_m_s: clamp_z(self.vertical_velocity_m_s, p),
            yaw_rate_rad_s: c(self.yaw_rate_rad_s, p.max_yaw_rate_rad_s),
        }
    }
}

/// The z command limited to the vehicle's range; a non-finite command is the neutral one
/// (no vertical speed, or the hover thrust).
fn clamp_z(z: f64, p: &VehicleParams) -> f64 {
    let (lo, hi) = p.z_command_range();
    match (z.is_finite(), p.z_command) {
        (true, _) => z.clamp(lo, hi),
        (false, ZCommand::VerticalVelocity) => 0.0,
        (false, ZCommand::Thrust) => p.hover_thrust_n().clamp(lo, hi),
    }
}

/// Thrust and torques the rotors produce.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuation {
    pub thrust_n: f64,
    pub torque_n_m: Vec3,
}

/// The inner loop's state: desired yaw (integrated from the yaw-rate command) and the rotors'
/// lagged output.
#[derive(Debug, Clone)]
pub struct InnerLoop {
    params: VehicleParams,
    gains: InnerLoopGains,
    nominal_mass_kg: f64,
    desired_yaw_rad: f64,
    rotors: Actuation,
    /// The last commanded roll and pitch, with their sines and cosines (its yaw's are the
    /// step's own).
    tilt_trig: (f64, f64, EulerTrig),
    /// The rotors' lag factor `1 - exp(-dt / tau)` of the last step length.
    rotor_lag: Memo,
}

impl InnerLoop {
    pub fn new(params: VehicleParams, gains: InnerLoopGains, initial: &State) -> InnerLoop {
        let hover = params.mass_kg * params.gravity_m_s2;
        InnerLoop {
            params,
            gains,
            nominal_mass_kg: params.mass_kg,
            desired_yaw_rad: initial.euler_rad[2],
            rotors: Actuation {
                thrust_n: hover,
                torque_n_m: [0.0; 3],
            },
            tilt_trig: (f64::NAN, f64::NAN, EulerTrig::of(&[f64::NAN; 3])),
            rotor_lag: Memo::default(),
        }
    }

    /// Advances the inner loop by `dt_s`: computes the thrust and torques that track `cmd`
    /// from the vehicle's state (its onboard estimate is taken as exact) and passes them
    /// through the rotors' first-order lag.
    pub fn update(&mut self, cmd: &HighLevelCommand, s: &State, dt_s: f64) -> Actuation {
        self.update_with(cmd, s, &EulerTrig::of(&s.euler_rad), dt_s)
    }

    /// [`InnerLoop::update`] with the sines and cosines of `s`'s angles already computed
    /// (shared with the first stage of the RK4 step).
    pub fn update_with(
        &mut self,
        cmd: &HighLevelCommand,
        s: &State,
        trig: &EulerTrig,
        dt_s: f64,
    ) -> Actuation {
        self.desired_yaw_rad += cmd.yaw_rate_rad_s * dt_s;
        let r = trig.rotation();
        let rd = self.desired_rotation(cmd);
        let p = &self.params;
        let j = p.inertia_kg_m2;
        let wn = self.gains.attitude_natural_frequency_rad_s;
        let zeta = self.gains.attitude_damping_ratio;
        // e_R = 1/2 vee(Rd^T R - R^T Rd), e_Omega = Omega - R^T Rd Omega_d.
        let a = mat_t_mat(&rd, &r);
        let at = transpose(&a);
        let diff = [
            [a[0][0] - at[0][0], a[0][1] - at[0][1], a[0][2] - at[0][2]],
            [a[1][0] - at[1][0], a[1][1] - at[1][1], a[1][2] - at[1][2]],
            [a[2][0] - at[2][0], a[2][1] - at[2][1], a[2][2] - at[2][2]],
        ];
        let mut e_r = scale(vee(&diff), 0.5);
        // Rate limit: the attitude term asks for a body rate of about (wn / 2 zeta) e_R;
        // scale e_R down so that it never asks for more than the vehicle's maximum rate.
        let rate_asked = wn / (2.0 * zeta) * norm(e_r);
        if rate_asked > p.max_rate_rad_s {
            e_r = scale(e_r, p.max_rate_rad_s / rate_asked);
        }
        let omega_d = [0.0, 0.0, cmd.yaw_rate_rad_s];
        let rd_omega_d = crate::math::mat_vec(&rd, omega_d);
        let e_w = sub(s.body_rates_rad_s, mat_t_vec(&r, rd_omega_d));
        let jw = [
            j[0] * s.body_rates_rad_s[0],
            j[1] * s.body_rates_rad_s[1],
            j[2] * s.body_rates_rad_s[2],
        ];
        let gyro = cross(s.body_rates_rad_s, jw);
        let mut torque = [0.0; 3];
        for i in 0..3 {
            let k_r = j[i] * wn * wn;
            let k_w = j[i] * 2.0 * zeta * wn;
            torque[i] = (-k_r * e_r[i] - k_w * e_w[i] + gyro[i])
                .clamp(-p.max_torque_n_m[i], p.max_torque_n_m[i]);
        }
        let thrust = self.thrust_n(cmd, s, trig);

        let k = self
            .rotor_lag
            .get(dt_s, |dt_s| 1.0 - (-dt_s / p.motor_time_constant_s).exp());
        self.rotors.thrust_n += k * (thrust - self.rotors.thrust_n);
        for (out, want) in self.rotors.torque_n_m.iter_mut().zip(torque) {
            *out += k * (want - *out);
        }
        self.rotors
    }

    /// The desired attitude's rotation: the commanded roll and pitch change only at the
    /// control steps, so their sines and cosines are kept until they do; the desired yaw's
    /// are computed every step.
    fn desired_rotation(&mut self, cmd: &HighLevelCommand) -> Mat3 {
        let (roll, pitch, trig) = &mut self.tilt_trig;
        if roll.to_bits() != cmd.roll_rad.to_bits() || pitch.to_bits() != cmd.pitch_rad.to_bits() {
            (*roll, *pitch) = (cmd.roll_rad, cmd.pitch_rad);
            *trig = EulerTrig::of(&[cmd.roll_rad, cmd.pitch_rad, 0.0]);
        }
        let mut trig = *trig;
        (trig.sin_psi, trig.cos_psi) = self.desired_yaw_rad.sin_cos();
        trig.rotation()
    }

    /// The thrust asked of the rotors, N: the vertical-velocity loop's (with the nominal
    /// mass and the tilt compensated), or the command itself on a thrust-commanded vehicle.
    fn thrust_n(&self, cmd: &HighLevelCommand, s: &State, trig: &EulerTrig) -> f64 {
        let p = &self.params;
        let wanted = match p.z_command {
            ZCommand::VerticalVelocity => {
                let tilt_cos = (trig.cos_phi * trig.cos_theta).max(0.5);
                let accel_z = p.gravity_m_s2
                    + self.gains.vertical_velocity_gain_1_s
                        * (cmd.vertical_velocity_m_s - s.velocity_m_s[2]);
                self.nominal_mass_kg * accel_z / tilt_cos
            }
            ZCommand::Thrust => cmd.vertical_velocity_m_s,
        };
        wanted.clamp(0.0, p.max_thrust_n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{rk4_step, rk4_step_with, Inputs, RigidBody};
    use crate::math::rotation_from_euler;

    /// The inner loop and RK4 step with the sines and cosines carried (of the state once,
    /// of the commanded tilt until it changes, the rotor lag's exp kept) give the same bits
    /// as computing every one afresh, as the simulator did before issue 23.
    #[test]
    fn carried_trigonometry_gives_the_same_bits_as_computing_it_again() {
        let params = VehicleParams::default();
        let body = RigidBody {
            mass_kg: params.mass_kg,
            inertia_kg_m2: params.inertia_kg_m2,
            gravity_m_s2: params.gravity_m_s2,
        };
        let mut s = State::hovering_at([0.0, 0.0, 2.0]);
        let mut inner = InnerLoop::new(params, InnerLoopGains::default(), &s);
        let mut fresh = inner.clone();
        for n in 0..5000 {
            // The command changes every 10 steps, like the 100 Hz controller's.
            let k = (n / 10) as f64;
            let cmd = HighLevelCommand {
                pitch_rad: 0.2 * (0.05 * k).sin(),
                roll_rad: -0.15 * (0.03 * k).cos(),
                vertical_velocity_m_s: 0.3 * (0.02 * k).sin(),
                yaw_rate_rad_s: 0.1,
            };
            let trig = EulerTrig::of(&s.euler_rad);
            let act = inner.update_with(&cmd, &s, &trig, 1e-3);
            let want = fresh_update(&mut fresh, &cmd, &s, 1e-3);
            assert_eq!(format!("{act:?}"), format!("{want:?}"), "step {n}");
            let input = Inputs {
                thrust_n: act.thrust_n,
                torque_n_m: act.torque_n_m,
                external_force_n: [0.01, -0.02, 0.0],
            };
            let next = rk4_step_with(&body, &s, &trig, &input, 1e-3);
            assert!(next == rk4_step(&body, &s, &input, 1e-3), "step {n}");
            s = next;
        }
    }

    /// `InnerLoop::update` as it was: every sine, cosine and exp computed again.
    fn fresh_update(
        inner: &mut InnerLoop,
        cmd: &HighLevelCommand,
        s: &State,
        dt_s: f64,
    ) -> Actuation {
        inner.desired_yaw_rad += cmd.yaw_rate_rad_s * dt_s;
        let r = rotation_from_euler(s.euler_rad[0], s.euler_rad[1], s.euler_rad[2]);
        let rd = rotation_from_euler(cmd.roll_rad, cmd.pitch_rad, inner.desired_yaw_rad);
        let (p, g) = (inner.params, inner.gains);
        let (j, wn, zeta) = (
            p.inertia_kg_m2,
            g.attitude_natural_frequency_rad_s,
            g.attitude_damping_ratio,
        );
        let a = mat_t_mat(&rd, &r);
        let at = transpose(&a);
        let diff: Mat3 = std::array::from_fn(|i| std::array::from_fn(|k| a[i][k] - at[i][k]));
        let mut e_r = scale(vee(&diff), 0.5);
        let rate_asked = wn / (2.0 * zeta) * norm(e_r);
        if rate_asked > p.max_rate_rad_s {
            e_r = scale(e_r, p.max_rate_rad_s / rate_asked);
        }
        let rd_omega_d = crate::math::mat_vec(&rd, [0.0, 0.0, cmd.yaw_rate_rad_s]);
        let e_w = sub(s.body_rates_rad_s, mat_t_vec(&r, rd_omega_d));
        let w = s.body_rates_rad_s;
        let gyro = cross(w, [j[0] * w[0], j[1] * w[1], j[2] * w[2]]);
        let torque: Vec3 = std::array::from_fn(|i| {
            (-(j[i] * wn * wn) * e_r[i] - (j[i] * 2.0 * zeta * wn) * e_w[i] + gyro[i])
                .clamp(-p.max_torque_n_m[i], p.max_torque_n_m[i])
        });
        let tilt_cos = (s.euler_rad[0].cos() * s.euler_rad[1].cos()).max(0.5);
        let accel_z = p.gravity_m_s2
            + g.vertical_velocity_gain_1_s * (cmd.vertical_velocity_m_s - s.velocity_m_s[2]);
        let thrust = (inner.nominal_mass_kg * accel_z / tilt_cos).clamp(0.0, p.max_thrust_n);
        let k = 1.0 - (-dt_s / p.motor_time_constant_s).exp();
        inner.rotors.thrust_n += k * (thrust - inner.rotors.thrust_n);
        for (out, want) in inner.rotors.torque_n_m.iter_mut().zip(torque) {
            *out += k * (want - *out);
        }
        inner.rotors
    }
}
