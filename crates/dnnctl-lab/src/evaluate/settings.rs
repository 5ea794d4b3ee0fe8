//! What the report says of how it was made: its settings (every number that decides a
//! flight) and its notes (how to read the reference rows and the spread).

use std::collections::BTreeMap;

use dnnctl_sim::sim::SimConfig;
use serde_json::json;

use super::EvaluateConfig;
use crate::nets::NetControllers;
use crate::preview_pid::Tuned;

pub(super) fn settings(
    config: &EvaluateConfig,
    base: &SimConfig,
    tuned: Option<&Tuned>,
    nets: &NetControllers,
) -> BTreeMap<String, serde_json::Value> {
    let mut s = BTreeMap::new();
    s.insert("dnnctl_version".into(), json!(env!("CARGO_PKG_VERSION")));
    s.insert("model".into(), json!(config.model.display().to_string()));
    s.insert("model_summary".into(), nets.describe());
    s.insert("learner".into(), config.learner_options.clone());
    s.insert("repetitions".into(), json!(config.repetitions));
    s.insert(
        "seeds".into(),
        json!((0..config.repetitions)
            .map(|r| base.seed + r as u64)
            .collect::<Vec<_>>()),
    );
    s.insert("hover_s".into(), json!(config.hover_s));
    s.insert("scored_duration_s".into(), json!(config.scored_s));
    s.insert("vehicle".into(), json!(base.vehicle));
    s.insert("inner_loop".into(), json!(base.inner));
    s.insert("sensing".into(), json!(base.sensing));
    s.insert("disturbances".into(), json!(base.disturbances));
    if let Some(scenario) = config.scenario {
        s.insert("scenario".into(), json!(scenario.name()));
    }
    s.insert("latency_s".into(), json!(base.latency_s));
    s.insert("control_rate_hz".into(), json!(base.control_rate_hz));
    s.insert("physics_rate_hz".into(), json!(base.physics_rate_hz));
    s.insert("pid_gains".into(), json!(config.pid));
    s.insert("pid_tuned_gains".into(), json!(tuned.map(|t| t.pid)));
    s.insert("pid_tuned_ff".into(), json!(tuned.map(|t| t.feedforward)));
    s
}

/// How to read the report, from the settings: the reference rows, and what varies between
/// repetitions.
pub(super) fn notes(
    config: &EvaluateConfig,
    base: &SimConfig,
    tuned: Option<&Tuned>,
) -> Vec<String> {
    let mut notes = vec![tuned.map_or_else(|| NOT_TUNED.to_string(), reference_rows)];
    if let Some(scenario) = config.scenario {
        notes.push(format!(
            "Scenario {} ({}): every controller flies it unprepared; the tuned rows were tuned \
             on the vehicle without it.",
            scenario.name(),
            scenario.describe()
        ));
    }
    if config.repetitions > 1 && base.disturbances.gust_std_m_s == 0.0 {
        notes.push(
            "Repetitions differ only in their sensor-noise seed (no gusts), so the spread is \
             small; `--gusts` makes flights that vary more."
                .to_string(),
        );
    }
    notes.push(
        "The online DNN's result depends on the DNN0 it starts from: see the README for the \
         same evaluation with DNN0 trained from other seeds."
            .to_string(),
    );
    notes
}

/// The note of a vehicle on which no gains of the tuning grid finish the training flights.
pub const NOT_TUNED: &str = "PID tuned and PID tuned+FF: not flown. No PID gains of the search \
     grid finished the training flights on this vehicle (every one crashed, diverged or left \
     the flight box), so there are no tuned gains; PID+FF is a reference row: the PID with \
     the current step's reference acceleration as feed-forward.";

/// The note on the reference rows, with the tuned gains.
fn reference_rows(tuned: &Tuned) -> String {
    let g = tuned.pid.axes[0];
    let ff = tuned.feedforward;
    let acceleration = match ff.acceleration_window_s {
        Some(w) => format!("a the mean acceleration over {w} s centred there"),
        None => "a sampled there".to_string(),
    };
    format!(
        "PID tuned, PID+FF and PID tuned+FF are reference rows, not the paper's controllers: \
         the same PID with its x/y gains tuned by a grid search on the training flights (kp {} \
         ki {:.4} kd {}); the PID with the current step's reference acceleration as \
         feed-forward; and the tuned PID with feed-forward of the reference {} s ahead (tilt \
         {} atan(a/g) + {} rad s/m times v, {acceleration}, and the vertical velocity), its \
         gains, preview and acceleration (sampled or windowed) chosen on the training flights \
         only. The last has the information of the learner beyond the paper (--learner ff): \
         the reference ahead, and the window over its acceleration.",
        g.kp, g.ki, g.kd, ff.preview_s, ff.acceleration_gain, ff.velocity_gain
    )
}
