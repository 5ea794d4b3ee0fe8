//! The PID that flew the log: `s u = kp e + ki sum(e) dt + kd edot` per axis (`s` the axis's
//! control sign), by least squares over the steps whose command is not at its largest
//! magnitude (a saturated command says nothing about the gains).

use serde::Serialize;

use crate::lsq::{self, Degenerate, Quality};
use dnnctl_frames::steps::ControlSegment;

/// One axis's gains.
#[derive(Debug, Clone, Serialize)]
pub struct PidAxisFit {
    pub axis: &'static str,
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// Of the command.
    pub quality: Quality,
    /// Why the axis is not written into the vehicle's PID (the base's gains stand), when
    /// it fails a gate.
    pub rejected: Option<String>,
}

/// Sign of d(acceleration)/d(command) per axis (x pitch, y roll, z vertical velocity).
pub const CONTROL_SIGN: [f64; 3] = [1.0, -1.0, 1.0];

/// Integral gains scanned (log-spaced, per decade).
const KI_PER_DECADE: usize = 40;

/// The integral gains scanned: the least and the largest.
pub const KI_SCAN: [f64; 2] = [1e-4, 10.0];

/// Fits one axis. `integral_limit` is the largest magnitude of `ki sum(e) dt` the controller
/// allows (the base PID's): a heavy vehicle's hover keeps the integral at that clamp, so
/// `ki` is scanned (1e-4 to 10, log-spaced), the clamped integral term computed at each, and
/// `kp`, `kd` fitted by least squares on the rest; the `ki` of least residual wins.
/// `offset` is what the controller adds to the PID's output (the hover thrust on the z axis
/// of a thrust-commanded vehicle, else 0), taken off the command first.
pub fn fit_axis(
    segments: &[ControlSegment],
    axis: usize,
    period_s: f64,
    integral_limit: f64,
    offset: f64,
) -> Result<PidAxisFit, Degenerate> {
    let largest = segments
        .iter()
        .flat_map(|s| s.u.iter().map(|u| u[axis].abs()))
        .fold(0.0, f64::max);
    let build = |ki: f64| {
        let mut rows = Vec::new();
        let mut y = Vec::new();
        let bound = if ki > 0.0 {
            integral_limit / ki
        } else {
            f64::INFINITY
        };
        for s in segments {
            let mut integral = 0.0f64;
            for k in 0..s.t_s.len() {
                integral = (integral + s.e_m[k][axis] * period_s).clamp(-bound, bound);
                if s.u[k][axis].abs() >= 0.999 * largest {
                    continue;
                }
                rows.push(vec![s.e_m[k][axis], s.edot_m_s[k][axis]]);
                y.push(CONTROL_SIGN[axis] * (s.u[k][axis] - offset) - ki * integral);
            }
        }
        (rows, y)
    };
    let mut best: Option<(f64, f64, lsq::Solution)> = None;
    let decades = (KI_SCAN[1] / KI_SCAN[0]).log10().round() as usize;
    for i in 0..=decades * KI_PER_DECADE {
        let ki = KI_SCAN[0] * 10f64.powf(i as f64 / KI_PER_DECADE as f64);
        let (rows, y) = build(ki);
        let s = lsq::solve(&rows, &y)?;
        let ssr: f64 = s.residual.iter().map(|r| r * r).sum();
        if best.as_ref().is_none_or(|b| ssr < b.0) {
            best = Some((ssr, ki, s));
        }
    }
    let (_, ki, s) = best.expect("at least one ki scanned");
    // R^2 of the command itself (the scan's target has the integral term taken out).
    let (_, y0) = build(0.0);
    let mean = y0.iter().sum::<f64>() / y0.len().max(1) as f64;
    let ss_tot: f64 = y0.iter().map(|v| (v - mean) * (v - mean)).sum();
    let ss_res: f64 = s.residual.iter().map(|r| r * r).sum();
    let mut quality = s.quality;
    quality.r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        0.0
    };
    Ok(PidAxisFit {
        axis: ["x", "y", "z"][axis],
        kp: s.x[0],
        ki,
        kd: s.x[1],
        quality,
        rejected: None,
    })
}
