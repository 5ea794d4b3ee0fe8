//! Scaling and unscaling layers, as OpenNN defines them.
//!
//! Minimum-maximum (the default): `x_s = 2 (x - min) / (max - min) - 1`, unscaling
//! `y = (y_s + 1) (max - min) / 2 + min`. Mean/standard deviation: `x_s = (x - mean) / std`.
//! Statistics come from the training rows only (which `pretrain` takes without the command
//! outliers of [`crate::robust`], so one absurd value cannot stretch a range). Both reduce to an affine map
//! `x_s = a x + c`, which is what the net applies; the statistics themselves are what the
//! model file stores, so another program can rebuild the layer from its definition.
//!
//! A column that is constant over the training rows (range or deviation below 1e-12 of its
//! magnitude) maps to 0: it carries no information and a huge factor would amplify noise.

use serde::{Deserialize, Serialize};

/// Which statistics a scaling layer uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScalingMethod {
    /// OpenNN's default: min-max to `[-1, 1]`.
    #[default]
    MinimumMaximum,
    /// Zero mean, unit standard deviation (population deviation).
    MeanStandardDeviation,
}

/// The statistics of one scaling layer, one entry per column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum Scaling {
    MinimumMaximum {
        minimum: Vec<f64>,
        maximum: Vec<f64>,
    },
    MeanStandardDeviation {
        mean: Vec<f64>,
        standard_deviation: Vec<f64>,
    },
}

fn degenerate(spread: f64, magnitude: f64) -> bool {
    spread.is_nan() || spread <= 1e-12 * magnitude.max(1.0)
}

impl Scaling {
    /// Statistics of `columns` columns over `rows` (`get(row, col)` reads one value).
    pub fn fit(
        method: ScalingMethod,
        rows: usize,
        columns: usize,
        get: impl Fn(usize, usize) -> f64,
    ) -> Scaling {
        match method {
            ScalingMethod::MinimumMaximum => {
                let mut minimum = vec![f64::INFINITY; columns];
                let mut maximum = vec![f64::NEG_INFINITY; columns];
                for r in 0..rows {
                    for c in 0..columns {
                        let v = get(r, c);
                        minimum[c] = minimum[c].min(v);
                        maximum[c] = maximum[c].max(v);
                    }
                }
                if rows == 0 {
                    minimum.fill(0.0);
                    maximum.fill(0.0);
                }
                Scaling::MinimumMaximum { minimum, maximum }
            }
            ScalingMethod::MeanStandardDeviation => {
                let mut mean = vec![0.0; columns];
                for r in 0..rows {
                    for (c, m) in mean.iter_mut().enumerate() {
                        *m += get(r, c);
                    }
                }
                let n = rows.max(1) as f64;
                mean.iter_mut().for_each(|m| *m /= n);
                let mut var = vec![0.0; columns];
                for r in 0..rows {
                    for c in 0..columns {
                        let d = get(r, c) - mean[c];
                        var[c] += d * d;
                    }
                }
                let standard_deviation = var.iter().map(|v| (v / n).sqrt()).collect();
                Scaling::MeanStandardDeviation {
                    mean,
                    standard_deviation,
                }
            }
        }
    }

    pub fn method(&self) -> ScalingMethod {
        match self {
            Scaling::MinimumMaximum { .. } => ScalingMethod::MinimumMaximum,
            Scaling::MeanStandardDeviation { .. } => ScalingMethod::MeanStandardDeviation,
        }
    }

    /// Number of columns; `None` when the two statistics vectors differ in length.
    pub fn columns(&self) -> Option<usize> {
        let (a, b) = match self {
            Scaling::MinimumMaximum { minimum, maximum } => (minimum.len(), maximum.len()),
            Scaling::MeanStandardDeviation {
                mean,
                standard_deviation,
            } => (mean.len(), standard_deviation.len()),
        };
        (a == b).then_some(a)
    }

    /// `true` when every statistic is finite and every spread non-negative.
    pub fn is_valid(&self) -> bool {
        match self {
            Scaling::MinimumMaximum { minimum, maximum } => minimum
                .iter()
                .zip(maximum)
                .all(|(lo, hi)| lo.is_finite() && hi.is_finite() && hi >= lo),
            Scaling::MeanStandardDeviation {
                mean,
                standard_deviation,
            } => mean
                .iter()
                .zip(standard_deviation)
                .all(|(m, s)| m.is_finite() && s.is_finite() && *s >= 0.0),
        }
    }

    /// The affine map `x_s = a x + c` of column `col`.
    pub fn affine(&self, col: usize) -> (f64, f64) {
        match self {
            Scaling::MinimumMaximum { minimum, maximum } => {
                let (lo, hi) = (minimum[col], maximum[col]);
                if degenerate(hi - lo, lo.abs().max(hi.abs())) {
                    (0.0, 0.0)
                } else {
                    let a = 2.0 / (hi - lo);
                    (a, -a * lo - 1.0)
                }
            }
            Scaling::MeanStandardDeviation {
                mean,
                standard_deviation,
            } => {
                let (m, s) = (mean[col], standard_deviation[col]);
                if degenerate(s, m.abs()) {
                    (0.0, 0.0)
                } else {
                    (1.0 / s, -m / s)
                }
            }
        }
    }

    /// The inverse map of column `col`, `x = p x_s + q` (OpenNN's unscaling layer).
    /// A constant column unscales to its constant.
    pub fn inverse_affine(&self, col: usize) -> (f64, f64) {
        match self {
            Scaling::MinimumMaximum { minimum, maximum } => {
                let (lo, hi) = (minimum[col], maximum[col]);
                if degenerate(hi - lo, lo.abs().max(hi.abs())) {
                    (0.0, 0.5 * (lo + hi))
                } else {
                    (0.5 * (hi - lo), 0.5 * (hi - lo) + lo)
                }
            }
            Scaling::MeanStandardDeviation {
                mean,
                standard_deviation,
            } => {
                let (m, s) = (mean[col], standard_deviation[col]);
                if degenerate(s, m.abs()) {
                    (0.0, m)
                } else {
                    (s, m)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_maps_to_unit_interval_and_back() {
        let data = [[1.0, -3.0], [3.0, 5.0], [2.0, 1.0]];
        let s = Scaling::fit(ScalingMethod::MinimumMaximum, 3, 2, |r, c| data[r][c]);
        let (a, c) = s.affine(0);
        assert_eq!(a * 1.0 + c, -1.0);
        assert_eq!(a * 3.0 + c, 1.0);
        let (p, q) = s.inverse_affine(1);
        assert!((q - p + 3.0).abs() < 1e-15);
        assert!((p * 1.0 + q - 5.0).abs() < 1e-15);
    }

    #[test]
    fn mean_std_standardizes() {
        let data = [[1.0], [3.0]];
        let s = Scaling::fit(ScalingMethod::MeanStandardDeviation, 2, 1, |r, c| {
            data[r][c]
        });
        let (a, c) = s.affine(0);
        assert!((a * 1.0 + c + 1.0).abs() < 1e-15);
        assert!((a * 3.0 + c - 1.0).abs() < 1e-15);
    }

    #[test]
    fn constant_column_maps_to_zero() {
        let s = Scaling::fit(ScalingMethod::MinimumMaximum, 3, 1, |_, _| 2.5);
        assert_eq!(s.affine(0), (0.0, 0.0));
        assert_eq!(s.inverse_affine(0), (0.0, 2.5));
    }
}
