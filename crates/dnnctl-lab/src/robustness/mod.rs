//! The robustness study (issue 22): the seed study's controllers (the PID and the three
//! reference rows, and per DNN0 seed DNN0 and both learners) flown on the paper's test set in
//! every disturbance [`Scenario`], and tabulated as scenario x controller: the mean position
//! error in each minute after the hover, and for the payload step the time to return within
//! 1.25x of the error before each change ([`metrics`]). Written to `<reports>/<name>/` as
//! `robustness.md`, `robustness.json` and `payload-step.svg` (the error per second through the
//! payload step, per controller, mean over seeds).
//!
//! The reference rows are tuned once, on the vehicle without any scenario (read from the
//! tuning cache when it holds them): no controller is told of a disturbance. Only the metrics
//! of each flight are kept (not its trace), so the study's memory stays small.

mod metrics;
mod table;

use std::path::PathBuf;

use dnnctl_report::Series;
use dnnctl_sim::sim::{SimConfig, StopReason};

use crate::error::{LabError, Result};
use crate::flying::{fly, repetition};
use crate::parallel::Runner;
use crate::progress::Stage;
use crate::scenario::Scenario;
use crate::seeds::{Fleet, Job, SeedsConfig};
pub use metrics::FlightMetrics;
pub use table::{Cell, Table};

/// What marks a directory as a robustness report (which a new one may replace).
pub const ROBUSTNESS_DIR: dnnctl_io::DirKind = dnnctl_io::DirKind {
    description: "a dnnctl robustness report",
    marker: "robustness.json",
    format_prefix: "dnnctl-robustness",
};

/// The figure's file.
pub const FIGURE_FILE: &str = "payload-step.svg";

/// A robustness study: the seed study's settings (its `scored_s` is each scenario's own,
/// [`Scenario::scored_s`]) and the scenarios.
pub struct RobustnessConfig {
    pub study: SeedsConfig,
    pub scenarios: Vec<Scenario>,
}

/// The written study.
pub struct Robustness {
    pub table: Table,
    pub json: String,
    pub dir: PathBuf,
}

/// One flight of the study: the scenario's index and the seed study's job.
type ScenarioJob<'a> = (usize, Job<'a>);

/// What a flight gave: its metrics, or how it stopped when it did not finish.
pub(crate) type Outcome = std::result::Result<FlightMetrics, StopReason>;

/// Flies every scenario and writes the report.
pub fn run(config: &RobustnessConfig, runner: Runner<'_>) -> Result<Robustness> {
    let study = &config.study;
    let fleet = Fleet::prepare(study, runner)?;
    let flown: Vec<SimConfig> = config
        .scenarios
        .iter()
        .map(|s| SimConfig {
            duration_s: study.hover_s + s.scored_s(),
            ..s.apply(&fleet.base, study.hover_s)
        })
        .collect();
    let mut jobs: Vec<ScenarioJob<'_>> = Vec::new();
    for i in 0..config.scenarios.len() {
        jobs.extend(fleet.jobs(study.repetitions).into_iter().map(|j| (i, j)));
    }
    let outcomes = runner.map(Stage::SeedFlights, &jobs, |&(i, job)| {
        fly_one(&fleet, &flown[i], config.scenarios[i], job, study.hover_s)
    })?;
    let labels: Vec<String> = fleet.models.iter().map(|m| m.label.clone()).collect();
    let trajectories: Vec<String> = fleet.trajectories.iter().map(|(n, _)| n.clone()).collect();
    let table = table::tabulate(config, &jobs, &outcomes, &trajectories, &labels);
    let json = serde_json::to_string_pretty(&table)? + "\n";
    let dir = study.reports.join(&study.name);
    let staged = dnnctl_io::StagedDir::create(&dir, ROBUSTNESS_DIR)?;
    staged.write("robustness.json", json.as_bytes())?;
    staged.write("robustness.md", table::markdown(&table, config).as_bytes())?;
    if let Some(svg) = figure(&table)? {
        staged.write(FIGURE_FILE, svg.as_bytes())?;
    }
    staged
        .commit()
        .map_err(|e| LabError::writing_report(&dir, e))?;
    Ok(Robustness { table, json, dir })
}

/// The trajectory whose payload step is drawn: the fast circle (the second of the test set).
const FIGURE_TRAJECTORY: usize = 1;

fn fly_one(
    fleet: &Fleet,
    flown: &SimConfig,
    scenario: Scenario,
    (t, rep, model, controller): Job<'_>,
    hover_s: f64,
) -> Result<Outcome> {
    let sim = repetition(flown, rep);
    let trajectory = fleet.trajectories[t].1.as_ref();
    let flight = fly(&sim, trajectory, fleet.pilot(model, controller), false)?.flight;
    if flight.stop != StopReason::Finished {
        return Ok(Err(flight.stop));
    }
    let per_second = scenario == Scenario::PayloadStep && t == FIGURE_TRAJECTORY;
    Ok(Ok(metrics::measure(
        &flight,
        hover_s,
        scenario.scored_s(),
        &scenario.changes_s(),
        per_second,
    )))
}

/// The payload step's error per second on the figure's trajectory, one line per controller.
fn figure(table: &Table) -> Result<Option<String>> {
    let series: Vec<Series> = table
        .payload_error_per_second_m
        .iter()
        .map(|(controller, values)| Series {
            name: controller.clone(),
            t_s: (0..values.len()).map(|s| s as f64 + 0.5).collect(),
            values: values.clone(),
        })
        .collect();
    if series.is_empty() {
        return Ok(None);
    }
    let title = format!(
        "Payload step on the {}: mass +30 % at 60 s, dropped at 120 s (mean over DNN0 seeds)",
        table.trajectories.get(FIGURE_TRAJECTORY).map_or("", |s| s)
    );
    Ok(Some(dnnctl_report::time_series_svg(
        FIGURE_FILE,
        &title,
        "position error per second (m), time after the hover (s)",
        &series,
    )?))
}
