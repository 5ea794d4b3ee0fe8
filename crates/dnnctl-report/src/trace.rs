//! The input of a report: one flight of one controller on one trajectory.
//!
//! A `Trace` is plain data (serde), filled by whoever flew it (the simulator, a log
//! replay), so this crate depends on no other dnnctl crate. Positions are per control
//! step, the reference and the true position side by side, in metres in the world frame.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::ReportError;

/// One flight: a controller flying a trajectory once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// Controller name, e.g. `PID`, `DNN0`, `DNN`; a column of the MAE table.
    pub controller: String,
    /// Trajectory name, e.g. `slow circle`; a row of the MAE table.
    pub trajectory: String,
    /// Repetition index (0-based or 1-based, as the caller likes); unique per
    /// (trajectory, controller).
    pub repetition: u32,
    /// The noise seed of this repetition, listed in the report.
    pub seed: u64,
    /// Sample time of each control step in seconds, strictly increasing.
    pub t_s: Vec<f64>,
    /// Reference position per step, metres.
    pub reference_m: Vec<[f64; 3]>,
    /// Actual (true) position per step, metres.
    pub actual_m: Vec<[f64; 3]>,
    /// Compute time of the controller per step in microseconds, if measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compute_us: Option<Vec<f64>>,
    /// Event counters (e.g. `nan_guard`, `rollback`, `saturated`), summed in the report. An
    /// event `stopped: <why>` marks a flight that ended early; the findings name it.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub events: BTreeMap<String, u64>,
}

impl Trace {
    /// A trace without compute times or events.
    pub fn new(
        trajectory: impl Into<String>,
        controller: impl Into<String>,
        repetition: u32,
        seed: u64,
        t_s: Vec<f64>,
        reference_m: Vec<[f64; 3]>,
        actual_m: Vec<[f64; 3]>,
    ) -> Self {
        Trace {
            controller: controller.into(),
            trajectory: trajectory.into(),
            repetition,
            seed,
            t_s,
            reference_m,
            actual_m,
            compute_us: None,
            events: BTreeMap::new(),
        }
    }

    /// `trajectory/controller/rep N`, the name used in error messages.
    pub fn label(&self) -> String {
        format!(
            "{}/{}/rep {}",
            self.trajectory, self.controller, self.repetition
        )
    }

    /// Checks the trace is usable: names set, non-empty, all series as long as `t_s`,
    /// all values finite, times strictly increasing, compute times non-negative.
    pub fn validate(&self) -> Result<(), ReportError> {
        let trace = self.label();
        if self.trajectory.trim().is_empty() || self.controller.trim().is_empty() {
            return Err(ReportError::InvalidSpec {
                reason: format!("trace {trace} has an empty trajectory or controller name"),
            });
        }
        let n = self.t_s.len();
        if n == 0 {
            return Err(ReportError::EmptyTrace { trace });
        }
        let lengths = [
            ("reference_m", self.reference_m.len()),
            ("actual_m", self.actual_m.len()),
            ("compute_us", self.compute_us.as_ref().map_or(n, Vec::len)),
        ];
        for (field, found) in lengths {
            if found != n {
                return Err(ReportError::LengthMismatch {
                    trace,
                    field,
                    expected: n,
                    found,
                });
            }
        }
        let bad = |field, index, value| ReportError::InvalidValue {
            trace: trace.clone(),
            field,
            index,
            value,
        };
        for (index, &t) in self.t_s.iter().enumerate() {
            if !t.is_finite() {
                return Err(bad("t_s", index, t));
            }
            if index > 0 && t <= self.t_s[index - 1] {
                return Err(ReportError::TimeNotIncreasing {
                    trace: trace.clone(),
                    index,
                });
            }
        }
        for (field, series) in [
            ("reference_m", &self.reference_m),
            ("actual_m", &self.actual_m),
        ] {
            for (index, p) in series.iter().enumerate() {
                if let Some(&v) = p.iter().find(|v| !v.is_finite()) {
                    return Err(bad(field, index, v));
                }
            }
        }
        if let Some(us) = &self.compute_us {
            for (index, &v) in us.iter().enumerate() {
                if !v.is_finite() || v < 0.0 {
                    return Err(bad("compute_us", index, v));
                }
            }
        }
        Ok(())
    }
}
