//! The one rule of the paths a command touches, before any work: every path it reads is
//! listed by the command's `check_outputs` (the files of every option that names one: logs,
//! mapping, model, dataset and manifest, reference, vehicle, `--pid-from`, base vehicle) and
//! that one list is
//!
//! - checked here: each input that exists is a regular file or a folder (a FIFO would block
//!   the read forever, a device never end), and
//! - handed to every output check (`dnnctl_io::check_output_file`, `check_output_dir`), so
//!   that no output is an input under another name and no report directory replaced whole
//!   holds one.
//!
//! Before issue 20 only `--model`, `--log`, `--mapping` and `--reference` were in the lists,
//! and `fly --vehicle v.toml -o v.toml` overwrote the vehicle file.

use std::path::Path;

use anyhow::Result;

/// Checks every path a command reads (see the module's documentation).
pub fn check_reads(inputs: &[&Path]) -> Result<()> {
    Ok(dnnctl_io::check_inputs(inputs)?)
}
