//! The error of reading or writing a dataset (the Parquet file and its JSON manifest): the
//! file, the column and row where it applies, and what was expected.

use std::path::PathBuf;

/// Everything that can go wrong reading or writing a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// An output path refused before any work, a write that failed, or an operating-system
    /// error on a path while reading it (one error type for them all: `dnnctl-io`'s).
    #[error(transparent)]
    Output(#[from] dnnctl_io::OutputError),
    /// The manifest beside a dataset belongs to another dataset file.
    #[error(
        "{}: the manifest {} belongs to another dataset (it records dataset_sha256 {recorded_sha256}, \
         the file's is {actual_sha256}); they were written by different runs: run dnnctl ingest again",
        dataset.display(),
        manifest.display()
    )]
    ManifestMismatch {
        dataset: PathBuf,
        manifest: PathBuf,
        recorded_sha256: String,
        actual_sha256: String,
    },
    /// A dataset that cannot be read or written: the column and row where it applies.
    #[error("{}{}{}: {what}", path.display(), column_of(column), row_of(row))]
    Dataset {
        path: PathBuf,
        column: Option<String>,
        row: Option<usize>,
        what: String,
    },
    /// The hash of an input given up because the work it was for failed first.
    #[error("{}: hashing stopped: the log's reading failed first", path.display())]
    Stopped { path: PathBuf },
    /// A value passed to the writer that cannot be written.
    #[error("{}: {what}", path.display())]
    InvalidInput { path: PathBuf, what: String },
}

impl DatasetError {
    /// An operating-system error on `path` while doing `action` ("reading", "renaming", ...).
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        DatasetError::Output(dnnctl_io::OutputError::io(&path.into(), action, source))
    }
}

fn column_of(column: &Option<String>) -> String {
    column
        .as_ref()
        .map(|c| format!(": column {c}"))
        .unwrap_or_default()
}

fn row_of(row: &Option<usize>) -> String {
    row.map(|r| format!(", row {r}")).unwrap_or_default()
}
