//! Outliers of a command series: the one rule `ingest` and `pretrain` share, so that one
//! absurd value (a `1e300` among thousands) can never decide a command limit, a scaling range
//! or a model's training.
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

use crate::net::INPUTS;
use crate::train::OutlierRecord;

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
    let bound = PLAUSIBLE_COMMAND[axis];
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

/// One axis's training rows without its command outliers, and what was left out.
#[derive(Debug, Clone)]
pub struct KeptRows {
    pub inputs: Vec<[f64; INPUTS]>,
    pub targets: Vec<f64>,
    pub segments: Vec<u32>,
    pub outliers: OutlierRecord,
}

/// Axis `axis`'s rows without those whose command is an outlier ([`command_outliers`]);
/// `None` when there is none (the rows are used as they are).
pub fn drop_outlier_rows(
    axis: usize,
    inputs: &[[f64; INPUTS]],
    targets: &[f64],
    segments: &[u32],
) -> Option<KeptRows> {
    let o = command_outliers(axis, targets);
    if o.rows.is_empty() {
        return None;
    }
    let mut out = vec![false; targets.len()];
    o.rows.iter().for_each(|&i| out[i] = true);
    let keep = |i: &usize| !out[*i];
    let idx: Vec<usize> = (0..targets.len()).filter(keep).collect();
    Some(KeptRows {
        inputs: idx.iter().map(|&i| inputs[i]).collect(),
        targets: idx.iter().map(|&i| targets[i]).collect(),
        segments: idx.iter().map(|&i| segments[i]).collect(),
        outliers: OutlierRecord {
            samples: o.rows.len(),
            worst: o.worst,
            fences: o.fences,
        },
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
        assert_eq!((k.outliers.samples, k.outliers.worst), (1, -1e300));
        assert!(drop_outlier_rows(1, &x, &series(3000), &seg).is_none());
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
