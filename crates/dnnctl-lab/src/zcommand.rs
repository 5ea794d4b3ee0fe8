//! The z command kind travels as the control rate does ([`dnnctl_nn::zcommand`]): before any
//! flight, `evaluate` refuses a model whose z net commands another kind than the vehicle it
//! flies (the vehicle file's `z_command`, the built-in Bebop's vertical velocity), and shadow
//! mode one whose kind is not the log's (as the log declares, else inferred as `ingest`
//! does). A vertical-velocity net's 0 m/s in a hover taken as 0 N is a fall; a thrust net's
//! 20 N taken as 20 m/s a climb at full speed: either flight would score garbage.

use std::path::Path;

use dnnctl_nn::zcommand::ZCommand;

use crate::error::{LabError, Result};
use crate::nets::NetControllers;

/// Refuses the model at `model` (its `nets`) when its z net commands another kind than
/// `against` (named in the message) takes. A model without an axis z passes: its own check
/// names that.
pub fn check(model: &Path, nets: &NetControllers, against: &str, kind: ZCommand) -> Result<()> {
    match nets.z_command() {
        Some(of) if of.kind() != kind => Err(LabError::ZCommandMismatch {
            model: model.to_path_buf(),
            model_kind: of,
            against: against.to_string(),
            kind,
        }),
        _ => Ok(()),
    }
}
