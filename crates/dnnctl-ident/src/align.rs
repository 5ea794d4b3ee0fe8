//! The measured pose brought onto the command times (a tracking log's: its reference's): one
//! row per control step, cut into segments where the commands or the pose have a gap.
//!
//! Position and attitude at a command time: linear interpolation between the two pose
//! samples around it (yaw along the shorter arc). A step outside the pose's span, or whose
//! two pose samples are more than [`GAP_PERIODS`] pose periods apart, ends a segment; so
//! does a command period more than [`GAP_PERIODS`] times the median, and, in a log with
//! attitude, a step whose pose samples have no orientation (NaN: a ULog's pose sample with
//! no `vehicle_attitude` around it).
//!
//! The median period and the gap rule are [`dnnctl_frames::clock`]'s, the ones `ingest`
//! cuts its segments at; only the threshold, [`GAP_PERIODS`], is identify's own.

use dnnctl_frames::clock::{is_gap, median_period};
use dnnctl_frames::rotation::wrap_rad;

use crate::FlightLog;

/// A gap: consecutive samples further apart than this many median periods.
pub const GAP_PERIODS: f64 = 2.5;

/// A run of consecutive control steps with the pose interpolated onto them.
#[derive(Debug, Clone, Default)]
pub struct Segment {
    pub t_s: Vec<f64>,
    pub position_m: Vec<[f64; 3]>,
    /// `[roll, pitch, yaw]`, rad (empty when the log has no attitude).
    pub attitude_rad: Vec<[f64; 3]>,
    /// `[pitch, roll, vertical velocity]` commands (empty in a tracking log).
    pub command: Vec<[f64; 3]>,
    /// The reference position at each step, m (empty when the log has none).
    pub reference_m: Vec<[f64; 3]>,
}

/// The log's control steps with the pose at each, in segments (each at least `min_len`).
pub fn segments(log: &FlightLog, command_period_s: f64, min_len: usize) -> Vec<Segment> {
    let pose_period = median_period(&log.pose_t_s).unwrap_or(f64::INFINITY);
    let mut out = Vec::new();
    let mut cur = Segment::default();
    let mut j = 0usize;
    let mut last_t: Option<f64> = None;
    let mut r = 0usize;
    let has_reference = !log.reference_position_m.is_empty()
        && log.reference_position_m.len() == log.reference_t_s.len();
    let finish = |cur: &mut Segment, out: &mut Vec<Segment>| {
        let s = std::mem::take(cur);
        if s.t_s.len() >= min_len {
            out.push(s);
        }
    };
    // A tracking log's steps are its reference's times, with no command.
    let steps_t_s = if log.no_commands {
        &log.reference_t_s
    } else {
        &log.command_t_s
    };
    for (k, &t) in steps_t_s.iter().enumerate() {
        if last_t.is_some_and(|l| is_gap(t - l, command_period_s, GAP_PERIODS) || t <= l) {
            finish(&mut cur, &mut out);
        }
        last_t = Some(t);
        while j + 1 < log.pose_t_s.len() && log.pose_t_s[j + 1] < t {
            j += 1;
        }
        let ok = j + 1 < log.pose_t_s.len()
            && log.pose_t_s[j] <= t
            && pose_follows(log.pose_t_s[j + 1] - log.pose_t_s[j], pose_period)
            && log
                .attitude_rad
                .as_ref()
                .is_none_or(|a| a[j].iter().chain(&a[j + 1]).all(|v| v.is_finite()));
        if !ok {
            finish(&mut cur, &mut out);
            continue;
        }
        let (t0, t1) = (log.pose_t_s[j], log.pose_t_s[j + 1]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        let lerp = |a: [f64; 3], b: [f64; 3]| {
            [
                a[0] + w * (b[0] - a[0]),
                a[1] + w * (b[1] - a[1]),
                a[2] + w * (b[2] - a[2]),
            ]
        };
        cur.t_s.push(t);
        cur.position_m
            .push(lerp(log.position_m[j], log.position_m[j + 1]));
        if has_reference {
            cur.reference_m.push(reference_at(log, t, &mut r));
        }
        if let Some(att) = &log.attitude_rad {
            let (a, b) = (att[j], att[j + 1]);
            let mut at = lerp(a, b);
            at[2] = wrap_rad(a[2] + w * wrap_rad(b[2] - a[2]));
            cur.attitude_rad.push(at);
        }
        if let Some(c) = log.command.get(k) {
            cur.command.push(*c);
        }
    }
    finish(&mut cur, &mut out);
    out
}

/// The reference position at `t_s`: linear between its two samples around it, held beyond
/// its ends. `j` is the search's place, advanced with the (increasing) step times.
fn reference_at(log: &FlightLog, t_s: f64, j: &mut usize) -> [f64; 3] {
    let (t, p) = (&log.reference_t_s, &log.reference_position_m);
    if t_s < t[*j] {
        *j = 0;
    }
    while *j + 1 < t.len() && t[*j + 1] <= t_s {
        *j += 1;
    }
    if *j + 1 >= t.len() || t_s <= t[*j] || t[*j + 1] <= t[*j] {
        return p[*j];
    }
    let w = (t_s - t[*j]) / (t[*j + 1] - t[*j]);
    std::array::from_fn(|i| p[*j][i] + w * (p[*j + 1][i] - p[*j][i]))
}

/// Whether two pose samples `dt_s` apart are no gap (a NaN difference is one).
fn pose_follows(dt_s: f64, pose_period_s: f64) -> bool {
    !dt_s.is_nan() && !is_gap(dt_s, pose_period_s, GAP_PERIODS)
}
