//! Linear least squares with faer: QR for the solution, the singular values for the
//! conditioning (a fit whose columns are nearly dependent is refused, not reported), and
//! the fit's quality. Also instrumental variables ([`solve_instrumented`]), for a fit whose
//! regressors carry the same noise as its target (a closed loop's measured states).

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
    let norms = column_norms(rows, p)?;
    let a = Mat::from_fn(n, p, |i, j| rows[i][j] / norms[j]);
    let condition = condition_of(&a)?;
    let b = Mat::from_fn(n, 1, |i, _| y[i]);
    let z = a.qr().solve_lstsq(&b);
    let x: Vec<f64> = (0..p).map(|j| z[(j, 0)] / norms[j]).collect();
    Ok(with_x(rows, y, x, condition))
}

/// Solves `A x = y` for `A` given by rows by instrumental variables: `x = (Z' A)^-1 Z' y`,
/// with `Z` (`instruments`, one row per row of `A`, as many columns) correlated with `A` but
/// not with the noise of `A` and `y`, which biases least squares (errors in variables).
/// The quality is [`solve`]'s of `A` with this `x` (R^2 and residual of `A x - y`, the
/// condition of `A`); refused as ill-conditioned when `Z' A`, column-scaled, is.
pub fn solve_instrumented(
    rows: &[Vec<f64>],
    instruments: &[Vec<f64>],
    y: &[f64],
) -> Result<Solution, Degenerate> {
    let ols = solve(rows, y)?;
    let p = ols.x.len();
    let z_norms = column_norms(instruments, p)?;
    let a_norms = column_norms(rows, p)?;
    let m = Mat::from_fn(p, p, |i, j| {
        let s: f64 = instruments.iter().zip(rows).map(|(z, a)| z[i] * a[j]).sum();
        s / (z_norms[i] * a_norms[j])
    });
    condition_of(&m)?;
    let b = Mat::from_fn(p, 1, |i, _| {
        instruments
            .iter()
            .zip(y)
            .map(|(z, yi)| z[i] * yi)
            .sum::<f64>()
            / z_norms[i]
    });
    let sol = m.qr().solve_lstsq(&b);
    let x: Vec<f64> = (0..p).map(|j| sol[(j, 0)] / a_norms[j]).collect();
    Ok(with_x(rows, y, x, ols.quality.condition))
}

/// The Euclidean norm of each of the `p` columns of `rows`; a zero (or non-finite) column
/// is refused, naming it.
fn column_norms(rows: &[Vec<f64>], p: usize) -> Result<Vec<f64>, Degenerate> {
    let norms: Vec<f64> = (0..p)
        .map(|j| rows.iter().map(|r| r[j] * r[j]).sum::<f64>().sqrt())
        .collect();
    match norms.iter().position(|v| !v.is_finite() || *v <= 0.0) {
        Some(j) => Err(Degenerate::IllConditioned {
            condition: f64::INFINITY,
            column: Some(j),
        }),
        None => Ok(norms),
    }
}

/// The condition number of `a` (largest over least singular value), refused above
/// [`MAX_CONDITION`].
fn condition_of(a: &Mat<f64>) -> Result<f64, Degenerate> {
    let sv = a
        .singular_values()
        .map_err(|_| Degenerate::IllConditioned {
            condition: f64::INFINITY,
            column: None,
        })?;
    let condition = sv[0] / sv[sv.len() - 1];
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(Degenerate::IllConditioned {
            condition,
            column: None,
        });
    }
    Ok(condition)
}

/// The solution `x` of `rows x = y` with its residual and quality (`condition` of `rows`).
fn with_x(rows: &[Vec<f64>], y: &[f64], x: Vec<f64>, condition: f64) -> Solution {
    let n = rows.len();
    let residual: Vec<f64> = rows
        .iter()
        .zip(y)
        .map(|(r, yi)| yi - r.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>())
        .collect();
    let mean = y.iter().sum::<f64>() / n as f64;
    let ss_tot: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
    let ss_res: f64 = residual.iter().map(|v| v * v).sum();
    Solution {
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
    }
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

    /// Uniform in [-1, 1), deterministic (a 64-bit LCG's top bits).
    fn noise(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// A regressor measured with noise: least squares' slope is attenuated (errors in
    /// variables), the instrumented one (the noise-free signal as instrument) is not; a zero
    /// instrument column is refused.
    #[test]
    fn instruments_remove_the_bias_of_a_noisy_regressor() {
        let mut state = 7u64;
        let signal: Vec<f64> = (0..2000).map(|i| (0.01 * i as f64).sin()).collect();
        let rows: Vec<Vec<f64>> = signal
            .iter()
            .map(|s| vec![1.0, s + 0.8 * noise(&mut state)])
            .collect();
        let y: Vec<f64> = signal.iter().map(|s| 1.0 + 2.0 * s).collect();
        let z: Vec<Vec<f64>> = signal.iter().map(|s| vec![1.0, *s]).collect();
        let ols = solve(&rows, &y).unwrap();
        assert!(ols.x[1] < 1.8, "{:?}", ols.x);
        let iv = solve_instrumented(&rows, &z, &y).unwrap();
        assert!((iv.x[1] - 2.0).abs() < 0.05, "{:?}", iv.x);
        assert!((iv.x[0] - 1.0).abs() < 0.05, "{:?}", iv.x);
        assert_eq!(iv.quality.samples, 2000);
        let zero: Vec<Vec<f64>> = z.iter().map(|r| vec![r[0], 0.0]).collect();
        assert!(matches!(
            solve_instrumented(&rows, &zero, &y),
            Err(Degenerate::IllConditioned {
                column: Some(1),
                ..
            })
        ));
    }
}
