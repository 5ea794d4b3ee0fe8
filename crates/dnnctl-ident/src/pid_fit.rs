//! The PID that flew the log: `s u = kp e + ki sum(e) dt + kd edot` per axis (`s` the axis's
//! control sign), by least squares over the steps whose command is not at its largest
//! magnitude (a saturated command says nothing about the gains). The integral is rebuilt as
//! the controller keeps it: clamped, and held while the command is saturated and the error
//! pushes it further (conditional integration; without it a vertical axis whose command
//! saturates in climbs gave ki 0.35, kp 0.89, kd 0.27 for the true 0.1, 1.0, 0.2).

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

/// Whether a saturated command's integration is held: the error (times the control sign)
/// drives the output, `output` (the command less its offset), further the way it is
/// saturated. The controller's conditional integration (`dnnctl_sim::pid::Pid`, PX4's and
/// most autopilots' anti-windup): the integral does not grow while the output is at its limit.
fn pushes_further(signed_error: f64, output: f64) -> bool {
    signed_error != 0.0 && signed_error.signum() == output.signum()
}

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
                let e = s.e_m[k][axis];
                let saturated = s.u[k][axis].abs() >= 0.999 * largest;
                let candidate = (integral + e * period_s).clamp(-bound, bound);
                if !(saturated && pushes_further(CONTROL_SIGN[axis] * e, s.u[k][axis] - offset)) {
                    integral = candidate;
                }
                if saturated {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical PID (kp 1, ki 0.1, kd 0.2, integral term within 0.3) whose command
    /// saturates at 0.8 m/s with conditional integration, as `dnnctl_sim::pid::Pid` flies:
    /// the fit gives its gains back (an always-integrating fit did not).
    #[test]
    fn a_saturating_axis_with_conditional_integration_gives_its_gains() {
        let (kp, ki, kd, limit, u_max, dt) = (1.0, 0.1, 0.2, 0.3, 0.8, 0.01);
        let mut s = ControlSegment::default();
        let mut integral = 0.0f64;
        for k in 0..6000 {
            let t = k as f64 * dt;
            let e = 0.25 + 0.5 * (0.3 * t).sin() + 0.3 * (1.1 * t).sin();
            let edot = 0.15 * (0.3 * t).cos() + 0.33 * (1.1 * t).cos();
            let candidate = (integral + e * dt).clamp(-limit / ki, limit / ki);
            let wanted = kp * e + ki * candidate + kd * edot;
            if !(wanted.abs() > u_max && wanted.signum() == e.signum()) {
                integral = candidate;
            }
            let u = (kp * e + ki * integral + kd * edot).clamp(-u_max, u_max);
            s.t_s.push(t);
            s.e_m.push([0.0, 0.0, e]);
            s.edot_m_s.push([0.0, 0.0, edot]);
            s.u.push([0.0, 0.0, u]);
        }
        assert!(s.u.iter().filter(|u| u[2] >= u_max).count() > 300);
        let f = fit_axis(&[s], 2, dt, limit, 0.0).unwrap();
        assert!((f.ki - ki).abs() <= 0.05 * ki, "{f:?}");
        assert!((f.kp - kp).abs() <= 0.01 * kp, "{f:?}");
        assert!((f.kd - kd).abs() <= 0.01 * kd, "{f:?}");
    }
}
