//! The error of turning logs into a dataset: a container's or the dataset's own error passed
//! through as it is, or what the roles, the mapping, the clocks and the sample count can get
//! wrong. Every variant names the file and the place (topic, message, row, column).

use std::path::PathBuf;

use dnnctl_dataset::DatasetError;
use dnnctl_logs::LogError;

/// A topic found in a log, for the error that lists them all.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicListing {
    pub topic: String,
    pub schema: String,
    pub encoding: String,
    pub count: u64,
}

/// Everything that can go wrong reading a flight's roles from its logs and building the dataset.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    /// The container could not be read ([`dnnctl_logs`]).
    #[error(transparent)]
    Log(#[from] LogError),
    /// The dataset could not be written ([`dnnctl_dataset`]).
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A PX4 ULog file that cannot be read: the byte offset and what was expected.
    #[error("{}: PX4 ULog at byte offset {offset}: {what}", path.display())]
    Ulog {
        path: PathBuf,
        offset: u64,
        what: String,
    },
    /// A message whose bytes do not decode under its schema.
    #[error("{}: topic {topic}, message {message}: {what}", path.display())]
    Decode {
        path: PathBuf,
        topic: String,
        /// 0-based index of the message on its topic.
        message: u64,
        what: String,
    },
    /// Logs at different control rates: a dataset, and the model trained on it, has one.
    #[error(
        "{}: its commands run at {log_hz} Hz, the dataset's other logs at {dataset_hz} Hz \
         (their median): one dataset holds logs of one control rate, since the nets' inputs \
         e_k-1, e_k-2 are the errors one and two steps back and the model stores one rate; \
         ingest the logs of each rate into a dataset of their own",
        path.display()
    )]
    MixedRates {
        path: PathBuf,
        log_hz: String,
        dataset_hz: String,
    },
    /// Logs whose z commands are of different kinds: a dataset, and the model trained on it,
    /// commands one.
    #[error(
        "{}: its z command is {log_kind} ({}), the first log's ({}) is {first_kind} ({}): one dataset \
         holds logs of one z command kind, since the z net learns one (a vertical velocity in \
         m/s or a thrust in N) and the model stores it; ingest the logs of each kind into a \
         dataset of their own (a CSV mapping declares the kind with csv.z_command)",
        path.display(),
        log_kind.unit(),
        first.display(),
        first_kind.unit(),
    )]
    MixedZCommands {
        path: PathBuf,
        log_kind: dnnctl_nn::zcommand::ZCommand,
        first: PathBuf,
        first_kind: dnnctl_nn::zcommand::ZCommand,
    },
    /// A role (pose, reference, command) that no topic fills; every topic is listed.
    #[error("{}: {what}{}", path.display(), listing(topics))]
    Topic {
        path: PathBuf,
        what: String,
        topics: Vec<TopicListing>,
    },
    /// A value that is NaN or infinite (an error only with `--strict`; otherwise the row or
    /// message is a counted dropout).
    #[error(
        "{}: {place}: expected a finite number, found NaN or infinity (--strict refuses \
         it; without --strict the row or message is left out, counted and splits segments)",
        path.display()
    )]
    NonFinite {
        path: PathBuf,
        /// "topic /pose, message 12, field pose.position.x" or "line 5, column x_m".
        place: String,
    },
    /// Time going backwards on one topic or in one CSV column.
    #[error(
        "{}: {place}: time goes backwards ({found_s} s after {previous_s} s); expected \
         non-decreasing times",
        path.display()
    )]
    TimeBackwards {
        path: PathBuf,
        place: String,
        previous_s: f64,
        found_s: f64,
    },
    /// A row whose time is far ahead of the next one's while its neighbours are in order
    /// ([`crate::rows::time_outliers`]): an error with `--strict`, or when there are many.
    #[error(
        "{}: {place}: {what} (a time outlier: ahead of the next row's time by more than \
         options.gap_periods median periods while the rows either side are in order); {}",
        path.display(),
        if *count > 1 {
            format!(
                "{count} of {rows} rows are, more than {:.0} %: the clock is broken, expected \
                 one time per row that advances",
                100.0 * crate::rows::MAX_TIME_OUTLIER_FRACTION
            )
        } else {
            "--strict refuses it (without it the row is left out and counted)".to_string()
        }
    )]
    TimeOutlier {
        path: PathBuf,
        place: String,
        /// "the time 1e300 s, the next 12.34 s".
        what: String,
        count: u64,
        rows: usize,
    },
    /// Two messages of one topic at the same time (an error only with `--strict`; otherwise
    /// the first is kept and the repeats counted).
    #[error(
        "{}: {place}: the time {time_s} s repeats that of the message before it (a duplicate; \
         --strict refuses it, without it the first is kept and the repeats are counted)",
        path.display()
    )]
    DuplicateTime {
        path: PathBuf,
        place: String,
        time_s: f64,
    },
    /// A forward time jump of more than `limit_periods` median periods (an error only
    /// with `--strict`; otherwise a counted gap that splits segments).
    #[error(
        "{}: {place}: time jumps from {previous_s} s to {found_s} s ({periods:.1} median \
         periods, more than options.gap_periods = {limit_periods}); --strict refuses \
         time jumps (without it they are counted and split segments)",
        path.display()
    )]
    TimeJump {
        path: PathBuf,
        place: String,
        previous_s: f64,
        found_s: f64,
        periods: f64,
        limit_periods: f64,
    },
    /// A log without commands (a tracking log) given to `ingest`: a dataset pairs each
    /// step's tracking errors with the command that answered them.
    #[error(
        "{}: the log has no commands ({why}); a dataset pairs each control step's tracking \
         errors with the command that answered them, so ingest needs them (in a CSV the \
         command columns: csv.command = [x, y, z], or csv.command_quaternion with \
         csv.command_z; in a bag, an MCAP or a ULog the command topic: --command-topic, or \
         [command] topic in a mapping file); a tracking \
         log can be flown as a reference (evaluate --log) or identified for what it gives \
         (identify)",
        path.display()
    )]
    NoCommands { path: PathBuf, why: String },
    /// A mapping file (TOML) or a mapping option that cannot be used.
    #[error("{}: {what}", path.display())]
    Mapping { path: PathBuf, what: String },
    /// Fewer samples than asked for (`axis` is the first axis short; all share the steps);
    /// `logs` says, per log, what it gave and why not more, and `advice` what to do.
    #[error(
        "not enough samples: {available} per axis available (the axes share the control \
         steps), {wanted} asked for; {logs}; {advice}"
    )]
    NotEnoughSamples {
        axis: char,
        wanted: usize,
        available: usize,
        logs: String,
        advice: String,
    },
}

fn listing(topics: &[TopicListing]) -> String {
    if topics.is_empty() {
        return "; the log has no topics".into();
    }
    let mut s = String::from("; topics in the log:");
    for t in topics {
        s.push_str(&format!(
            "\n    {}  {} ({}), {} messages",
            t.topic, t.schema, t.encoding, t.count
        ));
    }
    s
}

impl IngestError {
    /// An operating-system error on `path` while doing `action` (a [`LogError::io`]).
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        IngestError::Log(LogError::io(path, action, source))
    }

    /// A CSV file that does not have the expected shape (a [`LogError::Csv`]).
    pub fn csv(path: impl Into<PathBuf>, line: u64, column: Option<String>, what: String) -> Self {
        IngestError::Log(LogError::Csv {
            path: path.into(),
            line,
            column,
            what,
        })
    }

    /// A topic whose type cannot serve (a [`LogError::Schema`]).
    pub fn schema(path: impl Into<PathBuf>, topic: String, schema: String, what: String) -> Self {
        IngestError::Log(LogError::Schema {
            path: path.into(),
            topic,
            schema,
            what,
        })
    }

    /// A value that cannot be used (a [`LogError::InvalidInput`]).
    pub fn invalid(path: impl Into<PathBuf>, what: String) -> Self {
        IngestError::Log(LogError::InvalidInput {
            path: path.into(),
            what,
        })
    }
}
