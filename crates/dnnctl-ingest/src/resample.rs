//! From role series to per-step errors: resample the pose and the reference onto the command
//! times, take the errors in the heading frame, and cut the log into segments at dropouts. A
//! tracking log (no commands, [`LogSeries::no_commands`]) is resampled onto its reference's
//! times, its segments with the errors and no command (`u` empty): `identify` reports the
//! logged flight's tracking error from them.
//!
//! Definitions (the tests recompute them independently):
//! - Position and yaw at a command time: linear interpolation between the two samples around
//!   it (yaw along the shorter arc). A command time outside a series' span is dropped.
//! - Velocity: the series' own (odometry twist, CSV columns) interpolated the same way; else
//!   the least-squares slope of the positions within `derivative_half_window_periods`
//!   median periods either side of the command time.
//! - Errors: `e = R_z(-yaw) (p_ref - p)`, `edot = R_z(-yaw) (v_ref - v)` with the measured
//!   yaw, so x is the pitch axis, y the roll axis, z the vertical axis.
//! - A dropout: two consecutive samples of a series (or two commands) further apart than
//!   `gap_periods` median periods. A command step whose surrounding pose or reference samples
//!   span a dropout is dropped; segments are the runs of consecutive kept steps with no
//!   command dropout between them, nor a time where a role's clock went back or a message
//!   was left out ([`LogSeries::breaks_s`]). The first two steps of a segment have no
//!   `e_k-1, e_k-2` history and give no sample.

use std::collections::BTreeMap;

use crate::mapping::Options;
use crate::series::{LogSeries, PoseSeries};
use dnnctl_frames::clock::median_period;
use dnnctl_frames::rotation::wrap_rad;
pub use dnnctl_frames::steps::ControlSegment;

/// A log resampled onto its control steps.
#[derive(Debug, Clone, Default)]
pub struct Resampled {
    pub segments: Vec<ControlSegment>,
    /// Command steps dropped, by reason.
    pub dropped: BTreeMap<String, u64>,
    pub steps: u64,
}

struct Cursor<'a> {
    s: &'a PoseSeries,
    j: usize,
    period: f64,
    gap: f64,
    half_window: f64,
}

enum At {
    Ok([f64; 3], f64, [f64; 3]),
    Drop(&'static str),
}

fn lerp3(a: &[f64; 3], b: &[f64; 3], w: f64) -> [f64; 3] {
    [
        a[0] + w * (b[0] - a[0]),
        a[1] + w * (b[1] - a[1]),
        a[2] + w * (b[2] - a[2]),
    ]
}

impl Cursor<'_> {
    /// Value at `t` (non-decreasing across calls).
    fn at(&mut self, t: f64, what: &'static [&'static str; 4]) -> At {
        let ts = &self.s.t_s;
        let n = ts.len();
        if n == 0 || t < ts[0] || t > ts[n - 1] {
            return At::Drop(what[0]);
        }
        while self.j + 1 < n && ts[self.j + 1] <= t {
            self.j += 1;
        }
        let j = self.j;
        let (a, b, w) = if ts[j] == t || j + 1 == n {
            (j, j, 0.0)
        } else {
            let dt = ts[j + 1] - ts[j];
            if dt > self.gap * self.period {
                return At::Drop(what[1]);
            }
            (j, j + 1, (t - ts[j]) / dt)
        };
        let p = lerp3(&self.s.position_m[a], &self.s.position_m[b], w);
        let yaw = match &self.s.yaw_rad {
            Some(y) => y[a] + w * wrap_rad(y[b] - y[a]),
            None => 0.0,
        };
        let v = match &self.s.velocity_world_m_s {
            Some(v) => lerp3(&v[a], &v[b], w),
            None => match self.slope(t) {
                Some(v) => v,
                None => return At::Drop(what[2]),
            },
        };
        At::Ok(p, yaw, v)
    }

    /// Least-squares slope of the positions with |t_i - t| <= half window.
    fn slope(&self, t: f64) -> Option<[f64; 3]> {
        let h = self.half_window * self.period;
        let ts = &self.s.t_s;
        let mut lo = self.j;
        while lo > 0 && ts[lo - 1] >= t - h {
            lo -= 1;
        }
        while lo < ts.len() && ts[lo] < t - h {
            lo += 1;
        }
        let mut hi = self.j.max(lo);
        while hi + 1 < ts.len() && ts[hi + 1] <= t + h {
            hi += 1;
        }
        if hi >= ts.len() || hi <= lo {
            return None;
        }
        let n = (hi - lo + 1) as f64;
        let tm = ts[lo..=hi].iter().sum::<f64>() / n;
        let stt: f64 = ts[lo..=hi].iter().map(|x| (x - tm) * (x - tm)).sum();
        if stt <= 0.0 {
            return None;
        }
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let pm = self.s.position_m[lo..=hi].iter().map(|p| p[k]).sum::<f64>() / n;
            let stp: f64 = (lo..=hi)
                .map(|i| (ts[i] - tm) * (self.s.position_m[i][k] - pm))
                .sum();
            *o = stp / stt;
        }
        Some(out)
    }
}

/// Resamples one log. Errors only when a series has fewer than two distinct times.
pub fn resample(log: &LogSeries, opts: &Options) -> Result<Resampled, String> {
    let period = |s: &[f64], what: &str| {
        median_period(s).ok_or_else(|| {
            format!(
                "the {what} has {} samples but no two at different times; a rate cannot be found",
                s.len()
            )
        })
    };
    let pp = period(&log.pose.t_s, "pose")?;
    let rp = period(&log.reference.t_s, "reference")?;
    // The control steps: the commands', or in a tracking log (no commands) the reference's,
    // whose segments then hold the errors and no command (`u` empty).
    let (steps_t_s, what) = if log.has_commands() {
        (&log.command.t_s, "command")
    } else {
        (&log.reference.t_s, "reference")
    };
    let cp = period(steps_t_s, what)?;
    let mk = |s, p| Cursor {
        s,
        j: 0,
        period: p,
        gap: opts.gap_periods,
        half_window: opts.derivative_half_window_periods,
    };
    let mut pose = mk(&log.pose, pp);
    let mut reference = mk(&log.reference, rp);
    const P: [&str; 4] = [
        "outside the pose's time span",
        "pose dropout",
        "too few pose samples for the velocity",
        "",
    ];
    const R: [&str; 4] = [
        "outside the reference's time span",
        "reference dropout",
        "too few reference samples for its velocity",
        "",
    ];
    let mut out = Resampled::default();
    let mut cur = ControlSegment::default();
    let mut last_t: Option<f64> = None;
    let close = |cur: &mut ControlSegment, out: &mut Resampled| {
        if !cur.t_s.is_empty() {
            let n = cur.t_s.len() as u64;
            *out.dropped
                .entry("first two steps of a segment (no e_k-1, e_k-2 history)".into())
                .or_insert(0) += n.min(2);
            if n > 2 {
                out.segments.push(std::mem::take(cur));
            } else {
                *cur = ControlSegment::default();
            }
        }
    };
    let mut breaks = log.breaks_s.clone();
    breaks.sort_by(f64::total_cmp);
    let mut next_break = 0;
    for (k, &t) in steps_t_s.iter().enumerate() {
        out.steps += 1;
        if let Some(lt) = last_t {
            if t - lt > opts.gap_periods * cp {
                close(&mut cur, &mut out);
            }
        }
        // A clock that went back between the previous step and this one.
        let mut crossed = false;
        while next_break < breaks.len() && breaks[next_break] < t {
            crossed |= last_t.is_some_and(|lt| lt <= breaks[next_break]);
            next_break += 1;
        }
        if crossed {
            close(&mut cur, &mut out);
        }
        last_t = Some(t);
        let a = pose.at(t, &P);
        let b = reference.at(t, &R);
        let (p, yaw, v, rp, rv) = match (a, b) {
            (At::Ok(p, yaw, v), At::Ok(rp, _, rv)) => (p, yaw, v, rp, rv),
            (At::Drop(why), _) | (_, At::Drop(why)) => {
                *out.dropped.entry(why.into()).or_insert(0) += 1;
                close(&mut cur, &mut out);
                continue;
            }
        };
        let (s, c) = yaw.sin_cos();
        let rot = |d: [f64; 3]| [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]];
        cur.t_s.push(t);
        cur.e_m
            .push(rot([rp[0] - p[0], rp[1] - p[1], rp[2] - p[2]]));
        cur.edot_m_s
            .push(rot([rv[0] - v[0], rv[1] - v[1], rv[2] - v[2]]));
        if let Some(u) = log.command.u.get(k) {
            cur.u.push(*u);
        }
    }
    close(&mut cur, &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::Mapping;

    /// A tracking log: 300 rows 10 ms apart, the pose 5 cm behind the reference in x.
    fn tracking_log() -> LogSeries {
        let map = Mapping::from_toml(
            std::path::Path::new("m.toml"),
            "[csv]\ntime = \"t\"\nposition = [\"x\", \"y\", \"z\"]\n\
             reference_position = [\"rx\", \"ry\", \"rz\"]\n",
        )
        .expect("a mapping without command columns is a tracking log's");
        let csv = map.csv.expect("the csv table");
        assert!(!csv.has_commands());
        let mut text = String::from("t,x,y,z,rx,ry,rz\n");
        for k in 0..300 {
            let x = 0.01 * k as f64;
            text.push_str(&format!("{},{},0,1,{},0,1\n", k as f64 * 0.01, x - 0.05, x));
        }
        let path = std::path::Path::new("track.csv");
        crate::read_csv_log("track", path, text.as_bytes(), &csv, true).unwrap()
    }

    #[test]
    fn a_tracking_log_has_no_commands_and_is_resampled_at_its_references_times() {
        let log = tracking_log();
        assert!(!log.has_commands());
        assert!(log
            .no_commands
            .as_deref()
            .unwrap()
            .contains("no command columns"));
        assert!(log.command.t_s.is_empty() && log.command.u.is_empty());
        assert_eq!(log.roles[2].source, "none (a tracking log)");
        let r = resample(&log, &Options::default()).unwrap();
        assert_eq!(r.steps, 300);
        let seg = &r.segments[0];
        assert!(seg.u.is_empty() && seg.len() > 290, "{}", seg.len());
        for e in &seg.e_m {
            assert!((e[0] - 0.05).abs() < 1e-9 && e[1].abs() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn a_mapping_with_one_or_two_command_columns_is_neither_commands_nor_none() {
        let text = "[csv]\ntime = \"t\"\nposition = [\"x\", \"y\", \"z\"]\n\
                    reference_position = [\"rx\", \"ry\", \"rz\"]\ncommand = [\"a\", \"b\"]\n";
        let e = Mapping::from_toml(std::path::Path::new("m.toml"), text).unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("m.toml") && e.contains("found 2") && e.contains("tracking log"),
            "{e}"
        );
    }
}
