//! What the z net commands, and the z command of the caller's vehicle (the settings' key
//! `"z_command"`): a vertical velocity in m/s (the paper's Bebop) or a collective thrust in N
//! (a PX4 quadrotor, a Crazyflie; `dnnctl_sim`'s vehicle files say which). A controller is not
//! made when the two differ: a vertical-velocity net commands about 0 m/s in a hover, which a
//! thrust-commanded vehicle takes as about 0 N, a fall; a thrust net's 20 N taken as 20 m/s
//! is a climb at full speed.
//!
//! The model file states what its z net commands (`z_command`, from its dataset); a file
//! written before it did has it read off the z commands the model was trained on, whose
//! range it stores (`control.u_range` of axis z): a rotor's collective thrust is never below
//! zero, while a flight's vertical-velocity command takes both signs
//! ([`dnnctl_nn::zcommand::of_model`]; the message then says the kind was inferred).
//!
//! [`ZCommand`] (`dnnctl_frames`' one enum, re-exported by `dnnctl_nn`) has the spellings of
//! the vehicle files' `z_command`.

use std::fmt;

use dnnctl_nn::model::ModelFile;

pub use dnnctl_nn::zcommand::ZCommand;
use dnnctl_nn::zcommand::ZCommandOf;

/// The caller's vehicle takes one z command and the model's z net commands the other.
#[derive(Debug, Clone, PartialEq)]
pub struct ZCommandMismatch {
    pub path: String,
    /// The caller's (`"z_command"`).
    pub declared: ZCommand,
    /// The model's, and how it is known (stated in the file or inferred).
    pub model: ZCommandOf,
}

impl fmt::Display for ZCommandMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.model.kind() {
            ZCommand::VerticalVelocity => "a vertical velocity in m/s",
            ZCommand::Thrust => "a collective thrust in N",
        };
        write!(
            f,
            "{}: settings: z_command \"{}\": the model's z net commands {what} ({}); \
             pretrain a model on this vehicle's own logs (pretrain --vehicle FILE stores its \
             limits)",
            self.path,
            self.declared.name(),
            self.model.why()
        )
    }
}

/// Refuses `model` for a vehicle whose z command is `declared`.
pub fn check(path: &str, model: &ModelFile, declared: ZCommand) -> Result<(), ZCommandMismatch> {
    match dnnctl_nn::zcommand::of_model(model) {
        Some(of) if of.kind() != declared => Err(ZCommandMismatch {
            path: path.to_string(),
            declared,
            model: of,
        }),
        _ => Ok(()),
    }
}
