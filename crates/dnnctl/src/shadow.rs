//! Replaying real logs: the reference recorded in a log as a trajectory to fly again
//! (`evaluate --log`), and shadow mode (`evaluate --open-loop`): the recorded errors fed through
//! DNN0 and the online learner, their commands compared with the recorded PID's, as a safety
//! check before a learned controller flies. Every control step of the log is fed, through the
//! same controller as the C library and the Python module, its history restarted at each
//! dropout; `steps.csv` holds what went in and came out, so they can be checked against it.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context, Result};
use dnnctl_ingest::mapping::Mapping;
use dnnctl_ingest::series::LogSeries;
use dnnctl_sim::trajectory::Table;
use serde::Serialize;

use crate::nets::NetControllers;

/// Reads one flight log (MCAP, rosbag2 folder, ULog, CSV or a folder of one flight's CSVs)
/// through `mapping` (`evaluate`'s source options, the same as `ingest`'s).
pub fn read_log(path: &Path, mapping: &Mapping) -> Result<LogSeries> {
    let sources = dnnctl_ingest::ingest::csv_sets(
        dnnctl_ingest::ingest::find_sources(&[path.to_path_buf()])?,
        mapping,
    );
    let source = match sources.as_slice() {
        [one] => one,
        [] => bail!("{}: no flight log found there", path.display()),
        many => bail!("{}: holds {} logs; give one", path.display(), many.len()),
    };
    Ok(dnnctl_ingest::ingest::read_source(
        source,
        mapping,
        false,
        &mut |_| {},
    )?)
}

/// The reference recorded in a log, as a trajectory (times from the log's first reference).
pub fn recorded_reference(path: &Path, mapping: &Mapping) -> Result<Table> {
    let log = read_log(path, mapping)?;
    let r = &log.reference;
    if r.t_s.len() < 2 {
        bail!(
            "{}: the log's reference has {} messages; at least 2 are needed to fly it",
            path.display(),
            r.t_s.len()
        );
    }
    let name = path
        .file_stem()
        .map_or("log".into(), |s| s.to_string_lossy().into_owned());
    Table::new(
        format!("replay of {name}"),
        r.t_s.clone(),
        r.position_m.clone(),
        r.velocity_world_m_s.clone(),
    )
    .with_context(|| format!("{}: the recorded reference cannot be flown", path.display()))
}

/// A log's file stem, the name of its saved online weights.
fn slug_of(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map_or("log".into(), |s| s.to_string_lossy().into_owned());
    dnnctl_report::slug(&stem)
}

#[derive(Serialize)]
struct AxisShadow {
    axis: &'static str,
    steps: usize,
    /// Mean |u_net - u_recorded| (the command's unit: rad for x and y, m/s for z).
    dnn0_mean_abs_diff: f64,
    dnn0_max_abs_diff: f64,
    online_mean_abs_diff: f64,
    online_max_abs_diff: f64,
    /// Steps where the online command differs from the recorded one by more than 10 % of the
    /// axis's command limit.
    online_steps_over_10pct_of_limit: usize,
    command_limit: f64,
    /// Largest |recorded command| and the steps where it exceeds the model's limit (the nets
    /// are clamped to the limit: a vehicle flown beyond it is not one the model knows).
    recorded_max_abs: f64,
    recorded_steps_over_limit: usize,
}

/// What a shadow-mode report directory is: a `shadow.json` of this format. It never
/// replaces a closed-loop report, nor one a closed-loop report.
pub const SHADOW_DIR: dnnctl_io::DirKind = dnnctl_io::DirKind {
    description: "a dnnctl shadow-mode report (a shadow.json of format dnnctl-shadow/N)",
    marker: "shadow.json",
    format_prefix: "dnnctl-shadow/",
};

const SHADOW_FORMAT: &str = "dnnctl-shadow/1";

#[derive(Serialize)]
struct ShadowReport {
    format: &'static str,
    log: String,
    model: String,
    segments: usize,
    axes: Vec<AxisShadow>,
    events: dnnctl_online::learner::Events,
}

/// The columns of `steps.csv`: per control step the segment, the time, the errors and rates
/// fed (heading frame), the recorded commands and DNN0's and the online DNN's, each number
/// printed shortest-round-trip (read back, the same bits).
const STEPS_HEADER: &str = "segment,t_s,e_x_m,e_y_m,e_z_m,edot_x_m_s,edot_y_m_s,edot_z_m_s,\
     u_log_x,u_log_y,u_log_z,u_dnn0_x,u_dnn0_y,u_dnn0_z,u_online_x,u_online_y,u_online_z\n";

/// Shadow mode: writes `<reports>/<name>/shadow.json`, `shadow.md` and `steps.csv`; with
/// `save_online`, the online DNN's weights at the end of the log there.
#[allow(clippy::too_many_arguments)]
pub fn open_loop(
    log_path: &Path,
    mapping: &Mapping,
    model_path: &Path,
    nets: &NetControllers,
    reports: &Path,
    name: &str,
    save_online: Option<&Path>,
    quiet: bool,
) -> Result<()> {
    let log = read_log(log_path, mapping)?;
    let resampled = dnnctl_ingest::resample::resample(&log, &mapping.options)
        .map_err(|e| anyhow::anyhow!("{}: {e}", log_path.display()))?;
    if resampled.segments.iter().all(|s| s.t_s.len() < 3) {
        bail!(
            "{}: no run of at least 3 control steps to replay",
            log_path.display()
        );
    }
    let limits = nets.command_limits();
    let mut frozen = nets.controller(false);
    let mut online = nets.controller(true);
    let mut diffs: [Vec<(f64, f64)>; 3] = Default::default();
    let mut recorded: [Vec<f64>; 3] = Default::default();
    let mut steps_csv = String::from(STEPS_HEADER);
    for (index, seg) in resampled.segments.iter().enumerate() {
        // A dropout: the history starts again, the learning goes on.
        frozen.restart();
        online.restart();
        for k in 0..seg.t_s.len() {
            let (e, edot) = (&seg.e_m[k], &seg.edot_m_s[k]);
            let u0 = frozen.step_errors(e, edot).commands;
            let u1 = online.step_errors(e, edot).commands;
            for a in 0..3 {
                diffs[a].push(((u0[a] - seg.u[k][a]).abs(), (u1[a] - seg.u[k][a]).abs()));
                recorded[a].push(seg.u[k][a].abs());
            }
            let row: Vec<String> = [seg.t_s[k]]
                .iter()
                .chain(e)
                .chain(edot)
                .chain(&seg.u[k])
                .chain(&u0)
                .chain(&u1)
                .map(|v| v.to_string())
                .collect();
            let _ = writeln!(steps_csv, "{index},{}", row.join(","));
        }
    }
    let axes: Vec<AxisShadow> = (0..3)
        .map(|a| {
            let d = &diffs[a];
            let n = d.len().max(1) as f64;
            AxisShadow {
                axis: ["x", "y", "z"][a],
                steps: d.len(),
                dnn0_mean_abs_diff: d.iter().map(|x| x.0).sum::<f64>() / n,
                dnn0_max_abs_diff: d.iter().map(|x| x.0).fold(0.0, f64::max),
                online_mean_abs_diff: d.iter().map(|x| x.1).sum::<f64>() / n,
                online_max_abs_diff: d.iter().map(|x| x.1).fold(0.0, f64::max),
                online_steps_over_10pct_of_limit: d
                    .iter()
                    .filter(|x| x.1 > 0.1 * limits[a])
                    .count(),
                command_limit: limits[a],
                recorded_max_abs: recorded[a].iter().copied().fold(0.0, f64::max),
                recorded_steps_over_limit: recorded[a].iter().filter(|u| **u > limits[a]).count(),
            }
        })
        .collect();
    for a in axes.iter().filter(|a| a.recorded_steps_over_limit > 0) {
        eprintln!(
            "warning: {}: axis {}: {} recorded commands exceed the model's command limit {:.4} (up to {:.4});              the nets are clamped to it (pretrain --vehicle FILE stores your vehicle's limits)",
            log_path.display(),
            a.axis,
            a.recorded_steps_over_limit,
            a.command_limit,
            a.recorded_max_abs
        );
    }
    let report = ShadowReport {
        format: SHADOW_FORMAT,
        log: log_path.display().to_string(),
        model: model_path.display().to_string(),
        segments: resampled.segments.len(),
        axes,
        events: online.events(),
    };
    if let Some(dir) = save_online {
        crate::save_online::write(dir, &[(slug_of(log_path), online.learned_model())])?;
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Shadow mode: {}\n", report.log);
    let _ = writeln!(md, "The recorded errors of the log fed through DNN0 (`{}`) and the online learner, open loop; their commands compared with the recorded ones. {} segments.\n", report.model, report.segments);
    let _ = writeln!(md, "| axis | steps | DNN0 mean abs diff | DNN0 max | online mean abs diff | online max | online steps > 10 % of limit | limit |");
    let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for a in &report.axes {
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} | {:.3} |",
            a.axis,
            a.steps,
            a.dnn0_mean_abs_diff,
            a.dnn0_max_abs_diff,
            a.online_mean_abs_diff,
            a.online_max_abs_diff,
            a.online_steps_over_10pct_of_limit,
            a.command_limit
        );
    }
    let _ = writeln!(
        md,
        "\nCommands in rad (x: pitch, y: roll) and m/s (z: vertical velocity). Learner events: {}.",
        report.events
    );
    let json = serde_json::to_string_pretty(&report)? + "\n";
    let dir = reports.join(name);
    let staged = dnnctl_io::StagedDir::create(&dir, SHADOW_DIR)?;
    staged.write("shadow.json", json.as_bytes())?;
    staged.write("shadow.md", md.as_bytes())?;
    staged.write("steps.csv", steps_csv.as_bytes())?;
    staged.commit()?;
    if !quiet {
        eprint!("{md}");
        eprintln!("written to {}", reports.join(name).display());
    }
    Ok(())
}
