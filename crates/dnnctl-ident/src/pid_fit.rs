//! The PID that flew the log: `s u = kp e + ki sum(e) dt + kd edot` per axis (`s` the axis's
//! control sign), by least squares over the steps whose command is not at its largest
//! magnitude (a saturated command says nothing about the gains).

use serde::Serialize;

use crate::lsq::{self, Degenerate, Quality};

/// The controller's view at the control steps of one run without gaps: heading-frame error
/// and error rate, and the command.
#[derive(Debug, Clone, Default)]
pub struct PidSegment {
    pub t_s: Vec<f64>,
    pub e_m: Vec<[f64; 3]>,
    pub edot_m_s: Vec<[f64; 3]>,
    pub u: Vec<[f64; 3]>,
}

/// One axis's gains.
#[derive(Debug, Clone, Serialize)]
pub struct PidAxisFit {
    pub axis: &'static str,
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// Of the command.
    pub quality: Quality,
}

/// Sign of d(acceleration)/d(command) per axis (x pitch, y roll, z vertical velocity).
pub const CONTROL_SIGN: [f64; 3] = [1.0, -1.0, 1.0];

/// Refits after the first with the integral clamped as the controller clamps it.
const ITERATIONS: usize = 4;

/// Fits one axis. `integral_limit` is the largest magnitude of `ki sum(e) dt` the controller
/// allows (the base PID's): the integral is recomputed with that clamp at the gain of the
/// previous fit, so that a saturated integral (a heavy vehicle's hover) does not bias the
/// gains.
pub fn fit_axis(
    segments: &[PidSegment],
    axis: usize,
    period_s: f64,
    integral_limit: f64,
) -> Result<PidAxisFit, Degenerate> {
    let largest = segments
        .iter()
        .flat_map(|s| s.u.iter().map(|u| u[axis].abs()))
        .fold(0.0, f64::max);
    let build = |ki: Option<f64>| {
        let mut rows = Vec::new();
        let mut y = Vec::new();
        let bound = match ki {
            Some(ki) if ki > 0.0 => integral_limit / ki,
            _ => f64::INFINITY,
        };
        for s in segments {
            let mut integral = 0.0f64;
            for k in 0..s.t_s.len() {
                integral = (integral + s.e_m[k][axis] * period_s).clamp(-bound, bound);
                if s.u[k][axis].abs() >= 0.999 * largest {
                    continue;
                }
                rows.push(vec![s.e_m[k][axis], integral, s.edot_m_s[k][axis]]);
                y.push(CONTROL_SIGN[axis] * s.u[k][axis]);
            }
        }
        (rows, y)
    };
    let (rows, y) = build(None);
    let mut s = lsq::solve(&rows, &y)?;
    for _ in 0..ITERATIONS {
        let (rows, y) = build(Some(s.x[1]));
        match lsq::solve(&rows, &y) {
            Ok(next) if next.quality.r2 >= s.quality.r2 => s = next,
            _ => break,
        }
    }
    Ok(PidAxisFit {
        axis: ["x", "y", "z"][axis],
        kp: s.x[0],
        ki: s.x[1],
        kd: s.x[2],
        quality: s.quality,
    })
}
