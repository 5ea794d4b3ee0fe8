//! What a z command is: a vertical velocity in m/s (the paper's Bebop) or a collective thrust
//! in N (a PX4 quadrotor, a Crazyflie). One enum for the vehicle files (the simulator), the
//! log series and manifests (ingest, the dataset) and the model files (the nets), so that a
//! vehicle's, a log's and a model's kind compare without any of them depending on another.

use std::fmt;

use serde::{Deserialize, Serialize};

/// What a z command is (the vehicle files' `z_command`, the models', the settings').
///
/// Why two: the Bebop of the paper holds its own vertical-velocity loop and takes `w*` in
/// m/s; a PX4 or Crazyflie flown in attitude mode, and most research quadrotors, take the
/// collective thrust in newtons, and the vertical loop is the outer controller's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZCommand {
    /// Vertical velocity, m/s up, tracked by the vehicle's own loop (the Bebop's; the
    /// default).
    #[default]
    VerticalVelocity,
    /// Collective thrust, N; hover is the vehicle's weight.
    Thrust,
}

impl ZCommand {
    /// The spelling of the files and settings.
    pub fn name(self) -> &'static str {
        match self {
            ZCommand::VerticalVelocity => "vertical_velocity",
            ZCommand::Thrust => "thrust",
        }
    }

    /// The spelling read back (`None` for anything else).
    pub fn from_name(name: &str) -> Option<ZCommand> {
        [ZCommand::VerticalVelocity, ZCommand::Thrust]
            .into_iter()
            .find(|z| z.name() == name)
    }

    /// The unit of the z command, for messages and docs.
    pub fn unit(self) -> &'static str {
        match self {
            ZCommand::VerticalVelocity => "m/s",
            ZCommand::Thrust => "N",
        }
    }

    /// Whether it is the default (serde's `skip_serializing_if` of a vehicle file).
    pub fn is_vertical_velocity(&self) -> bool {
        *self == ZCommand::VerticalVelocity
    }
}

impl fmt::Display for ZCommand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
