//! What a model's z net commands: a vertical velocity in m/s (the paper's Bebop) or a
//! collective thrust in N (a PX4 quadrotor, a Crazyflie). It travels as the control rate
//! does: `ingest` records the logs' kind in the dataset's manifest (`z_command`),
//! `pretrain` stores it in the model file (`z_command`), and `evaluate`, shadow mode, the C
//! library and the Python module refuse a model whose kind is not the vehicle's or log's.
//!
//! A file written before models stored it does not say; its kind is then inferred from the
//! range of its training z commands (`control.u_range` of axis z): a rotor's collective
//! thrust is never below zero, while a flight's vertical-velocity command takes both signs.
//! [`ZCommandOf`] says which of the two a kind is, so that messages can say so.

use crate::model::ModelFile;

pub use dnnctl_frames::zcommand::ZCommand;

/// A model's z command kind and where it comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZCommandOf {
    /// Stated in the model file (`z_command`, from its dataset's manifest).
    Stated(ZCommand),
    /// Inferred from the range of the training z commands (a file that does not state it).
    Inferred(ZCommand, [f64; 2]),
}

impl ZCommandOf {
    /// The kind, however it is known.
    pub fn kind(self) -> ZCommand {
        match self {
            ZCommandOf::Stated(k) | ZCommandOf::Inferred(k, _) => k,
        }
    }

    /// How the kind is known, for messages: "its z_command" or the inference with its range.
    pub fn why(self) -> String {
        match self {
            ZCommandOf::Stated(_) => "its z_command, from the dataset it was trained on".into(),
            ZCommandOf::Inferred(k, [lo, hi]) => {
                let rule = match k {
                    ZCommand::VerticalVelocity => "both signs; a thrust is never below 0",
                    ZCommand::Thrust => "all above 0; a vertical velocity takes both signs",
                };
                format!(
                    "inferred: the file has no z_command, and its training z commands span \
                     {lo:.4} to {hi:.4}, {rule}"
                )
            }
        }
    }
}

/// The model's z command kind: the stated one, else inferred from the training range of
/// its axis z; `None` for neither (no z_command and no axis z).
pub fn of_model(model: &ModelFile) -> Option<ZCommandOf> {
    if let Some(k) = model.z_command {
        return Some(ZCommandOf::Stated(k));
    }
    let range = model.axis("z")?.control.u_range;
    let kind = if range[0] > 0.0 {
        ZCommand::Thrust
    } else {
        ZCommand::VerticalVelocity
    };
    Some(ZCommandOf::Inferred(kind, range))
}
