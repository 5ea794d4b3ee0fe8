//! The one row rule, for every format (MCAP, bags and rosbag2 through [`crate::extract`], CSV
//! through [`crate::csv_log`], PX4 ULog through [`crate::ulog`]):
//!
//! - a row (a message, a CSV row, a ULog sample) whose values cannot be used (a non-finite
//!   field, a row a filter leaves out, a sample flagged invalid, a time that does not advance)
//!   is left out, counted by its reason, and **ends the segment** at the latest kept time
//!   ([`crate::series::LogSeries::breaks_s`]), so that no step's `e_k-1, e_k-2` history reaches
//!   across it;
//! - a kept row's time must advance past the latest kept one ([`order`] says how it
//!   fails otherwise; whether a repeat is an error or a dropout is the format's word);
//! - a **time outlier**, a row whose time is ahead of the next row's by more than a gap while
//!   the rows either side of it are in order (one `t = 1e300` among thousands), is that one
//!   row left out and counted ([`time_outliers`]), not the end of every row after it; more
//!   than one and more than [`MAX_TIME_OUTLIER_FRACTION`] of the rows so is a broken clock,
//!   an error ([`too_many_time_outliers`]);
//! - forward jumps of more than `gap_periods` median periods are counted by the resampling,
//!   which ends segments there ([`crate::resample`], `dnnctl_frames::clock::is_gap`).
//!
//! - a command step whose value is an outlier by [`dnnctl_nn::robust`]'s rule (beyond what a
//!   vehicle can be commanded, and far outside the rest of its series: a `1e300` among
//!   thousands) is left out like the rows above, counted per axis with the worst value
//!   ([`drop_command_outliers`], one place for every format, after reading).
//!
//! Under `--strict` each format turns the first row left out into its error instead.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::series::LogSeries;
use crate::IngestError;

/// How a row's time stands against the latest kept one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// The first row, or later than the latest kept one.
    Advances,
    /// The same time as the latest kept one (`previous_s`).
    Repeats { previous_s: f64 },
    /// Earlier than the latest kept one.
    Back { previous_s: f64 },
}

/// A row is left out: the rows kept before it (times `kept_t_s`) and after it are in
/// different segments, so the segment ends at the latest kept time (once per run of rows
/// left out; nothing to end before the first kept row).
pub fn leave_out(kept_t_s: &[f64], breaks_s: &mut Vec<f64>) {
    if let Some(&prev) = kept_t_s.last() {
        if breaks_s.last() != Some(&prev) {
            breaks_s.push(prev);
        }
    }
}

/// Where a row at `t_s` stands against the latest of the kept times `kept_t_s`.
pub fn order(kept_t_s: &[f64], t_s: f64) -> Order {
    match kept_t_s.last() {
        Some(&prev) if t_s == prev => Order::Repeats { previous_s: prev },
        Some(&prev) if t_s < prev => Order::Back { previous_s: prev },
        _ => Order::Advances,
    }
}

/// More than this fraction of a series' rows being time outliers is an error, not a count.
pub const MAX_TIME_OUTLIER_FRACTION: f64 = 0.01;

/// Which rows of a series (times `t_s`, in row order; non-finite ones are not rows to judge)
/// are time outliers: ahead of the next row by more than `gap_periods` median periods, while
/// the row before (if any) is not after the next. Such a row would otherwise be kept and every
/// row after it, up to its time, left out as going back.
pub fn time_outliers(t_s: &[f64], gap_periods: f64) -> Vec<bool> {
    let mut out = vec![false; t_s.len()];
    let idx: Vec<usize> = (0..t_s.len()).filter(|&i| t_s[i].is_finite()).collect();
    let mut sorted: Vec<f64> = idx.iter().map(|&i| t_s[i]).collect();
    sorted.sort_by(f64::total_cmp);
    let Some(period) = dnnctl_frames::clock::median_period(&sorted) else {
        return out;
    };
    for k in 0..idx.len().saturating_sub(1) {
        let (t, next) = (t_s[idx[k]], t_s[idx[k + 1]]);
        let before_ok = k == 0 || t_s[idx[k - 1]] <= next;
        if before_ok && dnnctl_frames::clock::is_gap(t - next, period, gap_periods) {
            out[idx[k]] = true;
        }
    }
    out
}

/// Whether `outliers` time outliers among `rows` rows are too many to be glitches: more
/// than [`MAX_TIME_OUTLIER_FRACTION`] of them, and more than one (a single outlier is a
/// glitch in a short series too: one of a ULog topic's 20 samples).
pub fn too_many_time_outliers(outliers: u64, rows: usize) -> bool {
    outliers > 1 && outliers as f64 > MAX_TIME_OUTLIER_FRACTION * rows as f64
}

/// The error for a time outlier at `place` of the file `path` (`count` of them among the
/// series' `rows` rows): `--strict`'s refusal of the first, or a broken clock.
pub fn outlier_error(
    path: &Path,
    place: String,
    time_s: f64,
    count: u64,
    rows: usize,
) -> IngestError {
    IngestError::TimeOutlier {
        path: path.to_path_buf(),
        place,
        what: format!("the time {} s", dnnctl_io::seconds(time_s)),
        count,
        rows,
    }
}

/// Where the rows of one series are, for the counts and warnings of [`OddTimes`].
pub struct SeriesNames<'a> {
    /// The topic (`/odom`, `vehicle_attitude_setpoint`).
    pub topic: &'a str,
    /// `, child frame `NAME`` when the series is one child frame of a transform topic, or
    /// empty.
    pub child_note: &'a str,
    /// The clock the times are read from (`log_time`, `header`, `timestamp`).
    pub time_source: &'a str,
}

/// The rows of one series left out for their time alone, the same for every format that
/// has topics (MCAP, bags, rosbag2 and ULog; CSV counts its rows by line): time outliers
/// ([`time_outliers`]) and duplicates (a time that repeats the latest kept one's: the first
/// is kept, the repeats left out without ending the segment, since the steps kept are then
/// those the log would have without them). Each kind's count and first row (its index on the
/// topic and its time).
#[derive(Debug, Default)]
pub struct OddTimes {
    outliers: u64,
    first_outlier: Option<(usize, f64)>,
    duplicates: u64,
    /// Of the duplicates, those whose values differ from the row kept at that time.
    conflicting: u64,
    first_duplicate: Option<(usize, f64)>,
}

impl OddTimes {
    /// Row `row`, at `time_s`, is a time outlier.
    pub fn outlier(&mut self, row: usize, time_s: f64) {
        self.outliers += 1;
        self.first_outlier.get_or_insert((row, time_s));
    }

    /// Row `row`, at `time_s`, repeats the latest kept row's time; `conflicting` when its
    /// values differ from that row's.
    pub fn duplicate(&mut self, row: usize, time_s: f64, conflicting: bool) {
        self.duplicates += 1;
        self.conflicting += u64::from(conflicting);
        self.first_duplicate.get_or_insert((row, time_s));
    }

    /// The counts into `series.gaps` and a warning each (`msg_at` names a row: `message
    /// 12`). Too many outliers among the series' `rows` rows are a broken clock: `Err` with
    /// the first outlier's row and time and the count, for the caller's error.
    pub fn report(
        &self,
        names: &SeriesNames,
        msg_at: impl Fn(usize) -> String,
        rows: usize,
        series: &mut LogSeries,
    ) -> Result<(), (usize, f64, u64)> {
        let SeriesNames {
            topic,
            child_note,
            time_source,
        } = names;
        if let Some((m, time)) = self.first_outlier {
            if too_many_time_outliers(self.outliers, rows) {
                return Err((m, time, self.outliers));
            }
            *series
                .gaps
                .entry(format!(
                    "time outliers in {topic}{child_note} ({time_source} times far ahead of \
                     both neighbours; the messages are left out)"
                ))
                .or_insert(0) += self.outliers;
            series.warnings.push(format!(
                "topic {topic}: {} messages whose time ({time_source}) is far ahead of the \
                 next one's while their neighbours are in order were left out as time \
                 outliers and split segments; the first: {}, {} s",
                self.outliers,
                msg_at(m),
                dnnctl_io::seconds(time)
            ));
        }
        if let Some((m, time)) = self.first_duplicate {
            *series
                .gaps
                .entry(format!(
                    "duplicate times in {topic}{child_note} ({time_source} times repeating \
                     the message before; the first is kept, the repeats left out)"
                ))
                .or_insert(0) += self.duplicates;
            series.warnings.push(format!(
                "topic {topic}: {} messages repeat the time ({time_source}) of the message \
                 before them ({} of them with other values): the first at each time is kept, \
                 the repeats are left out; the first: {}, {} s",
                self.duplicates,
                self.conflicting,
                msg_at(m),
                dnnctl_io::seconds(time)
            ));
        }
        Ok(())
    }
}

/// Counts of rows left out, by reason, each row counted once per reason, with the place of
/// the first (for the warning that names it).
#[derive(Debug, Default)]
pub struct Tally {
    seen: BTreeSet<(String, usize, u64)>,
    pub counts: BTreeMap<String, u64>,
    pub first: BTreeMap<String, String>,
}

impl Tally {
    /// Row `row` of source `source` (a file, a topic) left out for `why`; `place` names it.
    pub fn add(&mut self, why: String, source: usize, row: u64, place: impl FnOnce() -> String) {
        if self.seen.insert((why.clone(), source, row)) {
            *self.counts.entry(why.clone()).or_insert(0) += 1;
            self.first.entry(why).or_insert_with(place);
        }
    }
}

/// The command steps of `series` whose value is an outlier on some axis
/// ([`dnnctl_nn::robust::command_outliers`]) are left out: each such run ends the segment at
/// the latest kept step, the steps are counted in `series.gaps` per axis, and a warning
/// names the axis, the count, the worst value and its time. With `strict`, the first axis
/// with an outlier is the error instead.
pub fn drop_command_outliers(
    series: &mut LogSeries,
    path: &Path,
    strict: bool,
) -> Result<(), IngestError> {
    let c = &series.command;
    let mut out = vec![false; c.t_s.len()];
    for (a, axis) in ["x (pitch)", "y (roll)", "z (vertical velocity)"]
        .iter()
        .enumerate()
    {
        let u: Vec<f64> = c.u.iter().map(|u| u[a]).collect();
        let o = dnnctl_nn::robust::command_outliers(a, &u);
        let Some(&first) = o.rows.first() else {
            continue;
        };
        let worst_at = o
            .rows
            .iter()
            .copied()
            .find(|&i| u[i] == o.worst)
            .unwrap_or(first);
        let what = format!(
            "{} command steps of axis {axis} are outliers (beyond {:.3} {}, the largest \
             command a model may store, and outside [{:.3e}, {:.3e}], the 0.1-99.9 % quantile \
             range of the log's commands widened by its width); the worst {:.3e} at t = {} s \
             ({})",
            o.rows.len(),
            dnnctl_nn::robust::PLAUSIBLE_COMMAND[a],
            if a == 2 { "m/s" } else { "rad" },
            o.fences[0],
            o.fences[1],
            o.worst,
            dnnctl_io::seconds(c.t_s[worst_at]),
            series.roles[2].source,
        );
        if strict {
            return Err(IngestError::invalid(
                path,
                format!("{what}; --strict refuses them (without it they are left out, counted and split segments)"),
            ));
        }
        series
            .warnings
            .push(format!("{what}: left out, and they split segments"));
        *series
            .gaps
            .entry(format!("command outliers on axis {axis} (left out)"))
            .or_insert(0) += o.rows.len() as u64;
        for i in o.rows {
            out[i] = true;
        }
    }
    if !out.contains(&true) {
        return Ok(());
    }
    let c = &mut series.command;
    let mut kept_t = Vec::with_capacity(c.t_s.len());
    let mut kept_u = Vec::with_capacity(c.t_s.len());
    let modes = series.step_modes.len() == c.t_s.len();
    let mut kept_modes = Vec::new();
    for (i, &drop) in out.iter().enumerate() {
        if drop {
            leave_out(&kept_t, &mut series.breaks_s);
            continue;
        }
        kept_t.push(c.t_s[i]);
        kept_u.push(c.u[i]);
        if modes {
            kept_modes.push(series.step_modes[i].clone());
        }
    }
    (c.t_s, c.u) = (kept_t, kept_u);
    if modes {
        series.step_modes = kept_modes;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_left_out_ends_the_segment_once_at_the_latest_kept_time() {
        let (mut t, mut breaks) = (Vec::new(), Vec::new());
        leave_out(&t, &mut breaks); // nothing kept yet: no segment to end
        t.extend([0.0, 0.1]);
        leave_out(&t, &mut breaks);
        leave_out(&t, &mut breaks);
        t.push(0.3);
        assert_eq!(breaks, vec![0.1]);
        assert_eq!(order(&t, 0.3), Order::Repeats { previous_s: 0.3 });
        assert_eq!(order(&t, 0.2), Order::Back { previous_s: 0.3 });
        assert_eq!(order(&t, 0.4), Order::Advances);
    }

    #[test]
    fn a_time_outlier_is_the_one_row_ahead_not_the_rows_after_it() {
        let mut t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        t[40] = 1e300;
        t[0] = 5.0; // a first row ahead of all the others
        let o = time_outliers(&t, 4.0);
        let at: Vec<usize> = (0..100).filter(|&i| o[i]).collect();
        assert_eq!(at, vec![0, 40]);
        // A clock that restarts is not an outlier: the rows after it go back.
        let r = [1.0, 1.01, 1.02, 1.03, 0.0, 0.01, 0.02];
        assert!(!time_outliers(&r, 4.0).contains(&true));
        // Jitter within a gap is not one either.
        assert!(!time_outliers(&[0.0, 0.01, 0.025, 0.02, 0.03], 4.0).contains(&true));
        assert!(!too_many_time_outliers(1, 100));
        assert!(too_many_time_outliers(2, 100));
        assert!(!too_many_time_outliers(1, 20));
        assert!(too_many_time_outliers(2, 20));
    }

    #[test]
    fn a_tally_counts_a_row_once_per_reason_and_keeps_the_first_place() {
        let mut t = Tally::default();
        t.add("nan".into(), 0, 5, || "line 5".into());
        t.add("nan".into(), 0, 5, || "again".into());
        t.add("nan".into(), 0, 7, || "line 7".into());
        assert_eq!(t.counts["nan"], 2);
        assert_eq!(t.first["nan"], "line 5");
    }
}
