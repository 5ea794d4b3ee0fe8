//! Writing dnnctl's outputs so that nothing the user had is lost.
//!
//! Every file and report directory that dnnctl writes goes through this crate, so the
//! promise "a failure never leaves half a file or clobbers the previous one" is kept in one
//! place:
//!
//! - [`check_output_file`] and [`check_output_dir`] validate an output path *before any
//!   work*: not a directory (or a file, for a report directory), not a device, FIFO, socket
//!   or symbolic link, not read-only, not the same file as one of the inputs (compared by
//!   device and inode, so `a.csv` and `./x/../a.csv` or a hard link are caught), and its
//!   folder writable. [`check_name`] keeps a report name to one path component.
//! - [`AtomicFile`] writes into a temporary file beside the destination, then syncs it and
//!   renames it over the destination; dropped uncommitted, it removes the temporary file.
//! - [`StagedDir`] builds a directory (a report) in a hidden staging directory beside the
//!   destination and swaps it into place whole; an existing directory is replaced only when
//!   it is empty or holds a report of the same [`DirKind`], so a mistyped name cannot wipe an
//!   unrelated folder or turn a closed-loop report into a shadow-mode one.
//! - Temporary files and staging directories are named `.<name>.dnnctl-<pid>.<random>.tmp`;
//!   the next write to the same destination removes those of processes that no longer run
//!   (a killed run leaves nothing behind for long). On systems without `/proc` they are kept.
//! - [`short`] prints a number for a message with at most 6 significant digits: the one rule
//!   every crate's errors, warnings and summaries use ([`number`]).
//!
//! ```
//! use std::io::Write;
//! let dir = tempfile::tempdir()?;
//! let dest = dir.path().join("model.json");
//! dnnctl_io::check_output_file(&dest, &[])?;
//! let mut f = dnnctl_io::AtomicFile::create(&dest)?;
//! f.write_all(b"{}").map_err(|e| dnnctl_io::OutputError::io(&dest, "writing", e))?;
//! f.commit()?;
//! assert_eq!(std::fs::read(&dest)?, b"{}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod check;
mod dir;
mod error;
mod file;
pub mod number;
mod stale;

pub use check::{
    check_apart, check_inputs, check_name, check_output_dir, check_output_file, check_sibling,
    same_file, MAX_NAME_BYTES, MAX_OUTPUT_NAME_BYTES,
};
pub use dir::{DirKind, StagedDir};
pub use error::OutputError;
pub use file::{commit_together, write_file, AtomicFile};
pub use number::{seconds, short};
