//! The training options ([`TrainConfig`], [`Optimizer`], [`ModelOptions`]) and their check
//! before any work: each option's range, and the parameter counts a full-matrix BFGS run
//! can hold.

use std::fmt;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::NnError;
use crate::net::Layout;
use crate::scaling::ScalingMethod;

/// Which quasi-Newton method minimizes the loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "method")]
pub enum Optimizer {
    /// Full-matrix BFGS (the paper's and OpenNN's quasi-Newton method).
    Bfgs,
    /// Limited-memory BFGS keeping `memory` curvature pairs.
    Lbfgs { memory: usize },
}

/// Training options; `Default` is the paper's set-up.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    /// Hidden layer sizes (paper: 6, 6; the authors' code: 64, 64).
    pub hidden: Vec<usize>,
    pub scaling: ScalingMethod,
    /// Weight of the L2 penalty `l2 * sum w^2` (0 = none; the authors used 1e-3).
    pub l2: f64,
    pub seed: u64,
    /// Random-search iterations before the optimizer (OpenNN: 100; 0 = uniform start only).
    pub random_search_iterations: usize,
    pub optimizer: Optimizer,
    /// Optimizer iterations at most.
    pub max_iterations: u64,
    /// Stop when the gradient norm falls below this.
    pub tolerance_grad: f64,
    /// Stop when the loss changes by less than this between iterations.
    pub tolerance_cost: f64,
    /// Stop the optimizer after this much wall-clock time (then the result depends on speed).
    pub time_limit: Option<Duration>,
    /// Fraction of the segments held out for validation (0 = none; needs 2+ segments).
    pub validation_fraction: f64,
    /// Threads evaluating one axis's loss (its batch shards, see [`crate::batch`]); the
    /// result does not depend on it.
    pub threads: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            hidden: vec![6, 6],
            scaling: ScalingMethod::MinimumMaximum,
            l2: 0.0,
            seed: 0,
            random_search_iterations: 100,
            optimizer: Optimizer::Bfgs,
            max_iterations: 1000,
            tolerance_grad: 1e-9,
            tolerance_cost: f64::EPSILON,
            time_limit: None,
            validation_fraction: 0.2,
            threads: 1,
        }
    }
}

/// Most optimizer iterations per axis (and random-search iterations): far more than
/// training ever needs (BFGS converges in a few hundred), and a bound on its time.
pub const MAX_ITERATIONS: u64 = 1_000_000;
/// Most parameters a full-matrix BFGS run holds: its inverse Hessian is `n * n` doubles
/// (6,000 parameters: 288 MB); beyond it use L-BFGS. The authors' 64, 64 net has 4,673.
pub const MAX_BFGS_PARAMS: usize = 6_000;
/// Most parameters of any net trained (L-BFGS keeps `2 * memory` vectors of them): far
/// beyond what a 6-input controller needs.
pub const MAX_PARAMS: usize = 100_000;
/// Most curvature pairs L-BFGS keeps.
pub const MAX_LBFGS_MEMORY: usize = 100;
/// Longest time limit, s (a week): longer is no limit and overflows a `Duration`.
pub const MAX_TIME_LIMIT_S: f64 = 604_800.0;

fn out_of_range(setting: &'static str, value: impl fmt::Display, requirement: String) -> NnError {
    NnError::OutOfRange {
        setting,
        value: value.to_string(),
        requirement,
    }
}

/// A time limit of `seconds`, checked: in `(0, MAX_TIME_LIMIT_S]`.
pub fn time_limit(seconds: f64) -> Result<Duration, NnError> {
    if seconds.is_finite() && seconds > 0.0 && seconds <= MAX_TIME_LIMIT_S {
        Ok(Duration::from_secs_f64(seconds))
    } else {
        Err(out_of_range(
            "time_limit",
            seconds,
            format!("be in (0, {MAX_TIME_LIMIT_S}] s"),
        ))
    }
}

/// The largest pitch and roll command limit a model may store, degrees (the simulator flies
/// no more).
pub const MAX_TILT_LIMIT_DEG: f64 = 60.0;
/// The largest vertical-velocity command limit a model may store, m/s.
pub const MAX_VZ_LIMIT_M_S: f64 = 10.0;

/// What a model file stores beside the nets that comes from options, not data: the command
/// limits and the fuzzy scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelOptions {
    /// Pitch and roll command limit, degrees (the simulator's tilt limit).
    pub tilt_limit_deg: f64,
    /// Vertical-velocity command limit, m/s.
    pub vz_limit_m_s: f64,
    pub fuzzy_e_scale_m: f64,
    pub fuzzy_edot_scale_m_s: f64,
}

impl ModelOptions {
    /// Checks each option is finite and in its range: a tilt limit in (0, 60] degrees (the
    /// simulator flies no more), a vertical limit in (0, 10] m/s, fuzzy scales in (0, 100].
    pub fn validate(&self) -> Result<(), NnError> {
        let checks = [
            (
                "tilt_limit_deg",
                self.tilt_limit_deg,
                MAX_TILT_LIMIT_DEG,
                "degrees",
            ),
            ("vz_limit", self.vz_limit_m_s, MAX_VZ_LIMIT_M_S, "m/s"),
            ("fuzzy_e_scale", self.fuzzy_e_scale_m, 100.0, "m"),
            ("fuzzy_edot_scale", self.fuzzy_edot_scale_m_s, 100.0, "m/s"),
        ];
        for (setting, v, max, unit) in checks {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return Err(out_of_range(setting, v, format!("be in (0, {max}] {unit}")));
            }
        }
        Ok(())
    }
}

impl TrainConfig {
    /// Checks every option (the same check [`super::train_axis`] makes first).
    pub fn check(&self) -> Result<(), NnError> {
        self.validate().map(|_| ())
    }

    /// Checks every option and returns the net's layout.
    pub(super) fn validate(&self) -> Result<Layout, NnError> {
        let layout = Layout::new(&self.hidden)?;
        if !(0.0..=1e3).contains(&self.l2) {
            return Err(out_of_range("l2", self.l2, "be in [0, 1000]".into()));
        }
        if !(0.0..1.0).contains(&self.validation_fraction) {
            return Err(out_of_range(
                "validation_fraction",
                self.validation_fraction,
                "be in [0, 1)".into(),
            ));
        }
        if !(self.tolerance_grad >= 0.0 && self.tolerance_grad.is_finite()) {
            return Err(out_of_range(
                "tolerance_grad",
                self.tolerance_grad,
                "be finite and >= 0".into(),
            ));
        }
        if !(self.tolerance_cost >= 0.0 && self.tolerance_cost.is_finite()) {
            return Err(out_of_range(
                "tolerance_cost",
                self.tolerance_cost,
                "be finite and >= 0".into(),
            ));
        }
        if !(1..=MAX_ITERATIONS).contains(&self.max_iterations) {
            return Err(out_of_range(
                "max_iterations",
                self.max_iterations,
                format!(
                    "be 1 to {MAX_ITERATIONS} (0 would write a model the optimizer never \
                     trained)"
                ),
            ));
        }
        if self.random_search_iterations as u64 > MAX_ITERATIONS {
            return Err(out_of_range(
                "random_search_iterations",
                self.random_search_iterations,
                format!("be 0 to {MAX_ITERATIONS}"),
            ));
        }
        if let Some(t) = self.time_limit {
            time_limit(t.as_secs_f64())?;
        }
        if self.threads == 0 {
            return Err(out_of_range(
                "threads",
                self.threads,
                "be at least 1".into(),
            ));
        }
        if layout.n_params() > MAX_PARAMS {
            return Err(out_of_range(
                "hidden",
                format!("{:?}", self.hidden),
                format!(
                    "give at most {MAX_PARAMS} parameters (these layers have {})",
                    layout.n_params()
                ),
            ));
        }
        match self.optimizer {
            Optimizer::Lbfgs { memory } if !(1..=MAX_LBFGS_MEMORY).contains(&memory) => {
                return Err(out_of_range(
                    "lbfgs_memory",
                    memory,
                    format!("be 1 to {MAX_LBFGS_MEMORY}"),
                ));
            }
            Optimizer::Bfgs if layout.n_params() > MAX_BFGS_PARAMS => {
                return Err(out_of_range(
                    "hidden",
                    format!("{:?}", self.hidden),
                    format!(
                        "give at most {MAX_BFGS_PARAMS} parameters for BFGS (these layers \
                         have {}; its inverse Hessian holds their square): use fewer \
                         neurons or L-BFGS",
                        layout.n_params()
                    ),
                ));
            }
            _ => {}
        }
        Ok(layout)
    }
}
