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
//! - forward jumps of more than `gap_periods` median periods are counted by the resampling,
//!   which ends segments there ([`crate::resample`], `dnnctl_frames::clock::is_gap`).
//!
//! Under `--strict` each format turns the first row left out into its error instead.

use std::collections::{BTreeMap, BTreeSet};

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
    fn a_tally_counts_a_row_once_per_reason_and_keeps_the_first_place() {
        let mut t = Tally::default();
        t.add("nan".into(), 0, 5, || "line 5".into());
        t.add("nan".into(), 0, 5, || "again".into());
        t.add("nan".into(), 0, 7, || "line 7".into());
        assert_eq!(t.counts["nan"], 2);
        assert_eq!(t.first["nan"], "line 5");
    }
}
