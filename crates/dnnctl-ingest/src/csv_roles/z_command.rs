//! The z command of a CSV flight as `[csv] z_command` declares it: its kind (which the
//! plausibility warnings follow), its scale (a normalised throttle read in N with the hover
//! values by the ULog reader's own [`crate::ulog::throttle`], so that both formats read a
//! throttle alike) and the name the manifest gives its field. A declared thrust below zero or
//! a throttle outside 0 to 1 is refused: a sign or a scale is mapped wrongly (a NED
//! `thrust_body[2]`, a percentage), and the nets would learn it silently.

use std::path::Path;

use crate::mapping::{CsvMapping, CsvZCommand};
use crate::series::{AssumedHover, CommandSeries, PoseSeries, ZCommandKind};
use crate::ulog::throttle;
use crate::IngestError;

/// The z command read as declared: its kind and the hover a throttle was scaled to N by
/// (`LogSeries::assumed_hover`), with `field` (the manifest's name of the z column) renamed
/// to say the unit and the scale, and the throttle's warning added.
pub(super) fn read_z(
    map: &CsvMapping,
    path: &Path,
    pose: &PoseSeries,
    command: &mut CommandSeries,
    field: &mut String,
    warnings: &mut Vec<String>,
) -> Result<(ZCommandKind, Option<AssumedHover>), IngestError> {
    let Some(declared) = map.z_command else {
        return Ok((ZCommandKind::Undeclared, None));
    };
    let err = |what: String| IngestError::csv(path, 0, Some(field.clone()), what);
    match declared {
        CsvZCommand::VerticalVelocity => {
            *field = format!("{field} (m/s up)");
            Ok((ZCommandKind::VerticalVelocity, None))
        }
        CsvZCommand::Thrust => {
            check_range(command, declared, f64::INFINITY).map_err(err)?;
            *field = format!("{field} (N)");
            Ok((ZCommandKind::Thrust, None))
        }
        CsvZCommand::Throttle => {
            check_range(command, declared, 1.0).map_err(err)?;
            let read = throttle::read_thrust(map.hover_keys(), pose, command).map_err(err)?;
            *field = read.field(field);
            warnings.push(read.warning(field));
            Ok((ZCommandKind::Thrust, read.assumed_hover()))
        }
    }
}

/// An error at the first step whose z command is outside `[0, max]`, naming the time and the
/// likely mistake.
fn check_range(command: &CommandSeries, kind: CsvZCommand, max: f64) -> Result<(), String> {
    let bad = command
        .t_s
        .iter()
        .zip(&command.u)
        .find(|(_, u)| !(0.0..=max).contains(&u[2]));
    let Some((t, u)) = bad else {
        return Ok(());
    };
    let expected = match kind {
        CsvZCommand::Throttle => {
            "a normalised throttle from 0 to 1 (a percentage takes [csv.fields] scale = 0.01; \
             a NED thrust_body[2] sign = -1)"
        }
        _ => {
            "a collective thrust of at least 0 N (a NED thrust_body[2] takes [csv.fields] \
              sign = -1)"
        }
    };
    Err(format!(
        "csv.z_command = \"{}\" but the z command is {} at t = {t} s (after the column's \
         transform): expected {expected}",
        kind.name(),
        u[2]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(z: &[f64]) -> CommandSeries {
        CommandSeries {
            t_s: (0..z.len()).map(|i| i as f64 * 0.02).collect(),
            u: z.iter().map(|&z| [0.0, 0.0, z]).collect(),
        }
    }

    fn map(kind: CsvZCommand, extra: (Option<f64>, Option<f64>)) -> CsvMapping {
        CsvMapping {
            z_command: Some(kind),
            hover_throttle: extra.0,
            hover_thrust_n: extra.1,
            ..CsvMapping::fly()
        }
    }

    type Read = (ZCommandKind, Option<AssumedHover>, String);

    fn read(m: &CsvMapping, c: &mut CommandSeries) -> Result<Read, String> {
        let mut field = "thr".to_string();
        let mut warnings = Vec::new();
        let pose = PoseSeries::default();
        read_z(m, Path::new("f.csv"), &pose, c, &mut field, &mut warnings)
            .map(|(k, h)| (k, h, field))
            .map_err(|e| e.to_string())
    }

    #[test]
    fn a_declared_throttle_is_read_in_newtons_and_named_with_its_scale() {
        let mut c = command(&[0.4, 0.5]);
        let m = map(CsvZCommand::Throttle, (Some(0.4), Some(20.0)));
        let (kind, hover, field) = read(&m, &mut c).unwrap();
        assert_eq!(kind, ZCommandKind::Thrust);
        assert_eq!(field, "thr / 0.4 * 20 N");
        assert!((c.u[1][2] - 25.0).abs() < 1e-12);
        let scaled_by = AssumedHover {
            hover_throttle: 0.4,
            hover_thrust_n: 20.0,
        };
        assert_eq!(hover, Some(scaled_by));
        let mut c = command(&[-1.0, 2.0]);
        let (kind, hover, field) =
            read(&map(CsvZCommand::VerticalVelocity, (None, None)), &mut c).unwrap();
        assert_eq!(
            (kind, hover, field.as_str()),
            (ZCommandKind::VerticalVelocity, None, "thr (m/s up)")
        );
        let (kind, hover, _) = read(&CsvMapping::fly(), &mut c).unwrap();
        assert_eq!((kind, hover), (ZCommandKind::Undeclared, None));
    }

    /// A thrust in N and a throttle left normalised (no `hover_thrust_n`) assume no hover.
    #[test]
    fn only_a_throttle_scaled_to_newtons_assumes_a_hover() {
        let mut c = command(&[19.6, 20.1]);
        let (kind, hover, field) = read(&map(CsvZCommand::Thrust, (None, None)), &mut c).unwrap();
        assert_eq!(
            (kind, hover, field.as_str()),
            (ZCommandKind::Thrust, None, "thr (N)")
        );
        let mut c = command(&[0.4, 0.5]);
        let (kind, hover, field) =
            read(&map(CsvZCommand::Throttle, (Some(0.4), None)), &mut c).unwrap();
        assert_eq!(
            (kind, hover, field.as_str()),
            (ZCommandKind::Thrust, None, "thr (normalised)")
        );
        assert_eq!(c.u[1][2], 0.5);
    }

    #[test]
    fn a_negative_thrust_or_a_throttle_beyond_one_is_refused_at_its_time() {
        let e = read(
            &map(CsvZCommand::Thrust, (None, None)),
            &mut command(&[19.6, -19.6]),
        )
        .unwrap_err();
        assert!(
            e.contains("f.csv") && e.contains("-19.6 at t = 0.02 s"),
            "{e}"
        );
        let e = read(
            &map(CsvZCommand::Throttle, (Some(0.4), None)),
            &mut command(&[42.0]),
        )
        .unwrap_err();
        assert!(e.contains("scale = 0.01") && e.contains("thr"), "{e}");
    }
}
