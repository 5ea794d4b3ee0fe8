//! Evaluate: PID, DNN0, the online DNN and three reference rows (the PID tuned to the limit,
//! the PID with acceleration feed-forward, the tuned PID with feed-forward of the reference
//! ahead) flown in the simulator on the same trajectories
//! with the same noise seeds, and the report written to `<reports>/<name>/`.
//!
//! In stages, so that a caller can say what happens between them: [`Evaluation::prepare`]
//! (the trajectories and DNN0), [`Evaluation::tune`], [`Evaluation::fly`] and
//! [`Evaluation::write`].
//!
//! One controller never loses the report: a vehicle on which no gains of the tuning grid
//! finish the training flights has no `PID tuned` and `PID tuned+FF` rows, and a flight that
//! stops (crashes, diverges, leaves the flight box) before the scoring starts has no trace;
//! the report's notes say which and when, and every other row stands.

mod figure;
mod rate;
mod settings;

pub use rate::FlightRate;
pub use settings::NOT_TUNED;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dnnctl_ingest::Mapping;
use dnnctl_nn::model::ModelFile;
use dnnctl_online::Settings;
use dnnctl_report::{paper_reference, Report, ReportSpec, Trace};
use dnnctl_sim::paper;
use dnnctl_sim::pid::PidGains;
use dnnctl_sim::sim::{mean_position_error_m, Flight, SimConfig, StopReason};
use dnnctl_sim::trajectory::Trajectory;
use serde::Serialize;

use crate::error::{LabError, Result};
use crate::flight_log::{write_flight, LogFormat};
use crate::flying::{fly, paper_test_set, repetition, trace_of, Column, Pilot, TraceLabel};
use crate::nets::NetControllers;
use crate::parallel::Runner;
use crate::preview_pid::Tuned;
use crate::progress::Stage;
use crate::scenario::Scenario;
use crate::shared_flights::{fly_for_report, SharedFlight, SharedFlights};
use crate::tune_cache::TuneCache;

/// What to fly: the paper's test set, one trajectory, or the reference recorded in a log.
// One per evaluation: the mapping's size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Route {
    PaperTestSet,
    Trajectory(Box<dyn Trajectory>),
    /// The reference of this log, read through the mapping (as `ingest` reads it).
    Log {
        path: PathBuf,
        mapping: Mapping,
        /// Score the log's own duration (its reference's span less the hover) instead of
        /// [`EvaluateConfig::scored_s`].
        own_duration: bool,
    },
}

/// Everything an evaluation is.
pub struct EvaluateConfig {
    /// The report is written to `<reports>/<name>/`.
    pub name: String,
    pub reports: PathBuf,
    /// DNN0's model file.
    pub model: PathBuf,
    pub route: Route,
    /// Flights per trajectory and controller, each with its own noise seed (seed, seed+1, ...).
    pub repetitions: u32,
    /// The hover before scoring starts, s.
    pub hover_s: f64,
    /// The scored flight time after the hover, s.
    pub scored_s: f64,
    /// The simulator's settings (its `duration_s` is replaced by `hover_s + scored_s`, its
    /// `control_rate_hz` by the model's unless `control_rate_given`).
    pub sim: SimConfig,
    /// The vehicle `sim` flies, for messages ("the vehicle file x.toml").
    pub vehicle: String,
    /// Whether `sim.control_rate_hz` was asked for (`--control-rate`): it then flies, with a
    /// warning when it is not the model's rate ([`FlightRate`]).
    pub control_rate_given: bool,
    /// The PID's gains.
    pub pid: PidGains,
    /// The online learner's settings.
    pub learner: Settings,
    /// The learner's options as given, for the report's settings.
    pub learner_options: serde_json::Value,
    /// Also write the MCAP of every flight under `<report>/flights/`.
    pub mcap: bool,
    /// Write the online DNN's weights at the end of each flight to this directory.
    pub save_online: Option<PathBuf>,
    /// A disturbance scenario on top of `sim`, for the flights only (the reference rows are
    /// tuned without it).
    pub scenario: Option<Scenario>,
    /// Where the tuned reference rows are cached (none: searched every time).
    pub tune_cache: Option<TuneCache>,
}

/// What the report says of one flight.
#[derive(Serialize)]
pub struct FlightSummary {
    pub trajectory: String,
    pub controller: String,
    pub seed: u64,
    pub stop: StopReason,
    pub mae_m: Option<f64>,
}

/// One flight as the report keeps it: its trace, its summary, the flight itself when it is
/// drawn or written, and the online DNN's weights when they are saved.
struct FlightResult {
    trace: Trace,
    summary: FlightSummary,
    flight: Option<Flight>,
    learned: Option<ModelFile>,
}

impl FlightResult {
    /// A flight of a controller that does not learn, shared with the run's other studies.
    fn shared(f: SharedFlight, label: TraceLabel<'_>) -> FlightResult {
        let mut trace = f.trace;
        if f.stop != StopReason::Finished {
            trace
                .events
                .insert(format!("stopped: {}", stop_name(&f.stop)), 1);
        }
        let summary = FlightSummary {
            trajectory: label.trajectory.to_string(),
            controller: label.controller.to_string(),
            seed: label.seed,
            stop: f.stop,
            mae_m: f.mae_m,
        };
        FlightResult {
            trace,
            summary,
            flight: None,
            learned: None,
        }
    }
}

/// The evaluation's flights, flown, in job order (trajectory, repetition, controller).
pub struct Flights {
    tuned: Option<Tuned>,
    results: Vec<FlightResult>,
}

impl Flights {
    /// The tuned gains that flew the `PID tuned` and `PID tuned+FF` rows (none when no gains
    /// of the grid finished the training flights: those rows are not flown).
    pub fn tuned(&self) -> Option<&Tuned> {
        self.tuned.as_ref()
    }

    /// The flights that did not finish (crashed, diverged, left the flight box).
    pub fn unfinished(&self) -> impl Iterator<Item = &FlightSummary> {
        self.results
            .iter()
            .map(|r| &r.summary)
            .filter(|s| s.stop != StopReason::Finished)
    }
}

/// The written report.
pub struct Evaluated {
    pub report: Report,
    /// Where it was written.
    pub dir: PathBuf,
    /// The MAE table, mean over repetitions, after the hover, one trajectory a line.
    pub table: String,
}

/// An evaluation under way.
pub struct Evaluation {
    config: EvaluateConfig,
    /// The simulator's settings of the first repetition, without the scenario (the
    /// reference rows are tuned on it).
    base: SimConfig,
    /// The same with the scenario: what flies.
    flown: SimConfig,
    trajectories: Vec<(String, Box<dyn Trajectory>)>,
    /// They are the paper's test set: their flights may be shared with other studies.
    test_set: bool,
    nets: NetControllers,
    /// The rate flown and what is said of it.
    rate: FlightRate,
}

/// One flight of the evaluation: trajectory index, repetition (0-based), controller.
type Job = (usize, u32, Column);

impl Evaluation {
    /// Reads what the flights need (the log's reference, DNN0).
    pub fn prepare(mut config: EvaluateConfig) -> Result<Evaluation> {
        if config.repetitions == 0 {
            return Err(LabError::NoRepetitions);
        }
        // The route is spent on the trajectories: a given one moves into them.
        let route = std::mem::replace(&mut config.route, Route::PaperTestSet);
        let test_set = matches!(route, Route::PaperTestSet);
        let trajectories = match route {
            Route::Log {
                path,
                mapping,
                own_duration,
            } => {
                let t = crate::shadow::recorded_reference(&path, &mapping)?;
                if own_duration {
                    config.scored_s = log_scored_s(&path, t.duration_s(), config.hover_s)?;
                }
                vec![(t.name(), Box::new(t) as Box<dyn Trajectory>)]
            }
            Route::Trajectory(t) => vec![(t.name(), t)],
            Route::PaperTestSet => paper_test_set(config.hover_s)?,
        };
        let nets = NetControllers::load(&config.model, config.learner)?;
        crate::zcommand::check(
            &config.model,
            &nets,
            &config.vehicle,
            config.sim.vehicle.z_command,
        )?;
        let rate = rate::flight_rate(&config.sim, config.control_rate_given, nets.control_rate());
        config.sim.control_rate_hz = rate.hz;
        config.sim.validate()?;
        let base = SimConfig {
            duration_s: config.hover_s + config.scored_s,
            ..config.sim
        };
        let flown = match config.scenario {
            Some(s) => {
                s.check_scored(config.scored_s)?;
                s.apply(&base, config.hover_s)
            }
            None => base,
        };
        Ok(Evaluation {
            config,
            base,
            flown,
            trajectories,
            test_set,
            nets,
            rate,
        })
    }

    /// The control rate every controller flies at, and the warning or note on it (also in
    /// the report's notes).
    pub fn rate(&self) -> &FlightRate {
        &self.rate
    }

    /// The PID tuned to the limit ([`crate::tune_pid`]) and the feed-forward of `PID
    /// tuned+FF` on it ([`crate::preview_pid`]), on this evaluation's vehicle and on the
    /// training flights only: the trajectories flown here do not enter (nor the scenario).
    /// Read from the cache when it holds this vehicle's. `None` when no gains of the grid
    /// finish the training flights on this vehicle (the two rows are then not flown, and the
    /// report says so).
    pub fn tune(&self, runner: Runner<'_>) -> Result<Option<Tuned>> {
        let tuned = crate::tune_cache::tune_cached(
            &self.base,
            &self.config.pid,
            self.config.hover_s,
            self.config.tune_cache.as_ref(),
            runner,
        );
        match tuned {
            Ok(t) => Ok(Some(t)),
            Err(LabError::NoTunedGains) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Flies every controller on every trajectory, `repetitions` times, in parallel (the
    /// tuned rows only with `tuned` gains).
    pub fn fly(&self, tuned: Option<Tuned>, runner: Runner<'_>) -> Result<Flights> {
        let mut jobs: Vec<Job> = Vec::new();
        for traj_index in 0..self.trajectories.len() {
            for rep in 0..self.config.repetitions {
                for c in Column::ALL {
                    if tuned.is_some() || !is_tuned(c) {
                        jobs.push((traj_index, rep, c));
                    }
                }
            }
        }
        let results = runner.map(Stage::EvaluateFlights, &jobs, |job| {
            self.fly_one(*job, tuned.as_ref(), runner.shared)
        })?;
        Ok(Flights { tuned, results })
    }

    fn fly_one(
        &self,
        (traj_index, rep, column): Job,
        tuned: Option<&Tuned>,
        shared: Option<&SharedFlights>,
    ) -> Result<FlightResult> {
        let (name, trajectory) = &self.trajectories[traj_index];
        let config = repetition(&self.flown, rep);
        let tuned = || tuned.copied().ok_or(LabError::NoTunedGains);
        let pilot = match column {
            Column::Pid => Pilot::Pid(self.config.pid),
            Column::PidTuned => Pilot::Pid(tuned()?.pid),
            Column::PidFf => Pilot::PidFf(self.config.pid),
            Column::PidTunedFf => Pilot::PidPreview(tuned()?),
            Column::Dnn0 => Pilot::Frozen(&self.nets),
            Column::Dnn => Pilot::Online(&self.nets),
        };
        let label = TraceLabel {
            trajectory: name,
            controller: column.name(),
            repetition: rep + 1,
            seed: config.seed,
        };
        // The PID flight of the DNN0 figure: the first repetition on the fast circle (the
        // second trajectory of the paper's set, never seen in training), or on the only one.
        let figure_trajectory = 1.min(self.trajectories.len() - 1);
        let keep = self.config.mcap
            || (column == Column::Pid && rep == 0 && traj_index == figure_trajectory);
        let shared = shared.filter(|_| self.test_set && !keep && column != Column::Dnn);
        if shared.is_some() {
            let trajectory = (name.as_str(), trajectory.as_ref());
            let hover_s = self.config.hover_s;
            let f = fly_for_report(shared, &config, trajectory, hover_s, pilot, label)?;
            return Ok(FlightResult::shared(f, label));
        }
        let flown = fly(
            &config,
            trajectory.as_ref(),
            pilot,
            self.config.save_online.is_some(),
        )?;
        let flight = flown.flight;
        let mut events = flown.events;
        if flight.stop != StopReason::Finished {
            events.insert(format!("stopped: {}", stop_name(&flight.stop)), 1);
        }
        let summary = FlightSummary {
            trajectory: name.clone(),
            controller: column.name().to_string(),
            seed: config.seed,
            stop: flight.stop,
            mae_m: mean_position_error_m(&flight, self.config.hover_s),
        };
        let mut trace = trace_of(label, &flight);
        trace.compute_us = Some(flight.controller_time_us.clone());
        trace.events = events;
        Ok(FlightResult {
            trace,
            summary,
            flight: keep.then_some(flight),
            learned: flown.learned,
        })
    }

    /// Writes the report (with the DNN0 figure and, when asked, the flights' MCAPs) and the
    /// online DNN's weights.
    pub fn write(&self, flights: Flights) -> Result<Evaluated> {
        let tuned = flights.tuned;
        let kept = Kept::sort(flights.results, self.config.mcap, self.config.hover_s);
        let mut spec = self.spec(tuned.as_ref());
        spec.notes.extend(kept.unscored.iter().cloned());
        let dir = self.config.reports.join(&self.config.name);
        let (report, staged) = stage_report(&spec, &kept.traces, &dir)?;
        if let Some((name, flight)) = kept.dnn0_figure_flight.as_ref() {
            figure::dnn0_vs_pid(&self.nets, name, flight, &staged)?;
        }
        for (stem, flight) in &kept.flights {
            let path = staged.path().join("flights").join(format!("{stem}.mcap"));
            write_flight(flight, &path, LogFormat::Mcap, &BTreeMap::new())?;
        }
        staged
            .commit()
            .map_err(|e| LabError::writing_report(&dir, e))?;
        if let Some(online_dir) = &self.config.save_online {
            crate::save_online::write(online_dir, &kept.learned_models)?;
        }
        let table = mae_table(&report, &spec.trajectories, &Column::ALL);
        Ok(Evaluated { report, dir, table })
    }

    fn spec(&self, tuned: Option<&Tuned>) -> ReportSpec {
        let name = &self.config.name;
        let mut spec = ReportSpec::new(name.clone(), format!("dnnctl evaluate: {name}"));
        spec.scoring_start_s = self.config.hover_s;
        spec.paper = paper_reference(&paper::MAE_M, &paper::CONTROLLERS);
        spec.baselines = vec![
            Column::Pid.name().to_string(),
            Column::Dnn0.name().to_string(),
        ];
        spec.controllers = Column::ALL.iter().map(|c| c.name().to_string()).collect();
        spec.trajectories = self.trajectories.iter().map(|(n, _)| n.clone()).collect();
        spec.settings = settings::settings(&self.config, &self.flown, tuned, &self.nets);
        spec.notes = settings::notes(&self.config, &self.flown, tuned);
        spec.notes.extend(self.rate.note.clone());
        spec
    }
}

/// The flights' results sorted by what becomes of them.
struct Kept {
    traces: Vec<Trace>,
    /// The MCAPs to write, by file stem.
    flights: Vec<(String, Flight)>,
    /// The PID flight of the DNN0 figure, with its trajectory's name.
    dnn0_figure_flight: Option<(String, Flight)>,
    /// The online DNN's weights, by file stem.
    learned_models: Vec<(String, ModelFile)>,
    /// A note for each flight that did not finish: scored up to its stop, or (stopped
    /// before the scoring start) without a trace.
    unscored: Vec<String>,
}

impl Kept {
    fn sort(results: Vec<FlightResult>, mcap: bool, scoring_start_s: f64) -> Kept {
        let mut kept = Kept {
            traces: Vec::new(),
            flights: Vec::new(),
            dnn0_figure_flight: None,
            learned_models: Vec::new(),
            unscored: Vec::new(),
        };
        for r in results {
            let summary = &r.summary;
            let scored = match unfinished_note(summary, scoring_start_s) {
                Some((note, scored)) => {
                    kept.unscored.push(note);
                    scored
                }
                None => true,
            };
            if let Some(model) = r.learned {
                let stem = format!(
                    "{}_seed{}",
                    dnnctl_report::slug(&summary.trajectory),
                    summary.seed
                );
                kept.learned_models.push((stem, model));
            }
            if let Some(f) = r.flight {
                if summary.controller == Column::Pid.name() && kept.dnn0_figure_flight.is_none() {
                    kept.dnn0_figure_flight = Some((summary.trajectory.clone(), f.clone()));
                }
                if mcap {
                    let stem = format!(
                        "{}_{}_seed{}",
                        dnnctl_report::slug(&summary.trajectory),
                        dnnctl_report::slug(&summary.controller),
                        summary.seed
                    );
                    kept.flights.push((stem, f));
                }
            }
            if scored {
                kept.traces.push(r.trace);
            }
        }
        kept
    }
}

/// The scored time of a log's reference of `duration_s` flown as it is: what follows the
/// hover, positive and within a flight's longest.
fn log_scored_s(path: &Path, duration_s: f64, hover_s: f64) -> Result<f64> {
    let max_s = dnnctl_sim::sim::MAX_DURATION_S;
    let scored = duration_s - hover_s;
    if scored > 0.0 && duration_s <= max_s {
        Ok(scored)
    } else {
        Err(LabError::LogDuration {
            path: path.to_path_buf(),
            duration_s,
            hover_s,
            max_s,
        })
    }
}

/// `PID tuned` and `PID tuned+FF`: flown only with tuned gains.
fn is_tuned(c: Column) -> bool {
    matches!(c, Column::PidTuned | Column::PidTunedFf)
}

/// The time a flight stopped at, when it did not finish.
fn stop_time_s(s: &StopReason) -> Option<f64> {
    match s {
        StopReason::Finished => None,
        StopReason::Crashed { t_s, .. }
        | StopReason::Diverged { t_s }
        | StopReason::LeftFlightBox { t_s, .. } => Some(*t_s),
    }
}

/// For a flight that did not finish: the report's note of it, and whether its trace is
/// scored (it stopped after the scoring start: scored up to the stop).
fn unfinished_note(s: &FlightSummary, scoring_start_s: f64) -> Option<(String, bool)> {
    let t = stop_time_s(&s.stop)?;
    let who = format!("{} on {} (seed {})", s.controller, s.trajectory, s.seed);
    Some(if t > scoring_start_s {
        (
            format!(
                "{who} did not finish: it {} after {:.2} s of scoring; its row is scored up to the stop.",
                s.stop,
                t - scoring_start_s
            ),
            true,
        )
    } else {
        (
            format!(
                "{who} did not finish: it {}, before the scoring starts at {scoring_start_s} s; it has no row.",
                s.stop
            ),
            false,
        )
    })
}

/// The report of `traces`, computed and written into a staged `dir` (committed by the
/// caller once it has added its own files).
pub(crate) fn stage_report(
    spec: &ReportSpec,
    traces: &[Trace],
    dir: &Path,
) -> Result<(Report, dnnctl_io::StagedDir)> {
    let report = Report::compute(spec, traces).map_err(LabError::ComputeReport)?;
    let staged = dnnctl_io::StagedDir::create(dir, dnnctl_report::REPORT_DIR)?;
    report
        .write_into(&staged)
        .map_err(|e| LabError::writing_report(dir, e))?;
    Ok((report, staged))
}

fn stop_name(s: &StopReason) -> &'static str {
    match s {
        StopReason::Finished => "finished",
        StopReason::Crashed { .. } => "crashed",
        StopReason::Diverged { .. } => "diverged",
        StopReason::LeftFlightBox { .. } => "left flight box",
    }
}

/// The MAE table of `report` (m, mean over repetitions, after the hover): a title line, a
/// header, one line per trajectory, `-` where a controller has no flights.
pub fn mae_table(report: &Report, trajectories: &[String], columns: &[Column]) -> String {
    use std::fmt::Write as _;
    // Wide enough for the longest name ("PID tuned+FF") and a space.
    const W: usize = 13;
    let mut s = String::from("MAE (m), mean over repetitions, after the hover:\n");
    let _ = write!(s, "{:14}", "trajectory");
    for c in columns {
        let _ = write!(s, "{:>W$}", c.name());
    }
    s.push('\n');
    for t in trajectories {
        let _ = write!(s, "{t:14}");
        for c in columns {
            match report.group(t, c.name()) {
                Some(g) => {
                    let _ = write!(s, "{:>W$.3}", g.mae_m.mean);
                }
                None => {
                    let _ = write!(s, "{:>W$}", "-");
                }
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests;
