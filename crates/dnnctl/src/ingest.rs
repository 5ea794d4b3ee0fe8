//! `dnnctl ingest`: flight logs (MCAP files, rosbag2 folders, CSV) into the per-axis training
//! dataset. Glue only: flags into a [`dnnctl_logs::Mapping`], the library's
//! [`dnnctl_logs::ingest`], a progress bar, the summary, and the atomic write.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::ValueEnum;
use dnnctl_logs::dataset::{manifest_path, AXES};
use dnnctl_logs::mapping::{TimeSource, VecPath};
use dnnctl_logs::{IngestOptions, Mapping};
use indicatif::{ProgressBar, ProgressStyle};

use crate::Global;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TimeArg {
    /// Header stamps when every selected topic has them, else log times.
    Auto,
    Header,
    LogTime,
}

#[derive(clap::Args)]
pub struct Args {
    /// MCAP files, rosbag2 folders, CSV files, or directories of them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The dataset to write (the manifest goes beside it, as .json).
    #[arg(short, long, default_value = "data/dataset.parquet")]
    pub output: PathBuf,
    /// Samples per axis, chosen evenly over all segments of all logs (1 to 100,000,000; at
    /// most the control steps the logs hold).
    #[arg(long, default_value_t = 100_000, value_parser = crate::ranges::count::<usize, 1, 100_000_000>)]
    pub samples_per_axis: usize,
    /// A TOML file mapping the log format onto pose, reference and command (see the README).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Topic of the measured pose (default /odom, else /pose).
    #[arg(long)]
    pub pose_topic: Option<String>,
    /// Topic of the reference (default /reference).
    #[arg(long)]
    pub reference_topic: Option<String>,
    /// Topic of the command (default /cmd_vel).
    #[arg(long)]
    pub command_topic: Option<String>,
    /// Field path of the measured position in its message (e.g. pose.position).
    #[arg(long)]
    pub pose_field: Option<String>,
    /// Field path of the reference position in its message.
    #[arg(long)]
    pub reference_field: Option<String>,
    /// Field paths of the x, y and z axis commands, comma-separated (e.g. linear.x,linear.y,linear.z).
    #[arg(long, value_delimiter = ',')]
    pub command_fields: Option<Vec<String>>,
    /// Which message times to use.
    #[arg(long, value_enum)]
    pub time: Option<TimeArg>,
    /// Fail on any damage (a truncated or corrupted MCAP, a cut CSV) instead of using what can
    /// be read and warning of what was lost.
    #[arg(long)]
    pub strict: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

fn mapping(args: &Args) -> Result<Mapping> {
    let mut m = match &args.mapping {
        Some(p) => Mapping::from_file(p)?,
        None => Mapping::default(),
    };
    if let Some(t) = &args.pose_topic {
        m.pose.topic = Some(t.clone());
    }
    if let Some(t) = &args.reference_topic {
        m.reference.topic = Some(t.clone());
    }
    if let Some(t) = &args.command_topic {
        m.command.topic = Some(t.clone());
    }
    if let Some(f) = &args.pose_field {
        m.pose.position = Some(VecPath::Base(f.clone()));
    }
    if let Some(f) = &args.reference_field {
        m.reference.position = Some(VecPath::Base(f.clone()));
    }
    if let Some(f) = &args.command_fields {
        m.command.fields = Some(f.clone());
    }
    if let Some(t) = args.time {
        m.options.time = match t {
            TimeArg::Auto => TimeSource::Auto,
            TimeArg::Header => TimeSource::Header,
            TimeArg::LogTime => TimeSource::LogTime,
        };
    }
    m.validate(args.mapping.as_deref().unwrap_or("(command line)".as_ref()))?;
    Ok(m)
}

/// Checks, before reading anything, that the dataset and its manifest can be written
/// without destroying an input (a log, a file in a folder of logs, the mapping).
pub fn check_outputs(args: &Args) -> Result<()> {
    let inputs: Vec<&Path> = args
        .inputs
        .iter()
        .map(PathBuf::as_path)
        .chain(args.mapping.as_deref())
        .collect();
    Ok(dnnctl_logs::dataset::check_output(&args.output, &inputs)?)
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    check_outputs(&args)?;
    let opts = IngestOptions {
        inputs: args.inputs.clone(),
        mapping: mapping(&args)?,
        samples_per_axis: args.samples_per_axis,
        strict: args.strict,
        command_line: std::env::args().collect(),
        dnnctl_version: env!("CARGO_PKG_VERSION").to_string(),
    };
    let bar = if global.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(0);
        b.set_style(
            ProgressStyle::with_template("{msg:12} [{bar:30}] {bytes}/{total_bytes} ({eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_message("ingesting");
        b
    };
    let result = dnnctl_logs::ingest(&opts, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    });
    bar.finish_and_clear();
    let mut ingested = result?;
    dnnctl_logs::write_dataset(
        &args.output,
        &ingested.axes,
        &ingested.log_names,
        &mut ingested.manifest,
    )
    .with_context(|| format!("writing the dataset {}", args.output.display()))?;
    let m = &ingested.manifest;
    if args.json {
        let summary = serde_json::json!({
            "dataset": args.output.display().to_string(),
            "manifest": manifest_path(&args.output).display().to_string(),
            "dataset_sha256": m.dataset_sha256,
            "samples_per_axis": m.samples_per_axis,
            "segments": m.segments,
            "axes": m.axes,
            "logs": m.logs.iter().map(|l| serde_json::json!({
                "name": l.name,
                "pose": l.pose.source,
                "reference": l.reference.source,
                "command": l.command.source,
                "time_source": l.time_source,
                "control_steps": l.control_steps,
                "segments": l.segments,
                "samples_available": l.samples_available,
                "dropped": l.dropped,
                "lost_messages": l.lost_messages,
                "warnings": l.warnings,
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    if !global.quiet {
        for l in &m.logs {
            eprintln!(
                "{}: {} control steps, {} segments, {} samples available; pose {} ({}), reference {} ({}), command {} ({}); times: {}",
                l.name,
                l.control_steps,
                l.segments,
                l.samples_available,
                l.pose.source,
                l.pose.chosen_by,
                l.reference.source,
                l.reference.chosen_by,
                l.command.source,
                l.command.chosen_by,
                l.time_source
            );
            for (why, n) in &l.dropped {
                eprintln!("  dropped {n} steps: {why}");
            }
        }
    }
    // Damage and loss are printed even with --quiet: nothing lost goes unsaid.
    for l in &m.logs {
        for (why, n) in &l.lost_messages {
            eprintln!("{}: warning: lost {n} messages: {why}", l.name);
        }
        for w in &l.warnings {
            eprintln!("{}: warning: {w}", l.name);
        }
    }
    if !global.quiet {
        eprintln!(
            "{} samples per axis from {} segments -> {} (manifest {})",
            m.samples_per_axis,
            m.segments,
            args.output.display(),
            manifest_path(&args.output).display()
        );
        eprintln!("  axis  sign  |e| p95 / max (m)     |edot| p95 / max (m/s)  |u| p95 / max");
        for a in AXES {
            if let Some(r) = m.axes.get(a) {
                eprintln!(
                    "  {a}     {:+}    {:.4} / {:.4}       {:.4} / {:.4}         {:.4} / {:.4}",
                    r.control_sign,
                    r.e.p95_abs,
                    r.e.max_abs,
                    r.edot.p95_abs,
                    r.edot.max_abs,
                    r.u.p95_abs,
                    r.u.max_abs
                );
            }
        }
    }
    Ok(())
}
