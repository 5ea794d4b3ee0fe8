//! Writing a report directory as one unit, through `dnnctl-io`'s [`StagedDir`]: every file
//! is rendered first, written into a hidden staging directory beside the target, and the
//! staging directory is swapped into place. A failure leaves the previous report (or
//! nothing) where it was, and an existing directory is replaced only when it is empty or
//! holds a `report.json` of this crate's format, so a mistyped path cannot wipe a folder.

use dnnctl_io::{DirKind, StagedDir};

use crate::error::ReportError;

/// One file of a report, rendered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportFile {
    /// File name inside the report directory.
    pub name: String,
    /// The file's bytes.
    pub bytes: Vec<u8>,
}

/// What an `evaluate` report directory is: a `report.json` whose format is any version of
/// `REPORT_FORMAT` (a newer report may replace an older one).
pub const REPORT_DIR: DirKind = DirKind {
    description: "a dnnctl evaluate report (a report.json of format dnnctl-report/N)",
    marker: "report.json",
    format_prefix: "dnnctl-report/",
};

/// Writes `files` into the staging directory `staged`.
pub(crate) fn write_files(staged: &StagedDir, files: &[ReportFile]) -> Result<(), ReportError> {
    for f in files {
        staged.write(&f.name, &f.bytes)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::REPORT_FORMAT;

    #[test]
    fn the_marker_matches_this_crates_format() {
        assert!(REPORT_FORMAT.starts_with(REPORT_DIR.format_prefix));
    }
}
