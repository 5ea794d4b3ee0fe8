//! What the z net commands, and the z command of the caller's vehicle (the settings' key
//! `"z_command"`): a vertical velocity in m/s (the paper's Bebop) or a collective thrust in N
//! (a PX4 quadrotor, a Crazyflie; `dnnctl_sim`'s vehicle files say which). A controller is not
//! made when the two differ: a vertical-velocity net commands about 0 m/s in a hover, which a
//! thrust-commanded vehicle takes as about 0 N, a fall; a thrust net's 20 N taken as 20 m/s
//! is a climb at full speed.
//!
//! A model file does not state what its z net commands; it is read off the z commands the
//! model was trained on, whose range it stores (`control.u_range` of axis z): a rotor's
//! collective thrust is never below zero, and in flight never zero, while a flight's
//! vertical-velocity command takes both signs (its PID answers the noise about the
//! reference's height). The same rule `ingest` applies to a log that does not declare its z
//! command (`dnnctl_ingest::plausible::z_is_thrust`).
//!
//! [`ZCommand`] has the spellings of the vehicle files' `z_command` (`dnnctl_sim`'s enum of
//! the same name): this crate knows nothing of the simulator, so it names the two itself.

use std::fmt;

use dnnctl_nn::model::ModelFile;
use serde::{Deserialize, Serialize};

/// What a z command is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZCommand {
    /// A vertical velocity, m/s up.
    VerticalVelocity,
    /// A collective thrust, N.
    Thrust,
}

impl ZCommand {
    /// The settings' spelling.
    pub fn name(self) -> &'static str {
        match self {
            ZCommand::VerticalVelocity => "vertical_velocity",
            ZCommand::Thrust => "thrust",
        }
    }

    /// What a model's z net commands, from the range of its training z commands (`None`
    /// when the model has no axis z: the controller's own check names that).
    pub fn of_model(model: &ModelFile) -> Option<(ZCommand, [f64; 2])> {
        let z = model.axis("z")?;
        let range = z.control.u_range;
        let kind = if range[0] > 0.0 {
            ZCommand::Thrust
        } else {
            ZCommand::VerticalVelocity
        };
        Some((kind, range))
    }
}

/// The caller's vehicle takes one z command and the model's z net commands the other.
#[derive(Debug, Clone, PartialEq)]
pub struct ZCommandMismatch {
    pub path: String,
    /// The caller's (`"z_command"`).
    pub declared: ZCommand,
    /// The model's, with the range of its training z commands.
    pub model: ZCommand,
    pub u_range: [f64; 2],
}

impl fmt::Display for ZCommandMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [lo, hi] = self.u_range;
        let (what, why) = match self.model {
            ZCommand::VerticalVelocity => (
                "a vertical velocity in m/s",
                format!("its training z commands span {lo:.4} to {hi:.4}, both signs; a thrust is never below 0"),
            ),
            ZCommand::Thrust => (
                "a collective thrust in N",
                format!("its training z commands are all above 0, {lo:.4} to {hi:.4}; a vertical velocity takes both signs"),
            ),
        };
        write!(
            f,
            "{}: settings: z_command \"{}\": the model's z net commands {what} ({why}); \
             pretrain a model on this vehicle's own logs (pretrain --vehicle FILE stores its \
             limits)",
            self.path,
            self.declared.name()
        )
    }
}

/// Refuses `model` for a vehicle whose z command is `declared`.
pub fn check(path: &str, model: &ModelFile, declared: ZCommand) -> Result<(), ZCommandMismatch> {
    match ZCommand::of_model(model) {
        Some((kind, u_range)) if kind != declared => Err(ZCommandMismatch {
            path: path.to_string(),
            declared,
            model: kind,
            u_range,
        }),
        _ => Ok(()),
    }
}
