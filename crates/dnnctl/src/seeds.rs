//! `dnnctl seeds`: the pretrain-seed study. The online DNN's result depends on the DNN0 it
//! starts from, so one evaluation says little; this flies the paper's test set with several
//! DNN0s (one per pretraining seed, as `dnnctl pretrain --seed S` wrote them), each frozen
//! and with both learners (`--learner paper` and `ff`), beside the PID and the two reference
//! rows, and writes `reports/<name>/`: `seeds.md` / `seeds.json` (MAE per seed and
//! trajectory, and how many seeds beat the PID and DNN0, and the PID tuned, on all three)
//! and the usual report over every flight (its `mae-box.svg`: MAE per trajectory across
//! seeds and repetitions).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use dnnctl_report::{ReportSpec, Trace};
use dnnctl_sim::paper;
use dnnctl_sim::pid::Pid;
use dnnctl_sim::sim::{mean_position_error_m, SimConfig, StopReason};
use dnnctl_sim::trajectory::{BuiltIn, Plane};
use serde::Serialize;

use crate::evaluate::{fly_with, stage_report, tune_pid};
use crate::flight_args::SimArgs;
use crate::nets::{Learner, LearnerArgs, NetControllers};
use crate::Global;

#[derive(clap::Args)]
#[command(mut_arg("duration", |a| a.help(
    "Scored flight time after the hover, s (the hover, --hover, is flown before it)"
)))]
pub struct Args {
    /// DNN0 model files, one per pretraining seed (labelled by file stem in the tables).
    #[arg(long, num_args = 1.., required = true)]
    pub models: Vec<PathBuf>,
    /// Name of the report: it is written to `<reports>/<name>/`.
    #[arg(long, default_value = "seeds")]
    pub name: String,
    /// Directory of reports.
    #[arg(long, default_value = "reports")]
    pub reports: PathBuf,
    /// Flights per trajectory, controller and model, each with its own noise seed; 1 to 100.
    #[arg(long, default_value_t = 2, value_parser = crate::ranges::count::<u32, 1, 100>)]
    pub repetitions: u32,
    /// Seconds of hover before scoring starts.
    #[arg(long, default_value_t = 5.0)]
    pub hover: f64,
    /// Gains `kp,kd` of the PID tuned row (x and y; ki = kp / 6 as the grid search sets it)
    /// instead of the grid search on the training flights, which takes most of a short study.
    #[arg(long, value_delimiter = ',')]
    pub pid_tuned_xy: Option<Vec<f64>>,
    /// Print the study's table as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub sim: SimArgs,
    /// The learners' settings; `--learner` is ignored: both are flown.
    #[command(flatten)]
    pub learner: LearnerArgs,
}

/// The study's controllers, by report name: the PID and the reference rows (one per
/// repetition, not per model), then per model DNN0 and the two learners.
const PID: &str = "PID";
const PID_TUNED: &str = "PID tuned";
const PID_FF: &str = "PID+FF";
const DNN0: &str = "DNN0";
const DNN: &str = "DNN";
const DNN_FF: &str = "DNN ff";
const PER_MODEL: [&str; 3] = [DNN0, DNN, DNN_FF];

/// Most models in one study.
const MAX_MODELS: usize = 100;

/// One seed's row: per trajectory (test-set order) the MAE of each per-model controller, m,
/// mean over repetitions; `None` when a flight did not finish.
#[derive(Serialize)]
struct SeedRow {
    model: String,
    mae_m: BTreeMap<String, Vec<Option<f64>>>,
}

#[derive(Serialize)]
struct Study {
    trajectories: Vec<String>,
    /// Per reference controller (PID, PID tuned, PID+FF) and trajectory, m.
    reference_mae_m: BTreeMap<String, Vec<Option<f64>>>,
    seeds: Vec<SeedRow>,
    /// Per learner: seeds whose online DNN beats the PID and its DNN0 on every trajectory.
    beat_pid_and_dnn0: BTreeMap<String, usize>,
    /// Per learner: seeds whose online DNN is below the PID tuned on every trajectory.
    below_pid_tuned: BTreeMap<String, usize>,
    /// Per learner and trajectory: the mean over seeds, m.
    mean_over_seeds_m: BTreeMap<String, Vec<Option<f64>>>,
    /// Flights that did not finish (left the box, crashed, diverged).
    unfinished: Vec<String>,
}

pub fn check(args: &Args) -> Result<()> {
    if args.models.len() > MAX_MODELS {
        bail!(
            "--models: {} given, at most {MAX_MODELS}",
            args.models.len()
        );
    }
    learners(&args.learner)?;
    args.sim.config_after_hover(args.hover)?;
    args.sim.pid_gains()?;
    if !(args.hover.is_finite() && (0.0..=600.0).contains(&args.hover)) {
        bail!("--hover {}: must be 0 to 600 s", args.hover);
    }
    if let Some(g) = &args.pid_tuned_xy {
        if g.len() != 2
            || !g
                .iter()
                .all(|v| v.is_finite() && (0.0..=1000.0).contains(v))
        {
            bail!("--pid-tuned-xy {g:?}: give kp,kd, each 0 to 1000");
        }
    }
    dnnctl_io::check_name(&args.name, "--name")?;
    let inputs: Vec<&std::path::Path> = args.models.iter().map(PathBuf::as_path).collect();
    dnnctl_io::check_output_dir(
        &args.reports.join(&args.name),
        &dnnctl_report::REPORT_DIR,
        &inputs,
    )?;
    Ok(())
}

/// The learner settings of the two learners: `args` with `--learner paper`, then `ff`.
fn learners(args: &LearnerArgs) -> Result<[LearnerArgs; 2]> {
    let with = |learner| LearnerArgs {
        learner,
        ..args.clone()
    };
    let both = [with(Learner::Paper), with(Learner::Ff)];
    for l in &both {
        l.config()?;
    }
    Ok(both)
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    check(&args)?;
    let hover_s = args.hover;
    let base = SimConfig {
        duration_s: hover_s + args.sim.duration,
        ..args.sim.config()?
    };
    let pid_gains = args.sim.pid_gains()?;
    let [paper_args, ff_args] = learners(&args.learner)?;
    let mut models = Vec::new();
    for path in &args.models {
        let label = path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into(),
        );
        models.push((
            label,
            NetControllers::load(path, &paper_args)?,
            NetControllers::load(path, &ff_args)?,
        ));
    }
    let trajectories: Vec<(String, BuiltIn)> = paper::test_set()
        .into_iter()
        .map(|(name, shape)| -> Result<(String, BuiltIn)> {
            Ok((
                name.to_string(),
                BuiltIn::new(shape, Plane::Xy, paper::CENTRE_M, hover_s)?,
            ))
        })
        .collect::<Result<_>>()?;
    let tuned = match args.pid_tuned_xy.as_deref() {
        Some(&[kp, kd]) => dnnctl_sim::tune::with_xy(&pid_gains, (kp, kd)),
        _ => tune_pid(&base, &pid_gains, hover_s, global)?,
    };

    // (trajectory, repetition, model or none for the PID rows, controller)
    let mut jobs: Vec<(usize, u32, Option<usize>, &str)> = Vec::new();
    for t in 0..trajectories.len() {
        for rep in 0..args.repetitions {
            for c in [PID, PID_TUNED, PID_FF] {
                jobs.push((t, rep, None, c));
            }
            for m in 0..models.len() {
                for c in PER_MODEL {
                    jobs.push((t, rep, Some(m), c));
                }
            }
        }
    }
    let bar = crate::progress::bar(global, jobs.len() as u64, "seed study (flights)");
    let results = crate::parallel::map(
        &jobs,
        |&(t, rep, model, controller)| -> Result<(Trace, Option<f64>, StopReason)> {
            let (name, trajectory) = &trajectories[t];
            let config = SimConfig {
                seed: base.seed + rep as u64,
                ..base
            };
            let dt = 1.0 / config.control_rate_hz;
            let flight = match (model, controller) {
                (None, PID) => fly_with(
                    &config,
                    trajectory,
                    &mut Pid::new(pid_gains, &config.vehicle, dt),
                )?,
                (None, PID_TUNED) => fly_with(
                    &config,
                    trajectory,
                    &mut Pid::new(tuned, &config.vehicle, dt),
                )?,
                (None, _) => fly_with(
                    &config,
                    trajectory,
                    &mut Pid::new(pid_gains, &config.vehicle, dt)
                        .with_feedforward(config.vehicle.gravity_m_s2),
                )?,
                (Some(m), DNN0) => fly_with(&config, trajectory, &mut models[m].1.frozen())?,
                (Some(m), DNN) => {
                    fly_with(&config, trajectory, &mut models[m].1.online(trajectory))?
                }
                (Some(m), _) => fly_with(&config, trajectory, &mut models[m].2.online(trajectory))?,
            };
            // Repetitions of the per-model rows are numbered model by model, so that the report's
            // box plot has one box per controller over every seed and repetition.
            let repetition = model.unwrap_or(0) as u32 * args.repetitions + rep + 1;
            let trace = Trace::new(
                name.clone(),
                controller,
                repetition,
                config.seed,
                flight.steps.iter().map(|s| s.t_s).collect(),
                flight
                    .steps
                    .iter()
                    .map(|s| s.reference.position_m)
                    .collect(),
                flight.steps.iter().map(|s| s.truth.position_m).collect(),
            );
            bar.inc(1);
            Ok((trace, mean_position_error_m(&flight, hover_s), flight.stop))
        },
    )?;
    bar.finish_and_clear();

    let study = tabulate(&jobs, &results, &trajectories, &models);
    let mut spec = ReportSpec::new(
        args.name.clone(),
        format!("dnnctl seeds: {} DNN0s, both learners", models.len()),
    );
    spec.scoring_start_s = hover_s;
    spec.controllers = [PID, DNN0, DNN, DNN_FF, PID_TUNED, PID_FF]
        .map(String::from)
        .to_vec();
    spec.trajectories = trajectories.iter().map(|(n, _)| n.clone()).collect();
    spec.notes = vec![format!(
        "Each DNN0, DNN and DNN ff box holds {} flights: {} DNN0s (pretraining seeds) times {} \
         repetitions; the PID rows do not depend on DNN0 and hold {} each. The table per seed \
         is seeds.md.",
        models.len() * args.repetitions as usize,
        models.len(),
        args.repetitions,
        args.repetitions
    )];
    spec.settings
        .insert("models".into(), serde_json::json!(args.models));
    spec.settings.insert(
        "learner_paper".into(),
        serde_json::json!(paper_args.config()?),
    );
    spec.settings
        .insert("learner_ff".into(), serde_json::json!(ff_args.config()?));
    spec.settings
        .insert("vehicle".into(), serde_json::json!(base.vehicle));
    spec.settings
        .insert("disturbances".into(), serde_json::json!(base.disturbances));
    spec.settings
        .insert("pid_tuned_gains".into(), serde_json::json!(tuned));
    let traces: Vec<Trace> = results.into_iter().map(|(t, _, _)| t).collect();
    let dir = args.reports.join(&args.name);
    let (_, staged) = stage_report(&spec, &traces, &dir)?;
    let json = serde_json::to_string_pretty(&study)? + "\n";
    staged.write("seeds.json", json.as_bytes())?;
    staged.write("seeds.md", markdown(&study, &args).as_bytes())?;
    staged
        .commit()
        .with_context(|| format!("writing the report to {}", dir.display()))?;
    for u in &study.unfinished {
        eprintln!("warning: {u}");
    }
    if args.json {
        println!("{json}");
    }
    if !global.quiet {
        eprintln!("report written to {}", dir.display());
        for (learner, n) in &study.beat_pid_and_dnn0 {
            eprintln!(
                "{learner}: {n} of {} seeds beat the PID and DNN0 on all three; {} below the PID tuned",
                models.len(),
                study.below_pid_tuned[learner]
            );
        }
    }
    Ok(())
}

type Flown = (Trace, Option<f64>, StopReason);
/// A group of flights: (model, none for the PID rows; controller; trajectory index).
type Group<'a> = (Option<usize>, &'a str, usize);

fn tabulate(
    jobs: &[(usize, u32, Option<usize>, &str)],
    results: &[Flown],
    trajectories: &[(String, BuiltIn)],
    models: &[(String, NetControllers, NetControllers)],
) -> Study {
    let n_traj = trajectories.len();
    // Mean over repetitions of (model, controller, trajectory); None if any flight is missing
    // its MAE or did not finish.
    let mut sums: BTreeMap<Group<'_>, Vec<Option<f64>>> = BTreeMap::new();
    let mut unfinished = Vec::new();
    for (&(t, rep, model, c), (_, mae, stop)) in jobs.iter().zip(results) {
        let ok = *stop == StopReason::Finished;
        if !ok {
            let who = model.map_or(String::new(), |m| format!(" ({})", models[m].0));
            unfinished.push(format!(
                "{c}{who} on {} (repetition {}): {stop}",
                trajectories[t].0,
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
    let reference_mae_m: BTreeMap<String, Vec<Option<f64>>> = [PID, PID_TUNED, PID_FF]
        .iter()
        .map(|c| (c.to_string(), row(None, c)))
        .collect();
    let seeds: Vec<SeedRow> = models
        .iter()
        .enumerate()
        .map(|(m, (label, _, _))| SeedRow {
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
    let mut mean_over_seeds_m = BTreeMap::new();
    for learner in [DNN, DNN_FF] {
        let pid = &reference_mae_m[PID];
        let tuned = &reference_mae_m[PID_TUNED];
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
        let means: Vec<Option<f64>> = (0..n_traj)
            .map(|t| {
                let v: Option<Vec<f64>> = seeds.iter().map(|s| s.mae_m[learner][t]).collect();
                v.map(|v| v.iter().sum::<f64>() / v.len().max(1) as f64)
            })
            .collect();
        mean_over_seeds_m.insert(learner.to_string(), means);
    }
    Study {
        trajectories: trajectories.iter().map(|(n, _)| n.clone()).collect(),
        reference_mae_m,
        seeds,
        beat_pid_and_dnn0,
        below_pid_tuned,
        mean_over_seeds_m,
        unfinished,
    }
}

fn cells(v: &[Option<f64>]) -> String {
    v.iter()
        .map(|x| x.map_or("not finished".to_string(), |x| format!("{x:.3}")))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn markdown(study: &Study, args: &Args) -> String {
    let n = study.seeds.len();
    let mut md = String::new();
    let _ = writeln!(md, "# Pretrain-seed study: {}\n", args.name);
    let _ = writeln!(
        md,
        "MAE in m after the hover, mean over {} repetitions, {} (each cell: {}). `DNN` is the \
         paper's learner (`--learner paper`), `DNN ff` the learner beyond the paper \
         (`--learner ff`). Written by `dnnctl seeds`; the box plot of every flight is \
         `mae-box.svg`, the full report `report.md`.\n",
        args.repetitions,
        if args.sim.mass_factor.is_some_and(|m| m != 1.0)
            || args.sim.vehicle.is_some()
            || args.sim.wind.is_some()
        {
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
        "| mean over seeds | | {} | {} |\n",
        cells(&study.mean_over_seeds_m[DNN]),
        cells(&study.mean_over_seeds_m[DNN_FF])
    );
    let _ = writeln!(md, "| reference | MAE |\n|---|---|");
    for c in [PID, PID_TUNED, PID_FF] {
        let _ = writeln!(md, "| {c} | {} |", cells(&study.reference_mae_m[c]));
    }
    let _ = writeln!(md);
    for learner in [DNN, DNN_FF] {
        let _ = writeln!(
            md,
            "- `{learner}`: {} of {n} seeds beat the PID and their DNN0 on all three; {} of {n} \
             are below the PID tuned on all three.",
            study.beat_pid_and_dnn0[learner], study.below_pid_tuned[learner]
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
