//! Outliers of a command series, and of the nets' inputs: the one rule `ingest` and
//! `pretrain` share, so that one absurd value (a `1e300` among thousands) can never decide a
//! command limit, a scaling range or a model's training.
//!
//! The inputs (the errors `e` in m and their rates `edot` in m/s, each of the six columns
//! on its own) follow the same rule with their own plausible bound, [`PLAUSIBLE_INPUT`]
//! ([`input_outliers`]): a row with an outlier in any input is left out like a row with an
//! outlier command, so the input scaling and the stored training ranges come from the rest.
//!
//! A value is an **outlier** when both hold:
//!
//! 1. it lies outside the robust fences `[q_lo - w, q_hi + w]`, where `q_lo` and `q_hi` are the
//!    0.1 % and 99.9 % quantiles of the series ([`TAIL`]) and `w = q_hi - q_lo` their distance
//!    (a margin of one whole inter-quantile width, [`MARGIN`]); and
//! 2. its magnitude is beyond the largest command limit `pretrain` accepts for its axis
//!    ([`PLAUSIBLE_COMMAND`]: 60 degrees of tilt, 10 m/s of vertical speed, the documented
//!    ranges of `--tilt-limit-deg` and `--vz-limit`).
//!
//! Why both: the fences alone would flag the rare large commands of a real flight (a
//! take-off, a gust), and would flag every value of a log whose commands are constant but
//! for a brief manoeuvre; the absolute bound alone would throw away every command of a log
//! in degrees read as radians (which `ingest` warns about rather than hides). Together, a
//! flight whose commands stay within what a vehicle can be commanded loses nothing (the
//! fences are never consulted), so on clean data limits and ranges are exactly the plain
//! minimum and maximum; and a value beyond the vehicle's reach that is also far from the
//! rest of its series is dropped and counted. A log whose commands are *all* implausible
//! (degrees as radians) keeps them, and `pretrain` refuses its limit instead.
//!
//! The 0.1/99.9 % quantiles, not the minimum and maximum, so that up to 0.1 % of the values
//! (3 of 3,000) may be absurd without moving the fences; a whole width of margin, so that a
//! series bounded by a limit it reaches now and then (a PID saturating) is nowhere near them.

use crate::inputs::INPUT_NAMES;
use crate::net::INPUTS;
use crate::train::{InputOutlierRecord, OutlierRecord};

/// The tail probability of the quantiles the fences start from (0.1 %).
pub const TAIL: f64 = 0.001;
/// The fences' margin beyond the quantiles, in inter-quantile widths.
pub const MARGIN: f64 = 1.0;
/// The largest command magnitude per axis that can be real (x: pitch rad, y: roll rad, z:
/// vertical m/s): the upper ends of `pretrain`'s `--tilt-limit-deg` (60 degrees) and
/// `--vz-limit` (10 m/s) ranges.
pub const PLAUSIBLE_COMMAND: [f64; 3] = [
    crate::plausible::MAX_TILT_LIMIT_RAD,
    crate::plausible::MAX_TILT_LIMIT_RAD,
    crate::train::MAX_VZ_LIMIT_M_S,
];

/// The largest magnitude of an error (m) or error rate (m/s) that can be training data:
/// a model file refuses a training range or scaling statistic beyond it
/// ([`crate::plausible::MAX_RANGE_MAGNITUDE`], a kilometre).
pub const PLAUSIBLE_INPUT: f64 = crate::plausible::MAX_RANGE_MAGNITUDE;

/// The `p`-quantile of sorted values (linear interpolation between order statistics, the
/// definition numpy and R call type 7). `sorted` must not be empty.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + frac * (sorted[hi] - sorted[lo])
}

/// The robust fences `[q_lo - w, q_hi + w]` of the finite values of a series; `None` for a
/// series with no finite value.
pub fn fences(values: &[f64]) -> Option<[f64; 2]> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    let (lo, hi) = (quantile(&sorted, TAIL), quantile(&sorted, 1.0 - TAIL));
    let w = MARGIN * (hi - lo);
    Some([lo - w, hi + w])
}

/// The outliers of one axis's series: which values, and the fences they fell outside of.
#[derive(Debug, Clone, PartialEq)]
pub struct Outliers {
    /// Indices into the series, in order.
    pub rows: Vec<usize>,
    /// The fences of the series (infinite when no value is beyond the plausible bound: they
    /// were not needed).
    pub fences: [f64; 2],
    /// The outlier of largest magnitude (`NaN` when there is none).
    pub worst: f64,
}

/// The outliers of axis `axis`'s (0: x, 1: y, 2: z) command series `u` by the rule of the
/// module docs. Non-finite values are not this rule's business (the row rule drops them).
pub fn command_outliers(axis: usize, u: &[f64]) -> Outliers {
    outliers_beyond(PLAUSIBLE_COMMAND[axis], u)
}

/// The outliers of one series by the rule of the module docs, with `bound` the plausible
/// magnitude: the values beyond it and outside the series' robust fences.
fn outliers_beyond(bound: f64, u: &[f64]) -> Outliers {
    let implausible = |v: f64| v.is_finite() && v.abs() > bound;
    // Nothing beyond the bound (every clean flight): no sort.
    let fences = if u.iter().any(|&v| implausible(v)) {
        fences(u).unwrap_or([f64::NEG_INFINITY, f64::INFINITY])
    } else {
        [f64::NEG_INFINITY, f64::INFINITY]
    };
    let mut rows = Vec::new();
    let mut worst = f64::NAN;
    let mut worst_abs = 0.0f64;
    for (i, &v) in u.iter().enumerate() {
        if implausible(v) && (v < fences[0] || v > fences[1]) {
            rows.push(i);
            if v.abs() > worst_abs {
                worst_abs = v.abs();
                worst = v;
            }
        }
    }
    Outliers {
        rows,
        fences,
        worst,
    }
}

/// The rows of a series of net inputs with an outlier in some input column (each column
/// judged on its own, bound [`PLAUSIBLE_INPUT`]): a flag per row, and the record (the count,
/// and the worst value with its column and that column's fences); `None` when there is none.
pub fn input_outliers(inputs: &[[f64; INPUTS]]) -> (Vec<bool>, Option<InputOutlierRecord>) {
    let mut out = vec![false; inputs.len()];
    let mut worst: Option<(usize, Outliers)> = None;
    for c in 0..INPUTS {
        let column: Vec<f64> = inputs.iter().map(|x| x[c]).collect();
        let o = outliers_beyond(PLAUSIBLE_INPUT, &column);
        if o.rows.is_empty() {
            continue;
        }
        o.rows.iter().for_each(|&i| out[i] = true);
        if worst
            .as_ref()
            .is_none_or(|(_, w)| o.worst.abs() > w.worst.abs())
        {
            worst = Some((c, o));
        }
    }
    let record = worst.map(|(c, o)| InputOutlierRecord {
        samples: out.iter().filter(|&&o| o).count(),
        column: INPUT_NAMES[c].to_string(),
        worst: o.worst,
        fences: o.fences,
    });
    (out, record)
}

/// One axis's training rows without its outliers, and what was left out.
#[derive(Debug, Clone)]
pub struct KeptRows {
    pub inputs: Vec<[f64; INPUTS]>,
    pub targets: Vec<f64>,
    pub segments: Vec<u32>,
    /// The command outliers, when there were any.
    pub outliers: Option<OutlierRecord>,
    /// The rows with an input outlier, when there were any.
    pub input_outliers: Option<InputOutlierRecord>,
}

/// Axis `axis`'s rows without those whose command is an outlier ([`command_outliers`]) or
/// that have an outlier input ([`input_outliers`]); `None` when there is none (the rows are
/// used as they are).
pub fn drop_outlier_rows(
    axis: usize,
    inputs: &[[f64; INPUTS]],
    targets: &[f64],
    segments: &[u32],
) -> Option<KeptRows> {
    let o = command_outliers(axis, targets);
    let (mut out, input_record) = input_outliers(inputs);
    if o.rows.is_empty() && input_record.is_none() {
        return None;
    }
    o.rows.iter().for_each(|&i| out[i] = true);
    let keep = |i: &usize| !out[*i];
    let idx: Vec<usize> = (0..targets.len()).filter(keep).collect();
    Some(KeptRows {
        inputs: idx.iter().map(|&i| inputs[i]).collect(),
        targets: idx.iter().map(|&i| targets[i]).collect(),
        segments: idx.iter().map(|&i| segments[i]).collect(),
        outliers: (!o.rows.is_empty()).then_some(OutlierRecord {
            samples: o.rows.len(),
            worst: o.worst,
            fences: o.fences,
        }),
        input_outliers: input_record,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(n: usize) -> Vec<f64> {
        (0..n).map(|i| 0.3 * (i as f64 * 0.01).sin()).collect()
    }

    #[test]
    fn one_absurd_command_among_thousands_is_the_one_outlier() {
        let mut u = series(3000);
        u[1234] = 1e300;
        let o = command_outliers(0, &u);
        assert_eq!(o.rows, vec![1234]);
        assert_eq!(o.worst, 1e300);
        assert!(o.fences[1] < 1.0, "{:?}", o.fences);
    }

    #[test]
    fn clean_series_and_saturated_ones_have_none() {
        assert!(command_outliers(2, &series(3000)).rows.is_empty());
        // A PID that saturates at its limit now and then, and one large take-off step.
        let mut u: Vec<f64> = series(3000).iter().map(|v| v.clamp(-0.2, 0.2)).collect();
        u[0] = 0.9;
        assert!(command_outliers(2, &u).rows.is_empty());
    }

    #[test]
    fn a_series_all_beyond_the_bound_keeps_its_values() {
        // Degrees read as radians: every value implausible, none far from the others.
        let u: Vec<f64> = series(3000).iter().map(|v| v.to_degrees() * 4.0).collect();
        assert!(u.iter().any(|v| v.abs() > PLAUSIBLE_COMMAND[0]));
        assert!(command_outliers(0, &u).rows.is_empty());
    }

    #[test]
    fn the_rows_of_an_outlier_are_left_out_of_every_column() {
        let mut u = series(3000);
        u[7] = -1e300;
        let x: Vec<[f64; INPUTS]> = (0..3000).map(|i| [i as f64; INPUTS]).collect();
        let seg: Vec<u32> = (0..3000).map(|i| i / 1000).collect();
        let k = drop_outlier_rows(1, &x, &u, &seg).expect("one outlier");
        assert_eq!(
            (k.targets.len(), k.inputs.len(), k.segments.len()),
            (2999, 2999, 2999)
        );
        assert_eq!(k.inputs[7][0], 8.0);
        let o = k.outliers.expect("a command outlier");
        assert_eq!((o.samples, o.worst), (1, -1e300));
        assert!(k.input_outliers.is_none());
        assert!(drop_outlier_rows(1, &x, &series(3000), &seg).is_none());
    }

    /// Errors of a smooth flight (m, m/s): every column within a metre.
    fn input_rows(n: usize) -> Vec<[f64; INPUTS]> {
        (0..n)
            .map(|i| {
                let e = series(n)[i];
                [e, e * 0.9, e * 0.8, e * 2.0, e * 1.9, e * 1.8]
            })
            .collect()
    }

    #[test]
    fn one_absurd_error_among_thousands_is_the_one_input_outlier() {
        let mut x = input_rows(3000);
        assert!(input_outliers(&x).1.is_none());
        x[1500][0] = 1e300;
        x[42][4] = -2e5;
        let (out, record) = input_outliers(&x);
        let r = record.expect("two outliers");
        assert_eq!((r.samples, r.column.as_str(), r.worst), (2, "e0", 1e300));
        assert!(r.fences[1] < 1.0, "{:?}", r.fences);
        let flagged: Vec<usize> = (0..out.len()).filter(|&i| out[i]).collect();
        assert_eq!(flagged, [42, 1500]);
        // Left out of every column, commands included; the command record stays empty.
        let u = series(3000);
        let seg = vec![0u32; 3000];
        let k = drop_outlier_rows(0, &x, &u, &seg).expect("two input outliers");
        assert_eq!(k.targets.len(), 2998);
        assert!(k.outliers.is_none());
        assert!(k.inputs.iter().flatten().all(|v| v.abs() < 1.0));
    }

    #[test]
    fn large_but_plausible_errors_are_kept() {
        // A take-off 50 m from the reference: far outside the fences, but a real error.
        let mut x = input_rows(3000);
        x[0] = [50.0, 50.0, 50.0, 10.0, 10.0, 10.0];
        assert!(input_outliers(&x).1.is_none());
    }

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let s = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&s, 0.5), 2.0);
        assert_eq!(quantile(&s, 0.125), 0.5);
        assert_eq!(quantile(&s, 1.0), 4.0);
        assert_eq!(quantile(&[7.0], 0.001), 7.0);
    }
}
