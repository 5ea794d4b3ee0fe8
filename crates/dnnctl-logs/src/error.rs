//! The error of reading or writing a log file. Every variant names the file, the place in it
//! (topic, message number, row, column, byte offset) and what was expected, so that the CLI can
//! print it as is. No variant carries a boxed `dyn Error`: callers can match on what went wrong.

use std::path::PathBuf;

/// Everything that can go wrong reading a log container or writing a log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// An output path refused before any work, a write that failed, or an operating-system
    /// error on a path while reading it (one error type for them all: `dnnctl-io`'s).
    #[error(transparent)]
    Output(#[from] dnnctl_io::OutputError),
    /// The file does not start with the magic bytes of any container dnnctl reads.
    #[error(
        "{}: not a log dnnctl reads (expected the magic bytes of MCAP, 89 4D 43 41 50 30 0D 0A, or of a \
         ROS 1 bag, a rosbag2 sqlite3 file or a zstd-compressed split at byte 0; found {})",
        path.display(),
        hex(found)
    )]
    NotMcap { path: PathBuf, found: Vec<u8> },
    /// The MCAP ends in the middle of a record (only an error under `--strict`, or when
    /// nothing at all could be read).
    #[error(
        "{}: truncated MCAP: the file ends inside a record at byte offset {offset} \
         ({messages} complete messages before it; a truncation is an error with --strict, or when \
         no complete message precedes it, else the complete messages are used and the loss counted)",
        path.display()
    )]
    Truncated {
        path: PathBuf,
        offset: u64,
        messages: u64,
    },
    /// A chunk whose decompressed bytes do not match its stored CRC-32.
    #[error(
        "{}: corrupted chunk at byte offset {offset}: CRC-32 of the decompressed data is \
         {calculated:08X}, the chunk says {saved:08X}",
        path.display()
    )]
    BadChunkCrc {
        path: PathBuf,
        offset: u64,
        saved: u32,
        calculated: u32,
    },
    /// Bytes of an MCAP that are damaged: skipped, unparseable or inconsistent with the rest of
    /// the file (an error under `--strict`, or when the damage cannot be accounted for).
    #[error("{}: damaged MCAP at byte offset {offset} ({record} record): {what}", path.display())]
    Corrupt {
        path: PathBuf,
        offset: u64,
        /// The record kind ("Chunk", "MessageIndex", "unknown (opcode 0x85)", ...).
        record: String,
        what: String,
    },
    /// A ROS 1 bag, a rosbag2 sqlite3 storage or a compressed rosbag2 split (`format`) that
    /// is damaged or cannot be read; `place` says where ("byte offset 4117", "table messages").
    #[error("{}: {format}, {place}: {what}", path.display())]
    Container {
        path: PathBuf,
        format: &'static str,
        place: String,
        what: String,
    },
    /// Any other malformed MCAP record.
    #[error("{}: bad MCAP record at byte offset {offset}: {what}", path.display())]
    Mcap {
        path: PathBuf,
        offset: u64,
        what: String,
    },
    /// A topic whose channels disagree on its type (in one file or across a log's files).
    #[error("{}: topic {topic} (schema {schema}): {what}", path.display())]
    Schema {
        path: PathBuf,
        topic: String,
        schema: String,
        what: String,
    },
    /// A CSV file that does not have the expected shape.
    #[error("{}{}{}: {what}", path.display(), line_of(*line), column_of(column))]
    Csv {
        path: PathBuf,
        /// 1-based line number in the file (the header is line 1), 0 when not about a line.
        line: u64,
        column: Option<String>,
        what: String,
    },
    /// A rosbag2 `metadata.yaml` that cannot be used.
    #[error("{}: {what}", path.display())]
    Metadata { path: PathBuf, what: String },
    /// A value passed to a writer that cannot be written (negative time, NaN, time going back).
    #[error("{}: {what}", path.display())]
    InvalidInput { path: PathBuf, what: String },
}

impl LogError {
    /// An operating-system error on `path` while doing `action` ("reading", "renaming", ...).
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        LogError::Output(dnnctl_io::OutputError::io(&path.into(), action, source))
    }
}

fn line_of(line: u64) -> String {
    if line > 0 {
        format!(": line {line}")
    } else {
        String::new()
    }
}

fn column_of(column: &Option<String>) -> String {
    column
        .as_ref()
        .map(|c| format!(", column {c}"))
        .unwrap_or_default()
}

fn hex(b: &[u8]) -> String {
    if b.is_empty() {
        return "an empty file".into();
    }
    b.iter()
        .map(|x| format!("{x:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}
