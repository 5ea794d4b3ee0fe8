//! Time series of the three roles ingest needs, as read from one log (MCAP or CSV), before
//! resampling. Positions and velocities in the world frame, yaw in rad.

use std::collections::BTreeMap;

pub use dnnctl_dataset::RoleSource;

/// A pose-like role: the measured pose or the reference.
#[derive(Debug, Clone, Default)]
pub struct PoseSeries {
    pub t_s: Vec<f64>,
    pub position_m: Vec<[f64; 3]>,
    /// Yaw of the body, rad; absent when the source has no orientation.
    pub yaw_rad: Option<Vec<f64>>,
    /// Orientation `[x, y, z, w]` of the body in the world, when the source carries a
    /// quaternion (`dnnctl identify` needs roll and pitch).
    pub orientation_xyzw: Option<Vec<[f64; 4]>>,
    /// Velocity in the world frame, when the source carries one.
    pub velocity_world_m_s: Option<Vec<[f64; 3]>>,
}

/// The commands, one per control step: `[x axis (pitch), y axis (roll), z axis (vertical
/// velocity or thrust, [`ZCommandKind`])]`.
#[derive(Debug, Clone, Default)]
pub struct CommandSeries {
    pub t_s: Vec<f64>,
    pub u: Vec<[f64; 3]>,
}

/// What a log's z command is, as its reader or mapping declares it. Only the plausibility
/// warnings ([`crate::plausible`]) read it: the nets learn the command as it is, either way.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ZCommandKind {
    /// The log does not say: a z command positive at every step is taken as a thrust (a
    /// flight's vertical-velocity command takes both signs; a rotor's thrust never does).
    #[default]
    Undeclared,
    /// A vertical velocity, m/s up.
    VerticalVelocity,
    /// A collective thrust (newtons, or normalised).
    Thrust,
}

/// The hover a normalised thrust was read in newtons by, `u / hover_throttle *
/// hover_thrust_n` ([`crate::ulog::throttle`]): the thrust is then what that hover assumes,
/// so a thrust balance on it can only return the mass of `hover_thrust_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssumedHover {
    /// The normalised thrust of a hover (given or estimated).
    pub hover_throttle: f64,
    /// The thrust that hover was taken to be, N.
    pub hover_thrust_n: f64,
}

/// One log's three roles.
#[derive(Debug, Clone, Default)]
pub struct LogSeries {
    pub name: String,
    pub pose: PoseSeries,
    pub reference: PoseSeries,
    pub command: CommandSeries,
    pub roles: [RoleSource; 3],
    /// "header" or "log_time" for MCAP, "column NAME (unit)" for CSV.
    pub time_source: String,
    pub warnings: Vec<String>,
    /// Messages (MCAP) or rows (CSV) the log holds that could not be read, by reason.
    pub lost: BTreeMap<String, u64>,
    /// Samples left out as gaps (not damage: a NaN setpoint outside position control, a
    /// message with a non-finite field), by reason.
    pub gaps: BTreeMap<String, u64>,
    /// Times at which a role's clock went back, or after which a message was left out for a
    /// non-finite field (the latest time kept before it): segments are split there. Empty
    /// when neither happened.
    pub breaks_s: Vec<f64>,
    /// Which frames were read, per role (the child frame kept from a transform topic, the
    /// frame an odometry twist was read in); empty when nothing was to choose.
    pub frames: Vec<String>,
    /// The flight mode of each command step, when the log records one (ULog's
    /// `vehicle_status.nav_state`); empty otherwise.
    pub step_modes: Vec<String>,
    /// What the z command is, when the log or its mapping says.
    pub z_command: ZCommandKind,
    /// Set by the reader that scaled a normalised thrust to N (a ULog's `thrust_body`, a
    /// CSV's `z_command = "throttle"`): the hover it was scaled by. `None` when the z
    /// command is in the units it was logged in.
    pub assumed_hover: Option<AssumedHover>,
    /// Why the log has no commands (a tracking log: pose and reference only, as a
    /// motion-capture export or a crazyflie-suite log records them); `None` when it has
    /// them. Such a log is flown as a reference (`evaluate --log`) and identified for what
    /// pose and reference give; `ingest` and shadow mode, which need commands, refuse it.
    pub no_commands: Option<String>,
}

impl LogSeries {
    /// Whether the log has commands (else it is a tracking log, [`LogSeries::no_commands`]).
    pub fn has_commands(&self) -> bool {
        self.no_commands.is_none()
    }
}
