//! Linear least squares with faer: QR for the solution, the singular values for the
//! conditioning (a fit whose columns are nearly dependent is refused, not reported), and
//! the fit's quality.

use faer::prelude::SolveLstsq;
use faer::Mat;
use serde::Serialize;

/// Largest accepted condition number of the (column-scaled) design matrix: beyond it the
/// columns are so nearly dependent that the data cannot tell the parameters apart.
pub const MAX_CONDITION: f64 = 1e6;

/// How good a least-squares fit is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quality {
    /// Coefficient of determination of the fitted quantity.
    pub r2: f64,
    /// Standard deviation of the residual, in the fitted quantity's unit.
    pub residual_std: f64,
    pub samples: usize,
    /// Condition number of the design matrix with unit-norm columns.
    pub condition: f64,
}

/// A solved fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub x: Vec<f64>,
    pub quality: Quality,
    pub residual: Vec<f64>,
}

/// Why a fit has no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum Degenerate {
    /// Fewer rows than ten per parameter.
    TooFewSamples { samples: usize, parameters: usize },
    /// A column is zero (no excitation at all) or the columns are nearly dependent.
    IllConditioned {
        condition: f64,
        column: Option<usize>,
    },
}

/// Solves `min |A x - y|` for `A` given by rows.
pub fn solve(rows: &[Vec<f64>], y: &[f64]) -> Result<Solution, Degenerate> {
    let n = rows.len();
    let p = rows.first().map_or(0, Vec::len);
    if n < 10 * p.max(1) {
        return Err(Degenerate::TooFewSamples {
            samples: n,
            parameters: p,
        });
    }
    let norms: Vec<f64> = (0..p)
        .map(|j| rows.iter().map(|r| r[j] * r[j]).sum::<f64>().sqrt())
        .collect();
    if let Some(j) = norms.iter().position(|v| !v.is_finite() || *v <= 0.0) {
        return Err(Degenerate::IllConditioned {
            condition: f64::INFINITY,
            column: Some(j),
        });
    }
    let a = Mat::from_fn(n, p, |i, j| rows[i][j] / norms[j]);
    let sv = a
        .singular_values()
        .map_err(|_| Degenerate::IllConditioned {
            condition: f64::INFINITY,
            column: None,
        })?;
    let condition = sv[0] / sv[p - 1];
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(Degenerate::IllConditioned {
            condition,
            column: None,
        });
    }
    let b = Mat::from_fn(n, 1, |i, _| y[i]);
    let z = a.qr().solve_lstsq(&b);
    let x: Vec<f64> = (0..p).map(|j| z[(j, 0)] / norms[j]).collect();
    let residual: Vec<f64> = rows
        .iter()
        .zip(y)
        .map(|(r, yi)| yi - r.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>())
        .collect();
    let mean = y.iter().sum::<f64>() / n as f64;
    let ss_tot: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
    let ss_res: f64 = residual.iter().map(|v| v * v).sum();
    Ok(Solution {
        x,
        quality: Quality {
            r2: if ss_tot > 0.0 {
                1.0 - ss_res / ss_tot
            } else {
                0.0
            },
            residual_std: (ss_res / n as f64).sqrt(),
            samples: n,
            condition,
        },
        residual,
    })
}

/// Standard deviation of `v`.
pub fn std(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_line_and_refuses_dependent_columns() {
        let rows: Vec<Vec<f64>> = (0..100).map(|i| vec![1.0, i as f64]).collect();
        let y: Vec<f64> = (0..100).map(|i| 2.0 + 0.5 * i as f64).collect();
        let s = solve(&rows, &y).unwrap();
        assert!((s.x[0] - 2.0).abs() < 1e-9 && (s.x[1] - 0.5).abs() < 1e-12);
        assert!((s.quality.r2 - 1.0).abs() < 1e-12);
        let rows: Vec<Vec<f64>> = (0..100).map(|i| vec![i as f64, 2.0 * i as f64]).collect();
        assert!(matches!(
            solve(&rows, &y),
            Err(Degenerate::IllConditioned { .. })
        ));
        let rows: Vec<Vec<f64>> = (0..100).map(|_| vec![0.0]).collect();
        assert!(matches!(
            solve(&rows, &y),
            Err(Degenerate::IllConditioned {
                column: Some(0),
                ..
            })
        ));
    }
}
