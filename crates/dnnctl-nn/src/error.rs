//! The crate's one error type: every way training, loading or stepping can fail on bad
//! input, with enough context (axis, column, row, path) to act on.

use std::fmt;
use std::path::PathBuf;

/// Errors of `dnnctl-nn`. No function of this crate panics on bad input; it returns one of
/// these instead.
#[derive(Debug)]
pub enum NnError {
    /// The three per-axis slices (inputs, targets, segments) differ in length.
    LengthMismatch {
        axis: String,
        inputs: usize,
        targets: usize,
        segments: usize,
    },
    /// Too few rows to train on (after holding out validation segments).
    TooFewRows {
        axis: String,
        rows: usize,
        needed: usize,
    },
    /// A NaN or infinite value in the data.
    NonFinite {
        axis: String,
        column: String,
        row: usize,
    },
    /// The targets are constant: normalized squared error is undefined.
    ConstantTarget { axis: String },
    /// A configuration value outside its valid range.
    InvalidConfig(String),
    /// A training or model option outside its valid range: the option (the field of
    /// [`crate::train::TrainConfig`] or [`crate::train::ModelOptions`]), the value given and
    /// what it must be.
    OutOfRange {
        setting: &'static str,
        value: String,
        requirement: String,
    },
    /// A parameter of a model file that makes the net meaningless: not finite, or of a
    /// magnitude no training produces ([`crate::param_check::MAX_PARAM_MAGNITUDE`]).
    BadParameter {
        path: PathBuf,
        axis: String,
        layer: usize,
        /// `weights[neuron][input]` or `biases[neuron]`.
        index: String,
        value: f64,
    },
    /// A number of a model file outside the range a trained model has (see
    /// [`crate::plausible`]): the file, the axis, the field, its value and the range.
    Implausible {
        path: PathBuf,
        axis: String,
        field: String,
        value: String,
        range: String,
    },
    /// The optimizer failed (other than the benign "not a descent direction" at convergence).
    Optimizer { axis: String, message: String },
    /// Training produced a non-finite loss.
    Diverged { axis: String, iteration: u64 },
    /// Reading or writing a file failed.
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// An output path refused before any work, or a write that failed (see `dnnctl-io`).
    Output(dnnctl_io::OutputError),
    /// A model file is not valid JSON of the expected shape.
    Parse {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// A model file of a format version this build does not read.
    FormatVersion {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    /// A model file whose contents are inconsistent (shapes, scaling, axis names).
    Shape { path: PathBuf, message: String },
    /// A parameter or state vector of the wrong length was handed in.
    ParamLength { expected: usize, found: usize },
}

impl fmt::Display for NnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NnError::LengthMismatch {
                axis,
                inputs,
                targets,
                segments,
            } => write!(
                f,
                "axis {axis}: {inputs} input rows, {targets} targets and {segments} segment ids (they must be equal)"
            ),
            NnError::TooFewRows { axis, rows, needed } => {
                write!(f, "axis {axis}: {rows} training rows, at least {needed} needed")
            }
            NnError::NonFinite { axis, column, row } => {
                write!(f, "axis {axis}: column {column}, row {row} is NaN or infinite")
            }
            NnError::ConstantTarget { axis } => write!(
                f,
                "axis {axis}: the target is constant over the training rows, so normalized squared error is undefined"
            ),
            NnError::InvalidConfig(msg) => write!(f, "invalid configuration: {msg}"),
            NnError::OutOfRange {
                setting,
                value,
                requirement,
            } => write!(f, "{setting} {value}: must {requirement}"),
            NnError::BadParameter {
                path,
                axis,
                layer,
                index,
                value,
            } => write!(
                f,
                "{}: axis {axis}, layer {layer}, {index} = {value}: a parameter must be finite \
                 and at most {} in magnitude (beyond it tanh neurons are steps and the net \
                 means nothing); the file is corrupt or not a trained model",
                path.display(),
                crate::param_check::MAX_PARAM_MAGNITUDE
            ),
            NnError::Implausible {
                path,
                axis,
                field,
                value,
                range,
            } => write!(
                f,
                "{}: axis {axis}: {field} is {value}, expected {range}; the file is corrupt, \
                 hand-edited or not a trained model (retrain with `dnnctl pretrain`)",
                path.display()
            ),
            NnError::Optimizer { axis, message } => {
                write!(f, "axis {axis}: optimizer failed: {message}")
            }
            NnError::Diverged { axis, iteration } => {
                write!(f, "axis {axis}: loss became non-finite at iteration {iteration}")
            }
            NnError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            NnError::Output(e) => write!(f, "{e}"),
            NnError::Parse { path, source } => {
                write!(f, "{}: not a dnnctl model file: {source}", path.display())
            }
            NnError::FormatVersion {
                path,
                found,
                expected,
            } => write!(
                f,
                "{}: model format version {found}, this build reads version {expected} (retrain with `dnnctl pretrain`)",
                path.display()
            ),
            NnError::Shape { path, message } => {
                write!(f, "{}: inconsistent model: {message}", path.display())
            }
            NnError::ParamLength { expected, found } => {
                write!(f, "parameter vector of length {found}, expected {expected}")
            }
        }
    }
}

impl std::error::Error for NnError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            NnError::Io { source, .. } => Some(source),
            NnError::Parse { source, .. } => Some(source),
            NnError::Output(e) => e.source(),
            _ => None,
        }
    }
}

impl From<dnnctl_io::OutputError> for NnError {
    fn from(e: dnnctl_io::OutputError) -> Self {
        NnError::Output(e)
    }
}
