//! Shadow mode's report: per axis how far DNN0's and the online DNN's commands are from the
//! recorded ones (`shadow.json`), and the same as a Markdown table (`shadow.md`).

use std::fmt::Write as _;

use serde::Serialize;

use super::ShadowConfig;

const SHADOW_FORMAT: &str = "dnnctl-shadow/1";

#[derive(Serialize)]
pub struct AxisShadow {
    pub axis: &'static str,
    pub steps: usize,
    /// Mean |u_net - u_recorded| (the command's unit: rad for x and y, m/s for z).
    pub dnn0_mean_abs_diff: f64,
    pub dnn0_max_abs_diff: f64,
    pub online_mean_abs_diff: f64,
    pub online_max_abs_diff: f64,
    /// Steps where the online command differs from the recorded one by more than 10 % of the
    /// axis's command limit.
    pub online_steps_over_10pct_of_limit: usize,
    pub command_limit: f64,
    /// Largest |recorded command| and the steps where it exceeds the model's limit (the nets
    /// are clamped to the limit: a vehicle flown beyond it is not one the model knows).
    pub recorded_max_abs: f64,
    pub recorded_steps_over_limit: usize,
}

impl AxisShadow {
    /// Axis `a` (0: x) from its per-step differences `(|u_dnn0 - u_log|, |u_online -
    /// u_log|)`, its recorded `|u_log|` and the model's command limit.
    pub(super) fn new(a: usize, d: &[(f64, f64)], recorded: &[f64], limit: f64) -> AxisShadow {
        let n = d.len().max(1) as f64;
        AxisShadow {
            axis: ["x", "y", "z"][a],
            steps: d.len(),
            dnn0_mean_abs_diff: d.iter().map(|x| x.0).sum::<f64>() / n,
            dnn0_max_abs_diff: d.iter().map(|x| x.0).fold(0.0, f64::max),
            online_mean_abs_diff: d.iter().map(|x| x.1).sum::<f64>() / n,
            online_max_abs_diff: d.iter().map(|x| x.1).fold(0.0, f64::max),
            online_steps_over_10pct_of_limit: d.iter().filter(|x| x.1 > 0.1 * limit).count(),
            command_limit: limit,
            recorded_max_abs: recorded.iter().copied().fold(0.0, f64::max),
            recorded_steps_over_limit: recorded.iter().filter(|u| **u > limit).count(),
        }
    }
}

#[derive(Serialize)]
pub struct ShadowReport {
    format: &'static str,
    pub log: String,
    pub model: String,
    pub segments: usize,
    pub axes: Vec<AxisShadow>,
    pub events: dnnctl_online::learner::Events,
}

impl ShadowReport {
    pub(super) fn new(
        config: &ShadowConfig,
        segments: usize,
        axes: Vec<AxisShadow>,
        events: dnnctl_online::learner::Events,
    ) -> ShadowReport {
        ShadowReport {
            format: SHADOW_FORMAT,
            log: config.log.display().to_string(),
            model: config.model.display().to_string(),
            segments,
            axes,
            events,
        }
    }

    /// `shadow.md`.
    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let _ = writeln!(md, "# Shadow mode: {}\n", self.log);
        let _ = writeln!(md, "The recorded errors of the log fed through DNN0 (`{}`) and the online learner, open loop; their commands compared with the recorded ones. {} segments.\n", self.model, self.segments);
        let _ = writeln!(md, "| axis | steps | DNN0 mean abs diff | DNN0 max | online mean abs diff | online max | online steps > 10 % of limit | limit |");
        let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |");
        for a in &self.axes {
            let _ = writeln!(
                md,
                "| {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} | {:.3} |",
                a.axis,
                a.steps,
                a.dnn0_mean_abs_diff,
                a.dnn0_max_abs_diff,
                a.online_mean_abs_diff,
                a.online_max_abs_diff,
                a.online_steps_over_10pct_of_limit,
                a.command_limit
            );
        }
        let _ = writeln!(
            md,
            "\nCommands in rad (x: pitch, y: roll) and m/s (z: vertical velocity). Learner events: {}.",
            self.events
        );
        md
    }
}
