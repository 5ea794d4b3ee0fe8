//! The paper's rigid-body model (its eq. 2, after Mahony et al. 2012): 12 states
//! `[x y z phi theta psi u v w p q r]`, inputs total thrust `T` and body torques, integrated
//! with the classical fourth-order Runge-Kutta method.
//!
//! `[u v w]` here are the world-frame velocities `[vx vy vz]` (the paper's notation), and
//! `[p q r]` the body rates. External forces (drag, wind) enter as a world-frame force.

use crate::math::{EulerTrig, Vec3};

/// The 12 states of the paper's eq. 2.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    pub position_m: Vec3,
    /// `[phi, theta, psi]`: roll, pitch, yaw (ZYX Euler angles).
    pub euler_rad: Vec3,
    /// World-frame linear velocity.
    pub velocity_m_s: Vec3,
    /// Body-frame angular velocity `[p, q, r]`.
    pub body_rates_rad_s: Vec3,
}

impl State {
    pub fn hovering_at(position_m: Vec3) -> State {
        State {
            position_m,
            ..State::default()
        }
    }

    pub fn is_finite(&self) -> bool {
        self.position_m
            .iter()
            .chain(&self.euler_rad)
            .chain(&self.velocity_m_s)
            .chain(&self.body_rates_rad_s)
            .all(|v| v.is_finite())
    }
}

/// What acts on the rigid body during one integration step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inputs {
    /// Total thrust along the body z axis, N.
    pub thrust_n: f64,
    /// Body torques `[tau_phi, tau_theta, tau_psi]`, N m.
    pub torque_n_m: Vec3,
    /// Any other world-frame force (drag, wind), N.
    pub external_force_n: Vec3,
}

/// Rigid-body constants the model needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    pub mass_kg: f64,
    pub inertia_kg_m2: Vec3,
    pub gravity_m_s2: f64,
}

/// Time derivative of the state, the paper's eq. 2 verbatim.
pub fn derivative(body: &RigidBody, s: &State, input: &Inputs) -> State {
    derivative_with(body, s, &EulerTrig::of(&s.euler_rad), input)
}

/// [`derivative`] with the sines and cosines of `s`'s angles already computed.
fn derivative_with(body: &RigidBody, s: &State, trig: &EulerTrig, input: &Inputs) -> State {
    let [p, q, r] = s.body_rates_rad_s;
    let [ix, iy, iz] = body.inertia_kg_m2;
    let (sf, cf) = (trig.sin_phi, trig.cos_phi);
    let (st, ct) = (trig.sin_theta, trig.cos_theta);
    let (sp, cp) = (trig.sin_psi, trig.cos_psi);
    let tt = st / ct;
    let m = body.mass_kg;
    let t = input.thrust_n;
    let f = input.external_force_n;
    State {
        position_m: s.velocity_m_s,
        euler_rad: [
            p + sf * tt * q + cf * tt * r,
            cf * q - sf * r,
            sf / ct * q + cf / ct * r,
        ],
        velocity_m_s: [
            (cf * cp * st + sf * sp) * t / m + f[0] / m,
            (cf * sp * st - cp * sf) * t / m + f[1] / m,
            -body.gravity_m_s2 + cf * ct * t / m + f[2] / m,
        ],
        body_rates_rad_s: [
            (iy - iz) / ix * q * r + input.torque_n_m[0] / ix,
            (iz - ix) / iy * p * r + input.torque_n_m[1] / iy,
            (ix - iy) / iz * p * q + input.torque_n_m[2] / iz,
        ],
    }
}

fn axpy(s: &State, k: f64, d: &State) -> State {
    let f = |a: Vec3, b: Vec3| [a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2]];
    State {
        position_m: f(s.position_m, d.position_m),
        euler_rad: f(s.euler_rad, d.euler_rad),
        velocity_m_s: f(s.velocity_m_s, d.velocity_m_s),
        body_rates_rad_s: f(s.body_rates_rad_s, d.body_rates_rad_s),
    }
}

/// One RK4 step of length `dt_s` with the inputs held constant over the step.
pub fn rk4_step(body: &RigidBody, s: &State, input: &Inputs, dt_s: f64) -> State {
    rk4_step_with(body, s, &EulerTrig::of(&s.euler_rad), input, dt_s)
}

/// [`rk4_step`] with the sines and cosines of `s`'s angles already computed (the inner loop
/// computed them of the same state).
pub fn rk4_step_with(
    body: &RigidBody,
    s: &State,
    trig: &EulerTrig,
    input: &Inputs,
    dt_s: f64,
) -> State {
    let k1 = derivative_with(body, s, trig, input);
    let k2 = derivative(body, &axpy(s, dt_s / 2.0, &k1), input);
    let k3 = derivative(body, &axpy(s, dt_s / 2.0, &k2), input);
    let k4 = derivative(body, &axpy(s, dt_s, &k3), input);
    let mut out = axpy(s, dt_s / 6.0, &k1);
    out = axpy(&out, dt_s / 3.0, &k2);
    out = axpy(&out, dt_s / 3.0, &k3);
    axpy(&out, dt_s / 6.0, &k4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{dot, mat_vec, rotation_from_euler};
    use crate::params::VehicleParams;

    fn body() -> RigidBody {
        let p = VehicleParams::default();
        RigidBody {
            mass_kg: p.mass_kg,
            inertia_kg_m2: p.inertia_kg_m2,
            gravity_m_s2: p.gravity_m_s2,
        }
    }

    #[test]
    fn hover_equilibrium_holds() {
        let b = body();
        let mut s = State::hovering_at([0.0, 0.0, 2.0]);
        let input = Inputs {
            thrust_n: b.mass_kg * b.gravity_m_s2,
            ..Inputs::default()
        };
        for _ in 0..10_000 {
            s = rk4_step(&b, &s, &input, 1e-3);
        }
        assert!((s.position_m[2] - 2.0).abs() < 1e-9, "{:?}", s);
        assert!(s.velocity_m_s.iter().all(|v| v.abs() < 1e-9));
        assert!(s.euler_rad.iter().all(|v| v.abs() < 1e-12));
    }

    #[test]
    fn free_fall_follows_z0_minus_half_g_t_squared() {
        let b = body();
        let z0 = 50.0;
        let mut s = State::hovering_at([0.0, 0.0, z0]);
        let input = Inputs::default();
        let dt = 1e-3;
        for k in 1..=3000 {
            s = rk4_step(&b, &s, &input, dt);
            let t = k as f64 * dt;
            let want = z0 - b.gravity_m_s2 * t * t / 2.0;
            assert!(
                (s.position_m[2] - want).abs() < 1e-9,
                "t = {t}: {} vs {want}",
                s.position_m[2]
            );
        }
        assert!((s.velocity_m_s[2] + b.gravity_m_s2 * 3.0).abs() < 1e-9);
    }

    /// Torque-free rotation with unequal inertias: world-frame angular momentum and kinetic
    /// energy are invariants of the exact solution.
    #[test]
    fn torque_free_rotation_conserves_momentum_and_energy() {
        let b = RigidBody {
            mass_kg: 0.5,
            inertia_kg_m2: [2.3e-3, 3.1e-3, 4.6e-3],
            gravity_m_s2: 0.0,
        };
        let mut s = State {
            body_rates_rad_s: [0.4, 0.9, 0.3],
            ..State::default()
        };
        let invariants = |s: &State| {
            let j = b.inertia_kg_m2;
            let w = s.body_rates_rad_s;
            let h_body = [j[0] * w[0], j[1] * w[1], j[2] * w[2]];
            let r = rotation_from_euler(s.euler_rad[0], s.euler_rad[1], s.euler_rad[2]);
            (mat_vec(&r, h_body), 0.5 * dot(w, h_body))
        };
        let (h0, e0) = invariants(&s);
        let h0_norm = dot(h0, h0).sqrt();
        let mut worst_h: f64 = 0.0;
        let mut worst_e: f64 = 0.0;
        for _ in 0..10_000 {
            s = rk4_step(&b, &s, &Inputs::default(), 1e-3);
            let (h, e) = invariants(&s);
            let dh = [h[0] - h0[0], h[1] - h0[1], h[2] - h0[2]];
            worst_h = worst_h.max(dot(dh, dh).sqrt() / h0_norm);
            worst_e = worst_e.max((e - e0).abs() / e0);
        }
        assert!(
            s.euler_rad[1].abs() < 1.2,
            "stay clear of gimbal lock: {:?}",
            s.euler_rad
        );
        assert!(worst_h < 1e-9, "angular momentum drift {worst_h:e}");
        assert!(worst_e < 1e-9, "kinetic energy drift {worst_e:e}");
    }

    /// A small constant pitch with thrust balancing gravity gives `xdd = g tan(theta)`.
    #[test]
    fn small_pitch_gives_the_model_acceleration() {
        let b = body();
        let theta = 0.05;
        let s = State {
            euler_rad: [0.0, theta, 0.0],
            ..State::hovering_at([0.0, 0.0, 2.0])
        };
        let thrust = b.mass_kg * b.gravity_m_s2 / theta.cos();
        let d = derivative(
            &b,
            &s,
            &Inputs {
                thrust_n: thrust,
                ..Inputs::default()
            },
        );
        assert!((d.velocity_m_s[0] - b.gravity_m_s2 * theta.tan()).abs() < 1e-12);
        assert!(d.velocity_m_s[1].abs() < 1e-15 && d.velocity_m_s[2].abs() < 1e-12);
        // And positive roll accelerates towards -y.
        let s = State {
            euler_rad: [theta, 0.0, 0.0],
            ..s
        };
        let d = derivative(
            &b,
            &s,
            &Inputs {
                thrust_n: thrust,
                ..Inputs::default()
            },
        );
        assert!((d.velocity_m_s[1] + b.gravity_m_s2 * theta.tan()).abs() < 1e-12);
    }
}
