//! The last step of [`crate::identify`]: the PID that flew the logs, per axis, each axis
//! written into the vehicle file only when it passes its gates. Apart from the vehicle's
//! fits ([`super`]) because it needs none of them: the PID is fitted on the logged errors
//! and commands alone.

use dnnctl_frames::steps::ControlSegment;
use dnnctl_sim::params::ZCommand;
use dnnctl_sim::pid::PidGains;
use dnnctl_sim::vehicle::VehiclePid;

use super::degenerate_text;
use crate::decisions::Decisions;
use crate::gates;
use crate::pid_fit::{self, PidAxisFit};
use crate::FlightLog;

/// The PID that flew the logs, per axis: every axis fitted, each written into the vehicle's
/// PID only when it passes its gates ([`pid_gates`]); a rejected axis keeps the base's gains
/// (its reason noted as `pid.<axis>`).
pub(crate) fn pid(d: &mut Decisions<'_>, logs: &[FlightLog], period_s: f64) -> Vec<PidAxisFit> {
    let pid_segments: Vec<ControlSegment> = logs
        .iter()
        .flat_map(|l| l.pid_segments.iter().cloned())
        .collect();
    let mut pid = Vec::new();
    let base_gains = base_gains(d);
    let z_offset = match d.base.z_command() {
        ZCommand::VerticalVelocity => 0.0,
        ZCommand::Thrust => d.vehicle.get("mass_kg") * d.vehicle.get("gravity_m_s2"),
    };
    for axis in 0..3 {
        let limit = base_gains.axes[axis].integral_limit;
        let offset = if axis == 2 { z_offset } else { 0.0 };
        match pid_fit::fit_axis(&pid_segments, axis, period_s, limit, offset) {
            Ok(mut f) => {
                if let Err(why) = pid_gates(&f) {
                    d.note(format!("pid.{}", f.axis), why.clone());
                    f.rejected = Some(why);
                }
                pid.push(f);
            }
            Err(e) => d.note(
                format!("pid.{}", ["x", "y", "z"][axis]),
                degenerate_text("the error", &e),
            ),
        }
    }
    if pid.iter().any(|f| f.rejected.is_none()) {
        decide_pid(d, &pid);
    }
    pid
}

/// The gates of one PID axis: non-negative gains, the fit explains the command, and the
/// integral gain inside its scan (more than a tenth of a decade from either end: a PID with
/// no integral term gives the scan's least).
fn pid_gates(f: &PidAxisFit) -> Result<(), String> {
    if f.kp < 0.0 || f.ki < 0.0 || f.kd < 0.0 {
        return Err(format!("the fit gives a negative gain (kp {:.4}, ki {:.4}, kd {:.4}): the log's controller is not a PID on these errors", f.kp, f.ki, f.kd));
    }
    let [lo, hi] = pid_fit::KI_SCAN;
    gates::first([
        gates::fits("PID", f.quality.r2, gates::PID_MIN_R2),
        gates::inside_scan("ki (log10)", f.ki.log10(), [lo.log10(), hi.log10()], 0.1),
    ])
}

/// The base's `[pid]`, else the default gains for its vehicle (z in N on a thrust-commanded
/// one, [`PidGains::for_vehicle`]).
fn base_gains(d: &Decisions<'_>) -> PidGains {
    let mut c = dnnctl_sim::sim::SimConfig::default();
    d.base.apply(&mut c);
    d.base
        .pid
        .as_ref()
        .map_or_else(|| PidGains::for_vehicle(&c.vehicle), |p| p.gains)
}

/// The vehicle's PID: the accepted axes' fitted gains, the base's gains on the rejected axes,
/// the base's integral limits.
fn decide_pid(d: &mut Decisions<'_>, pid: &[PidAxisFit]) {
    let mut gains = base_gains(d);
    let mut parts = Vec::new();
    for f in pid {
        let i = ["x", "y", "z"]
            .iter()
            .position(|a| *a == f.axis)
            .expect("an axis");
        match &f.rejected {
            None => {
                let g = &mut gains.axes[i];
                (g.kp, g.ki, g.kd) = (f.kp, f.ki, f.kd);
                parts.push(format!("{} identified (R^2 {:.4})", f.axis, f.quality.r2));
            }
            Some(why) => parts.push(format!("{} the base's ({why})", f.axis)),
        }
    }
    for axis in ["x", "y", "z"] {
        if !pid.iter().any(|f| f.axis == axis) {
            parts.push(format!("{axis} the base's (not fitted)"));
        }
    }
    let samples = pid.first().map_or(0, |f| f.quality.samples);
    d.vehicle.pid = Some(VehiclePid {
        gains,
        source: format!(
            "u = kp e + ki sum(e) dt + kd edot per axis, {samples} samples: {}; integral limits the base's",
            parts.join("; ")
        ),
    });
}
