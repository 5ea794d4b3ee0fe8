//! What can go wrong in an experiment, as one enum: the errors of the crates it drives,
//! passed through unchanged (their messages and causes are the user's), and the experiment's
//! own, each with the words the command line has always printed.

use std::path::PathBuf;

use dnnctl_ident::IdentError;
use dnnctl_ingest::IngestError;
use dnnctl_io::OutputError;
use dnnctl_logs::LogError;
use dnnctl_nn::NnError;
use dnnctl_online::settings::SettingsError;
use dnnctl_report::ReportError;
use dnnctl_sim::sim::ConfigError;
use dnnctl_sim::trajectory::TrajectoryError;
use dnnctl_sim::vehicle::VehicleError;

use crate::reference::ReferenceError;

#[derive(Debug, thiserror::Error)]
pub enum LabError {
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Report(#[from] ReportError),
    #[error(transparent)]
    Sim(#[from] ConfigError),
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
    #[error(transparent)]
    Nn(#[from] NnError),
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Log(#[from] LogError),
    #[error(transparent)]
    Ingest(#[from] IngestError),
    #[error(transparent)]
    Ident(#[from] IdentError),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    #[error("cannot start the worker threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// The data's largest command is beyond what a model may store (and no option or vehicle
    /// file gives the limit).
    #[error(
        "axis {axis}: the dataset's largest command, {seen:.4} {unit}, is beyond the largest \
         command limit a model may store ({max:.4} {unit}, {flag}'s range); a unit read \
         wrongly (degrees as radians)? Give the limit with {flag} or --vehicle FILE, or fix \
         the mapping's unit"
    )]
    ImplausibleLimit {
        axis: &'static str,
        seen: f64,
        max: f64,
        unit: &'static str,
        flag: &'static str,
    },
    /// One model file given twice to a seed study.
    #[error(
        "--models: {} and {} are the same file: it would be counted as two DNN0s; expected \
         each model once",
        .first.display(),
        .second.display()
    )]
    SameModelTwice { first: PathBuf, second: PathBuf },
    #[error("--repetitions must be at least 1")]
    NoRepetitions,
    #[error("loading DNN0 from {}", .path.display())]
    LoadModel {
        path: PathBuf,
        #[source]
        source: Box<LabError>,
    },
    /// The cache of tuned gains cannot be used (its directory, or the executable it is keyed
    /// by).
    #[error("the cache of tuned gains: {}: {what}", .path.display())]
    TuneCache { path: PathBuf, what: String },
    #[error("--scenario {name}: no such scenario; expected one of {known}")]
    UnknownScenario { name: String, known: String },
    #[error(
        "--scenario {scenario}: its last change is at {last_change_s} s after the hover, the \
         scored flight of {scored_s} s ends before it; give --duration above {last_change_s} \
         ({needed_s} shows the scenario whole)"
    )]
    ScenarioTooShort {
        scenario: String,
        last_change_s: f64,
        scored_s: f64,
        needed_s: f64,
    },
    #[error("no PID gains of the search grid finished the training flights")]
    NoTunedGains,
    /// `evaluate --log` without `--duration`: the log's reference is what is scored after
    /// the hover, and it must outlast the hover and fit a flight.
    #[error(
        "{}: the log's reference lasts {duration_s:.3} s; flown as it is (without --duration) \
         the scored time after the {hover_s} s hover must be positive and the flight at most \
         {max_s} s; give --duration (the scored time) or a shorter --hover",
        .path.display()
    )]
    LogDuration {
        path: PathBuf,
        duration_s: f64,
        hover_s: f64,
        max_s: f64,
    },
    #[error("computing the report")]
    ComputeReport(#[source] ReportError),
    #[error("writing the report to {}", .dir.display())]
    WriteReport {
        dir: PathBuf,
        #[source]
        source: Box<LabError>,
    },
    #[error("writing {}", .path.display())]
    WriteFlight {
        path: PathBuf,
        #[source]
        source: LogError,
    },
    /// A log that cannot be resampled onto its control steps (the resampler's reason).
    #[error("{}: {what}", .path.display())]
    Resample { path: PathBuf, what: String },
    #[error("{}: no flight log found there", .path.display())]
    NoLog { path: PathBuf },
    #[error("{}: holds {count} logs; give one", .path.display())]
    ManyLogs { path: PathBuf, count: usize },
    #[error(
        "{}: the log's reference has {messages} messages; at least 2 are needed to fly it",
        .path.display()
    )]
    ShortReference { path: PathBuf, messages: usize },
    #[error("{log}: the recorded reference cannot be flown")]
    Unflyable {
        log: String,
        #[source]
        source: TrajectoryError,
    },
    #[error("{}: no run of at least 3 control steps to replay", .path.display())]
    NothingToReplay { path: PathBuf },
    /// Shadow mode on a log without commands (a tracking log): it compares the recorded
    /// commands with the nets'.
    #[error(
        "{}: the log has no commands ({why}); shadow mode (--open-loop) compares the \
         recorded commands with DNN0's and the online DNN's, so it needs them; to fly the \
         log's reference with every controller, give --log FILE without --open-loop",
        .path.display()
    )]
    NoCommands { path: PathBuf, why: String },
    /// Shadow mode on a log whose control rate is not the model's: refused, since the
    /// comparison with the recorded commands would measure the rate, not the nets.
    #[error(
        "shadow mode refuses {}: {}; replayed at the log's rate the nets' commands \
         cannot be compared with the recorded ones",
        .log.display(),
        .mismatch
    )]
    RateMismatch {
        log: PathBuf,
        mismatch: dnnctl_nn::rate::RateMismatch,
    },
    /// A model whose z net commands another kind than the vehicle flown or the log replayed
    /// ([`crate::zcommand`]): refused before any flight.
    #[error(
        "{}: the model's z net commands {} ({}), but {against} takes {} ({}): a {} command \
         read as {} is garbage; pretrain a model on logs of this kind (ingest records the \
         logs' kind, pretrain stores it)",
        .model.display(),
        .model_kind.kind(),
        .model_kind.why(),
        .kind,
        .kind.unit(),
        .model_kind.kind(),
        .kind
    )]
    ZCommandMismatch {
        model: PathBuf,
        model_kind: dnnctl_nn::zcommand::ZCommandOf,
        /// What the other side is: "the vehicle file x.toml", "the log y.mcap".
        against: String,
        kind: dnnctl_nn::zcommand::ZCommand,
    },
}

impl LabError {
    /// `error` with the report directory it was writing.
    pub(crate) fn writing_report(dir: &std::path::Path, error: impl Into<LabError>) -> LabError {
        LabError::WriteReport {
            dir: dir.to_path_buf(),
            source: Box::new(error.into()),
        }
    }
}

pub type Result<T, E = LabError> = std::result::Result<T, E>;
