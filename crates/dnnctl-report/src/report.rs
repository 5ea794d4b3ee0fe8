//! `Report::compute`: traces in, every number of the report out.
//!
//! The numbers are computed once, here, on the full data; `report.md`, `report.json` and
//! the plots only format them. Orderings are fixed (trajectories and controllers in the
//! order the spec lists them, then in order of first appearance; repetitions ascending),
//! so the same input always gives the same report, byte for byte.

use std::collections::{BTreeMap, BTreeSet};

use dnnctl_frames::clock::median_period;
use serde::{Deserialize, Serialize};

use crate::error::ReportError;
use crate::metrics::{improvement_pct, Accumulator, ComputeStats, ErrorMetrics, Stats};
use crate::plot_data::{self, PlotSet};
use crate::spec::ReportSpec;
use crate::trace::Trace;

/// Version tag written into `report.json`; `Report::write` only replaces a directory whose
/// `report.json` carries it.
pub const REPORT_FORMAT: &str = "dnnctl-report/1";

/// Label of the headline metric: the whole flight after the scoring start.
pub const SCORED: &str = "scored";

/// Metrics of one trace in one window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowResult {
    /// The window's label.
    pub label: String,
    /// Metrics over the samples in the window; `None` when the flight has none there.
    pub metrics: Option<ErrorMetrics>,
    /// First and last sample time in the window, seconds after the scoring start.
    pub span_s: Option<[f64; 2]>,
    /// The flight ends before the window does (more than 1.5 steps early).
    pub partial: bool,
}

/// Metrics of one trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceMetrics {
    /// Trajectory name.
    pub trajectory: String,
    /// Controller name.
    pub controller: String,
    /// Repetition index.
    pub repetition: u32,
    /// Noise seed.
    pub seed: u64,
    /// All samples of the trace (scored or not).
    pub samples: usize,
    /// Scored duration, seconds (last sample time minus scoring start).
    pub scored_duration_s: f64,
    /// Metrics over the whole flight after the scoring start: the headline numbers.
    pub scored: ErrorMetrics,
    /// Metrics per window of the spec, in its order.
    pub windows: Vec<WindowResult>,
    /// Compute time per step over the whole trace, if measured.
    pub compute: Option<ComputeStats>,
    /// Event counters of the trace.
    pub events: BTreeMap<String, u64>,
}

/// Statistics over repetitions of one window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowStats {
    /// The window's label.
    pub label: String,
    /// MAE over the repetitions with samples in the window, metres.
    pub mae_m: Option<Stats>,
    /// Maximum error over those repetitions, metres.
    pub max_error_m: Option<Stats>,
    /// At least one repetition ends before the window does.
    pub partial: bool,
}

/// Statistics over the repetitions of one (trajectory, controller).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupMetrics {
    /// Trajectory name.
    pub trajectory: String,
    /// Controller name.
    pub controller: String,
    /// Repetition indices, ascending.
    pub repetitions: Vec<u32>,
    /// Seeds, in the order of `repetitions`.
    pub seeds: Vec<u64>,
    /// Headline MAE (scored flight), metres.
    pub mae_m: Stats,
    /// RMSE (scored flight), metres.
    pub rmse_m: Stats,
    /// Maximum error (scored flight), metres.
    pub max_error_m: Stats,
    /// MAE per axis x, y, z (scored flight), metres.
    pub axis_mae_m: [Stats; 3],
    /// Per window of the spec.
    pub windows: Vec<WindowStats>,
    /// Compute time per step, pooled over all steps of the repetitions.
    pub compute: Option<ComputeStats>,
    /// Event counters summed over the repetitions.
    pub events: BTreeMap<String, u64>,
}

/// One controller against one baseline on one trajectory and window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Improvement {
    /// Trajectory name.
    pub trajectory: String,
    /// The controller compared.
    pub controller: String,
    /// The baseline it is compared with.
    pub baseline: String,
    /// `scored` or a window label.
    pub window: String,
    /// Mean MAE of the baseline, metres.
    pub baseline_mae_m: f64,
    /// Mean MAE of the controller, metres.
    pub mae_m: f64,
    /// `100 (baseline - controller) / baseline`; positive: the controller is better.
    pub improvement_pct: Option<f64>,
}

/// Per controller, over all its traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// Controller name.
    pub controller: String,
    /// Number of traces.
    pub traces: usize,
    /// Compute time per step, pooled over every step of every trace that has it.
    pub compute: Option<ComputeStats>,
    /// Event counters summed over all traces.
    pub events: BTreeMap<String, u64>,
}

/// Every number of a report, plus (not serialized) the decimated series for its plots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// `dnnctl-report/1`.
    pub format: String,
    /// The spec, verbatim.
    pub spec: ReportSpec,
    /// Trajectories, in table order.
    pub trajectories: Vec<String>,
    /// Controllers, in table order.
    pub controllers: Vec<String>,
    /// Per trace, ordered by trajectory, controller, repetition.
    pub traces: Vec<TraceMetrics>,
    /// Per (trajectory, controller), same order.
    pub groups: Vec<GroupMetrics>,
    /// Every controller against every baseline present, per trajectory, for the scored
    /// flight and each window.
    pub improvements: Vec<Improvement>,
    /// The same computed from the paper's numbers (window `scored`).
    pub paper_improvements: Vec<Improvement>,
    /// Per controller, compute time and events.
    pub controller_summaries: Vec<ControllerSummary>,
    /// Decimated series for the figures; not in `report.json` (a report read back from
    /// JSON writes no figures).
    #[serde(skip)]
    pub(crate) plots: PlotSet,
}

/// `names` ordered: those in `hint` first (in its order), then the rest in first-seen order.
fn ordered<'a>(hint: &[String], seen: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let seen: Vec<&str> = seen.collect();
    for h in hint {
        if seen.contains(&h.as_str()) && !out.contains(h) {
            out.push(h.clone());
        }
    }
    for s in seen {
        if !out.iter().any(|o| o == s) {
            out.push(s.to_string());
        }
    }
    out
}

fn trace_metrics(spec: &ReportSpec, trace: &Trace) -> Result<TraceMetrics, ReportError> {
    let t0 = spec.scoring_start_s;
    let mut scored = Accumulator::default();
    let mut windows = vec![Accumulator::default(); spec.windows.len()];
    let mut spans: Vec<Option<[f64; 2]>> = vec![None; spec.windows.len()];
    for ((&t, r), a) in trace
        .t_s
        .iter()
        .zip(&trace.reference_m)
        .zip(&trace.actual_m)
    {
        if t < t0 {
            continue;
        }
        scored.add(r, a);
        let rel = t - t0;
        for (k, w) in spec.windows.iter().enumerate() {
            if w.contains(rel) {
                windows[k].add(r, a);
                let span = spans[k].get_or_insert([rel, rel]);
                span[1] = rel;
            }
        }
    }
    let last_t_s = trace.t_s.last().copied().unwrap_or(f64::NEG_INFINITY);
    if scored.is_empty() {
        return Err(ReportError::NothingScored {
            trace: trace.label(),
            scoring_start_s: t0,
            last_t_s,
        });
    }
    // The trace is validated: its times increase, so every step counts.
    let dt = median_period(&trace.t_s).unwrap_or(0.0);
    let last_rel = last_t_s - t0;
    let windows = spec
        .windows
        .iter()
        .zip(windows.iter().zip(spans))
        .map(|(w, (acc, span_s))| WindowResult {
            label: w.label.clone(),
            metrics: (!acc.is_empty()).then(|| acc.finish()),
            span_s,
            partial: w.end_s.is_some_and(|end| last_rel < end - 1.5 * dt),
        })
        .collect();
    Ok(TraceMetrics {
        trajectory: trace.trajectory.clone(),
        controller: trace.controller.clone(),
        repetition: trace.repetition,
        seed: trace.seed,
        samples: trace.t_s.len(),
        scored_duration_s: last_rel,
        scored: scored.finish(),
        windows,
        compute: trace.compute_us.as_deref().and_then(ComputeStats::of),
        events: trace.events.clone(),
    })
}

fn add_events(into: &mut BTreeMap<String, u64>, from: &BTreeMap<String, u64>) {
    for (k, v) in from {
        let e = into.entry(k.clone()).or_insert(0);
        *e = e.saturating_add(*v);
    }
}

/// `Stats::of` for values known to be finite and non-empty.
fn stats(values: &[f64], what: &str) -> Result<Stats, ReportError> {
    Stats::of(values).ok_or_else(|| ReportError::InvalidSpec {
        reason: format!("no finite values for {what}"),
    })
}

fn group_metrics(
    members: &[(&Trace, &TraceMetrics)],
    spec: &ReportSpec,
) -> Result<GroupMetrics, ReportError> {
    let first = members[0].1;
    let what = format!("{}/{}", first.trajectory, first.controller);
    let pick = |f: &dyn Fn(&TraceMetrics) -> f64| -> Result<Stats, ReportError> {
        let v: Vec<f64> = members.iter().map(|(_, m)| f(m)).collect();
        stats(&v, &what)
    };
    let windows = spec
        .windows
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let present: Vec<ErrorMetrics> = members
                .iter()
                .filter_map(|(_, m)| m.windows[k].metrics)
                .collect();
            let mae: Vec<f64> = present.iter().map(|m| m.mae_m).collect();
            let max: Vec<f64> = present.iter().map(|m| m.max_error_m).collect();
            WindowStats {
                label: w.label.clone(),
                mae_m: Stats::of(&mae),
                max_error_m: Stats::of(&max),
                partial: members.iter().any(|(_, m)| m.windows[k].partial),
            }
        })
        .collect();
    let mut times_us: Vec<f64> = Vec::new();
    let mut events = BTreeMap::new();
    for (t, _) in members {
        if let Some(us) = &t.compute_us {
            times_us.extend_from_slice(us);
        }
        add_events(&mut events, &t.events);
    }
    Ok(GroupMetrics {
        trajectory: first.trajectory.clone(),
        controller: first.controller.clone(),
        repetitions: members.iter().map(|(_, m)| m.repetition).collect(),
        seeds: members.iter().map(|(_, m)| m.seed).collect(),
        mae_m: pick(&|m| m.scored.mae_m)?,
        rmse_m: pick(&|m| m.scored.rmse_m)?,
        max_error_m: pick(&|m| m.scored.max_error_m)?,
        axis_mae_m: [
            pick(&|m| m.scored.axis_mae_m[0])?,
            pick(&|m| m.scored.axis_mae_m[1])?,
            pick(&|m| m.scored.axis_mae_m[2])?,
        ],
        windows,
        compute: ComputeStats::of(&times_us),
        events,
    })
}

impl Report {
    /// Validates the spec and every trace, then computes all metrics on the full data.
    ///
    /// Errors: no traces, an invalid spec, an invalid trace (empty, lengths differ, NaN,
    /// time not increasing), a trace with nothing after the scoring start, or two traces
    /// with the same trajectory, controller and repetition.
    pub fn compute(spec: &ReportSpec, traces: &[Trace]) -> Result<Report, ReportError> {
        spec.validate()?;
        if traces.is_empty() {
            return Err(ReportError::NoTraces);
        }
        let mut keys = BTreeSet::new();
        for t in traces {
            t.validate()?;
            if !keys.insert((&t.trajectory, &t.controller, t.repetition)) {
                return Err(ReportError::DuplicateTrace { trace: t.label() });
            }
        }
        let traj_hint: Vec<String> = spec.paper.iter().map(|p| p.trajectory.clone()).collect();
        let trajectories = ordered(
            &[spec.trajectories.clone(), traj_hint].concat(),
            traces.iter().map(|t| t.trajectory.as_str()),
        );
        let ctrl_hint = [spec.controllers.clone(), spec.baselines.clone()].concat();
        let controllers = ordered(&ctrl_hint, traces.iter().map(|t| t.controller.as_str()));
        let rank = |names: &[String], n: &str| names.iter().position(|x| x == n).unwrap_or(0);

        let mut sorted: Vec<&Trace> = traces.iter().collect();
        sorted.sort_by_key(|t| {
            (
                rank(&trajectories, &t.trajectory),
                rank(&controllers, &t.controller),
                t.repetition,
            )
        });
        let metrics = sorted
            .iter()
            .map(|t| trace_metrics(spec, t))
            .collect::<Result<Vec<_>, _>>()?;

        let mut groups = Vec::new();
        for traj in &trajectories {
            for ctrl in &controllers {
                let members: Vec<(&Trace, &TraceMetrics)> = sorted
                    .iter()
                    .copied()
                    .zip(&metrics)
                    .filter(|(t, _)| &t.trajectory == traj && &t.controller == ctrl)
                    .collect();
                if !members.is_empty() {
                    groups.push(group_metrics(&members, spec)?);
                }
            }
        }

        let improvements = improvements(spec, &trajectories, &controllers, &groups);
        let paper_improvements = paper_improvements(spec);
        let controller_summaries = controllers
            .iter()
            .map(|c| {
                let mine: Vec<&&Trace> = sorted.iter().filter(|t| &t.controller == c).collect();
                let mut times_us = Vec::new();
                let mut events = BTreeMap::new();
                for t in &mine {
                    if let Some(us) = &t.compute_us {
                        times_us.extend_from_slice(us);
                    }
                    add_events(&mut events, &t.events);
                }
                ControllerSummary {
                    controller: c.clone(),
                    traces: mine.len(),
                    compute: ComputeStats::of(&times_us),
                    events,
                }
            })
            .collect();
        let plots = plot_data::collect(spec, &trajectories, &controllers, &sorted);
        Ok(Report {
            format: REPORT_FORMAT.to_string(),
            spec: spec.clone(),
            trajectories,
            controllers,
            traces: metrics,
            groups,
            improvements,
            paper_improvements,
            controller_summaries,
            plots,
        })
    }

    /// The group of one trajectory and controller, if flown.
    pub fn group(&self, trajectory: &str, controller: &str) -> Option<&GroupMetrics> {
        self.groups
            .iter()
            .find(|g| g.trajectory == trajectory && g.controller == controller)
    }

    /// The improvement of `controller` over `baseline` on `trajectory` in `window`
    /// (`SCORED` or a window label), in percent.
    pub fn improvement(
        &self,
        trajectory: &str,
        controller: &str,
        baseline: &str,
        window: &str,
    ) -> Option<f64> {
        self.improvements
            .iter()
            .find(|i| {
                i.trajectory == trajectory
                    && i.controller == controller
                    && i.baseline == baseline
                    && i.window == window
            })
            .and_then(|i| i.improvement_pct)
    }

    /// The paper's MAE for a trajectory and controller, if the spec has it.
    pub fn paper_mae_m(&self, trajectory: &str, controller: &str) -> Option<f64> {
        self.spec
            .paper
            .iter()
            .find(|p| p.trajectory == trajectory && p.controller == controller)
            .map(|p| p.mae_m)
    }
}

fn improvements(
    spec: &ReportSpec,
    trajectories: &[String],
    controllers: &[String],
    groups: &[GroupMetrics],
) -> Vec<Improvement> {
    let find = |traj: &str, ctrl: &str| {
        groups
            .iter()
            .find(|g| g.trajectory == traj && g.controller == ctrl)
    };
    let mut out = Vec::new();
    for traj in trajectories {
        for (bi, base) in spec.baselines.iter().enumerate() {
            let Some(b) = find(traj, base) else { continue };
            // a baseline is not compared with one listed before it: "DNN0 vs PID" is
            // reported, its mirror "PID vs DNN0" is not
            let earlier = &spec.baselines[..bi];
            for ctrl in controllers
                .iter()
                .filter(|c| *c != base && !earlier.contains(c))
            {
                let Some(g) = find(traj, ctrl) else { continue };
                let mut push = |window: &str, base_mae: f64, mae: f64| {
                    out.push(Improvement {
                        trajectory: traj.clone(),
                        controller: ctrl.clone(),
                        baseline: base.clone(),
                        window: window.to_string(),
                        baseline_mae_m: base_mae,
                        mae_m: mae,
                        improvement_pct: improvement_pct(base_mae, mae),
                    });
                };
                push(SCORED, b.mae_m.mean, g.mae_m.mean);
                for (bw, gw) in b.windows.iter().zip(&g.windows) {
                    if let (Some(bs), Some(gs)) = (bw.mae_m, gw.mae_m) {
                        push(&bw.label, bs.mean, gs.mean);
                    }
                }
            }
        }
    }
    out
}

fn paper_improvements(spec: &ReportSpec) -> Vec<Improvement> {
    let mut out = Vec::new();
    for (bi, base) in spec.baselines.iter().enumerate() {
        let earlier = &spec.baselines[..bi];
        for b in spec.paper.iter().filter(|p| &p.controller == base) {
            for p in spec.paper.iter().filter(|p| {
                p.trajectory == b.trajectory
                    && &p.controller != base
                    && !earlier.contains(&p.controller)
            }) {
                out.push(Improvement {
                    trajectory: p.trajectory.clone(),
                    controller: p.controller.clone(),
                    baseline: base.clone(),
                    window: SCORED.to_string(),
                    baseline_mae_m: b.mae_m,
                    mae_m: p.mae_m,
                    improvement_pct: improvement_pct(b.mae_m, p.mae_m),
                });
            }
        }
    }
    out
}
