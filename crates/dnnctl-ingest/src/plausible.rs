//! Plausibility checks of one log after resampling: numbers that read fine but are probably
//! wrong (a unit or a frame mapped wrongly). Each gives a warning in the summary and the
//! manifest; none is an error, since a log may really be like that. The pitch and roll
//! commands are held to a tilt limit ([`TiltLimit`]): the vehicle's when the caller gives one
//! (`ingest --vehicle FILE`), else the built-in vehicle's 25 degrees; the warning says which.

use crate::resample::Resampled;
use crate::series::{LogSeries, ZCommandKind};
use dnnctl_nn::zcommand::ZCommand;

/// dnnctl's command limits (the vehicle of `dnnctl-sim`, `VehicleParams::default()`): 25
/// degrees of tilt per axis, 1 m/s vertical speed (a vertical-velocity z command only: a
/// thrust, [`z_is_thrust`], is not held to it).
pub const MAX_TILT_RAD: f64 = 25.0 * std::f64::consts::PI / 180.0;
pub const MAX_VERTICAL_SPEED_M_S: f64 = 1.0;
/// The tilt limit the pitch and roll commands are held to, and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct TiltLimit {
    pub rad: f64,
    /// Where the limit came from, as the warning says it ("the vehicle file x.toml's
    /// max_tilt_rad").
    pub source: String,
}

impl Default for TiltLimit {
    /// The built-in vehicle's, [`MAX_TILT_RAD`].
    fn default() -> Self {
        TiltLimit {
            rad: MAX_TILT_RAD,
            source: "the built-in vehicle's; ingest --vehicle FILE holds them to your \
                     vehicle's max_tilt_rad"
                .into(),
        }
    }
}

/// Errors beyond this look like a unit or frame mix-up (mm as m, NED as ENU), m.
pub const MAX_PLAUSIBLE_ERROR_M: f64 = 3.0;

fn max_abs(it: impl Iterator<Item = f64>) -> f64 {
    it.fold(0.0, |m, x| m.max(x.abs()))
}

/// What the log's z command is: as it declares, else by [`z_is_thrust`] on its commands.
pub fn z_command_of(series: &LogSeries) -> ZCommand {
    if z_is_thrust(series.z_command, series.command.u.iter().map(|u| u[2])) {
        ZCommand::Thrust
    } else {
        ZCommand::VerticalVelocity
    }
}

/// Whether the z commands `z` are a thrust (newtons or normalised), to which the
/// vertical-velocity limit does not apply: as the log declares, else when every one is
/// positive. A flight's vertical-velocity command takes both signs (its PID answers noise
/// about the reference's height); a rotor's collective thrust is never below zero, and in
/// flight never zero.
pub fn z_is_thrust(kind: ZCommandKind, mut z: impl Iterator<Item = f64>) -> bool {
    match kind {
        ZCommandKind::Thrust => true,
        ZCommandKind::VerticalVelocity => false,
        ZCommandKind::Undeclared => {
            let mut any = false;
            z.all(|u| {
                any = true;
                u > 0.0
            }) && any
        }
    }
}

/// The warnings for one log, its pitch and roll commands held to `tilt`.
pub fn warnings(series: &LogSeries, r: &Resampled, tilt: &TiltLimit) -> Vec<String> {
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
        } else if m > tilt.rad {
            out.push(format!(
                "the {name} command reaches {m:.3} rad ({:.1} degrees), beyond the tilt limit of \
                 {:.3} rad ({:.1} degrees, {}); if the column is in degrees, give the column \
                 unit = \"deg\" in the mapping",
                m.to_degrees(),
                tilt.rad,
                tilt.rad.to_degrees(),
                tilt.source
            ));
        }
    }
    let mz = max_abs(steps().map(|u| u[2]));
    if mz > MAX_VERTICAL_SPEED_M_S && !z_is_thrust(series.z_command, steps().map(|u| u[2])) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_z_command_is_a_thrust_as_declared_else_when_positive_at_every_step() {
        let thrust = [22.1, 22.6, 23.0];
        let velocity = [0.4, -1.5, 2.0];
        let k = |kind, z: &[f64]| z_is_thrust(kind, z.iter().copied());
        assert!(k(ZCommandKind::Undeclared, &thrust));
        assert!(!k(ZCommandKind::Undeclared, &velocity));
        assert!(!k(ZCommandKind::Undeclared, &[0.3, 0.0, 0.2]));
        assert!(!k(ZCommandKind::Undeclared, &[]));
        assert!(!k(ZCommandKind::VerticalVelocity, &thrust));
        assert!(k(ZCommandKind::Thrust, &velocity));
    }
}
