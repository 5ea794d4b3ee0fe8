//! `dnnctl identify`: the options (logs, mapping, base vehicle), checked before any work,
//! into `dnnctl_lab::identify`, which reads the logs, fits the vehicle and writes the vehicle
//! file with its report; here the progress bar and what was found, printed.

use std::path::{Path, PathBuf};

use anyhow::Result;
use dnnctl_ingest::mapping::Mapping;
use dnnctl_lab::identify::{IdentifyConfig, IdentifyFiles};
use dnnctl_sim::vehicle::Vehicle;

use crate::progress::Bars;
use crate::Global;

#[derive(clap::Args)]
pub struct Args {
    /// Flight logs: MCAP files, rosbag2 folders, CSV files (the `fly` columns), or
    /// directories of them, as for `ingest`.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// The identified vehicle file (TOML). Its report is written beside it: for v.toml,
    /// v.identify.md, v.identify.json, v.identify.svg and (with --validate) v.validate.svg;
    /// an existing one of these is replaced only when it is dnnctl identify's, or with --force.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace the files this command writes beside its output (see above) even when they
    /// are not recognisably dnnctl's own output of that kind.
    #[arg(long)]
    pub force: bool,

    /// Which topic or column is what (the TOML mapping file of `ingest --mapping`); the
    /// pose's orientation is needed for the attitude loop, the latency and the drag.
    #[arg(long, value_name = "FILE")]
    pub mapping: Option<PathBuf>,
    /// PX4 ULog: keep only the command steps flown in these flight modes, comma-separated
    /// (as for `ingest`).
    #[arg(long, value_delimiter = ',')]
    pub flight_modes: Option<Vec<String>>,
    /// The vehicle whose values stand where the logs say nothing [default: the built-in
    /// data/vehicles/bebop2.toml].
    #[arg(long, value_name = "FILE")]
    pub base: Option<PathBuf>,
    /// Also fly each log's reference with the identified vehicle and PID in the simulator
    /// and report the simulated tracking error beside the recorded one.
    #[arg(long)]
    pub validate: bool,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn check_outputs(args: &Args) -> Result<()> {
    let mut inputs: Vec<&Path> = args.logs.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.mapping.as_deref());
    inputs.extend(args.base.as_deref());
    crate::paths::check_reads(&inputs)?;
    crate::source_args::check_flight_modes(args.flight_modes.as_ref(), &args.logs)?;
    let files = IdentifyFiles::beside(&args.output);
    dnnctl_io::check_output_file(&files.vehicle, &inputs)?;
    for (sibling, marks) in IdentifyFiles::marks(&files) {
        dnnctl_io::check_sibling(
            sibling,
            &inputs,
            &marks,
            "a report file of dnnctl identify",
            args.force,
        )?;
    }
    Ok(())
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    check_outputs(&args)?;
    let base = match &args.base {
        Some(p) => Vehicle::read(p)?,
        None => Vehicle::builtin(),
    };
    let mut mapping = match &args.mapping {
        Some(p) => Mapping::from_file(p)?,
        None => Mapping::default(),
    };
    if let Some(f) = &args.flight_modes {
        mapping.ulog.flight_modes = Some(f.clone());
        mapping.validate(args.mapping.as_deref().unwrap_or("(command line)".as_ref()))?;
    }
    let config = IdentifyConfig {
        logs: args.logs.clone(),
        vehicle_file: args.output.clone(),
        mapping,
        base,
        base_file: args.base.clone(),
        validate: args.validate,
    };
    let found = dnnctl_lab::identify::identify(&config, &Bars::new(global))?;
    if args.json {
        println!("{}", found.json);
    }
    if !global.quiet {
        print_summary(&args.output, &found);
    }
    Ok(())
}

/// What could not be identified, the main values (each not identified one marked with its
/// reason), and each validation flight's errors or that it is not validated.
fn print_summary(output: &Path, found: &dnnctl_lab::identify::Identified) {
    for (what, why) in &found.report.not_identified {
        crate::messages::say!("not identified: {what}: {why}");
    }
    for line in found.summary(output) {
        crate::messages::say!("{line}");
    }
}
