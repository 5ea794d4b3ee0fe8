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

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::fmt;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, State, TerminationReason,
    TerminationStatus, KV,
};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::{BFGS, LBFGS};
use ndarray::{Array1, Array2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::batch::{sse, sse_grad, Batch, Scratch};
use crate::error::NnError;
use crate::net::{Layout, Net, INPUTS, INPUT_NAMES};
use crate::scaling::{Scaling, ScalingMethod};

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
            ("tilt_limit_deg", self.tilt_limit_deg, 60.0, "degrees"),
            ("vz_limit", self.vz_limit_m_s, 10.0, "m/s"),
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
    /// Checks every option (the same check [`train_axis`] makes first).
    pub fn check(&self) -> Result<(), NnError> {
        self.validate().map(|_| ())
    }

    fn validate(&self) -> Result<Layout, NnError> {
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
    check_data(data)?;
    let name = data.name.to_string();

    // Validation split by segment.
    let mut split_rng = rng(config.seed, axis, 1);
    let segments: BTreeSet<u32> = data.segments.iter().copied().collect();
    let mut seg_list: Vec<u32> = segments.into_iter().collect();
    let n_val = if seg_list.len() >= 2 && config.validation_fraction > 0.0 {
        ((config.validation_fraction * seg_list.len() as f64).round() as usize)
            .clamp(1, seg_list.len() - 1)
    } else {
        0
    };
    // Fisher-Yates with the seeded generator.
    for i in (1..seg_list.len()).rev() {
        let j = split_rng.random_range(0..=i);
        seg_list.swap(i, j);
    }
    let mut val_segments: Vec<u32> = seg_list[..n_val].to_vec();
    val_segments.sort_unstable();
    let is_val = |r: usize| val_segments.binary_search(&data.segments[r]).is_ok();
    let train_rows: Vec<usize> = (0..data.targets.len()).filter(|&r| !is_val(r)).collect();
    let val_rows: Vec<usize> = (0..data.targets.len()).filter(|&r| is_val(r)).collect();
    if train_rows.len() < 10 {
        return Err(NnError::TooFewRows {
            axis: name,
            rows: train_rows.len(),
            needed: 10,
        });
    }

    // Scaling statistics from the training rows.
    let input_scaling = Scaling::fit(config.scaling, train_rows.len(), INPUTS, |r, c| {
        data.inputs[train_rows[r]][c]
    });
    let output_scaling = Scaling::fit(config.scaling, train_rows.len(), 1, |r, _| {
        data.targets[train_rows[r]]
    });
    let (oa, _) = output_scaling.affine(0);
    if oa == 0.0 {
        return Err(NnError::ConstantTarget { axis: name });
    }
    // A net with placeholder parameters, used for its scaling maps.
    let scaler = Net::new(
        layout.clone(),
        vec![0.0; layout.n_params()],
        input_scaling.clone(),
        output_scaling.clone(),
    )?;
    let make_batch = |rows: &[usize]| {
        Batch::new(rows.iter().map(|&r| {
            (
                scaler.scale_input(&data.inputs[r]),
                scaler.scale_output(data.targets[r]),
            )
        }))
    };
    let train = Arc::new(make_batch(&train_rows));
    let val = (!val_rows.is_empty()).then(|| Arc::new(make_batch(&val_rows)));
    if train.denominator() <= 0.0 {
        return Err(NnError::ConstantTarget { axis: name });
    }

    // Random search.
    let mut scratch = Scratch::new(&layout).with_threads(config.threads);
    let mut init_rng = rng(config.seed, axis, 0);
    let params = random_search(&layout, &train, config, &mut scratch, &mut init_rng, &name)?;
    let initial_nse = sse(&layout, &params, &train, &mut scratch) / train.denominator();

    // Quasi-Newton with validation tracking.
    let tracker = Arc::new(Mutex::new(Tracker::new(
        layout.clone(),
        val.clone(),
        &params,
        axis,
        config.max_iterations,
        progress.clone(),
        config.threads,
    )));
    let problem = Objective::new(layout.clone(), train.clone(), config.l2, config.threads);
    let mut evaluations = 0u64;
    let mut iterations = 0u64;
    let mut restarts = 0u32;
    let mut start = Array1::from(params);
    let termination = loop {
        let remaining = config.max_iterations.saturating_sub(iterations);
        if remaining == 0 {
            break Termination::MaxIterations;
        }
        let time_left = match config.time_limit {
            Some(limit) => match limit.checked_sub(started.elapsed()) {
                Some(left) if !left.is_zero() => Some(left),
                _ => break Termination::TimeLimit,
            },
            None => None,
        };
        let before = tracker_iters(&tracker);
        let outcome = run_optimizer(
            &problem,
            config,
            start.clone(),
            remaining,
            time_left,
            tracker.clone(),
        );
        let done = tracker_iters(&tracker) - before;
        iterations += done;
        match outcome {
            Ok(TerminationStatus::Terminated(reason)) => {
                break match reason {
                    TerminationReason::MaxItersReached => Termination::MaxIterations,
                    TerminationReason::Timeout => Termination::TimeLimit,
                    _ => Termination::Converged,
                }
            }
            Ok(TerminationStatus::NotTerminated) => break Termination::Converged,
            Err(e) if is_no_descent(&e) || problem.take_non_finite() => {
                // Restart along the gradient from the last iterate, unless the previous
                // restart made no progress at all (then the loss is flat to rounding).
                // A non-finite loss at a line-search trial point (a BFGS step blown up by
                // a near-singular curvature update at convergence) is handled the same way:
                // the iterates themselves are all finite.
                if done == 0 && restarts > 0 {
                    break Termination::ConvergedNoDescent;
                }
                if restarts >= 50 {
                    break Termination::ConvergedNoDescent;
                }
                restarts += 1;
                start = tracker.lock().map_err(poisoned)?.last.clone();
            }
            Err(e) => {
                return Err(NnError::Optimizer {
                    axis: name,
                    message: e.to_string(),
                });
            }
        }
    };
    evaluations += problem.evaluations();

    let t = tracker.lock().map_err(poisoned)?;
    let (best, best_iteration) = if t.best_val.is_some() {
        (t.best.to_vec(), t.best_iter)
    } else {
        (t.last.to_vec(), t.iters)
    };
    drop(t);
    let train_nse = sse(&layout, &best, &train, &mut scratch) / train.denominator();
    let validation_nse = val
        .as_ref()
        .map(|v| sse(&layout, &best, v, &mut scratch) / v.denominator());
    if !train_nse.is_finite() {
        return Err(NnError::Diverged {
            axis: name,
            iteration: iterations,
        });
    }
    if let Some(p) = &progress {
        p(&Progress {
            axis,
            iteration: iterations,
            max_iterations: config.max_iterations,
            loss: train_nse,
            validation_nse,
            finished: true,
        });
    }
    let net = Net::new(layout, best, input_scaling, output_scaling)?;
    Ok(AxisTraining {
        net,
        record: TrainingRecord {
            seed: config.seed,
            optimizer: config.optimizer,
            l2: config.l2,
            random_search_iterations: config.random_search_iterations,
            initial_nse,
            iterations,
            best_iteration,
            termination,
            restarts,
            evaluations,
            train_rows: train_rows.len(),
            validation_rows: val_rows.len(),
            validation_segments: val_segments,
            train_nse,
            validation_nse,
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

fn rng(seed: u64, axis: usize, purpose: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(axis as u64 * 16 + purpose);
    r
}

fn poisoned<T>(_: T) -> NnError {
    NnError::Optimizer {
        axis: String::new(),
        message: "internal lock poisoned".into(),
    }
}

fn is_no_descent(e: &ArgminError) -> bool {
    e.to_string().contains("descent direction")
}

fn check_data(d: &AxisData<'_>) -> Result<(), NnError> {
    let n = d.inputs.len();
    if d.targets.len() != n || d.segments.len() != n {
        return Err(NnError::LengthMismatch {
            axis: d.name.to_string(),
            inputs: n,
            targets: d.targets.len(),
            segments: d.segments.len(),
        });
    }
    for (r, (x, t)) in d.inputs.iter().zip(d.targets).enumerate() {
        for (c, v) in x.iter().enumerate() {
            if !v.is_finite() {
                return Err(NnError::NonFinite {
                    axis: d.name.to_string(),
                    column: INPUT_NAMES[c].to_string(),
                    row: r,
                });
            }
        }
        if !t.is_finite() {
            return Err(NnError::NonFinite {
                axis: d.name.to_string(),
                column: "u".to_string(),
                row: r,
            });
        }
    }
    Ok(())
}

/// OpenNN's random search (see the module docs). Returns the best parameters found.
fn random_search(
    layout: &Layout,
    batch: &Batch,
    config: &TrainConfig,
    scratch: &mut Scratch,
    rng: &mut ChaCha8Rng,
    name: &str,
) -> Result<Vec<f64>, NnError> {
    let n = layout.n_params();
    let penalty = |p: &[f64]| config.l2 * p.iter().map(|w| w * w).sum::<f64>();
    let loss =
        |p: &[f64], s: &mut Scratch| sse(layout, p, batch, s) / batch.denominator() + penalty(p);
    let mut best: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..=1.0)).collect();
    let mut best_loss = loss(&best, scratch);
    let mut trial = vec![0.0; n];
    let mut dir = vec![0.0; n];
    let mut step = 1.0;
    for it in 0..config.random_search_iterations {
        if it > 0 && it % 10 == 0 {
            step *= 0.9;
        }
        dir.iter_mut()
            .for_each(|d| *d = rng.random_range(-1.0..=1.0));
        let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        for ((t, b), d) in trial.iter_mut().zip(&best).zip(&dir) {
            *t = b + step * d / norm;
        }
        let l = loss(&trial, scratch);
        if l < best_loss {
            best_loss = l;
            best.copy_from_slice(&trial);
        }
    }
    if !best_loss.is_finite() {
        return Err(NnError::Diverged {
            axis: name.to_string(),
            iteration: 0,
        });
    }
    Ok(best)
}

/// The loss as argmin sees it. Loss and gradient come from one pass and are cached by
/// parameter vector: the line search asks for both at each trial point and BFGS asks again
/// for the gradient at the accepted one.
struct Objective {
    layout: Layout,
    batch: Arc<Batch>,
    l2: f64,
    cache: RefCell<Cache>,
}

struct Cache {
    scratch: Scratch,
    param: Vec<f64>,
    loss: f64,
    grad: Vec<f64>,
    valid: bool,
    evaluations: u64,
    non_finite: bool,
}

impl Objective {
    fn new(layout: Layout, batch: Arc<Batch>, l2: f64, threads: usize) -> Objective {
        let n = layout.n_params();
        Objective {
            cache: RefCell::new(Cache {
                scratch: Scratch::new(&layout).with_threads(threads),
                param: vec![0.0; n],
                loss: 0.0,
                grad: vec![0.0; n],
                valid: false,
                evaluations: 0,
                non_finite: false,
            }),
            layout,
            batch,
            l2,
        }
    }

    fn evaluations(&self) -> u64 {
        self.cache.borrow().evaluations
    }
    /// Whether an evaluation gave a non-finite loss since the last call (and clears it).
    fn take_non_finite(&self) -> bool {
        std::mem::take(&mut self.cache.borrow_mut().non_finite)
    }

    fn eval(&self, p: &Array1<f64>) -> Result<std::cell::Ref<'_, Cache>, ArgminError> {
        let p = p
            .as_slice()
            .ok_or_else(|| ArgminError::msg("parameter vector not contiguous"))?;
        {
            let mut guard = self.cache.borrow_mut();
            let c = &mut *guard;
            if !(c.valid && c.param == p) {
                let inv = 1.0 / self.batch.denominator();
                let s = sse_grad(&self.layout, p, &self.batch, &mut c.scratch, &mut c.grad);
                let mut loss = s * inv;
                for (g, w) in c.grad.iter_mut().zip(p) {
                    *g = *g * inv + 2.0 * self.l2 * w;
                    loss += self.l2 * w * w;
                }
                c.param.copy_from_slice(p);
                c.loss = loss;
                c.valid = true;
                c.evaluations += 1;
                if !loss.is_finite() {
                    c.non_finite = true;
                    c.valid = false;
                    return Err(ArgminError::msg("non-finite loss"));
                }
            }
        }
        Ok(self.cache.borrow())
    }
}

impl CostFunction for Objective {
    type Param = Array1<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, ArgminError> {
        Ok(self.eval(p)?.loss)
    }
}

impl Gradient for Objective {
    type Param = Array1<f64>;
    type Gradient = Array1<f64>;
    fn gradient(&self, p: &Self::Param) -> Result<Array1<f64>, ArgminError> {
        Ok(Array1::from(self.eval(p)?.grad.clone()))
    }
}

/// A borrowed objective, so that one cache and evaluation count survive restarts.
struct ObjectiveRef<'a>(&'a Objective);

impl CostFunction for ObjectiveRef<'_> {
    type Param = Array1<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, ArgminError> {
        self.0.cost(p)
    }
}
impl Gradient for ObjectiveRef<'_> {
    type Param = Array1<f64>;
    type Gradient = Array1<f64>;
    fn gradient(&self, p: &Self::Param) -> Result<Array1<f64>, ArgminError> {
        self.0.gradient(p)
    }
}

fn run_optimizer(
    problem: &Objective,
    config: &TrainConfig,
    start: Array1<f64>,
    max_iters: u64,
    time_left: Option<Duration>,
    tracker: Arc<Mutex<Tracker>>,
) -> Result<TerminationStatus, ArgminError> {
    let linesearch = MoreThuenteLineSearch::new();
    let n = start.len();
    match config.optimizer {
        Optimizer::Bfgs => {
            let solver = BFGS::new(linesearch)
                .with_tolerance_grad(config.tolerance_grad)?
                .with_tolerance_cost(config.tolerance_cost)?;
            let mut ex = Executor::new(ObjectiveRef(problem), solver)
                .configure(|s| {
                    s.param(start)
                        .inv_hessian(Array2::eye(n))
                        .max_iters(max_iters)
                })
                .add_observer(TrackerObserver(tracker), ObserverMode::Always);
            if let Some(t) = time_left {
                ex = ex.timeout(t);
            }
            let res = ex.run()?;
            Ok(res.state().get_termination_status().clone())
        }
        Optimizer::Lbfgs { memory } => {
            let solver = LBFGS::new(linesearch, memory)
                .with_tolerance_grad(config.tolerance_grad)?
                .with_tolerance_cost(config.tolerance_cost)?;
            let mut ex = Executor::new(ObjectiveRef(problem), solver)
                .configure(|s| s.param(start).max_iters(max_iters))
                .add_observer(TrackerObserver(tracker), ObserverMode::Always);
            if let Some(t) = time_left {
                ex = ex.timeout(t);
            }
            let res = ex.run()?;
            Ok(res.state().get_termination_status().clone())
        }
    }
}

/// Follows the optimizer: the last iterate, the best-validation iterate, progress.
struct Tracker {
    layout: Layout,
    val: Option<Arc<Batch>>,
    scratch: Scratch,
    axis: usize,
    max_iterations: u64,
    progress: Option<ProgressFn>,
    /// Iterations observed over all restarts.
    iters: u64,
    last: Array1<f64>,
    best: Array1<f64>,
    best_val: Option<f64>,
    best_iter: u64,
}

impl Tracker {
    fn new(
        layout: Layout,
        val: Option<Arc<Batch>>,
        start: &[f64],
        axis: usize,
        max_iterations: u64,
        progress: Option<ProgressFn>,
        threads: usize,
    ) -> Tracker {
        let mut t = Tracker {
            scratch: Scratch::new(&layout).with_threads(threads),
            layout,
            val,
            axis,
            max_iterations,
            progress,
            iters: 0,
            last: Array1::from(start.to_vec()),
            best: Array1::from(start.to_vec()),
            best_val: None,
            best_iter: 0,
        };
        t.best_val = t.val_nse(start);
        t
    }

    fn val_nse(&mut self, p: &[f64]) -> Option<f64> {
        let v = self.val.as_ref()?;
        Some(sse(&self.layout, p, v, &mut self.scratch) / v.denominator())
    }

    fn observe(&mut self, p: &Array1<f64>, loss: f64) {
        self.iters += 1;
        self.last.assign(p);
        let v = match p.as_slice() {
            Some(s) => self.val_nse(s),
            None => None,
        };
        if let (Some(v), Some(b)) = (v, self.best_val) {
            if v < b {
                self.best_val = Some(v);
                self.best.assign(p);
                self.best_iter = self.iters;
            }
        }
        if let Some(f) = &self.progress {
            f(&Progress {
                axis: self.axis,
                iteration: self.iters,
                max_iterations: self.max_iterations,
                loss,
                validation_nse: v,
                finished: false,
            });
        }
    }
}

fn tracker_iters(t: &Arc<Mutex<Tracker>>) -> u64 {
    t.lock().map(|t| t.iters).unwrap_or(0)
}

struct TrackerObserver(Arc<Mutex<Tracker>>);

impl<I> Observe<I> for TrackerObserver
where
    I: State<Param = Array1<f64>, Float = f64>,
{
    fn observe_iter(&mut self, state: &I, _kv: &KV) -> Result<(), ArgminError> {
        let mut t = self
            .0
            .lock()
            .map_err(|_| ArgminError::msg("tracker lock poisoned"))?;
        if let Some(p) = state.get_param() {
            t.observe(p, state.get_cost());
        }
        Ok(())
    }
}
