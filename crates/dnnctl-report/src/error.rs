//! The one error type of this crate.
//!
//! Every way `Report::compute` or `Report::write` can fail has its own variant, so the CLI
//! can print a precise message and tests can match on the cause. `Display` is written by
//! hand (no derive crate) and names the trace or file concerned.

use std::fmt;

/// Why a report could not be computed, rendered or written.
#[derive(Debug)]
pub enum ReportError {
    /// `Report::compute` was given no traces at all.
    NoTraces,
    /// A trace has no samples.
    EmptyTrace {
        /// `trajectory/controller/rep N` of the trace.
        trace: String,
    },
    /// Two per-step series of one trace differ in length.
    LengthMismatch {
        /// `trajectory/controller/rep N` of the trace.
        trace: String,
        /// The series whose length differs from `t_s`.
        field: &'static str,
        /// The length of `t_s`.
        expected: usize,
        /// The length of `field`.
        found: usize,
    },
    /// A NaN or infinite value (or a negative compute time).
    InvalidValue {
        /// `trajectory/controller/rep N` of the trace.
        trace: String,
        /// The series holding the value.
        field: &'static str,
        /// The step index of the value.
        index: usize,
        /// The value itself, for the message.
        value: f64,
    },
    /// Sample times must strictly increase.
    TimeNotIncreasing {
        /// `trajectory/controller/rep N` of the trace.
        trace: String,
        /// The first index whose time is not after the previous one.
        index: usize,
    },
    /// Every sample of a trace lies before the scoring start time.
    NothingScored {
        /// `trajectory/controller/rep N` of the trace.
        trace: String,
        /// The scoring start time of the spec.
        scoring_start_s: f64,
        /// The last sample time of the trace.
        last_t_s: f64,
    },
    /// Two traces share trajectory, controller and repetition.
    DuplicateTrace {
        /// `trajectory/controller/rep N` of the traces.
        trace: String,
    },
    /// A metric helper was given two position series of different lengths, or none.
    SeriesMismatch {
        /// Length of the reference series.
        reference: usize,
        /// Length of the actual series.
        actual: usize,
    },
    /// The report spec is not usable.
    InvalidSpec {
        /// What is wrong with it.
        reason: String,
    },
    /// plotters failed to draw a figure.
    Plot {
        /// The figure's file name.
        figure: String,
        /// plotters' message.
        message: String,
    },
    /// The report could not be serialized to JSON.
    Json {
        /// serde_json's message.
        message: String,
    },
    /// The report directory was refused before any work, or writing it failed (see
    /// `dnnctl-io`: an existing directory that is not a report is never replaced).
    Output(dnnctl_io::OutputError),
}

impl fmt::Display for ReportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReportError::NoTraces => write!(f, "no traces to report on"),
            ReportError::EmptyTrace { trace } => write!(f, "trace {trace} has no samples"),
            ReportError::LengthMismatch {
                trace,
                field,
                expected,
                found,
            } => write!(
                f,
                "trace {trace}: {field} has {found} samples but t_s has {expected}"
            ),
            ReportError::InvalidValue {
                trace,
                field,
                index,
                value,
            } => write!(f, "trace {trace}: {field}[{index}] is {value}, not a finite value"),
            ReportError::TimeNotIncreasing { trace, index } => write!(
                f,
                "trace {trace}: t_s[{index}] is not after t_s[{}]; sample times must strictly increase",
                index.saturating_sub(1)
            ),
            ReportError::NothingScored {
                trace,
                scoring_start_s,
                last_t_s,
            } => write!(
                f,
                "trace {trace} ends at {last_t_s} s, before scoring starts at {scoring_start_s} s"
            ),
            ReportError::DuplicateTrace { trace } => {
                write!(f, "trace {trace} appears more than once")
            }
            ReportError::SeriesMismatch { reference, actual } => write!(
                f,
                "reference has {reference} samples and actual has {actual}; they must be equal and non-zero"
            ),
            ReportError::InvalidSpec { reason } => write!(f, "invalid report spec: {reason}"),
            ReportError::Plot { figure, message } => {
                write!(f, "could not draw {figure}: {message}")
            }
            ReportError::Json { message } => write!(f, "could not serialize the report: {message}"),
            ReportError::Output(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ReportError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ReportError::Output(e) => e.source(),
            _ => None,
        }
    }
}

impl From<dnnctl_io::OutputError> for ReportError {
    fn from(e: dnnctl_io::OutputError) -> Self {
        ReportError::Output(e)
    }
}
