//! A ULog's collective thrust as a z command. PX4 logs `vehicle_attitude_setpoint.thrust_body`
//! normalised (`-thrust_body[2]` from 0 to 1, up being negative in NED), not in newtons; a
//! thrust-commanded vehicle file takes newtons. With the thrust of a hover in N
//! (`[ulog] hover_thrust_n`, the vehicle's mass times gravity) and the normalised thrust of a
//! hover (`[ulog] hover_throttle`, PX4's `MPC_THR_HOVER`; else estimated here from the log's
//! near-hover steps) the thrust is read in N, `throttle / hover_throttle * hover_thrust_n`
//! (PX4's own thrust model between 0 and full throttle is close to linear once
//! `THR_MDL_FAC` is set); without `hover_thrust_n` it stays normalised, with the hover
//! estimate reported so that the user can tell the scale. A CSV's `[csv] z_command =
//! "throttle"` is read here too, with the `[csv]` table's keys of the same names
//! ([`HoverKeys`]).

use crate::mapping::{CsvMapping, UlogMapping};
use crate::series::{AssumedHover, CommandSeries, PoseSeries};

/// Near-hover steps: vertical speed below this, m/s, ...
const HOVER_VZ_M_S: f64 = 0.1;
/// ... and commanded pitch and roll below this, rad.
const HOVER_TILT_RAD: f64 = 0.1;
/// Fewest near-hover steps an estimate is taken from.
const MIN_HOVER_STEPS: usize = 50;

/// The hover keys of one mapping table (`[ulog]` or `[csv]`), and the table's name, which
/// the errors and warnings name the keys by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverKeys {
    pub table: &'static str,
    pub hover_throttle: Option<f64>,
    pub hover_thrust_n: Option<f64>,
}

impl UlogMapping {
    pub fn hover_keys(&self) -> HoverKeys {
        HoverKeys {
            table: "ulog",
            hover_throttle: self.hover_throttle,
            hover_thrust_n: self.hover_thrust_n,
        }
    }
}

impl CsvMapping {
    pub fn hover_keys(&self) -> HoverKeys {
        HoverKeys {
            table: "csv",
            hover_throttle: self.hover_throttle,
            hover_thrust_n: self.hover_thrust_n,
        }
    }
}

/// Where the hover throttle came from.
#[derive(Debug, Clone, PartialEq)]
pub enum HoverSource {
    Mapping,
    /// Estimated: the median over this many near-hover steps.
    Estimated(usize),
}

/// How the thrust z command was read.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustRead {
    /// The normalised thrust of a hover, when known.
    pub hover_throttle: Option<(f64, HoverSource)>,
    /// The scale to newtons (`hover_thrust_n`), when asked for.
    pub hover_thrust_n: Option<f64>,
    /// Why no hover throttle could be estimated, when none could.
    pub no_estimate: Option<String>,
    /// The mapping table the keys are in (`ulog` or `csv`).
    pub table: &'static str,
}

impl ThrustRead {
    /// The command's field as the manifest names it.
    pub fn field(&self, raw: &str) -> String {
        match (self.hover_throttle.as_ref(), self.hover_thrust_n) {
            (Some((h, _)), Some(n)) => format!("{raw} / {h} * {n} N"),
            _ => format!("{raw} (normalised)"),
        }
    }

    /// The hover the thrust was scaled to N by, when it was (a hover throttle and
    /// `hover_thrust_n` both known): what [`crate::series::LogSeries::assumed_hover`] records.
    pub fn assumed_hover(&self) -> Option<AssumedHover> {
        let (hover_throttle, _) = self.hover_throttle.as_ref()?;
        Some(AssumedHover {
            hover_throttle: *hover_throttle,
            hover_thrust_n: self.hover_thrust_n?,
        })
    }

    /// The warning that says what the z command is, with the hover value and its source.
    pub fn warning(&self, field: &str) -> String {
        let t = self.table;
        let hover = match &self.hover_throttle {
            Some((h, HoverSource::Mapping)) => format!("hover throttle {h} ({t}.hover_throttle)"),
            Some((h, HoverSource::Estimated(n))) => format!(
                "hover throttle {h:.4} estimated as the median over {n} near-hover steps (|vz| < \
                 {HOVER_VZ_M_S} m/s, commanded tilt < {HOVER_TILT_RAD} rad; set \
                 {t}.hover_throttle, PX4's MPC_THR_HOVER, to give it)"
            ),
            None => format!(
                "no hover throttle: {}",
                self.no_estimate.as_deref().unwrap_or("not estimated")
            ),
        };
        match self.hover_thrust_n {
            Some(n) => format!(
                "the z command is the collective thrust in N, {field}: the normalised thrust \
                 scaled by the hover thrust {n} N ({t}.hover_thrust_n) over the {hover}"
            ),
            None => format!(
                "the z command is the collective thrust {field}, normalised (0 to 1), not N nor \
                 a vertical velocity in m/s; {hover}; set {t}.hover_thrust_n (the vehicle's \
                 mass times gravity) to read it in N"
            ),
        }
    }
}

/// An error naming the key when the mapping's hover values are out of range.
pub fn check_mapping(m: HoverKeys) -> Result<(), String> {
    let t = m.table;
    if let Some(h) = m.hover_throttle {
        if !(h.is_finite() && h > 0.0 && h <= 1.0) {
            return Err(format!(
                "{t}.hover_throttle = {h}: expected the normalised thrust of a hover, in (0, 1]"
            ));
        }
    }
    if let Some(n) = m.hover_thrust_n {
        if !(n.is_finite() && n > 0.0 && n <= 1e4) {
            return Err(format!(
                "{t}.hover_thrust_n = {n}: expected the thrust of a hover in N, in (0, 10000]"
            ));
        }
    }
    Ok(())
}

/// The thrust z command (`command.u[_][2]`, normalised) read as the mapping asks: scaled to
/// N when `hover_thrust_n` is given (an error when no hover throttle is given or can be
/// estimated), else left normalised.
pub fn read_thrust(
    m: HoverKeys,
    pose: &PoseSeries,
    command: &mut CommandSeries,
) -> Result<ThrustRead, String> {
    let (hover, no_estimate) = match m.hover_throttle {
        Some(h) => (Some((h, HoverSource::Mapping)), None),
        None => match estimate_hover(pose, command) {
            Ok((h, n)) => (Some((h, HoverSource::Estimated(n))), None),
            Err(why) => (None, Some(why)),
        },
    };
    if let Some(n) = m.hover_thrust_n {
        let Some((h, _)) = hover else {
            let t = m.table;
            return Err(format!(
                "the thrust is to be read in N ({t}.hover_thrust_n) but no hover throttle is \
                 given ({t}.hover_throttle) and none can be estimated: {}",
                no_estimate.unwrap_or_default()
            ));
        };
        for u in &mut command.u {
            u[2] *= n / h;
        }
    }
    Ok(ThrustRead {
        hover_throttle: hover,
        hover_thrust_n: m.hover_thrust_n,
        no_estimate,
        table: m.table,
    })
}

/// The median normalised thrust over the near-hover command steps (the pose's latest
/// vertical speed below [`HOVER_VZ_M_S`], pitch and roll commands below
/// [`HOVER_TILT_RAD`]), and how many there were; why not when too few.
fn estimate_hover(pose: &PoseSeries, command: &CommandSeries) -> Result<(f64, usize), String> {
    let Some(v) = pose.velocity_world_m_s.as_ref() else {
        return Err("the pose has no velocity to find near-hover steps by".into());
    };
    let mut near: Vec<f64> = Vec::new();
    for (&t, u) in command.t_s.iter().zip(&command.u) {
        let i = pose.t_s.partition_point(|&x| x <= t);
        let Some(vz) = i.checked_sub(1).map(|k| v[k][2]) else {
            continue;
        };
        if vz.abs() < HOVER_VZ_M_S && u[0].abs() < HOVER_TILT_RAD && u[1].abs() < HOVER_TILT_RAD {
            near.push(u[2]);
        }
    }
    if near.len() < MIN_HOVER_STEPS {
        return Err(format!(
            "{} near-hover steps (|vz| < {HOVER_VZ_M_S} m/s, commanded tilt < {HOVER_TILT_RAD} \
             rad), fewer than {MIN_HOVER_STEPS}",
            near.len()
        ));
    }
    near.sort_by(f64::total_cmp);
    let n = near.len();
    let median = if n % 2 == 1 {
        near[n / 2]
    } else {
        0.5 * (near[n / 2 - 1] + near[n / 2])
    };
    if !(median > 0.0 && median <= 1.0) {
        return Err(format!(
            "the near-hover steps' median thrust is {median}, not a normalised thrust in (0, 1]"
        ));
    }
    Ok((median, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hover at throttle 0.4 for 100 steps, then 100 climbing steps at 0.6.
    fn log() -> (PoseSeries, CommandSeries) {
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let pose = PoseSeries {
            t_s: t.clone(),
            position_m: vec![[0.0; 3]; 200],
            velocity_world_m_s: Some(
                (0..200)
                    .map(|i| [0.0, 0.0, if i < 100 { 0.0 } else { 1.0 }])
                    .collect(),
            ),
            ..Default::default()
        };
        let command = CommandSeries {
            t_s: t,
            u: (0..200)
                .map(|i| [0.0, 0.0, if i < 100 { 0.4 } else { 0.6 }])
                .collect(),
        };
        (pose, command)
    }

    #[test]
    fn the_hover_is_estimated_and_the_thrust_scaled_to_newtons() {
        let (pose, mut command) = log();
        let m = UlogMapping {
            hover_thrust_n: Some(20.0),
            ..Default::default()
        };
        let r = read_thrust(m.hover_keys(), &pose, &mut command).unwrap();
        assert_eq!(r.hover_throttle, Some((0.4, HoverSource::Estimated(100))));
        let scaled_by = AssumedHover {
            hover_throttle: 0.4,
            hover_thrust_n: 20.0,
        };
        assert_eq!(r.assumed_hover(), Some(scaled_by));
        assert!((command.u[0][2] - 20.0).abs() < 1e-12);
        assert!((command.u[150][2] - 30.0).abs() < 1e-12);
        let w = r.warning(&r.field("-thrust_body[2]"));
        assert!(
            w.contains("in N") && w.contains("estimated as the median over 100"),
            "{w}"
        );
        // Left normalised (no hover_thrust_n): a hover estimated, none assumed.
        let (pose, mut command) = log();
        let r = read_thrust(UlogMapping::default().hover_keys(), &pose, &mut command).unwrap();
        assert!(r.hover_throttle.is_some() && r.assumed_hover().is_none());
    }

    #[test]
    fn without_a_hover_the_newtons_are_refused_and_the_normalised_thrust_kept() {
        let (mut pose, mut command) = log();
        pose.velocity_world_m_s = None;
        let m = UlogMapping {
            hover_thrust_n: Some(20.0),
            ..Default::default()
        };
        let e = read_thrust(m.hover_keys(), &pose, &mut command).unwrap_err();
        assert!(e.contains("no hover throttle is given"), "{e}");
        let r = read_thrust(UlogMapping::default().hover_keys(), &pose, &mut command).unwrap();
        assert_eq!(command.u[0][2], 0.4);
        assert!(r.hover_throttle.is_none() && r.assumed_hover().is_none());
        assert!(r.warning("z").contains("normalised (0 to 1)"));
        for bad in [
            UlogMapping {
                hover_throttle: Some(1.5),
                ..Default::default()
            },
            UlogMapping {
                hover_thrust_n: Some(-1.0),
                ..Default::default()
            },
        ] {
            assert!(check_mapping(bad.hover_keys()).is_err());
        }
    }
}
