//! The control rate a model was trained at, and the check that a log, a flight or a caller
//! steps it at that rate.
//!
//! Why: a net's inputs `e_k-1, e_k-2` are the errors one and two control steps back, and the
//! online learner's step and the guards count control steps. A model trained on 100 Hz logs
//! and stepped at 50 Hz sees histories twice as far apart as it learnt from: its commands
//! are not the ones it was trained to give. The model file stores its rate
//! (`control_rate_hz`, from the dataset's manifest); a file written before it did is the
//! paper's, 100 Hz, and says so ([`RateOf::Assumed`]).

use std::fmt;
use std::path::{Path, PathBuf};

/// The paper's control rate (and every model file's that states none), Hz.
pub const PAPER_CONTROL_RATE_HZ: f64 = 100.0;
/// Largest control rate a model may store, Hz (the simulator's and a vehicle file's limit).
pub const MAX_CONTROL_RATE_HZ: f64 = 1000.0;
/// Two rates agree when they differ by at most this fraction of the model's: a log's rate
/// is a median of measured periods (a 100 Hz log reads 99.98 Hz), while 50 against 100 Hz
/// is a factor of two.
pub const RATE_TOLERANCE: f64 = 0.05;

/// Where a model's control rate comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RateOf {
    /// Stated in the model file (`control_rate_hz`).
    Stated(f64),
    /// Not stated (a file written before the rate was stored): the paper's 100 Hz.
    Assumed,
}

impl RateOf {
    pub fn hz(self) -> f64 {
        match self {
            RateOf::Stated(hz) => hz,
            RateOf::Assumed => PAPER_CONTROL_RATE_HZ,
        }
    }

    /// The rate and where it comes from, for messages.
    pub fn describe(self) -> String {
        match self {
            RateOf::Stated(hz) => {
                format!("{} Hz (its control_rate_hz)", crate::plausible::short(hz))
            }
            RateOf::Assumed => format!(
                "{PAPER_CONTROL_RATE_HZ} Hz (the paper's, assumed: the file states no \
                 control_rate_hz, it was written before models stored their rate)"
            ),
        }
    }
}

/// Whether `other_hz` is the model's rate, within [`RATE_TOLERANCE`].
pub fn agrees(model_hz: f64, other_hz: f64) -> bool {
    (other_hz - model_hz).abs() <= RATE_TOLERANCE * model_hz
}

/// A model stepped at another rate than it was trained at.
#[derive(Debug, Clone, PartialEq)]
pub struct RateMismatch {
    /// The model file.
    pub model: PathBuf,
    pub model_rate: RateOf,
    /// What steps it ("the log x.csv's commands", "the caller's control_rate_hz").
    pub other: String,
    pub other_hz: f64,
}

impl fmt::Display for RateMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: the model was trained at {}, but {} run at {} Hz; its nets' inputs e_k-1, \
             e_k-2 are the errors one and two steps back at its own rate, so at another rate \
             its commands are not the ones it learnt (pretrain a model on logs at {} Hz)",
            self.model.display(),
            self.model_rate.describe(),
            self.other,
            crate::plausible::short(self.other_hz),
            crate::plausible::short(self.other_hz),
        )
    }
}

impl std::error::Error for RateMismatch {}

/// `Ok` when `other_hz` agrees with the model's rate, else the mismatch naming both.
pub fn check(
    model: &Path,
    model_rate: RateOf,
    other: &str,
    other_hz: f64,
) -> Result<(), RateMismatch> {
    if agrees(model_rate.hz(), other_hz) {
        return Ok(());
    }
    Err(RateMismatch {
        model: model.to_path_buf(),
        model_rate,
        other: other.to_string(),
        other_hz,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measured_rate_agrees_and_half_the_rate_does_not() {
        assert!(agrees(100.0, 99.98));
        assert!(agrees(50.0, 51.0));
        assert!(!agrees(100.0, 50.0));
        assert!(!agrees(50.0, 100.0));
    }

    #[test]
    fn the_mismatch_names_both_rates_and_where_the_model_s_comes_from() {
        let e = check(
            Path::new("m.json"),
            RateOf::Assumed,
            "the log l.csv's commands",
            50.0,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("m.json") && e.contains("100 Hz (the paper's, assumed"),
            "{e}"
        );
        assert!(e.contains("l.csv's commands run at 50 Hz"), "{e}");
        let e = check(
            Path::new("m.json"),
            RateOf::Stated(50.0),
            "the flight",
            100.0,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("50 Hz (its control_rate_hz)") && e.contains("at 100 Hz"),
            "{e}"
        );
        assert!(check(Path::new("m.json"), RateOf::Stated(50.0), "x", 50.0).is_ok());
    }
}
