//! `dnnctl evaluate`: flies PID, DNN0, the online DNN and two reference rows (the PID tuned to
//! the limit, the PID with acceleration feed-forward) in the simulator on the same
//! trajectories with the same noise seeds, and writes `reports/<name>/`.

mod output;
use output::{dnn0_vs_pid_figure, print_table};

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use dnnctl_nn::inputs::InputHistory;
use dnnctl_report::{paper_reference, Report, ReportSpec, Trace};
use dnnctl_sim::controller::Controller;
use dnnctl_sim::paper;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate, Flight, SimConfig, StopReason};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Trajectory};
use dnnctl_sim::tune;
use serde::Serialize;
use serde_json::json;

use crate::flight_args::{SimArgs, TrajectoryArgs};
use crate::nets::{LearnerArgs, NetControllers};
use crate::source_args::SourceArgs;
use crate::Global;

#[derive(clap::Args)]
#[command(mut_arg("duration", |a| a.help(
    "Scored flight time after the hover, s (the hover, --hover, is flown before it; the two \
     together at most 1800 s)"
)))]
pub struct Args {
    /// DNN0, as `dnnctl pretrain` wrote it.
    #[arg(long, default_value = "models/dnn0.json")]
    pub model: PathBuf,
    /// Name of the report: it is written to `<reports>/<name>/`.
    #[arg(long, default_value = "evaluate")]
    pub name: String,
    /// Directory of reports.
    #[arg(long, default_value = "reports")]
    pub reports: PathBuf,
    /// Flights per trajectory and controller, each with its own noise seed (seed, seed+1, ...);
    /// 1 to 1000.
    #[arg(long, default_value_t = 5, value_parser = crate::ranges::count::<u32, 1, 1000>)]
    pub repetitions: u32,
    /// Also write the MCAP of every simulated flight (for Foxglove) under `<report>/flights/`.
    #[arg(long)]
    pub mcap: bool,
    /// Print the report's numbers as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// A trajectory to fly instead of the paper's test set (slow circle, fast circle, square):
    /// give --trajectory (with its shape options) or --reference FILE.
    #[command(flatten)]
    pub trajectory: TrajectoryArgs,
    /// Vehicle, disturbances, timing (--duration: the scored time after the hover).
    #[command(flatten)]
    pub sim: SimArgs,
    /// Fly again the reference recorded in this flight log (MCAP, rosbag2 folder, ULog or CSV), with
    /// every controller ("replaying the log"); not with --trajectory or --reference.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["trajectory", "reference"])]
    pub log: Option<PathBuf>,
    /// With --log: shadow mode. Feed the log's recorded errors through DNN0 and the online
    /// learner (no simulation) and report how their commands differ from the recorded ones.
    #[arg(long, requires = "log")]
    pub open_loop: bool,
    /// With --log: where the log's pose, reference and command are (as for ingest).
    #[command(flatten)]
    pub source: Box<SourceArgs>,
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// Write the online DNN's weights at the end of each flight to this directory, one model
    /// file per flight (loadable by --model, the C library and the Python module).
    #[arg(long, value_name = "DIR")]
    pub save_online: Option<PathBuf>,
}

/// The controllers of the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// The paper's PID, with the given gains.
    Pid,
    /// DNN0, frozen.
    Dnn0,
    /// The online DNN, starting from DNN0.
    Dnn,
    /// The PID with its x/y gains tuned to the limit ([`tune_pid`]); a reference row.
    PidTuned,
    /// The PID with the reference's acceleration as feed-forward; a reference row.
    PidFf,
}

impl Column {
    /// Every controller, in column order.
    pub const ALL: [Column; 5] = [
        Column::Pid,
        Column::Dnn0,
        Column::Dnn,
        Column::PidTuned,
        Column::PidFf,
    ];

    /// Its column name in the report (and in the paper's table, for the first three).
    pub fn name(self) -> &'static str {
        match self {
            Column::Pid => "PID",
            Column::Dnn0 => "DNN0",
            Column::Dnn => "DNN",
            Column::PidTuned => "PID tuned",
            Column::PidFf => "PID+FF",
        }
    }
}

#[derive(Serialize)]
struct FlightSummary {
    trajectory: String,
    controller: String,
    seed: u64,
    stop: StopReason,
    mae_m: Option<f64>,
}

/// Most control steps the report's traces hold, over all flights (each step keeps its time,
/// reference, position and compute time, 64 bytes: 1.3 GB at this limit). The default
/// evaluation holds under a million.
const MAX_REPORT_STEPS: f64 = 20e6;

/// Every option checked before any file is read or anything flies.
pub fn validate(args: &Args) -> Result<()> {
    args.learner.config()?;
    if args.open_loop && args.learner.learner == crate::nets::Learner::Ff {
        // Shadow mode feeds the recorded errors only; the ff learner would run without the
        // reference ahead it learns from, i.e. as the paper's learner, under its name.
        bail!(
            "--open-loop with --learner ff: shadow mode feeds the log's recorded errors only,              not the reference ahead that the learner beyond the paper reads, so it would run              as the paper's learner; use --learner paper, or fly the log's reference with              --log FILE without --open-loop"
        );
    }
    if args.log.is_none() && !args.source.is_empty() {
        bail!("--mapping and the topic, field and --time options read a log: give --log FILE");
    }
    args.source.mapping()?;
    args.trajectory.validate()?;
    let config = args.sim.config_after_hover(args.trajectory.hover)?;
    args.sim.pid_gains()?;
    let t = &args.trajectory;
    let trajectories = if args.log.is_some() || t.trajectory.is_some() || t.reference.is_some() {
        1
    } else {
        paper::test_set().len()
    };
    let flights = trajectories * Column::ALL.len() * args.repetitions as usize;
    let steps = flights as f64 * (config.duration_s * config.control_rate_hz).ceil();
    if !args.open_loop && steps > MAX_REPORT_STEPS {
        bail!(
            "--repetitions {} with --duration {} at --control-rate {} Hz: {flights} flights of \
             {} s hold {:.1} million control steps, at most {} million fit a report (about \
             1.3 GB); give fewer repetitions or a shorter --duration",
            args.repetitions,
            args.sim.duration,
            config.control_rate_hz,
            config.duration_s,
            steps / 1e6,
            MAX_REPORT_STEPS / 1e6
        );
    }
    Ok(())
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    validate(&args)?;
    check_outputs(&args)?;
    if args.open_loop {
        let nets = NetControllers::load(&args.model, &args.learner)?;
        let log = args.log.as_deref().context("--open-loop needs --log")?;
        return crate::shadow::open_loop(
            log,
            &args.source.mapping()?,
            &args.model,
            &nets,
            &args.reports,
            &args.name,
            args.save_online.as_deref(),
            global.quiet,
        );
    }
    let report = evaluate(&args, global)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

/// Checks, before any work, that the report can be written: `--name` one plain name, and
/// `<reports>/<name>` nothing yet, an empty directory or a report of the same kind (closed
/// loop or shadow mode), holding none of the inputs.
pub fn check_outputs(args: &Args) -> Result<()> {
    dnnctl_io::check_name(&args.name, "--name")?;
    let inputs: Vec<&std::path::Path> = [
        Some(args.model.as_path()),
        args.log.as_deref(),
        args.source.mapping.as_deref(),
        args.trajectory.reference.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    let kind = if args.open_loop {
        crate::shadow::SHADOW_DIR
    } else {
        dnnctl_report::REPORT_DIR
    };
    dnnctl_io::check_output_dir(&args.reports.join(&args.name), &kind, &inputs)?;
    if let Some(dir) = &args.save_online {
        crate::save_online::check(dir, &inputs)?;
    }
    Ok(())
}

/// Flies everything and writes the report; returns it.
pub fn evaluate(args: &Args, global: &Global) -> Result<Report> {
    if args.repetitions == 0 {
        bail!("--repetitions must be at least 1");
    }
    let hover_s = args.trajectory.hover;
    let base = SimConfig {
        duration_s: hover_s + args.sim.duration,
        ..args.sim.config()?
    };
    let pid_gains = args.sim.pid_gains()?;
    let trajectories: Vec<(String, Box<dyn Trajectory>)> = if let Some(log) = &args.log {
        let t = crate::shadow::recorded_reference(log, &args.source.mapping()?)?;
        vec![(t.name(), Box::new(t))]
    } else if args.trajectory.trajectory.is_some() || args.trajectory.reference.is_some() {
        let t = args.trajectory.build()?;
        vec![(t.name(), t)]
    } else {
        paper::test_set()
            .into_iter()
            .map(|(name, shape)| -> Result<(String, Box<dyn Trajectory>)> {
                Ok((
                    name.to_string(),
                    Box::new(BuiltIn::new(shape, Plane::Xy, paper::CENTRE_M, hover_s)?),
                ))
            })
            .collect::<Result<_>>()?
    };
    let nets = NetControllers::load(&args.model, &args.learner)?;

    let tuned = tune_pid(&base, &pid_gains, hover_s, global)?;
    if !global.quiet {
        let g = tuned.axes[0];
        eprintln!(
            "PID tuned to the limit on the training flights: xy kp {} ki {} kd {}",
            g.kp, g.ki, g.kd
        );
    }

    let controllers = Column::ALL;
    let mut jobs = Vec::new();
    for (traj_index, _) in trajectories.iter().enumerate() {
        for rep in 0..args.repetitions {
            for c in controllers {
                jobs.push((traj_index, rep, c));
            }
        }
    }
    let bar = crate::progress::bar(global, jobs.len() as u64, "evaluate (flights)");
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} flights ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    type Flown = (
        Trace,
        FlightSummary,
        Option<Flight>,
        Option<dnnctl_nn::model::ModelFile>,
    );
    let fly = |&(traj_index, rep, controller): &(usize, u32, Column)| -> Result<Flown> {
        let (name, trajectory) = &trajectories[traj_index];
        let config = SimConfig {
            seed: base.seed + rep as u64,
            ..base
        };
        let dt = 1.0 / config.control_rate_hz;
        let mut events = BTreeMap::new();
        let mut learned = None;
        let flight = match controller {
            Column::Pid => fly_with(
                &config,
                trajectory.as_ref(),
                &mut Pid::new(pid_gains, &config.vehicle, dt),
            )?,
            Column::PidTuned => fly_with(
                &config,
                trajectory.as_ref(),
                &mut Pid::new(tuned, &config.vehicle, dt),
            )?,
            Column::PidFf => fly_with(
                &config,
                trajectory.as_ref(),
                &mut Pid::new(pid_gains, &config.vehicle, dt)
                    .with_feedforward(config.vehicle.gravity_m_s2),
            )?,
            Column::Dnn0 => fly_with(&config, trajectory.as_ref(), &mut nets.frozen())?,
            Column::Dnn => {
                let mut online = nets.online(trajectory.as_ref());
                let flight = fly_with(&config, trajectory.as_ref(), &mut online)?;
                events = online.events();
                learned = args.save_online.is_some().then(|| online.learned_model());
                flight
            }
        };
        if flight.stop != StopReason::Finished {
            events.insert(format!("stopped: {}", stop_name(&flight.stop)), 1);
        }
        let summary = FlightSummary {
            trajectory: name.clone(),
            controller: controller.name().to_string(),
            seed: config.seed,
            stop: flight.stop,
            mae_m: mean_position_error_m(&flight, hover_s),
        };
        let mut trace = Trace::new(
            name.clone(),
            controller.name(),
            rep + 1,
            config.seed,
            flight.steps.iter().map(|s| s.t_s).collect(),
            flight
                .steps
                .iter()
                .map(|s| s.reference.position_m)
                .collect(),
            flight.steps.iter().map(|s| s.truth.position_m).collect(),
        );
        trace.compute_us = Some(flight.controller_time_us.clone());
        trace.events = events;
        // The PID flight of the DNN0 figure: the first repetition on the fast circle (the
        // second trajectory of the paper's set, never seen in training), or on the only one.
        let figure_trajectory = 1.min(trajectories.len() - 1);
        let keep =
            args.mcap || (controller == Column::Pid && rep == 0 && traj_index == figure_trajectory);
        Ok((trace, summary, keep.then_some(flight), learned))
    };
    let results = crate::parallel::map(&jobs, |job| {
        let r = fly(job);
        bar.inc(1);
        r
    })?;
    bar.finish_and_clear();

    let mut traces = Vec::new();
    let mut summaries = Vec::new();
    let mut flights = Vec::new();
    let mut dnn0_figure_flight = None;
    let mut learned_models = Vec::new();
    for (trace, summary, flight, learned) in results {
        if let Some(model) = learned {
            let stem = format!(
                "{}_seed{}",
                dnnctl_report::slug(&summary.trajectory),
                summary.seed
            );
            learned_models.push((stem, model));
        }
        if let Some(f) = flight {
            if summary.controller == Column::Pid.name() && dnn0_figure_flight.is_none() {
                dnn0_figure_flight = Some((summary.trajectory.clone(), f.clone()));
            }
            if args.mcap {
                let stem = format!(
                    "{}_{}_seed{}",
                    dnnctl_report::slug(&summary.trajectory),
                    dnnctl_report::slug(&summary.controller),
                    summary.seed
                );
                flights.push((stem, f));
            }
        }
        traces.push(trace);
        summaries.push(summary);
    }
    for s in summaries.iter().filter(|s| s.stop != StopReason::Finished) {
        eprintln!(
            "warning: {} on {} (seed {}): {}",
            s.controller, s.trajectory, s.seed, s.stop
        );
    }

    let mut spec = ReportSpec::new(args.name.clone(), format!("dnnctl evaluate: {}", args.name));
    spec.scoring_start_s = hover_s;
    spec.paper = paper_reference(&paper::MAE_M, &paper::CONTROLLERS);
    spec.baselines = vec![
        Column::Pid.name().to_string(),
        Column::Dnn0.name().to_string(),
    ];
    spec.controllers = controllers.iter().map(|c| c.name().to_string()).collect();
    spec.trajectories = trajectories.iter().map(|(n, _)| n.clone()).collect();
    spec.settings = settings(args, &base, &pid_gains, &tuned, &nets);
    spec.notes = notes(args, &tuned);
    let dir = args.reports.join(&args.name);
    let (report, staged) = stage_report(&spec, &traces, &dir)?;
    if let Some((name, flight)) = dnn0_figure_flight.as_ref() {
        dnn0_vs_pid_figure(&nets, name, flight, &staged)?;
    }
    for (stem, flight) in &flights {
        let path = staged.path().join("flights").join(format!("{stem}.mcap"));
        crate::fly::write_flight(flight, &path, crate::fly::Format::Mcap, &BTreeMap::new())?;
    }
    staged
        .commit()
        .with_context(|| format!("writing the report to {}", dir.display()))?;
    if let Some(dir) = &args.save_online {
        crate::save_online::write(dir, &learned_models)?;
    }
    if !global.quiet {
        eprintln!("report written to {}", dir.display());
        print_table(&report, &spec, &controllers);
    }
    Ok(report)
}

/// The report of `traces`, computed and written into a staged `dir` (committed by the
/// caller once it has added its own files).
pub(crate) fn stage_report(
    spec: &ReportSpec,
    traces: &[Trace],
    dir: &std::path::Path,
) -> Result<(Report, dnnctl_io::StagedDir)> {
    let report = Report::compute(spec, traces).context("computing the report")?;
    let staged = dnnctl_io::StagedDir::create(dir, dnnctl_report::REPORT_DIR)?;
    report
        .write_into(&staged)
        .with_context(|| format!("writing the report to {}", dir.display()))?;
    Ok((report, staged))
}

pub(crate) fn fly_with(
    config: &SimConfig,
    trajectory: &dyn Trajectory,
    controller: &mut dyn Controller,
) -> Result<Flight> {
    Ok(simulate(config, trajectory, controller, &mut |_| {})?)
}

fn stop_name(s: &StopReason) -> &'static str {
    match s {
        StopReason::Finished => "finished",
        StopReason::Crashed { .. } => "crashed",
        StopReason::Diverged { .. } => "diverged",
        StopReason::LeftFlightBox { .. } => "left flight box",
    }
}

/// How to read the report, from the settings: the reference rows, and what varies between
/// repetitions.
fn notes(args: &Args, tuned: &PidGains) -> Vec<String> {
    let g = tuned.axes[0];
    let mut notes = vec![format!(
        "PID tuned and PID+FF are reference rows, not the paper's controllers: the same PID \
         with its x/y gains tuned by a grid search on the training flights (kp {} ki {:.4} kd \
         {}), and the PID with the reference's acceleration as feed-forward. They show where \
         the online DNN stands against a PID tuned to the limit and one that knows the \
         trajectory ahead.",
        g.kp, g.ki, g.kd
    )];
    if args.repetitions > 1 && args.sim.gusts == 0.0 {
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

/// The PID "tuned to the limit" ([`dnnctl_sim::tune`]): its grid searched on the xy-plane
/// training flights (slow circle and eight, 60 s after the hover, the evaluation's vehicle
/// and latency), in parallel.
pub fn tune_pid(
    base: &SimConfig,
    start: &PidGains,
    hover_s: f64,
    global: &Global,
) -> Result<PidGains> {
    let training = paper::training_set(hover_s)?;
    let flights: Vec<&dyn Trajectory> = training
        .iter()
        .filter(|f| f.plane == Plane::Xy)
        .map(|f| &f.trajectory as &dyn Trajectory)
        .collect();
    let config = SimConfig {
        duration_s: hover_s + 60.0,
        ..*base
    };
    let grid = tune::grid();
    let bar = crate::progress::bar(global, grid.len() as u64, "tune PID (grid)");
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} gain pairs")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let scores = crate::parallel::map(&grid, |&pair| -> Result<Option<f64>> {
        let score = tune::score(&config, start, pair, &flights, hover_s)?;
        bar.inc(1);
        Ok(score)
    })?;
    bar.finish_and_clear();
    let best = tune::best(&grid, &scores)
        .context("no PID gains of the search grid finished the training flights")?;
    Ok(tune::with_xy(start, best))
}

fn settings(
    args: &Args,
    base: &SimConfig,
    pid: &PidGains,
    tuned: &PidGains,
    nets: &NetControllers,
) -> BTreeMap<String, serde_json::Value> {
    let mut s = BTreeMap::new();
    s.insert("dnnctl_version".into(), json!(env!("CARGO_PKG_VERSION")));
    s.insert("model".into(), json!(args.model.display().to_string()));
    s.insert("model_summary".into(), nets.describe());
    s.insert("learner".into(), json!(args.learner));
    s.insert("repetitions".into(), json!(args.repetitions));
    s.insert(
        "seeds".into(),
        json!((0..args.repetitions)
            .map(|r| base.seed + r as u64)
            .collect::<Vec<_>>()),
    );
    s.insert("hover_s".into(), json!(args.trajectory.hover));
    s.insert("scored_duration_s".into(), json!(args.sim.duration));
    s.insert("vehicle".into(), json!(base.vehicle));
    s.insert("inner_loop".into(), json!(base.inner));
    s.insert("sensing".into(), json!(base.sensing));
    s.insert("disturbances".into(), json!(base.disturbances));
    s.insert("latency_s".into(), json!(base.latency_s));
    s.insert("control_rate_hz".into(), json!(base.control_rate_hz));
    s.insert("physics_rate_hz".into(), json!(base.physics_rate_hz));
    s.insert("pid_gains".into(), json!(pid));
    s.insert("pid_tuned_gains".into(), json!(tuned));
    s
}
