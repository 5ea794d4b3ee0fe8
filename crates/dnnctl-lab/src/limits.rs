//! The command limits `pretrain` stores in a model: an option's, else the `--vehicle` file's,
//! else the data's (the larger of the built-in vehicle's limit and the largest command the
//! dataset holds, so that a vehicle commanded beyond the simulator's limits is never clamped
//! to them silently, but never beyond the largest limit a model may store: such data is
//! refused, [`LabError::ImplausibleLimit`]). Each with where it came from, for the summary.
//! The largest command is the caller's, taken without the command outliers
//! (`dnnctl_nn::robust`).

use std::path::Path;

use crate::error::{LabError, Result};
use dnnctl_sim::params::ZCommand;
use dnnctl_sim::vehicle::Vehicle;
use serde::Serialize;

/// One axis's limit and its source.
#[derive(Debug, Clone, Serialize)]
pub struct Limit {
    pub axis: &'static str,
    /// rad for x and y, m/s for z (N on a thrust-commanded `--vehicle`).
    pub limit: f64,
    pub source: String,
}

/// The limits of the axes x, y, z, given the options and the largest |command| per axis in
/// the data.
pub fn command_limits(
    tilt_limit_deg: Option<f64>,
    vz_limit_m_s: Option<f64>,
    vehicle: Option<&Path>,
    seen: [f64; 3],
) -> Result<[Limit; 3]> {
    let file = vehicle.map(Vehicle::read).transpose()?;
    let builtin = Vehicle::builtin();
    let one = |a: usize| -> Result<Limit> {
        let axis = ["x", "y", "z"][a];
        let (key, flag, option) = if a == 2 {
            ("max_vertical_speed_m_s", "--vz-limit", vz_limit_m_s)
        } else {
            (
                "max_tilt_rad",
                "--tilt-limit-deg",
                tilt_limit_deg.map(f64::to_radians),
            )
        };
        let unit = if a == 2 { "m/s" } else { "rad" };
        // A thrust-commanded vehicle's z command is a thrust: its limit the file's maximum.
        let thrust = a == 2
            && file
                .as_ref()
                .is_some_and(|f| f.z_command() == ZCommand::Thrust);
        let key = if thrust { "max_thrust_n" } else { key };
        if let Some(v) = option {
            return Ok(Limit {
                axis,
                limit: v,
                source: flag.to_string(),
            });
        }
        if let (Some(f), Some(p)) = (&file, vehicle) {
            return Ok(Limit {
                axis,
                limit: f.get(key),
                source: format!("the vehicle file {}: {key}", p.display()),
            });
        }
        let b = builtin.get(key);
        let max = dnnctl_nn::robust::PLAUSIBLE_COMMAND[a];
        if seen[a] > max {
            return Err(LabError::ImplausibleLimit {
                axis,
                seen: seen[a],
                max,
                unit,
                flag,
            });
        }
        Ok(if seen[a] > b {
            Limit {
                axis,
                limit: seen[a],
                source: format!(
                    "the data: its largest command, {:.4} {unit}, is above the built-in vehicle's {b:.4} {unit}",
                    seen[a]
                ),
            }
        } else {
            Limit {
                axis,
                limit: b,
                source: format!(
                    "the built-in vehicle's {key} ({b:.4} {unit}; the data command up to {:.4} {unit}); give --vehicle FILE for another vehicle's",
                    seen[a]
                ),
            }
        })
    };
    Ok([one(0)?, one(1)?, one(2)?])
}
