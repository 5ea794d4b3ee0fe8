//! `dnnctl fly`: flies the built-in simulator with the PID and writes the flight as a ROS 2
//! MCAP log (or CSV), or writes the paper's whole training set.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use clap::ValueEnum;
use dnnctl_lab::flight_log::{write_flight, LogFormat, McapFlightLog};
use dnnctl_sim::paper;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate_streamed, SimConfig, StopReason};
use dnnctl_sim::trajectory::Trajectory;
use serde::Serialize;

use crate::flight_args::{SimArgs, TrajectoryArgs};
use crate::Global;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Mcap,
    Csv,
}

impl From<Format> for LogFormat {
    fn from(f: Format) -> LogFormat {
        match f {
            Format::Mcap => LogFormat::Mcap,
            Format::Csv => LogFormat::Csv,
        }
    }
}

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub trajectory: TrajectoryArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    /// Output file (or, with --training-set, directory). A flight that does not finish is
    /// written beside it instead, as NAME.failed.EXT (f.mcap -> f.failed.mcap), so the output
    /// is never replaced by a failed flight; an existing NAME.failed.EXT is replaced only
    /// when it is a dnnctl flight log, or with --force.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace the files this command writes beside its output (see above) even when they
    /// are not recognisably dnnctl's own output of that kind.
    #[arg(long)]
    pub force: bool,

    /// Log format (default: csv for a .csv output, else mcap).
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Write the training flights instead: the paper's slow circle and eight on the xy, xz and
    /// yz planes at 1 m/s, then the eights of --extra-eights, 180 s each (18,000 control steps
    /// each); not with the options of one flight (--trajectory and its shape, --reference,
    /// --duration).
    #[arg(long, conflicts_with_all = [
        "trajectory", "reference", "duration", "plane", "radius", "size", "side", "speed", "centre",
    ])]
    pub training_set: bool,
    /// With --training-set: speeds of extra eights flown in each plane after the paper's six
    /// flights, m/s, comma-separated (each 0.1 to 5), e.g. 2 (the test set's fastest speed);
    /// `none` (the default): the paper's six only. Measured in docs/experiments.md.
    #[arg(long, default_value = "none", value_parser = parse_speeds, requires = "training_set")]
    pub extra_eights: ExtraEights,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// What one written flight was.
#[derive(Serialize)]
struct Summary {
    file: String,
    trajectory: String,
    seed: u64,
    stop: StopReason,
    duration_s: f64,
    control_steps: usize,
    mocap_samples: usize,
    /// Mean Euclidean error of the true position after the initial hover, m (none when the
    /// flight ended before the hover did).
    mae_m: Option<f64>,
}

/// `--extra-eights`: speeds in m/s, or none.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtraEights(pub Vec<f64>);

fn parse_speeds(s: &str) -> Result<ExtraEights, String> {
    if s == "none" {
        return Ok(ExtraEights(Vec::new()));
    }
    let speeds: Vec<f64> = s
        .split(',')
        .map(|v| match v.trim().parse::<f64>() {
            Ok(x) if (0.1..=5.0).contains(&x) => Ok(x),
            _ => Err(format!(
                "--extra-eights takes speeds in m/s, each 0.1 to 5, comma-separated, or `none`; got {v:?}"
            )),
        })
        .collect::<Result<_, _>>()?;
    // Each speed names three files (`train_eight_xy_v2...`): a speed given twice would fly
    // its flights twice into the same files.
    if let Some(twice) = speeds
        .iter()
        .enumerate()
        .find(|(i, v)| speeds[..*i].contains(v))
        .map(|(_, v)| v)
    {
        return Err(format!(
            "--extra-eights: the speed {twice} is given twice (each speed is three flights, \
             written to files named by the speed)"
        ));
    }
    Ok(ExtraEights(speeds))
}

/// The training flights `--training-set` writes.
fn training_flights(args: &Args) -> Result<Vec<paper::TrainingFlight>> {
    Ok(paper::training_set_with(
        args.trajectory.hover,
        &args.extra_eights.0,
    )?)
}

/// Seconds of each training flight.
const TRAINING_FLIGHT_S: f64 = 180.0;

/// Checks, before flying, every file the run may write: the output (or, with
/// `--training-set`, each flight in the output directory) and where the log of a flight that
/// does not finish would go.
pub fn check_outputs(args: &Args) -> Result<()> {
    let inputs: Vec<&Path> = args
        .trajectory
        .reference
        .iter()
        .map(PathBuf::as_path)
        .chain(args.sim.reads())
        .collect();
    crate::paths::check_reads(&inputs)?;
    if !args.training_set {
        return check_destinations(&args.output, &inputs, args.force);
    }
    if args.output.exists() && !args.output.is_dir() {
        bail!(
            "{}: exists and is not a directory; --training-set writes its six flights into a directory",
            args.output.display()
        );
    }
    let ext = match args.format.unwrap_or(Format::Mcap) {
        Format::Csv => "csv",
        Format::Mcap => "mcap",
    };
    for flight in training_flights(args)? {
        check_destinations(
            &args.output.join(format!("{}.{ext}", flight.stem)),
            &inputs,
            args.force,
        )?;
    }
    Ok(())
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    // The shape (no file read), then the paths: the options below read the vehicle files.
    args.trajectory.validate()?;
    check_outputs(&args)?;
    let gains = args.sim.pid_gains()?;
    let config = args.sim.config()?;
    let mut summaries = Vec::new();
    if args.training_set {
        if args.trajectory.reference.is_some() {
            bail!("--training-set flies the paper's training trajectories; it does not take --reference");
        }
        let format = args.format.unwrap_or(Format::Mcap);
        let ext = if format == Format::Csv { "csv" } else { "mcap" };
        for (i, flight) in training_flights(&args)?.into_iter().enumerate() {
            let config = SimConfig {
                duration_s: TRAINING_FLIGHT_S,
                seed: config.seed + i as u64,
                ..config
            };
            let path = args.output.join(format!("{}.{ext}", flight.stem));
            let one = OneFlight {
                config: &config,
                gains,
                trajectory: &flight.trajectory,
                path: &path,
                format,
                hover_s: args.trajectory.hover,
            };
            summaries.push(one.fly(global)?);
        }
    } else {
        let trajectory = args.trajectory.build()?;
        let format =
            args.format
                .unwrap_or(match args.output.extension().and_then(|e| e.to_str()) {
                    Some("csv") => Format::Csv,
                    _ => Format::Mcap,
                });
        let one = OneFlight {
            config: &config,
            gains,
            trajectory: trajectory.as_ref(),
            path: &args.output,
            format,
            hover_s: args.trajectory.hover,
        };
        summaries.push(one.fly(global)?);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summaries)?);
    }
    if let Some(bad) = summaries.iter().find(|s| s.stop != StopReason::Finished) {
        bail!(
            "the flight did not finish: {}; the log up to then was written to {} (an existing file at the output path is left as it was)",
            bad.stop,
            bad.file
        );
    }
    Ok(())
}

/// One flight to fly and write.
struct OneFlight<'a> {
    config: &'a SimConfig,
    gains: PidGains,
    trajectory: &'a dyn Trajectory,
    /// Where the log goes (a flight that does not finish goes to its [`failed_path`]).
    path: &'a Path,
    format: Format,
    /// The hover before the MAE is scored, s.
    hover_s: f64,
}

impl OneFlight<'_> {
    fn fly(&self, global: &Global) -> Result<Summary> {
        let OneFlight {
            config,
            gains,
            trajectory,
            path,
            format,
            hover_s,
        } = *self;
        let mut pid = Pid::new(gains, &config.vehicle, 1.0 / config.control_rate_hz);
        let bar = crate::progress::bar(
            global,
            config.duration_s as u64,
            &format!("fly {}", trajectory.name()),
        );
        let metadata = metadata(config, &gains, trajectory);
        // An MCAP is written while the flight is flown (its compression on the writer's
        // thread beside the simulation), to the output path; a flight that does not finish
        // goes to its failed path instead, written again from the start.
        let mut log = match format {
            Format::Mcap => Some(McapFlightLog::create(path, &metadata)?),
            Format::Csv => None,
        };
        let flight = simulate_streamed(
            config,
            trajectory,
            &mut pid,
            &mut |t| bar.set_position(t as u64),
            &mut |so_far| {
                if let Some(log) = &mut log {
                    log.write_new(so_far)
                }
            },
        )?;
        bar.finish_and_clear();
        let path = match (flight.stop, log) {
            (StopReason::Finished, Some(log)) => {
                log.finish(&flight)?;
                path.to_path_buf()
            }
            (StopReason::Finished, None) => {
                write_flight(&flight, path, format.into(), &metadata)?;
                path.to_path_buf()
            }
            _ => {
                let failed = failed_path(path);
                write_flight(&flight, &failed, format.into(), &metadata)?;
                failed
            }
        };
        let summary = Summary {
            file: path.display().to_string(),
            trajectory: trajectory.name(),
            seed: config.seed,
            stop: flight.stop,
            duration_s: flight.steps.last().map_or(0.0, |s| s.t_s),
            control_steps: flight.steps.len(),
            mocap_samples: flight.mocap.len(),
            mae_m: mean_position_error_m(&flight, hover_s),
        };
        if !global.quiet {
            crate::messages::say!(
                "{}: {} ({} control steps, {} motion-capture samples), MAE after the hover {}: {}",
                summary.file,
                summary.trajectory,
                summary.control_steps,
                summary.mocap_samples,
                summary.mae_m.map_or(
                    "n/a (the flight ended during the hover)".into(),
                    |m| format!("{m:.3} m")
                ),
                summary.stop
            );
        }
        Ok(summary)
    }
}

/// Where the log of a flight that did not finish goes: beside the output, `NAME.failed.EXT`,
/// so that a failed run never replaces the file at the output path.
pub fn failed_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "flight".into(), |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(ext) => format!("{stem}.failed.{}", ext.to_string_lossy()),
        None => format!("{stem}.failed"),
    };
    path.with_file_name(name)
}

/// Checks, before flying, the output and the file a failed flight would be written to (not
/// named by the user: replaced only when it is a flight log dnnctl wrote, or with `force`).
fn check_destinations(path: &Path, inputs: &[&Path], force: bool) -> Result<()> {
    dnnctl_io::check_output_file(path, inputs)?;
    dnnctl_io::check_sibling(
        &failed_path(path),
        inputs,
        &dnnctl_lab::flight_log::MARKS,
        "a flight log of dnnctl fly",
        force,
    )?;
    Ok(())
}

fn metadata(
    config: &SimConfig,
    gains: &PidGains,
    trajectory: &dyn Trajectory,
) -> BTreeMap<String, String> {
    let json = |v: &dyn erased::Json| v.json();
    let mut m = BTreeMap::new();
    m.insert("dnnctl_version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert("trajectory".into(), trajectory.name());
    m.insert("seed".into(), config.seed.to_string());
    m.insert("controller".into(), "pid".into());
    m.insert("pid_gains".into(), json(gains));
    m.insert("vehicle".into(), json(&config.vehicle));
    m.insert("inner_loop".into(), json(&config.inner));
    m.insert("sensing".into(), json(&config.sensing));
    m.insert("disturbances".into(), json(&config.disturbances));
    m.insert("latency_s".into(), config.latency_s.to_string());
    m.insert("control_rate_hz".into(), config.control_rate_hz.to_string());
    m.insert("physics_rate_hz".into(), config.physics_rate_hz.to_string());
    m
}

mod erased {
    pub trait Json {
        fn json(&self) -> String;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> String {
            serde_json::to_string(self).unwrap_or_default()
        }
    }
}
