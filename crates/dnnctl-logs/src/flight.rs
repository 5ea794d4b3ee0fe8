//! Plain data for one flight as `dnnctl fly` records it, shared by the MCAP and CSV writers
//! and readers. No simulator types here: the CLI converts simulator output into these.
//!
//! Frames: positions and the world-frame velocity are in the motion-capture world frame
//! (z up, ENU-like). Orientation is a unit quaternion `[x, y, z, w]` of the body in the world.

/// One motion-capture sample (topic `/pose`, `geometry_msgs/msg/PoseStamped`, 240 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSample {
    /// Measurement time, seconds since the start of the flight.
    pub t_s: f64,
    pub position_m: [f64; 3],
    pub orientation_xyzw: [f64; 4],
}

/// A pose with its velocity (topics `/odom`, `/reference`, `/ground_truth`,
/// `nav_msgs/msg/Odometry`). In the message the twist is expressed in the child frame
/// (`base_link`), as REP 105 says; here it is kept in the world frame and the writer rotates it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomSample {
    pub t_s: f64,
    pub position_m: [f64; 3],
    pub orientation_xyzw: [f64; 4],
    /// Linear velocity in the world frame.
    pub velocity_world_m_s: [f64; 3],
    /// Angular velocity in the body frame `[p, q, r]`.
    pub angular_velocity_body_rad_s: [f64; 3],
}

/// The high-level command sent at one control step (topic `/cmd_vel`,
/// `geometry_msgs/msg/Twist`, stamped by the record's log time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSample {
    pub t_s: f64,
    /// `linear.x`: pitch command, rad.
    pub pitch_rad: f64,
    /// `linear.y`: roll command, rad.
    pub roll_rad: f64,
    /// `linear.z`: vertical-velocity command, m/s.
    pub vertical_velocity_m_s: f64,
    /// `angular.z`: yaw-rate command, rad/s.
    pub yaw_rate_rad_s: f64,
}

/// Everything known at one control step: what the controller saw, what it was asked to
/// follow, what it commanded, and the true state. One CSV row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlStep {
    /// The estimate the controller used (`/odom`).
    pub estimate: OdomSample,
    /// The reference at this step (`/reference`).
    pub reference: OdomSample,
    /// The command computed at this step (`/cmd_vel`).
    pub command: CommandSample,
    /// The simulator's true state at this step (`/ground_truth`).
    pub truth: OdomSample,
}
