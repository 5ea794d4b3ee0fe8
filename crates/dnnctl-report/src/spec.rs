//! What a report is about: its name, settings, the paper's numbers, scoring windows.
//!
//! The spec is plain data so the CLI can fill it from its own options and the report can
//! list it verbatim. Windows are relative to the scoring start (the hover before a
//! trajectory starts is not scored), half-open `[start, end)`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::ReportError;

/// One reference number from the literature, shown beside ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperValue {
    /// Trajectory name as used in the traces.
    pub trajectory: String,
    /// Controller name as used in the traces.
    pub controller: String,
    /// The published MAE in metres.
    pub mae_m: f64,
}

/// Reference numbers from a table of the literature: `rows` of (trajectory name as in the
/// traces, MAE in metres per controller), the controllers named by `controllers` (e.g. the
/// paper's, `dnnctl_sim::paper::{MAE_M, CONTROLLERS}`).
pub fn paper_reference(rows: &[(&str, [f64; 3])], controllers: &[&str; 3]) -> Vec<PaperValue> {
    let mut out = Vec::with_capacity(rows.len() * 3);
    for (name, mae) in rows {
        for (controller, mae_m) in controllers.iter().zip(mae) {
            out.push(PaperValue {
                trajectory: (*name).to_string(),
                controller: (*controller).to_string(),
                mae_m: *mae_m,
            });
        }
    }
    out
}

/// A scoring window, relative to the scoring start, half-open `[start_s, end_s)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Label in tables, e.g. `0-60 s`.
    pub label: String,
    /// Start in seconds after the scoring start.
    pub start_s: f64,
    /// End in seconds after the scoring start; `None`: to the end of the flight.
    pub end_s: Option<f64>,
}

impl Window {
    /// A window `[start_s, end_s)` labelled `start-end s`.
    pub fn between(start_s: f64, end_s: f64) -> Self {
        Window {
            label: format!("{start_s}-{end_s} s"),
            start_s,
            end_s: Some(end_s),
        }
    }

    /// The whole scored flight.
    pub fn whole() -> Self {
        Window {
            label: "whole flight".to_string(),
            start_s: 0.0,
            end_s: None,
        }
    }

    /// Whether a time relative to the scoring start falls in the window.
    pub fn contains(&self, t_rel_s: f64) -> bool {
        t_rel_s >= self.start_s && self.end_s.is_none_or(|end| t_rel_s < end)
    }
}

/// The default windows: 0-60 s, 60-120 s, whole flight.
pub fn default_windows() -> Vec<Window> {
    vec![
        Window::between(0.0, 60.0),
        Window::between(60.0, 120.0),
        Window::whole(),
    ]
}

/// Everything about a report that is not a trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportSpec {
    /// Short name, used as the directory name `reports/<name>/`: letters, digits, `-`,
    /// `_`, `.`; not starting with `.`.
    pub name: String,
    /// Title of `report.md`.
    pub title: String,
    /// Free-form settings listed in the report (options, model file, disturbances, a
    /// timestamp if the caller wants one). Sorted by key, so output is deterministic.
    #[serde(default)]
    pub settings: BTreeMap<String, serde_json::Value>,
    /// Published numbers to show beside ours.
    #[serde(default)]
    pub paper: Vec<PaperValue>,
    /// Samples before this time (seconds, on the traces' clock) are not scored.
    pub scoring_start_s: f64,
    /// Scoring windows, relative to `scoring_start_s`.
    pub windows: Vec<Window>,
    /// Controllers every other controller is compared against, e.g. `PID`, `DNN0`.
    pub baselines: Vec<String>,
    /// At most this many points per line in a plot (metrics always use every sample).
    pub max_plot_points: usize,
    /// Row order of trajectories: those listed come first, in this order (then those of
    /// the paper numbers, then the rest in order of first appearance in the traces).
    #[serde(default)]
    pub trajectories: Vec<String>,
    /// Column order of controllers: those listed come first, then the baselines, then the
    /// rest in order of first appearance.
    #[serde(default)]
    pub controllers: Vec<String>,
    /// Caller's remarks on how to read the numbers (what differs between repetitions, what a
    /// reference row is), listed under "Findings" in `report.md`.
    #[serde(default)]
    pub notes: Vec<String>,
}

impl ReportSpec {
    /// A spec with the defaults: no settings, no paper numbers, scoring from 0 s, windows
    /// 0-60 s, 60-120 s, whole flight, baselines PID and DNN0, 4000 points per line.
    pub fn new(name: impl Into<String>, title: impl Into<String>) -> Self {
        ReportSpec {
            name: name.into(),
            title: title.into(),
            settings: BTreeMap::new(),
            paper: Vec::new(),
            scoring_start_s: 0.0,
            windows: default_windows(),
            baselines: vec!["PID".to_string(), "DNN0".to_string()],
            max_plot_points: 4000,
            trajectories: Vec::new(),
            controllers: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Checks name, windows and numbers.
    pub fn validate(&self) -> Result<(), ReportError> {
        let invalid = |reason: String| Err(ReportError::InvalidSpec { reason });
        let name_ok = !self.name.is_empty()
            && !self.name.starts_with('.')
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
        if !name_ok {
            return invalid(format!(
                "report name {:?} must be non-empty, use only letters, digits, '-', '_', '.', and not start with '.'",
                self.name
            ));
        }
        if !self.scoring_start_s.is_finite() {
            return invalid(format!(
                "scoring_start_s is {}, not finite",
                self.scoring_start_s
            ));
        }
        if self.max_plot_points < 16 {
            return invalid(format!(
                "max_plot_points is {}; at least 16 are needed for a readable line",
                self.max_plot_points
            ));
        }
        for w in &self.windows {
            let end_ok = w.end_s.is_none_or(|e| e.is_finite() && e > w.start_s);
            if !w.start_s.is_finite() || w.start_s < 0.0 || !end_ok {
                return invalid(format!(
                    "window {:?} must have 0 <= start < end (start {}, end {:?})",
                    w.label, w.start_s, w.end_s
                ));
            }
        }
        for p in &self.paper {
            if !p.mae_m.is_finite() || p.mae_m < 0.0 {
                return invalid(format!(
                    "paper MAE for {}/{} is {}",
                    p.trajectory, p.controller, p.mae_m
                ));
            }
        }
        Ok(())
    }
}
