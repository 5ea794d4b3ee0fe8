//! `dnnctl ingest` as a library call: find the logs among the inputs, read each into its role
//! series, resample, and choose exactly N samples per axis, spread evenly over all segments
//! of all logs (the same steps on every axis). The CLI only adds flags, the progress bar and
//! the summary.

use std::path::PathBuf;

use crate::mapping::{Mapping, VecPath};
use crate::series::LogSeries;
pub use crate::sources::{
    csv_sets, find_sources, read_source, skipped_folders, total_bytes, Source, SourceKind,
};
use crate::{plausible, provenance, resample, rows, IngestError};
use dnnctl_dataset::{
    AxisReport, AxisSamples, LogReport, Manifest, ProvenanceHash, Range, SourceFile,
};
use dnnctl_dataset::{AXES, AXIS_COMMANDS, COLUMNS};
use dnnctl_nn::zcommand::ZCommand;

/// Per log: the samples it gave, from how many control steps and segments, and the steps it
/// dropped by reason (the first 5 logs, then how many more), for the not-enough-samples error.
fn samples_by_log(logs: &[LogReport]) -> String {
    const SHOWN: usize = 5;
    let mut parts: Vec<String> = logs
        .iter()
        .take(SHOWN)
        .map(|l| {
            let dropped: Vec<String> = l
                .dropped
                .iter()
                .map(|(why, k)| format!("{k} dropped: {why}"))
                .collect();
            let dropped = if dropped.is_empty() {
                String::new()
            } else {
                format!("; {}", dropped.join("; "))
            };
            format!(
                "{}: {} samples from {} control steps in {} segments{dropped}",
                l.name, l.samples_available, l.control_steps, l.segments
            )
        })
        .collect();
    if logs.len() > SHOWN {
        parts.push(format!("and {} more logs", logs.len() - SHOWN));
    }
    if parts.is_empty() {
        return "no log was read".into();
    }
    parts.join(", ")
}

/// What an ingest needs.
#[derive(Debug, Clone)]
pub struct IngestOptions {
    pub inputs: Vec<PathBuf>,
    pub mapping: Mapping,
    pub samples_per_axis: usize,
    /// A truncated MCAP is an error rather than read up to the cut.
    pub strict: bool,
    /// Recorded in the manifest.
    pub command_line: Vec<String>,
    /// Recorded in the manifest.
    pub dnnctl_version: String,
    /// What the plausibility warnings hold the pitch and roll commands to.
    pub tilt_limit: plausible::TiltLimit,
    /// The hash the manifest records of each input file.
    pub provenance_hash: ProvenanceHash,
}

/// The dataset in memory, ready for [`dnnctl_dataset::write_dataset`].
#[derive(Debug, Clone)]
pub struct Ingested {
    pub axes: [AxisSamples; 3],
    pub log_names: Vec<String>,
    pub manifest: Manifest,
}

/// One available sample, all three axes.
struct Row {
    log: u32,
    segment: u32,
    t_s: f64,
    /// Per axis `[e0, e1, e2, de0, de1, de2]`.
    x: [[f64; 6]; 3],
    u: [f64; 3],
}

/// One source read, resampled and checksummed.
struct Done {
    series: LogSeries,
    resampled: resample::Resampled,
    files: Vec<SourceFile>,
}

fn process(
    s: &Source,
    opts: &IngestOptions,
    progress: &mut dyn FnMut(u64),
) -> Result<Done, IngestError> {
    // Every file hashed on its own thread while the log is decoded (no log is ever held
    // whole in memory).
    let inputs: Vec<PathBuf> = s.files.iter().chain(&s.extra).cloned().collect();
    let (mut series, files) = provenance::beside(&inputs, opts.provenance_hash, || {
        read_source(s, &opts.mapping, opts.strict, progress)
    })?;
    if let Some(why) = series.no_commands.take() {
        return Err(IngestError::NoCommands {
            path: s.files[0].clone(),
            why,
        });
    }
    rows::drop_command_outliers(&mut series, &s.files[0], opts.strict)?;
    let resampled = resample::resample(&series, &opts.mapping.options)
        .map_err(|what| IngestError::invalid(s.files[0].clone(), what))?;
    Ok(Done {
        series,
        resampled,
        files,
    })
}

/// Message fields given for the pose or reference (flags or `[pose]`/`[reference]`) that no
/// log would use, since every log is a CSV (whose columns come from `[csv]`): an error naming
/// the field and the columns there are, never a silently ignored option.
fn unused_fields(sources: &[Source], mapping: &Mapping) -> Result<(), IngestError> {
    let Some(first) = sources.first() else {
        return Ok(());
    };
    if sources.iter().any(|s| s.kind != SourceKind::Csv) {
        return Ok(());
    }
    for (role, m) in [("pose", &mapping.pose), ("reference", &mapping.reference)] {
        if !m.fields_given() && m.topic.is_none() {
            continue;
        }
        let field = match (&m.topic, &m.position) {
            (_, Some(VecPath::Base(p))) => format!("field `{p}`"),
            (_, Some(VecPath::Each(p))) => format!("fields `{}`", p.join(", ")),
            (Some(t), None) => format!("topic `{t}`"),
            (None, None) => "fields".to_string(),
        };
        let f = &first.files[0];
        let bytes = std::fs::read(f).map_err(|e| IngestError::io(f, "reading", e))?;
        let delim = mapping
            .csv
            .as_ref()
            .and_then(|c| c.delimiter)
            .unwrap_or(',');
        let header = String::from_utf8_lossy(&bytes)
            .lines()
            .find(|l| !l.trim().is_empty())
            .map(|l| l.split(delim).map(str::trim).collect::<Vec<_>>().join(", "))
            .unwrap_or_default();
        return Err(IngestError::Mapping {
            path: f.clone(),
            what: format!(
                "the {role} {field} names a message field, but this log is a CSV file (expected \
                 its columns in a mapping file's [csv] table; the header has: {})",
                if header.is_empty() {
                    "nothing"
                } else {
                    &header
                }
            ),
        });
    }
    Ok(())
}

/// Runs the whole ingest in memory, the logs read in parallel (rayon, one thread per core).
/// `progress(bytes_done, total_bytes)` may be called from any of the threads.
pub fn ingest(
    opts: &IngestOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Ingested, IngestError> {
    let sources = csv_sets(find_sources(&opts.inputs)?, &opts.mapping);
    unused_fields(&sources, &opts.mapping)?;
    let read = read_all(&sources, opts, progress);
    let (mut logs, all, segments) = rows_of(&sources, read, &opts.tilt_limit)?;
    warn_same_content(&mut logs);
    let control_rate_hz = dataset_rate(&logs)?;
    let z_command = dataset_z_command(&logs)?;
    let m = all.len();
    let n = opts.samples_per_axis;
    if n == 0 || n > m {
        return Err(IngestError::NotEnoughSamples {
            axis: 'x',
            wanted: n,
            available: m,
            logs: samples_by_log(&logs),
            advice: if m == 0 {
                "a sample needs three consecutive control steps in one segment with the pose \
                 and reference around them: check the roles chosen (--pose-topic, \
                 --reference-topic, --command-topic or --mapping) and the steps dropped"
                    .into()
            } else {
                format!("fly longer, add logs, or pass --samples-per-axis {m} or fewer")
            },
        });
    }
    let axes = pick_samples(&all, n);
    let manifest = Manifest {
        dnnctl_version: opts.dnnctl_version.clone(),
        command_line: opts.command_line.clone(),
        dataset_sha256: String::new(),
        samples_per_axis: n as u64,
        columns: COLUMNS.iter().map(|c| c.to_string()).collect(),
        logs,
        axes: axis_reports(&axes, m, opts.mapping.command.control_sign),
        gap_periods: opts.mapping.options.gap_periods,
        derivative_half_window_periods: opts.mapping.options.derivative_half_window_periods,
        segments,
        control_rate_hz,
        z_command,
    };
    Ok(Ingested {
        axes,
        log_names: sources.iter().map(|s| s.name.clone()).collect(),
        manifest,
    })
}

/// The dataset's control rate: the median of its logs' command rates, each of which must
/// agree with it ([`dnnctl_nn::rate::agrees`]; else [`IngestError::MixedRates`] on the first
/// log that does not). `None` when no log was read.
fn dataset_rate(logs: &[LogReport]) -> Result<Option<f64>, IngestError> {
    let mut rates: Vec<f64> = logs.iter().map(|l| l.command.rate_hz).collect();
    rates.sort_by(f64::total_cmp);
    let Some(&median) = rates.get(rates.len() / 2) else {
        return Ok(None);
    };
    for l in logs {
        if !dnnctl_nn::rate::agrees(median, l.command.rate_hz) {
            return Err(IngestError::MixedRates {
                path: log_file(l),
                log_hz: dnnctl_io::short(l.command.rate_hz),
                dataset_hz: dnnctl_io::short(median),
            });
        }
    }
    // To the millihertz: a measured median period is not exact (100.0000000002 Hz), and
    // the rate is the model's, which `evaluate` flies.
    Ok(Some((median * 1e3).round() / 1e3))
}

/// The z command kind of the dataset's logs, which must all have the first one's (else
/// [`IngestError::MixedZCommands`] on the first that does not). `None` when no log says.
fn dataset_z_command(logs: &[LogReport]) -> Result<Option<ZCommand>, IngestError> {
    let mut known = logs.iter().filter_map(|l| l.z_command.map(|k| (l, k)));
    let Some((first, kind)) = known.next() else {
        return Ok(None);
    };
    match known.find(|(_, k)| *k != kind) {
        Some((l, k)) => Err(IngestError::MixedZCommands {
            path: log_file(l),
            log_kind: k,
            first: log_file(first),
            first_kind: kind,
        }),
        None => Ok(Some(kind)),
    }
}

/// The file a log's errors name: its first file, else its name.
fn log_file(l: &LogReport) -> PathBuf {
    PathBuf::from(l.files.first().map_or(l.name.as_str(), |f| f.path.as_str()))
}

/// A file whose bytes (its digest) are those of another input's file: one log under two
/// names, whose samples would be in the dataset twice. A warning on the later log (the same
/// file under two spellings is refused before anything is read, [`find_sources`]).
fn warn_same_content(logs: &mut [LogReport]) {
    let mut seen: std::collections::BTreeMap<String, String> = Default::default();
    for l in logs.iter_mut() {
        for f in &l.files {
            let Some((hash, digest)) = f.digest() else {
                continue;
            };
            match seen.get(digest) {
                Some(first) if *first != f.path => l.warnings.push(format!(
                    "{} has the same bytes as {first} ({} {}): one log under two names? \
                     Its samples are in the dataset twice",
                    f.path,
                    hash.name(),
                    &digest[..digest.len().min(16)]
                )),
                _ => {
                    seen.insert(digest.to_string(), f.path.clone());
                }
            }
        }
    }
}

/// Every source read and resampled, in parallel, in source order. After a source fails, the
/// sources after it are not read (`None`): the first error in source order is the one
/// reported, whatever the threads' timing.
fn read_all(
    sources: &[Source],
    opts: &IngestOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Vec<Option<Result<Done, IngestError>>> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
    let total = total_bytes(sources);
    let done_bytes = AtomicU64::new(0);
    let first_failed = AtomicUsize::new(usize::MAX);
    sources
        .par_iter()
        .enumerate()
        .map(|(i, source)| {
            if i > first_failed.load(Ordering::Relaxed) {
                return None;
            }
            let mut last = 0u64;
            let r = process(source, opts, &mut |b| {
                let d = done_bytes.fetch_add(b.saturating_sub(last), Ordering::Relaxed)
                    + b.saturating_sub(last);
                last = last.max(b);
                progress(d, total);
            });
            if r.is_err() {
                first_failed.fetch_min(i, Ordering::Relaxed);
            }
            Some(r)
        })
        .collect()
}

/// The samples every log gives (three steps of history each, within a segment), numbered by
/// log and by segment across logs, with each log's report; the number of segments.
fn rows_of(
    sources: &[Source],
    read: Vec<Option<Result<Done, IngestError>>>,
    tilt: &plausible::TiltLimit,
) -> Result<(Vec<LogReport>, Vec<Row>, u64), IngestError> {
    let mut logs = Vec::new();
    let mut all: Vec<Row> = Vec::new();
    let mut next_segment = 0u32;
    for (li, (s, r)) in sources.iter().zip(read).enumerate() {
        let Some(r) = r else { continue };
        let Done {
            series,
            resampled: r,
            files,
        } = r?;
        let mut available = 0u64;
        for seg in &r.segments {
            for k in 2..seg.t_s.len() {
                all.push(Row {
                    log: li as u32,
                    segment: next_segment,
                    t_s: seg.t_s[k],
                    x: dnnctl_nn::inputs::at_step(&seg.e_m, &seg.edot_m_s, k),
                    u: seg.u[k],
                });
                available += 1;
            }
            next_segment += 1;
        }
        logs.push(log_report(s, (&series, &r), files, available, tilt));
    }
    Ok((logs, all, next_segment as u64))
}

fn log_report(
    s: &Source,
    (series, r): (&LogSeries, &resample::Resampled),
    files: Vec<SourceFile>,
    available: u64,
    tilt: &plausible::TiltLimit,
) -> LogReport {
    let [pose, reference, command] = series.roles.clone();
    LogReport {
        name: s.name.clone(),
        kind: s.kind.name().into(),
        files,
        pose,
        reference,
        command,
        time_source: series.time_source.clone(),
        control_steps: r.steps,
        segments: r.segments.len() as u64,
        samples_available: available,
        dropped: r.dropped.clone(),
        warnings: series
            .warnings
            .iter()
            .cloned()
            .chain(plausible::warnings(series, r, tilt))
            .collect(),
        lost_messages: series.lost.clone(),
        gaps: series.gaps.clone(),
        flight_modes: flight_modes(series, r),
        frames: series.frames.clone(),
        z_command: Some(plausible::z_command_of(series)),
    }
}

/// `n` of the rows, deterministic and evenly spread: sample i is row floor((i + 1/2) M / N).
fn pick_samples(all: &[Row], n: usize) -> [AxisSamples; 3] {
    let m = all.len();
    let mut axes: [AxisSamples; 3] = Default::default();
    for i in 0..n {
        let p = ((2 * i as u128 + 1) * m as u128 / (2 * n as u128)) as usize;
        let Row {
            log,
            segment: seg,
            t_s: t,
            x,
            u,
        } = &all[p];
        for (a, ax) in axes.iter_mut().enumerate() {
            ax.log.push(*log);
            ax.segment.push(*seg);
            ax.t_s.push(*t);
            ax.inputs.push(x[a]);
            ax.targets.push(u[a]);
        }
    }
    axes
}

/// Per axis: the command, the counts, the control sign (declared, else of the regression of
/// the command on the error) and the ranges, of the `available` rows' chosen samples.
fn axis_reports(
    axes: &[AxisSamples; 3],
    available: usize,
    declared: Option<[i8; 3]>,
) -> std::collections::BTreeMap<String, AxisReport> {
    let mut reports = std::collections::BTreeMap::new();
    for (a, ax) in axes.iter().enumerate() {
        let e: Vec<f64> = ax.inputs.iter().map(|x| x[0]).collect();
        let ed: Vec<f64> = ax.inputs.iter().map(|x| x[3]).collect();
        let slope = regression_slope(&e, &ax.targets);
        let regressed = if slope < 0.0 { -1 } else { 1 };
        let declared_sign = declared.map(|d| d[a]);
        reports.insert(
            AXES[a].to_string(),
            AxisReport {
                command: AXIS_COMMANDS[a].into(),
                samples: ax.targets.len() as u64,
                available: available as u64,
                control_sign: declared_sign.unwrap_or(regressed),
                regression_slope: slope,
                declared_sign,
                sign_warning: declared_sign
                    .filter(|d| *d != regressed && slope != 0.0)
                    .map(|d| sign_disagrees(d, slope)),
                e: Range::of(&e),
                edot: Range::of(&ed),
                u: Range::of(&ax.targets),
            },
        );
    }
    reports
}

/// The warning when the declared control sign `d` is not the regression's (slope `slope`).
fn sign_disagrees(d: i8, slope: f64) -> String {
    format!(
        "the mapping declares control_sign {d:+} but the regression of the command on the error \
         gives {:+} (slope {slope:.4}): the declared sign is used. A regressed sign flips on \
         vehicles flown with feed-forward; on a PID-only vehicle, check the declaration and \
         the command's sign in the mapping",
        -d
    )
}

/// Per flight mode of the command steps (when the log records modes): the steps logged in
/// it and the steps kept in segments.
fn flight_modes(
    series: &LogSeries,
    r: &resample::Resampled,
) -> std::collections::BTreeMap<String, dnnctl_dataset::ModeSteps> {
    let mut out: std::collections::BTreeMap<String, dnnctl_dataset::ModeSteps> = Default::default();
    if series.step_modes.len() != series.command.t_s.len() {
        return out;
    }
    let mut kept = r.segments.iter().flat_map(|s| s.t_s.iter()).peekable();
    for (t, m) in series.command.t_s.iter().zip(&series.step_modes) {
        let e = out.entry(m.clone()).or_default();
        e.steps += 1;
        while kept.peek().is_some_and(|k| **k < *t) {
            kept.next();
        }
        if kept.peek() == Some(&t) {
            e.kept += 1;
            kept.next();
        }
    }
    out
}

/// Least-squares slope of `y` on `x` (0 when `x` is constant).
pub fn regression_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    if x.is_empty() {
        return 0.0;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}
