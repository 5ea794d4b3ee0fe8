//! Vehicle parameters as data, each with its unit and its source (or marked as an assumption).
//!
//! The default is a Parrot Bebop 2-class quadrotor, the paper's platform.

use serde::{Deserialize, Serialize};

/// Standard gravity, m/s^2 (CGPM 1901, the conventional value used by ISO 80000-3).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// What the vehicle takes on its z command channel (the vehicle file's `z_command`): the
/// one enum of vehicles, logs and models ([`dnnctl_frames::zcommand`]), so their kinds compare.
pub use dnnctl_frames::zcommand::ZCommand;

/// Physical parameters of the vehicle and the limits of its inner loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleParams {
    /// Mass, kg. Parrot's Bebop 2 specification: 500 g with battery.
    pub mass_kg: f64,
    /// Principal moments of inertia `[Ix, Iy, Iz]`, kg m^2. Assumption: no published
    /// identification of the Bebop 2; a 0.5 kg quadrotor of 0.33 m span gives about
    /// 2.3e-3 about the rotor-plane axes and twice that about the vertical (the same values
    /// as the Python prototype of the closed loop that preceded dnnctl).
    pub inertia_kg_m2: [f64; 3],
    /// Gravity, m/s^2 ([`STANDARD_GRAVITY_M_S2`]).
    pub gravity_m_s2: f64,
    /// Maximum total thrust, N. Assumption: thrust-to-weight 2, typical of small quadrotors.
    pub max_thrust_n: f64,
    /// Maximum body torque magnitude per axis `[x, y, z]`, N m. Assumption: a quarter of the
    /// maximum thrust on a 0.08 m moment arm for roll and pitch, a tenth of that for yaw.
    pub max_torque_n_m: [f64; 3],
    /// Time constant of the rotors' first-order response to thrust and torque commands, s.
    /// Assumption, of the order measured on small quadrotors (20 ms).
    pub motor_time_constant_s: f64,
    /// Maximum commanded tilt (roll and pitch each), rad. 25 degrees: the fast circle
    /// (r = 1 m, 2 m/s) needs about 4 m/s^2, i.e. 22 degrees; the authors' own limit of
    /// 20 degrees makes it infeasible (`docs/simulator.md`).
    pub max_tilt_rad: f64,
    /// Maximum body rate the attitude loop will ask for, rad/s. Assumption (Bebop 2 firmware
    /// default for the maximum rotation speed is about 200 deg/s).
    pub max_rate_rad_s: f64,
    /// Maximum vertical-velocity command, m/s (the authors' setting, 1 m/s).
    pub max_vertical_speed_m_s: f64,
    /// Maximum yaw-rate command, rad/s. Assumption: 100 deg/s.
    pub max_yaw_rate_rad_s: f64,
    /// What the z command is. Left out of the serialized form when it is the default, so
    /// that a vertical-velocity vehicle's configuration (the PID-tuning cache's key) reads
    /// as it did before thrust-commanded vehicles existed.
    #[serde(default, skip_serializing_if = "ZCommand::is_vertical_velocity")]
    pub z_command: ZCommand,
}

impl VehicleParams {
    /// The thrust that holds the nominal mass in hover, N.
    pub fn hover_thrust_n(&self) -> f64 {
        self.mass_kg * self.gravity_m_s2
    }

    /// The range the z command is clamped to: `[-max, max]` m/s of vertical speed, or
    /// `[0, max_thrust_n]` N of thrust.
    pub fn z_command_range(&self) -> (f64, f64) {
        match self.z_command {
            ZCommand::VerticalVelocity => {
                (-self.max_vertical_speed_m_s, self.max_vertical_speed_m_s)
            }
            ZCommand::Thrust => (0.0, self.max_thrust_n),
        }
    }
}

impl Default for VehicleParams {
    fn default() -> Self {
        let mass_kg = 0.5;
        let g = STANDARD_GRAVITY_M_S2;
        let max_thrust_n = 2.0 * mass_kg * g;
        let arm_torque = 0.25 * max_thrust_n * 0.08;
        VehicleParams {
            mass_kg,
            inertia_kg_m2: [2.3e-3, 2.3e-3, 4.6e-3],
            gravity_m_s2: g,
            max_thrust_n,
            max_torque_n_m: [arm_torque, arm_torque, 0.1 * arm_torque],
            motor_time_constant_s: 0.02,
            max_tilt_rad: 25f64.to_radians(),
            max_rate_rad_s: 200f64.to_radians(),
            max_vertical_speed_m_s: 1.0,
            max_yaw_rate_rad_s: 100f64.to_radians(),
            z_command: ZCommand::VerticalVelocity,
        }
    }
}
