//! Pretraining DNN0 for one axis (and three in parallel): validation split by segment,
//! scaling statistics, random-search initialization, then BFGS (or L-BFGS) with a
//! More-Thuente line search on normalized squared error.
//!
//! - Loss: `NSE = sum (y_s - t_s)^2 / sum (t_s - mean t_s)^2` over the training rows, on the
//!   scaled targets (OpenNN's definition), plus `l2 * sum w^2` when `l2 > 0`.
//! - Validation: whole segments are held out (neighbouring samples of one flight are nearly
//!   identical, so a random row split would leak), chosen by the seeded generator. After
//!   every optimizer iteration the validation NSE is computed and the parameters with the
//!   best one are kept; with no validation segments the last iterate is kept.
//! - Initialization: OpenNN's random search (100 iterations from a uniform `[-1, 1]` start,
//!   unit random directions, step 1.0 shrunk by 0.9 every 10 iterations, a step kept only
//!   when it lowers the loss).
//! - Optimizer: argmin's BFGS with an identity initial inverse Hessian. When the line search
//!   reports that the BFGS direction is not a descent direction, the run restarts from the
//!   last iterate along the gradient (OpenNN's fallback); when even that fails the run has
//!   converged to machine precision and ends as "converged", not as an error.
//! - Determinism: the generator is ChaCha8 seeded with `seed`, one stream per axis and
//!   purpose, so the same seed and data give the same parameters (unless the time limit
//!   cut the run). Wall-clock time is returned beside the record, not inside it, so that
//!   model files are byte-identical.
//!
//! The stages, one module each: [`config`] (the options and their check), [`data`] (the
//! data's check, the validation split by segment, the scaling and the batches), [`init`]
//! (the random search), [`optimize`] (the BFGS or L-BFGS run with its restarts and the
//! validation tracking); [`train_axis`] runs them in order and writes the record.

mod config;
mod data;
mod init;
mod optimize;

use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::batch::{sse, Scratch};
use crate::error::NnError;
use crate::net::{Net, INPUTS};

pub use config::{
    time_limit, ModelOptions, Optimizer, TrainConfig, MAX_BFGS_PARAMS, MAX_ITERATIONS,
    MAX_LBFGS_MEMORY, MAX_PARAMS, MAX_TILT_LIMIT_DEG, MAX_TIME_LIMIT_S, MAX_VZ_LIMIT_M_S,
};

/// One axis's training data, as plain slices: row `r` is `inputs[r]` (in the order
/// `[e0, e1, e2, de0, de1, de2]`), `targets[r]` (the command) and `segments[r]` (which
/// flight or segment the row comes from, for the validation split).
#[derive(Debug, Clone, Copy)]
pub struct AxisData<'a> {
    /// Axis name for messages and the model file (`x`, `y`, `z`).
    pub name: &'a str,
    pub inputs: &'a [[f64; INPUTS]],
    pub targets: &'a [f64],
    pub segments: &'a [u32],
}

/// Why the optimizer stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// Gradient or loss-change tolerance met.
    Converged,
    /// The line search found no descent direction, even along the gradient: converged to
    /// the precision the loss can be evaluated at.
    ConvergedNoDescent,
    MaxIterations,
    TimeLimit,
}

impl Termination {
    pub fn as_str(self) -> &'static str {
        match self {
            Termination::Converged => "converged",
            Termination::ConvergedNoDescent => "converged (no descent direction)",
            Termination::MaxIterations => "maximum iterations",
            Termination::TimeLimit => "time limit",
        }
    }
}

/// What the model file records about one axis's training (no wall-clock time: see the
/// module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    pub seed: u64,
    pub optimizer: Optimizer,
    pub l2: f64,
    pub random_search_iterations: usize,
    /// NSE on the training rows after random search.
    pub initial_nse: f64,
    /// Optimizer iterations run (over restarts).
    pub iterations: u64,
    /// The iteration whose parameters were kept (best validation NSE).
    pub best_iteration: u64,
    pub termination: Termination,
    /// Restarts along the gradient after "not a descent direction".
    pub restarts: u32,
    /// Loss-and-gradient evaluations on the training rows.
    pub evaluations: u64,
    pub train_rows: usize,
    pub validation_rows: usize,
    pub validation_segments: Vec<u32>,
    /// NSE of the kept parameters (without the L2 term).
    pub train_nse: f64,
    pub validation_nse: Option<f64>,
    /// The samples left out of training as command outliers ([`crate::robust`]); absent when
    /// there were none (so a clean dataset's model file is what it always was).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outliers: Option<OutlierRecord>,
    /// The samples left out of training for an outlier input ([`crate::robust`]); absent
    /// when there were none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_outliers: Option<InputOutlierRecord>,
}

/// The samples of one axis's data with an outlier input (e in m, edot in m/s), as the model
/// file records them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputOutlierRecord {
    /// How many samples were left out.
    pub samples: usize,
    /// The input column of the worst outlier (`e0` .. `de2`).
    pub column: String,
    /// The outlier of largest magnitude (m or m/s).
    pub worst: f64,
    /// The robust fences of that column (m or m/s).
    pub fences: [f64; 2],
}

/// The command outliers of one axis's data, as the model file records them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutlierRecord {
    /// How many samples were left out.
    pub samples: usize,
    /// The outlier of largest magnitude (rad or m/s).
    pub worst: f64,
    /// The robust fences of the axis's commands (rad or m/s).
    pub fences: [f64; 2],
}

/// A trained axis: the net, its record, and the wall-clock time it took.
#[derive(Debug, Clone)]
pub struct AxisTraining {
    pub net: Net,
    pub record: TrainingRecord,
    pub seconds: f64,
}

/// Where one axis's training is, for progress bars.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Index of the axis in the call.
    pub axis: usize,
    pub iteration: u64,
    pub max_iterations: u64,
    /// Training loss (NSE plus any L2 term).
    pub loss: f64,
    pub validation_nse: Option<f64>,
    pub finished: bool,
}

/// A progress callback shared with the training threads.
pub type ProgressFn = Arc<dyn Fn(&Progress) + Send + Sync>;

/// Trains one axis. `axis` is the axis's index (it picks the generator streams, so the
/// three axes of one seed get different random starts).
pub fn train_axis(
    data: &AxisData<'_>,
    config: &TrainConfig,
    axis: usize,
    progress: Option<ProgressFn>,
) -> Result<AxisTraining, NnError> {
    let started = Instant::now();
    let layout = config.validate()?;
    let prepared = data::prepare(data, config, &layout, axis)?;
    let train = &prepared.train;

    let mut scratch = Scratch::new(&layout).with_threads(config.threads);
    let mut init_rng = rng(config.seed, axis, 0);
    let start = init::random_search(
        &layout,
        train,
        config,
        &mut scratch,
        &mut init_rng,
        data.name,
    )?;
    let initial_nse = sse(&layout, &start, train, &mut scratch) / train.denominator();

    let run = optimize::Run {
        name: data.name,
        axis,
        layout: &layout,
        train,
        validation: &prepared.validation,
        start,
        started,
        progress: &progress,
    };
    let minimized = optimize::minimize(run, config)?;

    let best = minimized.params;
    let train_nse = sse(&layout, &best, train, &mut scratch) / train.denominator();
    let validation_nse = prepared
        .validation
        .as_ref()
        .map(|v| sse(&layout, &best, v, &mut scratch) / v.denominator());
    if !train_nse.is_finite() {
        return Err(NnError::Diverged {
            axis: data.name.to_string(),
            iteration: minimized.iterations,
        });
    }
    if let Some(p) = &progress {
        p(&Progress {
            axis,
            iteration: minimized.iterations,
            max_iterations: config.max_iterations,
            loss: train_nse,
            validation_nse,
            finished: true,
        });
    }
    let net = Net::new(
        layout,
        best,
        prepared.input_scaling,
        prepared.output_scaling,
    )?;
    Ok(AxisTraining {
        net,
        record: TrainingRecord {
            seed: config.seed,
            optimizer: config.optimizer,
            l2: config.l2,
            random_search_iterations: config.random_search_iterations,
            initial_nse,
            iterations: minimized.iterations,
            best_iteration: minimized.best_iteration,
            termination: minimized.termination,
            restarts: minimized.restarts,
            evaluations: minimized.evaluations,
            train_rows: prepared.train_rows,
            validation_rows: prepared.validation_rows,
            validation_segments: prepared.validation_segments,
            train_nse,
            validation_nse,
            outliers: None,
            input_outliers: None,
        },
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Trains several axes, `jobs` at a time on their own threads (`jobs` 0 or more than the
/// axes: all at once; 1: one after another, on the calling thread). Results come in the
/// order given; the first error, in axis order, is returned. The result does not depend on
/// `jobs`.
pub fn train_axes(
    axes: &[AxisData<'_>],
    config: &TrainConfig,
    progress: Option<ProgressFn>,
    jobs: usize,
) -> Result<Vec<AxisTraining>, NnError> {
    let jobs = if jobs == 0 {
        axes.len()
    } else {
        jobs.min(axes.len().max(1))
    };
    let mut results: Vec<Result<AxisTraining, NnError>> = Vec::with_capacity(axes.len());
    let indexed: Vec<(usize, &AxisData<'_>)> = axes.iter().enumerate().collect();
    for group in indexed.chunks(jobs.max(1)) {
        if group.len() == 1 {
            let (i, d) = group[0];
            results.push(train_axis(d, config, i, progress.clone()));
            continue;
        }
        std::thread::scope(|s| {
            let handles: Vec<_> = group
                .iter()
                .map(|&(i, d)| {
                    let progress = progress.clone();
                    s.spawn(move || train_axis(d, config, i, progress))
                })
                .collect();
            for (h, (_, d)) in handles.into_iter().zip(group) {
                results.push(h.join().unwrap_or_else(|_| {
                    Err(NnError::Optimizer {
                        axis: d.name.to_string(),
                        message: "training thread panicked".into(),
                    })
                }));
            }
        });
    }
    results.into_iter().collect()
}

/// The generator of `axis` for `purpose` (0: initialization, 1: validation split).
fn rng(seed: u64, axis: usize, purpose: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(axis as u64 * 16 + purpose);
    r
}
