//! The pretrain-seed study. The online DNN's result depends on the DNN0 it starts from, so
//! one evaluation says little; this flies the paper's test set with several DNN0s (one per
//! pretraining seed), each frozen and with both learners (the paper's and `ff`), beside the
//! PID and the three reference rows, and writes `<reports>/<name>/`: `seeds.md` / `seeds.json`
//! (MAE per seed and trajectory, its mean and spread over seeds, and how many seeds beat the
//! PID and DNN0, the PID tuned and the PID tuned+FF on all three) and the usual report over
//! every flight (its `mae-box.svg`: MAE per trajectory across seeds and repetitions). The
//! flights are evaluate's ([`crate::flying`]).

mod study;

use std::path::{Path, PathBuf};

use dnnctl_online::Settings;
use dnnctl_report::{ReportSpec, Trace};
use dnnctl_sim::pid::PidGains;
use dnnctl_sim::sim::{SimConfig, StopReason};
use dnnctl_sim::trajectory::Trajectory;

use crate::error::{LabError, Result};
use crate::evaluate::stage_report;
use crate::flying::{paper_test_set, repetition, Pilot, TraceLabel};
use crate::nets::NetControllers;
use crate::parallel::Runner;
use crate::preview_pid::{tune_feedforward, Tuned};
use crate::progress::Stage;
use crate::shared_flights::{fly_for_report, SharedFlights};
use crate::tune_cache::TuneCache;
pub use study::{SeedRow, Study};
pub(crate) use study::{
    DNN, DNN0, DNN_FF, PER_MODEL, PID, PID_FF, PID_TUNED, PID_TUNED_FF, REFERENCE,
};

/// Everything a seed study is.
pub struct SeedsConfig {
    /// The report is written to `<reports>/<name>/`.
    pub name: String,
    pub reports: PathBuf,
    /// DNN0 model files, one per pretraining seed (labelled by file stem).
    pub models: Vec<PathBuf>,
    /// Flights per trajectory, controller and model, each with its own noise seed.
    pub repetitions: u32,
    /// The hover before scoring starts, s.
    pub hover_s: f64,
    /// The scored flight time after the hover, s.
    pub scored_s: f64,
    /// The simulator's settings (its `duration_s` is replaced by `hover_s + scored_s`).
    pub sim: SimConfig,
    /// The PID's gains.
    pub pid: PidGains,
    /// `(kp, kd)` of the PID tuned row (x and y), instead of the grid search (the
    /// feed-forward of PID tuned+FF is still searched, on these gains).
    pub pid_tuned_xy: Option<(f64, f64)>,
    /// The settings of the paper's learner (`DNN`) and of the learner beyond it (`DNN ff`).
    pub learners: [Settings; 2],
    /// The vehicle or the wind is not the paper's (the table says so).
    pub changed_vehicle_or_wind: bool,
    /// Where the tuned reference rows are cached (none: searched every time).
    pub tune_cache: Option<TuneCache>,
}

/// The written study.
pub struct SeedStudy {
    pub study: Study,
    /// `seeds.json`.
    pub json: String,
    /// Where the report was written.
    pub dir: PathBuf,
}

/// One DNN0 of the study, with its label and its controllers for both learners.
pub(crate) struct Model {
    pub(crate) label: String,
    paper: NetControllers,
    ff: NetControllers,
}

/// One flight: trajectory, repetition (0-based), model (none for the PID rows), controller.
pub(crate) type Job<'a> = (usize, u32, Option<usize>, &'a str);
/// What the study keeps of a flight: its trace, its MAE after the hover, how it ended.
type Flown = (Trace, Option<f64>, StopReason);

/// The flights of a study and what they fly.
pub(crate) struct Fleet {
    pub(crate) base: SimConfig,
    pid: PidGains,
    pub(crate) tuned: Tuned,
    pub(crate) trajectories: Vec<(String, Box<dyn Trajectory>)>,
    pub(crate) models: Vec<Model>,
}

/// Flies the study and writes its report.
pub fn run(config: &SeedsConfig, runner: Runner<'_>) -> Result<SeedStudy> {
    let fleet = Fleet::prepare(config, runner)?;
    let jobs = fleet.jobs(config.repetitions);
    let results = runner.map(Stage::SeedFlights, &jobs, |job| {
        fleet.fly_one(*job, config, runner.shared)
    })?;
    let trajectories: Vec<String> = fleet.trajectories.iter().map(|(n, _)| n.clone()).collect();
    let labels: Vec<String> = fleet.models.iter().map(|m| m.label.clone()).collect();
    let study = study::tabulate(&jobs, &results, &trajectories, &labels);
    let mut spec = ReportSpec::new(
        config.name.clone(),
        format!("dnnctl seeds: {} DNN0s, both learners", fleet.models.len()),
    );
    spec.scoring_start_s = config.hover_s;
    spec.controllers = [PID, DNN0, DNN, DNN_FF, PID_TUNED, PID_FF, PID_TUNED_FF]
        .map(String::from)
        .to_vec();
    spec.trajectories = trajectories;
    spec.notes = vec![format!(
        "Each DNN0, DNN and DNN ff box holds {} flights: {} DNN0s (pretraining seeds) times {} \
         repetitions; the PID rows do not depend on DNN0 and hold {} each. The table per seed \
         is seeds.md.",
        fleet.models.len() * config.repetitions as usize,
        fleet.models.len(),
        config.repetitions,
        config.repetitions
    )];
    spec.settings = fleet.settings(config);
    let traces: Vec<Trace> = results.into_iter().map(|(t, _, _)| t).collect();
    let dir = config.reports.join(&config.name);
    let (_, staged) = stage_report(&spec, &traces, &dir)?;
    let json = serde_json::to_string_pretty(&study)? + "\n";
    staged.write("seeds.json", json.as_bytes())?;
    staged.write("seeds.md", study::markdown(&study, config).as_bytes())?;
    staged
        .commit()
        .map_err(|e| LabError::writing_report(&dir, e))?;
    Ok(SeedStudy { study, json, dir })
}

/// A model's label: its file stem.
fn label_of(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into(),
    )
}

/// The models' labels, one per model and all different: the file stem, or where two models
/// share one, the path as given (`a/dnn0.json` and `b/dnn0.json` are `a/dnn0` and `b/dnn0`).
/// One file given twice (under any spelling) would count one model twice: refused, before
/// any flight.
pub fn model_labels(models: &[PathBuf]) -> Result<Vec<String>> {
    let mut seen: std::collections::BTreeMap<PathBuf, &Path> = Default::default();
    for m in models {
        let canonical = std::fs::canonicalize(m).unwrap_or_else(|_| m.clone());
        if let Some(first) = seen.insert(canonical, m) {
            return Err(LabError::SameModelTwice {
                first: first.to_path_buf(),
                second: m.clone(),
            });
        }
    }
    let stems: Vec<String> = models.iter().map(|m| label_of(m)).collect();
    Ok(models
        .iter()
        .zip(&stems)
        .map(|(m, stem)| {
            if stems.iter().filter(|s| *s == stem).count() == 1 {
                stem.clone()
            } else {
                m.with_extension("").display().to_string()
            }
        })
        .collect())
}

impl Fleet {
    /// Loads the models, builds the test set and tunes the PID (unless its gains are given).
    pub(crate) fn prepare(config: &SeedsConfig, runner: Runner<'_>) -> Result<Fleet> {
        let base = SimConfig {
            duration_s: config.hover_s + config.scored_s,
            ..config.sim
        };
        let [paper, ff] = config.learners;
        let labels = model_labels(&config.models)?;
        let models = config
            .models
            .iter()
            .zip(labels)
            .map(|(path, label)| -> Result<Model> {
                Ok(Model {
                    label,
                    paper: NetControllers::load(path, paper)?,
                    ff: NetControllers::load(path, ff)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let trajectories = paper_test_set(config.hover_s)?;
        let tuned = match config.pid_tuned_xy {
            Some(pair) => {
                let pid = dnnctl_sim::tune::with_xy(&config.pid, pair);
                Tuned {
                    pid,
                    feedforward: tune_feedforward(&base, pid, config.hover_s, runner)?,
                }
            }
            None => crate::tune_cache::tune_cached(
                &base,
                &config.pid,
                config.hover_s,
                config.tune_cache.as_ref(),
                runner,
            )?,
        };
        Ok(Fleet {
            base,
            pid: config.pid,
            tuned,
            trajectories,
            models,
        })
    }

    /// Per trajectory and repetition: the PID rows, then per model DNN0 and both learners.
    pub(crate) fn jobs(&self, repetitions: u32) -> Vec<Job<'static>> {
        let mut jobs = Vec::new();
        for t in 0..self.trajectories.len() {
            for rep in 0..repetitions {
                for c in REFERENCE {
                    jobs.push((t, rep, None, c));
                }
                for m in 0..self.models.len() {
                    for c in PER_MODEL {
                        jobs.push((t, rep, Some(m), c));
                    }
                }
            }
        }
        jobs
    }

    fn fly_one(
        &self,
        (t, rep, model, controller): Job<'_>,
        config: &SeedsConfig,
        shared: Option<&SharedFlights>,
    ) -> Result<Flown> {
        let (name, trajectory) = &self.trajectories[t];
        let sim = repetition(&self.base, rep);
        let pilot = self.pilot(model, controller);
        // Repetitions of the per-model rows are numbered model by model, so that the report's
        // box plot has one box per controller over every seed and repetition.
        let label = TraceLabel {
            trajectory: name,
            controller,
            repetition: model.unwrap_or(0) as u32 * config.repetitions + rep + 1,
            seed: sim.seed,
        };
        let trajectory = (name.as_str(), trajectory.as_ref());
        let flown = fly_for_report(shared, &sim, trajectory, config.hover_s, pilot, label)?;
        // The study's report has no compute-time rows.
        let trace = Trace {
            compute_us: None,
            ..flown.trace
        };
        Ok((trace, flown.mae_m, flown.stop))
    }

    /// What flies row `controller` (of `model`, for the per-model rows).
    pub(crate) fn pilot(&self, model: Option<usize>, controller: &str) -> Pilot<'_> {
        match (model.map(|m| &self.models[m]), controller) {
            (None, PID) => Pilot::Pid(self.pid),
            (None, PID_TUNED) => Pilot::Pid(self.tuned.pid),
            (None, PID_TUNED_FF) => Pilot::PidPreview(self.tuned),
            (None, _) => Pilot::PidFf(self.pid),
            (Some(m), DNN0) => Pilot::Frozen(&m.paper),
            (Some(m), DNN) => Pilot::Online(&m.paper),
            (Some(m), _) => Pilot::Online(&m.ff),
        }
    }

    fn settings(
        &self,
        config: &SeedsConfig,
    ) -> std::collections::BTreeMap<String, serde_json::Value> {
        let mut s = std::collections::BTreeMap::new();
        let [paper, ff] = &config.learners;
        s.insert("models".into(), serde_json::json!(config.models));
        s.insert("learner_paper".into(), serde_json::json!(paper.learner));
        s.insert("learner_ff".into(), serde_json::json!(ff.learner));
        s.insert("vehicle".into(), serde_json::json!(self.base.vehicle));
        s.insert(
            "disturbances".into(),
            serde_json::json!(self.base.disturbances),
        );
        s.insert("pid_tuned_gains".into(), serde_json::json!(self.tuned.pid));
        s.insert(
            "pid_tuned_ff".into(),
            serde_json::json!(self.tuned.feedforward),
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn models_sharing_a_stem_are_labelled_by_their_paths() {
        let models = [
            PathBuf::from("a/dnn0.json"),
            PathBuf::from("b/dnn0.json"),
            PathBuf::from("c/other.json"),
        ];
        assert_eq!(
            model_labels(&models).unwrap(),
            ["a/dnn0", "b/dnn0", "other"]
        );
    }
}
