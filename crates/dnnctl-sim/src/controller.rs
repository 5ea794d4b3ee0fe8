//! The controller interface the simulator calls at every control step. The simulator knows
//! nothing of what is behind it: a PID, a frozen net, a net that learns online.

use crate::sensors::Estimate;
use crate::trajectory::ReferenceSample;

/// Axis order everywhere: x (commands pitch), y (commands roll), z (commands vertical speed).
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// What a controller sees at one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Time of the control step, s.
    pub t_s: f64,
    /// Tracking error `e = y* - y` in the heading frame (world error rotated by the measured
    /// yaw), `[x, y, z]`, m.
    pub error_m: [f64; 3],
    /// Error rate `edot = ydot* - ydot` in the heading frame, m/s.
    pub error_rate_m_s: [f64; 3],
    /// The reference in the world frame.
    pub reference: ReferenceSample,
    /// The ground station's estimate (motion capture and the velocity estimator).
    pub estimate: Estimate,
}

/// A high-level controller: errors in, `[pitch_rad, roll_rad, vertical_velocity_m_s]` out.
/// The simulator clamps the output to the vehicle's limits and holds the yaw itself.
pub trait Controller {
    fn command(&mut self, obs: &Observation) -> [f64; 3];
}
