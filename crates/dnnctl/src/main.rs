//! The `dnnctl` command line: `main` parses and dispatches. Each subcommand lives in its own
//! module with its clap arguments, the checks of its options and output paths before any
//! work, and its `run`, which turns the options into the settings of a library crate (the
//! experiments are `dnnctl-lab`'s), draws the progress bars and prints what came back.

use std::process::ExitCode;
use std::sync::Arc;

use clap::parser::ValueSource;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use dnnctl_lab::SharedFlights;

mod evaluate;
mod flight_args;
mod fly;
mod identify;
mod ingest;
mod messages;
mod nets;
mod paths;
mod pretrain;
mod progress;
mod ranges;
mod reproduce;
mod seeds;
mod source_args;

#[derive(Parser)]
#[command(
    name = "dnnctl",
    version,
    about = "Quadrotor flight logs to learned controllers, with the evidence"
)]
pub struct Cli {
    /// No progress bars, no summary on stderr.
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly the built-in quadrotor simulator with the PID and write the flight log.
    Fly(fly::Args),
    /// Turn flight logs (MCAP, rosbag2 folders, PX4 ULog, CSV) into a per-axis training dataset.
    Ingest(ingest::Args),
    /// Pretrain DNN0 per axis on a dataset (random search, then BFGS on normalized squared error).
    Pretrain(pretrain::Args),
    /// Fly PID, DNN0, the online DNN and two reference PIDs in the simulator; write a report.
    Evaluate(evaluate::Args),
    /// Fit a vehicle file (latency, attitude and vertical loops, drag, mass factor, noise, the
    /// PID that flew) from its own flight logs.
    Identify(identify::Args),
    /// The paper end to end on the defaults: fly the training set, ingest, pretrain, evaluate.
    Reproduce(reproduce::Args),
    /// Pretrain-seed study: several DNN0s, each frozen and with both learners, on the test set.
    Seeds(seeds::Args),
}

impl Cli {
    /// Parses `argv` as [`Parser::try_parse_from`] does, noting the options whose default
    /// depends on whether they were given (`evaluate --duration`, with `--log`).
    pub fn parse_args<I, T>(argv: I) -> Result<Cli, clap::Error>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        let matches = Cli::command().try_get_matches_from(argv)?;
        let mut cli = Cli::from_arg_matches(&matches)?;
        if let Command::Evaluate(args) = &mut cli.command {
            args.duration_given = matches
                .subcommand_matches("evaluate")
                .and_then(|m| m.value_source("duration"))
                == Some(ValueSource::CommandLine);
        }
        Ok(cli)
    }
}

/// Options every subcommand sees.
pub struct Global {
    pub quiet: bool,
    /// The flights shared by the steps of one `reproduce` (none: each command flies its own).
    pub shared: Option<Arc<SharedFlights>>,
}

/// Runs one parsed command line.
pub fn dispatch(cli: Cli) -> anyhow::Result<()> {
    dispatch_sharing(cli, None)
}

/// Runs one parsed command line, its flights shared through `shared` with the other steps of
/// a run.
pub fn dispatch_sharing(cli: Cli, shared: Option<Arc<SharedFlights>>) -> anyhow::Result<()> {
    let global = Global {
        quiet: cli.quiet,
        shared,
    };
    match cli.command {
        Command::Fly(args) => fly::run(args, &global),
        Command::Ingest(args) => ingest::run(args, &global),
        Command::Pretrain(args) => pretrain::run(args, &global),
        Command::Evaluate(args) => evaluate::run(args, &global),
        Command::Identify(args) => identify::run(args, &global),
        Command::Reproduce(args) => reproduce::run(args, &global),
        Command::Seeds(args) => seeds::run(args, &global),
    }
}

/// Checks, before any work, a parsed command line's options and every output path it would
/// write (so that `reproduce` can refuse a bad one before its first step).
pub fn check_before_work(cli: &Cli) -> anyhow::Result<()> {
    match &cli.command {
        Command::Fly(args) => {
            args.trajectory.validate()?;
            fly::check_outputs(args)?;
            args.sim.pid_gains()?;
            args.sim.config().map(drop)
        }
        Command::Ingest(args) => ingest::check_outputs(args),
        Command::Pretrain(args) => {
            pretrain::check_outputs(args)?;
            pretrain::train_config(args).map(drop)
        }
        Command::Evaluate(args) => {
            evaluate::check_outputs(args)?;
            evaluate::validate(args)
        }
        Command::Identify(args) => identify::check_outputs(args),
        Command::Reproduce(_) => Ok(()),
        Command::Seeds(args) => seeds::check(args),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse_args(std::env::args_os()).unwrap_or_else(|e| e.exit());
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", messages::tidy(&err.to_string()));
            for cause in err.chain().skip(1) {
                eprintln!("  caused by: {}", messages::tidy(&cause.to_string()));
            }
            ExitCode::from(2)
        }
    }
}
