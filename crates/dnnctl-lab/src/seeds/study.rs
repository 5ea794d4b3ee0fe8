//! The seed study's table: the MAE per seed, learner and trajectory, its mean and spread over
//! seeds, the reference rows, how many seeds beat the PID and their DNN0 (and the PID tuned,
//! and the PID tuned+FF) on every trajectory, as `seeds.json` and `seeds.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use dnnctl_report::Stats;
use dnnctl_sim::sim::StopReason;
use serde::Serialize;

use super::{Flown, Job, SeedsConfig};

/// The study's controllers, by report name: the PID and the reference rows (one per
/// repetition, not per model), then per model DNN0 and the two learners.
pub(crate) const PID: &str = "PID";
pub(crate) const PID_TUNED: &str = "PID tuned";
pub(crate) const PID_FF: &str = "PID+FF";
pub(crate) const PID_TUNED_FF: &str = crate::flying::PID_TUNED_FF;
/// The rows that do not depend on DNN0.
pub(crate) const REFERENCE: [&str; 4] = [PID, PID_TUNED, PID_FF, PID_TUNED_FF];
pub(crate) const DNN0: &str = "DNN0";
pub(crate) const DNN: &str = "DNN";
pub(crate) const DNN_FF: &str = "DNN ff";
pub(crate) const PER_MODEL: [&str; 3] = [DNN0, DNN, DNN_FF];

/// One seed's row: per trajectory (test-set order) the MAE of each per-model controller, m,
/// mean over repetitions; `None` when a flight did not finish.
#[derive(Serialize)]
pub struct SeedRow {
    pub model: String,
    pub mae_m: BTreeMap<String, Vec<Option<f64>>>,
}

#[derive(Serialize)]
pub struct Study {
    pub trajectories: Vec<String>,
    /// Per reference controller (PID, PID tuned, PID+FF, PID tuned+FF) and trajectory, m.
    pub reference_mae_m: BTreeMap<String, Vec<Option<f64>>>,
    pub seeds: Vec<SeedRow>,
    /// Per learner: seeds whose online DNN beats the PID and its DNN0 on every trajectory.
    pub beat_pid_and_dnn0: BTreeMap<String, usize>,
    /// Per learner: seeds whose online DNN is below the PID tuned on every trajectory.
    pub below_pid_tuned: BTreeMap<String, usize>,
    /// Per learner: seeds whose online DNN is below the PID tuned+FF on every trajectory.
    pub below_pid_tuned_ff: BTreeMap<String, usize>,
    /// Per learner and trajectory: the mean over seeds, m.
    pub mean_over_seeds_m: BTreeMap<String, Vec<Option<f64>>>,
    /// Per learner and trajectory: the sample standard deviation over seeds, m (0 with one
    /// seed).
    pub std_over_seeds_m: BTreeMap<String, Vec<Option<f64>>>,
    /// Flights that did not finish (left the box, crashed, diverged).
    pub unfinished: Vec<String>,
}

/// A group of flights: (model, none for the PID rows; controller; trajectory index).
type Group<'a> = (Option<usize>, &'a str, usize);

pub(super) fn tabulate(
    jobs: &[Job<'_>],
    results: &[Flown],
    trajectories: &[String],
    models: &[String],
) -> Study {
    let n_traj = trajectories.len();
    // Mean over repetitions of (model, controller, trajectory); None if any flight is missing
    // its MAE or did not finish.
    let mut sums: BTreeMap<Group<'_>, Vec<Option<f64>>> = BTreeMap::new();
    let mut unfinished = Vec::new();
    for (&(t, rep, model, c), (_, mae, stop)) in jobs.iter().zip(results) {
        let ok = *stop == StopReason::Finished;
        if !ok {
            let who = model.map_or(String::new(), |m| format!(" ({})", models[m]));
            unfinished.push(format!(
                "{c}{who} on {} (repetition {}): {stop}",
                trajectories[t],
                rep + 1
            ));
        }
        sums.entry((model, c, t))
            .or_default()
            .push(mae.filter(|_| ok));
    }
    let mean = |key: Group<'_>| -> Option<f64> {
        let v = sums.get(&key)?;
        let all: Option<Vec<f64>> = v.iter().copied().collect();
        all.map(|a| a.iter().sum::<f64>() / a.len() as f64)
    };
    let row = |model: Option<usize>, c: &str| {
        (0..n_traj).map(|t| mean((model, c, t))).collect::<Vec<_>>()
    };
    let reference_mae_m: BTreeMap<String, Vec<Option<f64>>> = REFERENCE
        .iter()
        .map(|c| (c.to_string(), row(None, c)))
        .collect();
    let seeds: Vec<SeedRow> = models
        .iter()
        .enumerate()
        .map(|(m, label)| SeedRow {
            model: label.clone(),
            mae_m: PER_MODEL
                .iter()
                .map(|c| (c.to_string(), row(Some(m), c)))
                .collect(),
        })
        .collect();
    let below = |a: &[Option<f64>], b: &[Option<f64>]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| matches!((x, y), (Some(x), Some(y)) if x < y))
    };
    let mut beat_pid_and_dnn0 = BTreeMap::new();
    let mut below_pid_tuned = BTreeMap::new();
    let mut below_pid_tuned_ff = BTreeMap::new();
    let mut mean_over_seeds_m = BTreeMap::new();
    let mut std_over_seeds_m = BTreeMap::new();
    for learner in [DNN, DNN_FF] {
        let pid = &reference_mae_m[PID];
        let tuned = &reference_mae_m[PID_TUNED];
        let tuned_ff = &reference_mae_m[PID_TUNED_FF];
        let wins = seeds
            .iter()
            .filter(|s| below(&s.mae_m[learner], pid) && below(&s.mae_m[learner], &s.mae_m[DNN0]))
            .count();
        let under_tuned = seeds
            .iter()
            .filter(|s| below(&s.mae_m[learner], tuned))
            .count();
        beat_pid_and_dnn0.insert(learner.to_string(), wins);
        below_pid_tuned.insert(learner.to_string(), under_tuned);
        let under_tuned_ff = seeds
            .iter()
            .filter(|s| below(&s.mae_m[learner], tuned_ff))
            .count();
        below_pid_tuned_ff.insert(learner.to_string(), under_tuned_ff);
        let per_seed =
            |t: usize| -> Option<Vec<f64>> { seeds.iter().map(|s| s.mae_m[learner][t]).collect() };
        let (means, stds) = (0..n_traj)
            .map(|t| {
                let stats = per_seed(t).and_then(|v| Stats::of(&v));
                (stats.map(|s| s.mean), stats.map(|s| s.std))
            })
            .unzip();
        mean_over_seeds_m.insert(learner.to_string(), means);
        std_over_seeds_m.insert(learner.to_string(), stds);
    }
    Study {
        trajectories: trajectories.to_vec(),
        reference_mae_m,
        seeds,
        beat_pid_and_dnn0,
        below_pid_tuned,
        below_pid_tuned_ff,
        mean_over_seeds_m,
        std_over_seeds_m,
        unfinished,
    }
}

fn cells(v: &[Option<f64>]) -> String {
    v.iter()
        .map(|x| x.map_or("not finished".to_string(), |x| format!("{x:.3}")))
        .collect::<Vec<_>>()
        .join(" / ")
}

/// `a - b` per trajectory, signed, or `-` where one is missing.
fn difference_cells(a: &[Option<f64>], b: &[Option<f64>]) -> String {
    a.iter()
        .zip(b)
        .map(|(x, y)| match (x, y) {
            (Some(x), Some(y)) => format!("{:+.3}", x - y),
            _ => "-".to_string(),
        })
        .collect::<Vec<_>>()
        .join(" / ")
}

pub(super) fn markdown(study: &Study, config: &SeedsConfig) -> String {
    let n = study.seeds.len();
    let mut md = String::new();
    let _ = writeln!(md, "# Pretrain-seed study: {}\n", config.name);
    let _ = writeln!(
        md,
        "MAE in m after the hover, mean over {} repetitions, {} (each cell: {}). `DNN` is the \
         paper's learner (`--learner paper`), `DNN ff` the learner beyond the paper \
         (`--learner ff`). Written by `dnnctl seeds`; the box plot of every flight is \
         `mae-box.svg`, the full report `report.md`.\n",
        config.repetitions,
        if config.changed_vehicle_or_wind {
            "with the vehicle and wind of the report's settings"
        } else {
            "the paper's test set"
        },
        study.trajectories.join(" / ")
    );
    let _ = writeln!(
        md,
        "| DNN0 | DNN0 | DNN (paper) | DNN ff |\n|---|---|---|---|"
    );
    for s in &study.seeds {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            s.model,
            cells(&s.mae_m[DNN0]),
            cells(&s.mae_m[DNN]),
            cells(&s.mae_m[DNN_FF])
        );
    }
    let _ = writeln!(
        md,
        "| mean over seeds | | {} | {} |",
        cells(&study.mean_over_seeds_m[DNN]),
        cells(&study.mean_over_seeds_m[DNN_FF])
    );
    let _ = writeln!(
        md,
        "| std over seeds | | {} | {} |\n",
        cells(&study.std_over_seeds_m[DNN]),
        cells(&study.std_over_seeds_m[DNN_FF])
    );
    let _ = writeln!(md, "| reference | MAE |\n|---|---|");
    for c in REFERENCE {
        let _ = writeln!(md, "| {c} | {} |", cells(&study.reference_mae_m[c]));
    }
    let _ = writeln!(md);
    for learner in [DNN, DNN_FF] {
        let _ = writeln!(
            md,
            "- `{learner}`: {} of {n} seeds beat the PID and their DNN0 on all three; {} of {n} \
             are below the PID tuned on all three, {} of {n} below the PID tuned+FF; mean over \
             seeds minus PID tuned+FF: {} m.",
            study.beat_pid_and_dnn0[learner],
            study.below_pid_tuned[learner],
            study.below_pid_tuned_ff[learner],
            difference_cells(
                &study.mean_over_seeds_m[learner],
                &study.reference_mae_m[PID_TUNED_FF]
            )
        );
    }
    if study.unfinished.is_empty() {
        let _ = writeln!(md, "- Every flight finished (none left the flight box).");
    } else {
        for u in &study.unfinished {
            let _ = writeln!(md, "- Not finished: {u}");
        }
    }
    md
}
