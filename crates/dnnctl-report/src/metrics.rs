//! Tracking metrics on plain slices, and statistics over repetitions.
//!
//! The error of a step is the Euclidean distance `||reference - actual||` in metres; MAE is
//! its mean over the samples (the control steps are evenly spaced, so a sample mean is a
//! time mean), as in the paper's Table of MAE. Per-axis MAE is the mean of `|e_axis|`.
//! Everything here works on full data; decimation is only for plots.

use serde::{Deserialize, Serialize};

use crate::error::ReportError;

fn check(reference_m: &[[f64; 3]], actual_m: &[[f64; 3]]) -> Result<(), ReportError> {
    if reference_m.len() != actual_m.len() || reference_m.is_empty() {
        return Err(ReportError::SeriesMismatch {
            reference: reference_m.len(),
            actual: actual_m.len(),
        });
    }
    Ok(())
}

/// Nash-Sutcliffe efficiency error of `prediction` against `target`:
/// `sum (prediction - target)^2 / sum (target - mean target)^2` (0: perfect; 1: no better
/// than the target's mean), over the pairs of the two (the mean over all of `target`).
pub fn nse(target: &[f64], prediction: &[f64]) -> f64 {
    let mean = target.iter().sum::<f64>() / target.len().max(1) as f64;
    let num: f64 = target
        .iter()
        .zip(prediction)
        .map(|(t, p)| (p - t).powi(2))
        .sum();
    let den: f64 = target.iter().map(|t| (t - mean).powi(2)).sum();
    num / den
}

/// Euclidean distance between two points, metres.
pub fn distance_m(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// The Euclidean error per step, metres.
pub fn euclidean_errors_m(
    reference_m: &[[f64; 3]],
    actual_m: &[[f64; 3]],
) -> Result<Vec<f64>, ReportError> {
    check(reference_m, actual_m)?;
    Ok(reference_m
        .iter()
        .zip(actual_m)
        .map(|(r, a)| distance_m(r, a))
        .collect())
}

/// Mean absolute (Euclidean) error, metres: mean of `||reference - actual||`.
pub fn mae_m(reference_m: &[[f64; 3]], actual_m: &[[f64; 3]]) -> Result<f64, ReportError> {
    Ok(error_metrics(reference_m, actual_m)?.mae_m)
}

/// Root mean square of the Euclidean error, metres.
pub fn rmse_m(reference_m: &[[f64; 3]], actual_m: &[[f64; 3]]) -> Result<f64, ReportError> {
    Ok(error_metrics(reference_m, actual_m)?.rmse_m)
}

/// Largest Euclidean error, metres.
pub fn max_error_m(reference_m: &[[f64; 3]], actual_m: &[[f64; 3]]) -> Result<f64, ReportError> {
    Ok(error_metrics(reference_m, actual_m)?.max_error_m)
}

/// Mean of `|reference - actual|` per axis x, y, z, metres.
pub fn axis_mae_m(
    reference_m: &[[f64; 3]],
    actual_m: &[[f64; 3]],
) -> Result<[f64; 3], ReportError> {
    Ok(error_metrics(reference_m, actual_m)?.axis_mae_m)
}

/// All error metrics of one stretch of flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorMetrics {
    /// Number of samples the metrics are over.
    pub samples: usize,
    /// Mean Euclidean error, metres.
    pub mae_m: f64,
    /// Root mean square Euclidean error, metres.
    pub rmse_m: f64,
    /// Largest Euclidean error, metres.
    pub max_error_m: f64,
    /// Mean absolute error per axis x, y, z, metres.
    pub axis_mae_m: [f64; 3],
}

/// All metrics of `reference_m` against `actual_m` (equal, non-zero lengths).
pub fn error_metrics(
    reference_m: &[[f64; 3]],
    actual_m: &[[f64; 3]],
) -> Result<ErrorMetrics, ReportError> {
    check(reference_m, actual_m)?;
    let mut acc = Accumulator::default();
    for (r, a) in reference_m.iter().zip(actual_m) {
        acc.add(r, a);
    }
    Ok(acc.finish())
}

/// Running sums for `ErrorMetrics`, so windows need one pass and no copies.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct Accumulator {
    n: usize,
    sum_m: f64,
    sum_sq_m2: f64,
    max_m: f64,
    axis_sum_m: [f64; 3],
}

impl Accumulator {
    pub(crate) fn add(&mut self, r: &[f64; 3], a: &[f64; 3]) {
        let e = distance_m(r, a);
        self.n += 1;
        self.sum_m += e;
        self.sum_sq_m2 += e * e;
        self.max_m = self.max_m.max(e);
        for k in 0..3 {
            self.axis_sum_m[k] += (r[k] - a[k]).abs();
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Metrics of the samples added; call only when at least one was.
    pub(crate) fn finish(&self) -> ErrorMetrics {
        let n = self.n.max(1) as f64;
        ErrorMetrics {
            samples: self.n,
            mae_m: self.sum_m / n,
            rmse_m: (self.sum_sq_m2 / n).sqrt(),
            max_error_m: self.max_m,
            axis_mae_m: self.axis_sum_m.map(|s| s / n),
        }
    }
}

/// Improvement of `x` over `base` in percent: `100 (base - x) / base`; positive is better
/// (smaller error). `None` when `base` is zero or either is not finite.
pub fn improvement_pct(base: f64, x: f64) -> Option<f64> {
    if base == 0.0 || !base.is_finite() || !x.is_finite() {
        return None;
    }
    Some(100.0 * (base - x) / base)
}

/// Summary of one number over repetitions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divides by `n - 1`; 0 when `n == 1`).
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// Statistics of `values`; `None` when empty or when a value is not finite.
    pub fn of(values: &[f64]) -> Option<Stats> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
            (ss / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Stats {
            n,
            mean,
            std,
            min,
            max,
        })
    }
}

/// Compute time per step of one controller, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ComputeStats {
    /// Number of steps measured.
    pub steps: usize,
    /// Mean compute time per step, microseconds.
    pub mean_us: f64,
    /// 99th percentile (nearest rank), microseconds.
    pub p99_us: f64,
    /// Largest compute time of a step, microseconds.
    pub max_us: f64,
}

impl ComputeStats {
    /// Statistics of per-step times; `None` when there are none.
    pub fn of(times_us: &[f64]) -> Option<ComputeStats> {
        if times_us.is_empty() {
            return None;
        }
        let mut sorted = times_us.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        // nearest rank: the smallest value with at least 99 % of the values at or below it
        let rank = (0.99 * n as f64).ceil() as usize;
        Some(ComputeStats {
            steps: n,
            mean_us: sorted.iter().sum::<f64>() / n as f64,
            p99_us: sorted[rank.clamp(1, n) - 1],
            max_us: sorted[n - 1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_known_values() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(s.n, 4);
        assert!((s.mean - 2.5).abs() < 1e-15);
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((s.min, s.max), (1.0, 4.0));
        assert_eq!(Stats::of(&[7.0]).unwrap().std, 0.0);
        assert!(Stats::of(&[]).is_none());
        assert!(Stats::of(&[1.0, f64::NAN]).is_none());
    }

    #[test]
    fn compute_stats_percentile() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let c = ComputeStats::of(&v).unwrap();
        assert_eq!((c.steps, c.p99_us, c.max_us), (100, 99.0, 100.0));
        assert!((c.mean_us - 50.5).abs() < 1e-12);
        assert_eq!(ComputeStats::of(&[3.0]).unwrap().p99_us, 3.0);
    }

    #[test]
    fn improvement_math() {
        assert_eq!(improvement_pct(0.2, 0.1), Some(50.0));
        assert_eq!(improvement_pct(0.1, 0.2), Some(-100.0));
        assert_eq!(improvement_pct(0.0, 0.1), None);
        let paper = improvement_pct(0.241, 0.097).unwrap();
        assert!((paper - 59.75).abs() < 0.01, "{paper}");
    }
}
