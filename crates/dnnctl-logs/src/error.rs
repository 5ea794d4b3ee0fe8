//! The one error type of the crate. Every variant names the file, the place in it (topic,
//! message number, row, column, byte offset) and what was expected, so that the CLI can print
//! it as is. No variant carries a boxed `dyn Error`: callers can match on what went wrong.

use std::fmt;
use std::path::PathBuf;

/// A topic found in a log, for the error that lists them all.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicListing {
    pub topic: String,
    pub schema: String,
    pub encoding: String,
    pub count: u64,
}

/// Everything that can go wrong reading or writing a flight log or a dataset.
#[derive(Debug)]
pub enum LogError {
    /// An operating-system error on `path` while doing `action` ("reading", "renaming", ...).
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    /// An output path refused before any work, or a write that failed (see `dnnctl-io`).
    Output(dnnctl_io::OutputError),
    /// The manifest beside a dataset belongs to another dataset file.
    ManifestMismatch {
        dataset: PathBuf,
        manifest: PathBuf,
        recorded_sha256: String,
        actual_sha256: String,
    },
    /// The file does not start with the MCAP magic bytes.
    NotMcap { path: PathBuf, found: Vec<u8> },
    /// A PX4 ULog file that cannot be read: the byte offset and what was expected.
    Ulog {
        path: PathBuf,
        offset: u64,
        what: String,
    },
    /// The MCAP ends in the middle of a record (only an error under `--strict`, or when
    /// nothing at all could be read).
    Truncated {
        path: PathBuf,
        offset: u64,
        messages: u64,
    },
    /// A chunk whose decompressed bytes do not match its stored CRC-32.
    BadChunkCrc {
        path: PathBuf,
        offset: u64,
        saved: u32,
        calculated: u32,
    },
    /// Bytes of an MCAP that are damaged: skipped, unparseable or inconsistent with the rest of
    /// the file (an error under `--strict`, or when the damage cannot be accounted for).
    Corrupt {
        path: PathBuf,
        offset: u64,
        /// The record kind ("Chunk", "MessageIndex", "unknown (opcode 0x85)", ...).
        record: String,
        what: String,
    },
    /// A ROS 1 bag, a rosbag2 sqlite3 storage or a compressed rosbag2 split (`format`) that
    /// is damaged or cannot be read; `place` says where ("byte offset 4117", "table messages").
    Container {
        path: PathBuf,
        format: &'static str,
        place: String,
        what: String,
    },
    /// Any other malformed MCAP record.
    Mcap {
        path: PathBuf,
        offset: u64,
        what: String,
    },
    /// A message definition that cannot be parsed, or a type this crate does not read.
    Schema {
        path: PathBuf,
        topic: String,
        schema: String,
        what: String,
    },
    /// A message whose bytes do not decode under its schema.
    Decode {
        path: PathBuf,
        topic: String,
        /// 0-based index of the message on its topic.
        message: u64,
        what: String,
    },
    /// A role (pose, reference, command) that no topic fills; every topic is listed.
    Topic {
        path: PathBuf,
        what: String,
        topics: Vec<TopicListing>,
    },
    /// A value that is NaN or infinite (an error only with `--strict`; otherwise the row or
    /// message is a counted dropout).
    NonFinite {
        path: PathBuf,
        /// "topic /pose, message 12, field pose.position.x" or "line 5, column x_m".
        place: String,
    },
    /// Time going backwards on one topic or in one CSV column.
    TimeBackwards {
        path: PathBuf,
        place: String,
        previous_s: f64,
        found_s: f64,
    },
    /// A forward time jump of more than `limit_periods` median periods (an error only
    /// with `--strict`; otherwise a counted gap that splits segments).
    TimeJump {
        path: PathBuf,
        place: String,
        previous_s: f64,
        found_s: f64,
        periods: f64,
        limit_periods: f64,
    },
    /// A CSV file that does not have the expected shape.
    Csv {
        path: PathBuf,
        /// 1-based line number in the file (the header is line 1), 0 when not about a line.
        line: u64,
        column: Option<String>,
        what: String,
    },
    /// A mapping file (TOML) or a mapping option that cannot be used.
    Mapping { path: PathBuf, what: String },
    /// Fewer samples than asked for (`axis` is the first axis short; all share the steps).
    NotEnoughSamples {
        axis: char,
        wanted: usize,
        available: usize,
    },
    /// A dataset (Parquet + manifest) that cannot be read or written.
    Dataset {
        path: PathBuf,
        column: Option<String>,
        row: Option<usize>,
        what: String,
    },
    /// A value passed to a writer that cannot be written (negative time, NaN, time going back).
    InvalidInput { path: PathBuf, what: String },
}

impl LogError {
    pub(crate) fn io(
        path: impl Into<PathBuf>,
        action: &'static str,
        source: std::io::Error,
    ) -> Self {
        LogError::Io {
            path: path.into(),
            action,
            source,
        }
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use LogError::*;
        match self {
            Io {
                path,
                action,
                source,
            } => write!(f, "{}: error {action}: {source}", path.display()),
            Output(e) => write!(f, "{e}"),
            ManifestMismatch {
                dataset,
                manifest,
                recorded_sha256,
                actual_sha256,
            } => write!(
                f,
                "{}: the manifest {} belongs to another dataset (it records dataset_sha256 {recorded_sha256}, \
                 the file's is {actual_sha256}); they were written by different runs: run dnnctl ingest again",
                dataset.display(),
                manifest.display()
            ),
            NotMcap { path, found } => write!(
                f,
                "{}: not a log dnnctl reads (expected the magic bytes of MCAP, 89 4D 43 41 50 30 0D 0A, or of a \
                 ROS 1 bag, a rosbag2 sqlite3 file or a zstd-compressed split at byte 0; found {})",
                path.display(),
                hex(found)
            ),
            Ulog { path, offset, what } => write!(
                f,
                "{}: PX4 ULog at byte offset {offset}: {what}",
                path.display()
            ),
            Truncated {
                path,
                offset,
                messages,
            } => write!(
                f,
                "{}: truncated MCAP: the file ends inside a record at byte offset {offset} \
                 ({messages} complete messages before it); without --strict the complete messages are used",
                path.display()
            ),
            BadChunkCrc {
                path,
                offset,
                saved,
                calculated,
            } => write!(
                f,
                "{}: corrupted chunk at byte offset {offset}: CRC-32 of the decompressed data is \
                 {calculated:08X}, the chunk says {saved:08X}",
                path.display()
            ),
            Corrupt {
                path,
                offset,
                record,
                what,
            } => write!(
                f,
                "{}: damaged MCAP at byte offset {offset} ({record} record): {what}",
                path.display()
            ),
            Container {
                path,
                format,
                place,
                what,
            } => write!(f, "{}: {format}, {place}: {what}", path.display()),
            Mcap { path, offset, what } => {
                write!(f, "{}: bad MCAP record at byte offset {offset}: {what}", path.display())
            }
            Schema {
                path,
                topic,
                schema,
                what,
            } => write!(
                f,
                "{}: topic {topic} (schema {schema}): {what}",
                path.display()
            ),
            Decode {
                path,
                topic,
                message,
                what,
            } => write!(
                f,
                "{}: topic {topic}, message {message}: {what}",
                path.display()
            ),
            Topic { path, what, topics } => {
                write!(f, "{}: {what}", path.display())?;
                if topics.is_empty() {
                    write!(f, "; the log has no topics")
                } else {
                    write!(f, "; topics in the log:")?;
                    for t in topics {
                        write!(
                            f,
                            "\n    {}  {} ({}), {} messages",
                            t.topic, t.schema, t.encoding, t.count
                        )?;
                    }
                    Ok(())
                }
            }
            NonFinite { path, place } => write!(
                f,
                "{}: {place}: expected a finite number, found NaN or infinity (--strict refuses \
                 it; without --strict the row or message is left out, counted and splits segments)",
                path.display()
            ),
            TimeJump {
                path,
                place,
                previous_s,
                found_s,
                periods,
                limit_periods,
            } => write!(
                f,
                "{}: {place}: time jumps from {previous_s} s to {found_s} s ({periods:.1} median \
                 periods, more than options.gap_periods = {limit_periods}); --strict refuses \
                 time jumps (without it they are counted and split segments)",
                path.display()
            ),
            TimeBackwards {
                path,
                place,
                previous_s,
                found_s,
            } => write!(
                f,
                "{}: {place}: time goes backwards ({found_s} s after {previous_s} s); expected \
                 non-decreasing times",
                path.display()
            ),
            Csv {
                path,
                line,
                column,
                what,
            } => {
                write!(f, "{}", path.display())?;
                if *line > 0 {
                    write!(f, ": line {line}")?;
                }
                if let Some(c) = column {
                    write!(f, ", column {c}")?;
                }
                write!(f, ": {what}")
            }
            Mapping { path, what } => write!(f, "{}: {what}", path.display()),
            NotEnoughSamples {
                axis: _,
                wanted,
                available,
            } => write!(
                f,
                "not enough samples: {available} per axis available (the axes share the control \
                 steps), {wanted} asked for (fly longer, add logs, or pass \
                 --samples-per-axis {available} or fewer)"
            ),
            Dataset {
                path,
                column,
                row,
                what,
            } => {
                write!(f, "{}", path.display())?;
                if let Some(c) = column {
                    write!(f, ": column {c}")?;
                }
                if let Some(r) = row {
                    write!(f, ", row {r}")?;
                }
                write!(f, ": {what}")
            }
            InvalidInput { path, what } => write!(f, "{}: {what}", path.display()),
        }
    }
}

impl std::error::Error for LogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LogError::Io { source, .. } => Some(source),
            LogError::Output(e) => e.source(),
            _ => None,
        }
    }
}

impl From<dnnctl_io::OutputError> for LogError {
    fn from(e: dnnctl_io::OutputError) -> Self {
        LogError::Output(e)
    }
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
