//! The third stage of training: argmin's BFGS (or L-BFGS) with a More-Thuente line search,
//! from the random-search start with an identity initial inverse Hessian, restarted along
//! the gradient when the line search finds no descent direction (OpenNN's fallback), and
//! followed iteration by iteration to keep the parameters with the best validation NSE.

use std::cell::RefCell;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{
    ArgminError as ArgminErrorKind, CostFunction, Error as ArgminError, Executor, Gradient, State,
    TerminationReason, TerminationStatus, KV,
};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::{BFGS, LBFGS};
use ndarray::{Array1, Array2};

use crate::batch::{sse, sse_grad, Batch, Scratch};
use crate::error::NnError;
use crate::net::Layout;

use super::{Optimizer, Progress, ProgressFn, Termination, TrainConfig};

/// Most restarts along the gradient in one run.
const MAX_RESTARTS: u32 = 50;

/// What the optimizer run gives: the kept parameters and how it went.
pub(super) struct Minimized {
    pub params: Vec<f64>,
    pub best_iteration: u64,
    pub iterations: u64,
    pub termination: Termination,
    pub restarts: u32,
    pub evaluations: u64,
}

/// What one run needs besides the options: the axis (for its name and progress index), the
/// batches, the start, and when the whole training started (for the time limit).
pub(super) struct Run<'a> {
    pub name: &'a str,
    pub axis: usize,
    pub layout: &'a Layout,
    pub train: &'a Arc<Batch>,
    pub validation: &'a Option<Arc<Batch>>,
    pub start: Vec<f64>,
    pub started: Instant,
    pub progress: &'a Option<ProgressFn>,
}

/// Runs the optimizer with its restarts; keeps the best-validation parameters, or the last
/// iterate with no validation rows.
pub(super) fn minimize(run: Run<'_>, config: &TrainConfig) -> Result<Minimized, NnError> {
    let tracker = Arc::new(Mutex::new(Tracker::new(
        run.layout.clone(),
        run.validation.clone(),
        &run.start,
        run.axis,
        config.max_iterations,
        run.progress.clone(),
        config.threads,
    )));
    let problem = Objective::new(
        run.layout.clone(),
        run.train.clone(),
        config.l2,
        config.threads,
    );
    let mut evaluations = 0u64;
    let mut iterations = 0u64;
    let mut restarts = 0u32;
    let mut start = Array1::from(run.start);
    let termination = loop {
        let remaining = config.max_iterations.saturating_sub(iterations);
        if remaining == 0 {
            break Termination::MaxIterations;
        }
        let time_left = match config.time_limit {
            Some(limit) => match limit.checked_sub(run.started.elapsed()) {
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
                if restarts >= MAX_RESTARTS {
                    break Termination::ConvergedNoDescent;
                }
                restarts += 1;
                start = tracker.lock().map_err(poisoned)?.last.clone();
            }
            Err(e) => {
                return Err(NnError::Optimizer {
                    axis: run.name.to_string(),
                    message: e.to_string(),
                });
            }
        }
    };
    evaluations += problem.evaluations();

    let t = tracker.lock().map_err(poisoned)?;
    let (params, best_iteration) = if t.best_val.is_some() {
        (t.best.to_vec(), t.best_iter)
    } else {
        (t.last.to_vec(), t.iters)
    };
    Ok(Minimized {
        params,
        best_iteration,
        iterations,
        termination,
        restarts,
        evaluations,
    })
}

fn poisoned<T>(_: T) -> NnError {
    NnError::Optimizer {
        axis: String::new(),
        message: "internal lock poisoned".into(),
    }
}

/// Whether argmin's More-Thuente line search refused the search direction as not a descent
/// direction. argmin reports it as a `ConditionViolated` error whose kind is shared with
/// other conditions, so its text is matched too (a test below provokes the real error, so
/// that a change of argmin's wording fails loudly).
fn is_no_descent(e: &ArgminError) -> bool {
    matches!(
        e.downcast_ref::<ArgminErrorKind>(),
        Some(ArgminErrorKind::ConditionViolated { text }) if text.contains("descent direction")
    )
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

#[cfg(test)]
mod tests {
    use super::*;
    use argmin::core::{IterState, LineSearch};

    /// `f(x) = x^2 / 2` in one dimension.
    struct Parabola;

    impl CostFunction for Parabola {
        type Param = Array1<f64>;
        type Output = f64;
        fn cost(&self, p: &Self::Param) -> Result<f64, ArgminError> {
            Ok(p[0] * p[0] / 2.0)
        }
    }

    impl Gradient for Parabola {
        type Param = Array1<f64>;
        type Gradient = Array1<f64>;
        fn gradient(&self, p: &Self::Param) -> Result<Array1<f64>, ArgminError> {
            Ok(p.clone())
        }
    }

    /// argmin's own error for an uphill search direction is recognized: the restart logic
    /// depends on it.
    #[test]
    fn an_uphill_direction_is_recognized_as_no_descent() {
        let mut linesearch: MoreThuenteLineSearch<Array1<f64>, Array1<f64>, f64> =
            MoreThuenteLineSearch::new();
        linesearch.search_direction(Array1::from(vec![1.0]));
        let Err(err) = Executor::new(Parabola, linesearch)
            .configure(|s: IterState<_, _, (), (), (), f64>| {
                s.param(Array1::from(vec![1.0])).max_iters(1)
            })
            .run()
        else {
            panic!("the line search accepted an uphill direction");
        };
        assert!(is_no_descent(&err), "argmin's error changed: {err}");
        assert!(!is_no_descent(&ArgminError::msg("non-finite loss")));
    }
}
