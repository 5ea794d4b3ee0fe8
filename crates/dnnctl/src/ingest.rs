//! `dnnctl ingest`: flight logs (MCAP files, rosbag2 folders, CSV) into the per-axis training
//! dataset. Glue only: flags into a [`dnnctl_ingest::Mapping`], the library's
//! [`dnnctl_ingest::ingest`], a progress bar, the summary, and the atomic write.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dnnctl_dataset::{manifest_path, Manifest, ProvenanceHash, AXES};
use dnnctl_ingest::plausible::TiltLimit;
use dnnctl_ingest::IngestOptions;
use indicatif::{ProgressBar, ProgressStyle};

use crate::source_args::SourceArgs;
use crate::Global;

#[derive(clap::Args)]
pub struct Args {
    /// MCAP files, rosbag2 folders, PX4 ULog (.ulg) files, CSV files, or directories of them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The dataset to write. Writes two files: the dataset and its manifest beside it, with
    /// the extension .json (a.parquet -> a.json); an existing manifest is replaced only when
    /// it is a dnnctl manifest, or with --force.
    #[arg(short, long, default_value = "data/dataset.parquet")]
    pub output: PathBuf,
    /// Replace the files this command writes beside its output (see above) even when they
    /// are not recognisably dnnctl's own output of that kind.
    #[arg(long)]
    pub force: bool,

    /// Samples per axis, chosen evenly over all segments of all logs (1 to 100,000,000; at
    /// most the control steps the logs hold).
    #[arg(long, default_value_t = 100_000, value_parser = crate::ranges::count::<usize, 1, 100_000_000>)]
    pub samples_per_axis: usize,
    #[command(flatten)]
    pub source: SourceArgs,
    /// Fail on any damage or dropout (a truncated or corrupted MCAP, bag or ULog; a message
    /// with a NaN or infinite field, a time that goes back or jumps; a CSV row cut, with an
    /// empty or NaN cell, or a time that repeats or goes back) instead of using what can be
    /// read and counting what was left out.
    #[arg(long)]
    pub strict: bool,
    /// The vehicle (TOML vehicle file) whose tilt limit, max_tilt_rad, the warnings hold the
    /// pitch and roll commands to [default: the built-in vehicle's 25 degrees].
    #[arg(long, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
    /// The hash the manifest records of each input file: blake3 (`b3sum FILE` checks it) or
    /// sha256 (`sha256sum FILE`). BLAKE3 costs less CPU on a big bag (12-29 % less ingest
    /// CPU on the 2 GB logs measured).
    #[arg(long, value_name = "HASH", default_value = "blake3", value_parser = provenance_hash())]
    pub provenance_hash: ProvenanceHash,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

fn provenance_hash() -> impl clap::builder::TypedValueParser<Value = ProvenanceHash> {
    use clap::builder::TypedValueParser;
    // The parser admits only the names, so `from_name` always finds one.
    clap::builder::PossibleValuesParser::new(ProvenanceHash::ALL.map(ProvenanceHash::name))
        .map(|s| ProvenanceHash::from_name(&s).unwrap_or_default())
}

/// Checks, before reading anything, that the dataset and its manifest can be written
/// without destroying an input (a log, a file in a folder of logs, the mapping).
pub fn check_outputs(args: &Args) -> Result<()> {
    let inputs: Vec<&Path> = args
        .inputs
        .iter()
        .map(PathBuf::as_path)
        .chain(args.source.mapping.as_deref())
        .chain(args.vehicle.as_deref())
        .collect();
    crate::paths::check_reads(&inputs)?;
    crate::source_args::check_flight_modes(args.source.flight_modes.as_ref(), &args.inputs)?;
    Ok(dnnctl_dataset::check_output(
        &args.output,
        &inputs,
        args.force,
    )?)
}

/// The tilt limit of `--vehicle`, read and checked, else the built-in vehicle's.
fn tilt_limit(vehicle: Option<&Path>) -> Result<TiltLimit> {
    let Some(p) = vehicle else {
        return Ok(TiltLimit::default());
    };
    let v = dnnctl_sim::vehicle::Vehicle::read(p)?;
    Ok(TiltLimit {
        rad: v.get("max_tilt_rad"),
        source: format!("the vehicle file {}'s max_tilt_rad", p.display()),
    })
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    // The paths first, then the vehicle file: both before any log is read.
    check_outputs(&args)?;
    let tilt_limit = tilt_limit(args.vehicle.as_deref())?;
    let opts = IngestOptions {
        inputs: args.inputs.clone(),
        mapping: args.source.mapping()?,
        samples_per_axis: args.samples_per_axis,
        strict: args.strict,
        command_line: std::env::args().collect(),
        dnnctl_version: env!("CARGO_PKG_VERSION").to_string(),
        tilt_limit,
        provenance_hash: args.provenance_hash,
    };
    // Printed even with --quiet: nothing in the inputs goes unread without a word.
    for d in dnnctl_ingest::ingest::skipped_folders(&args.inputs) {
        crate::messages::say!(
            "warning: {}: a folder that is not a log (no metadata.yaml) is not read: ingest \
             reads the logs in each input folder and its rosbag2 folders, not deeper (give it \
             as an input to read its logs)",
            d.display()
        );
    }
    let bar = bytes_bar(global);
    let result = dnnctl_ingest::ingest(&opts, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    });
    bar.finish_and_clear();
    let mut ingested = result?;
    dnnctl_dataset::write_dataset(
        &args.output,
        &ingested.axes,
        &ingested.log_names,
        &mut ingested.manifest,
    )
    .with_context(|| format!("writing the dataset {}", args.output.display()))?;
    let m = &ingested.manifest;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json_summary(&args, m))?);
    }
    if !global.quiet {
        print_logs(m);
    }
    // Damage and loss are printed even with --quiet: nothing lost goes unsaid.
    print_losses(m);
    if !global.quiet {
        print_axes(&args, m);
    }
    Ok(())
}

/// The bar of bytes read (hidden with `--quiet`).
fn bytes_bar(global: &Global) -> ProgressBar {
    if global.quiet {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(0);
    b.set_style(
        ProgressStyle::with_template("{msg:12} [{bar:30}] {bytes}/{total_bytes} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    b.set_message("ingesting");
    b
}

/// `--json`: the dataset, its manifest's summary and what each log gave.
fn json_summary(args: &Args, m: &Manifest) -> serde_json::Value {
    serde_json::json!({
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
            "gaps": l.gaps,
            "flight_modes": l.flight_modes,
            "frames": l.frames,
        })).collect::<Vec<_>>(),
    })
}

/// Per log: what was read from where, and what was left out.
fn print_logs(m: &Manifest) {
    for l in &m.logs {
        crate::messages::say!(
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
            crate::messages::say!("  dropped {n} steps: {why}");
        }
        for (why, n) in &l.gaps {
            crate::messages::say!("  gap: {n} samples left out: {why}");
        }
        for f in &l.frames {
            crate::messages::say!("  frames: {f}");
        }
        for (mode, s) in &l.flight_modes {
            crate::messages::say!(
                "  flight mode {mode}: {} of {} command steps kept",
                s.kept,
                s.steps
            );
        }
    }
}

/// Damage and loss, per log; a declared control sign the data disagrees with, per axis.
fn print_losses(m: &Manifest) {
    for a in AXES {
        if let Some(w) = m.axes.get(a).and_then(|r| r.sign_warning.as_ref()) {
            eprintln!("warning: axis {a}: {w}");
        }
    }
    for l in &m.logs {
        // Tidied like the errors (`say!`): a warning may quote the input.
        for (why, n) in &l.lost_messages {
            crate::messages::say!("{}: warning: lost {n} messages: {why}", l.name);
        }
        for w in &l.warnings {
            crate::messages::say!("{}: warning: {w}", l.name);
        }
    }
}

/// The dataset's size and each axis's sign and ranges.
fn print_axes(args: &Args, m: &Manifest) {
    crate::messages::say!(
        "{} samples per axis from {} segments -> {} (manifest {})",
        m.samples_per_axis,
        m.segments,
        args.output.display(),
        manifest_path(&args.output).display()
    );
    crate::messages::say!(
        "  axis  sign  |e| p95 / max (m)     |edot| p95 / max (m/s)  |u| p95 / max"
    );
    for a in AXES {
        if let Some(r) = m.axes.get(a) {
            crate::messages::say!(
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
