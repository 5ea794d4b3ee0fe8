//! Time series of the three roles ingest needs, as read from one log (MCAP or CSV), before
//! resampling. Positions and velocities in the world frame, yaw in rad.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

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
/// velocity)]`.
#[derive(Debug, Clone, Default)]
pub struct CommandSeries {
    pub t_s: Vec<f64>,
    pub u: Vec<[f64; 3]>,
}

/// Where one role came from, for the manifest and the summary.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct RoleSource {
    /// Topic, or CSV column names joined by commas.
    pub source: String,
    /// Message type (schema name) or "csv".
    pub schema: String,
    /// Field paths or columns used, in order.
    pub fields: Vec<String>,
    /// How this role was chosen: "flag", "mapping", "default", "auto (...)".
    pub chosen_by: String,
    pub messages: u64,
    /// Median rate, Hz.
    pub rate_hz: f64,
    /// First and last time, s.
    pub span_s: [f64; 2],
    /// Whether velocities came with the data (else they are differentiated).
    pub has_velocity: bool,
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
}

/// Yaw (rad) of a unit quaternion `[x, y, z, w]` (ZYX convention).
pub fn yaw_of(q: &[f64; 4]) -> f64 {
    let [x, y, z, w] = *q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// Median of the positive differences of non-decreasing times; `None` if there are none.
pub fn median_period(t: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m)
}

pub(crate) fn rate_and_span(t: &[f64]) -> (f64, [f64; 2]) {
    let rate = median_period(t).map(|p| 1.0 / p).unwrap_or(0.0);
    let span = match (t.first(), t.last()) {
        (Some(a), Some(b)) => [*a, *b],
        _ => [0.0, 0.0],
    };
    (rate, span)
}
