//! `dnnctl evaluate`: the options of an evaluation (or, with `--open-loop`, of shadow mode),
//! checked before any work, into `dnnctl_lab`'s settings; the stages run with progress bars,
//! and what they found printed.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use dnnctl_lab::evaluate::{EvaluateConfig, Evaluation, Route};
use dnnctl_lab::shadow::{ShadowConfig, SHADOW_DIR};
use dnnctl_lab::Column;
use dnnctl_report::Report;
use dnnctl_sim::paper;

use crate::flight_args::{SimArgs, TrajectoryArgs, TuneCacheArgs};
use crate::nets::LearnerArgs;
use crate::progress::Bars;
use crate::source_args::SourceArgs;
use crate::Global;

#[derive(clap::Args)]
#[command(mut_arg("duration", |a| a.help(
    "Scored flight time after the hover, s (the hover, --hover, is flown before it; the two \
     together at most 1800 s) [default: 120; with --log, the log's reference as long as it \
     lasts]"
).hide_default_value(true)))]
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
    /// every controller ("replaying the log"), as long as the log's reference lasts unless
    /// --duration says otherwise; not with --trajectory or --reference.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["trajectory", "reference"])]
    pub log: Option<PathBuf>,
    /// With --log: shadow mode. Feed the log's recorded errors through DNN0 and the online
    /// learner (no simulation) and report how their commands differ from the recorded ones.
    /// Not with the options of a flight (trajectory, vehicle, disturbances, timing, PID,
    /// --repetitions, --mcap): nothing flies.
    #[arg(long, requires = "log", conflicts_with_all = [
        "trajectory", "plane", "radius", "size", "side", "speed", "centre", "hover",
        "duration", "seed", "vehicle", "pid_from", "latency", "control_rate", "physics_rate",
        "mocap_rate", "position_noise", "drag", "wind", "gusts", "mass_factor", "payload",
        "pid_xy", "pid_z", "repetitions", "mcap", "tune_cache",
    ])]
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
    /// Whether --duration was given on the command line (set by [`crate::Cli::parse_args`]):
    /// without it, `--log` scores the log's own duration.
    #[arg(skip)]
    pub duration_given: bool,
    /// Fly a disturbance scenario, unknown to every controller: nominal, wind-0, wind-1,
    /// wind-3, wind-6 (steady wind along x, m/s, with the vehicle's drag or 0.2 N s/m), gusts,
    /// mass-1.3, mass-1.3-wind-1, payload-step (mass +30 % picked up 60 s after the hover,
    /// dropped at 120 s: give --duration above 120). Not with the disturbance options.
    #[arg(long, value_name = "NAME", conflicts_with_all = [
        "open_loop", "drag", "wind", "gusts", "mass_factor", "payload",
    ])]
    pub scenario: Option<String>,
    #[command(flatten)]
    pub tune_cache: TuneCacheArgs,
}

/// Most control steps the report's traces hold, over all flights (each step keeps its time,
/// reference, position and compute time, 64 bytes: 1.3 GB at this limit). The default
/// evaluation holds under a million.
const MAX_REPORT_STEPS: f64 = 20e6;

/// Every option checked before any file is read or anything flies.
pub fn validate(args: &Args) -> Result<()> {
    args.learner.config_for_one_learner()?;
    if args.open_loop && args.learner.learner() == crate::nets::Learner::Ff {
        // Shadow mode feeds the recorded errors only; the ff learner would run without the
        // reference ahead it learns from, i.e. as the paper's learner, under its name.
        bail!(
            "--open-loop with --learner ff: shadow mode feeds the log's recorded errors only, \
             not the reference ahead that the learner beyond the paper reads, so it would run \
             as the paper's learner; use --learner paper, or fly the log's reference with \
             --log FILE without --open-loop"
        );
    }
    if args.log.is_none() && !args.source.is_empty() {
        bail!("--mapping and the topic, field and --time options read a log: give --log FILE");
    }
    args.source.mapping()?;
    if let Some(name) = &args.scenario {
        dnnctl_lab::Scenario::from_name(name)?.check_scored(args.sim.duration)?;
    }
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
    // The paths first: validating the options reads the mapping and vehicle files.
    check_outputs(&args)?;
    validate(&args)?;
    if args.open_loop {
        return open_loop(&args, global);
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
    .chain(args.sim.reads())
    .collect();
    crate::paths::check_reads(&inputs)?;
    args.tune_cache.check(&inputs)?;
    let kind = if args.open_loop {
        SHADOW_DIR
    } else {
        dnnctl_report::REPORT_DIR
    };
    if let Some(log) = &args.log {
        crate::source_args::check_flight_modes(
            args.source.flight_modes.as_ref(),
            std::slice::from_ref(log),
        )?;
    }
    let report = args.reports.join(&args.name);
    dnnctl_io::check_output_dir(&report, &kind, &inputs)?;
    if let Some(dir) = &args.save_online {
        dnnctl_lab::save_online::check(dir, &inputs)?;
        dnnctl_io::check_apart(dir, &report)?;
    }
    Ok(())
}

/// The evaluation the options describe.
fn config(args: &Args) -> Result<EvaluateConfig> {
    let sim = args.sim.config()?;
    let pid = args.sim.pid_gains()?;
    let route = if let Some(log) = &args.log {
        Route::Log {
            path: log.clone(),
            mapping: args.source.mapping()?,
            own_duration: !args.duration_given,
        }
    } else if args.trajectory.trajectory.is_some() || args.trajectory.reference.is_some() {
        Route::Trajectory(args.trajectory.build()?)
    } else {
        Route::PaperTestSet
    };
    Ok(EvaluateConfig {
        name: args.name.clone(),
        reports: args.reports.clone(),
        model: args.model.clone(),
        repetitions: args.repetitions,
        hover_s: args.trajectory.hover,
        scored_s: args.sim.duration,
        sim,
        vehicle: match &args.sim.vehicle {
            Some(path) => format!("the vehicle file {}", path.display()),
            None => "the built-in vehicle (data/vehicles/bebop2.toml)".into(),
        },
        control_rate_given: args.sim.control_rate.is_some(),
        pid,
        route,
        learner: args.learner.settings()?,
        learner_options: args.learner.options_in_use()?,
        mcap: args.mcap,
        save_online: args.save_online.clone(),
        scenario: args
            .scenario
            .as_deref()
            .map(dnnctl_lab::Scenario::from_name)
            .transpose()?,
        tune_cache: args.tune_cache.cache()?,
    })
}

/// Flies everything and writes the report; returns it.
pub fn evaluate(args: &Args, global: &Global) -> Result<Report> {
    let bars = Bars::new(global);
    let evaluation = Evaluation::prepare(config(args)?)?;
    match &evaluation.rate().note {
        Some(note) if note.starts_with("warning") => crate::messages::say!("{note}"),
        Some(note) if !global.quiet => crate::messages::say!("{note}"),
        _ => {}
    }
    let tuned = evaluation.tune(bars.runner())?;
    match &tuned {
        Some(t) if !global.quiet => {
            let g = t.pid.axes[0];
            let ff = t.feedforward;
            crate::messages::say!(
                "PID tuned to the limit on the training flights: xy kp {} ki {} kd {}; PID \
                 tuned+FF: acceleration gain {}, velocity gain {} rad s/m, preview {} s, \
                 acceleration {}",
                g.kp,
                g.ki,
                g.kd,
                ff.acceleration_gain,
                ff.velocity_gain,
                ff.preview_s,
                match ff.acceleration_window_s {
                    Some(w) => format!("the mean over {w} s"),
                    None => "sampled".to_string(),
                }
            );
        }
        Some(_) => {}
        None => crate::messages::say!("warning: {}", dnnctl_lab::evaluate::NOT_TUNED),
    }
    let flights = evaluation.fly(tuned, bars.runner())?;
    for s in flights.unfinished() {
        crate::messages::say!(
            "warning: {} on {} (seed {}): {}",
            s.controller,
            s.trajectory,
            s.seed,
            s.stop
        );
    }
    let written = evaluation.write(flights)?;
    if !global.quiet {
        crate::messages::say!("report written to {}", written.dir.display());
        eprint!("{}", written.table);
    }
    Ok(written.report)
}

/// Shadow mode: the log's recorded errors through DNN0 and the online learner.
fn open_loop(args: &Args, global: &Global) -> Result<()> {
    let nets = args.learner.load(&args.model)?;
    let log = args.log.clone().context("--open-loop needs --log")?;
    let config = ShadowConfig {
        log,
        mapping: args.source.mapping()?,
        model: args.model.clone(),
        reports: args.reports.clone(),
        name: args.name.clone(),
        save_online: args.save_online.clone(),
    };
    let replay = dnnctl_lab::shadow::replay(&config, &nets)?;
    for a in replay.over_limit() {
        crate::messages::say!(
            "warning: {}: axis {}: {} recorded commands exceed the model's command limit {:.4} (up to {:.4}); \
             the nets are clamped to it (pretrain --vehicle FILE stores your vehicle's limits)",
            config.log.display(),
            a.axis,
            a.recorded_steps_over_limit,
            a.command_limit,
            a.recorded_max_abs
        );
    }
    let dir = replay.write(&config)?;
    if !global.quiet {
        eprint!("{}", replay.markdown());
        crate::messages::say!("written to {}", dir.display());
    }
    Ok(())
}
