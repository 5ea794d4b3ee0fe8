//! Plausibility checks of one log after resampling: numbers that read fine but are probably
//! wrong (a unit or a frame mapped wrongly). Each gives a warning in the summary and the
//! manifest; none is an error, since a log may really be like that.

use crate::resample::Resampled;
use crate::series::LogSeries;

/// dnnctl's command limits (the vehicle of `dnnctl-sim`, `VehicleParams::default()`): 25
/// degrees of tilt per axis, 1 m/s vertical speed.
pub const MAX_TILT_RAD: f64 = 25.0 * std::f64::consts::PI / 180.0;
pub const MAX_VERTICAL_SPEED_M_S: f64 = 1.0;
/// Errors beyond this look like a unit or frame mix-up (mm as m, NED as ENU), m.
pub const MAX_PLAUSIBLE_ERROR_M: f64 = 3.0;

fn max_abs(it: impl Iterator<Item = f64>) -> f64 {
    it.fold(0.0, |m, x| m.max(x.abs()))
}

/// The warnings for one log.
pub fn warnings(series: &LogSeries, r: &Resampled) -> Vec<String> {
    let mut out = Vec::new();
    let steps = || r.segments.iter().flat_map(|s| s.u.iter());
    let names = ["pitch (x axis)", "roll (y axis)"];
    for (a, name) in names.iter().enumerate() {
        let m = max_abs(steps().map(|u| u[a]));
        if m > std::f64::consts::FRAC_PI_2 {
            out.push(format!(
                "the {name} command reaches {m:.3} rad ({:.0} degrees): degrees read as \
                 radians? (give the column unit = \"deg\" in the mapping)",
                m.to_degrees()
            ));
        } else if m > MAX_TILT_RAD {
            out.push(format!(
                "the {name} command reaches {m:.3} rad, beyond dnnctl's limit of {MAX_TILT_RAD:.3} \
                 rad (25 degrees); if the column is in degrees, give the column unit = \"deg\" \
                 in the mapping"
            ));
        }
    }
    let mz = max_abs(steps().map(|u| u[2]));
    if mz > MAX_VERTICAL_SPEED_M_S {
        out.push(format!(
            "the vertical-velocity command reaches {mz:.3} m/s, beyond dnnctl's limit of \
             {MAX_VERTICAL_SPEED_M_S} m/s"
        ));
    }
    let me = max_abs(
        r.segments
            .iter()
            .flat_map(|s| s.e_m.iter().flat_map(|e| e.iter().copied())),
    );
    if me > MAX_PLAUSIBLE_ERROR_M {
        out.push(format!(
            "a position error reaches {me:.2} m (more than {MAX_PLAUSIBLE_ERROR_M} m): a unit or \
             frame mismatch (mm as m, NED as ENU) or a reference from another frame?"
        ));
    }
    if series.pose.yaw_rad.is_none() && !series.warnings.iter().any(|w| w.contains("taken as 0")) {
        out.push(format!(
            "the pose ({}, {}) has no orientation: yaw is unavailable and taken as 0, so the \
             errors are in the world frame, not the heading frame",
            series.roles[0].source, series.roles[0].schema
        ));
    }
    if let Some(y) = &series.pose.yaw_rad {
        let m = max_abs(y.iter().copied());
        if m > std::f64::consts::TAU + 0.5 {
            out.push(format!(
                "the yaw reaches {m:.1} rad: degrees read as radians? (give the column unit = \
                 \"deg\" in the mapping)"
            ));
        }
    }
    out
}
