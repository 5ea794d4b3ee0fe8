//! Replaying real logs: the reference recorded in a log as a trajectory to fly again
//! (`evaluate --log`), and shadow mode (`evaluate --open-loop`): the recorded errors fed through
//! DNN0 and the online learner, their commands compared with the recorded PID's, as a safety
//! check before a learned controller flies. Every control step of the log is fed, through the
//! same controller as the C library and the Python module, its history restarted at each
//! dropout; `steps.csv` holds what went in and came out, so they can be checked against it.

mod report;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use dnnctl_ingest::mapping::Mapping;
use dnnctl_ingest::resample::Resampled;
use dnnctl_ingest::series::LogSeries;
use dnnctl_sim::trajectory::Table;

use crate::error::{LabError, Result};
use crate::nets::NetControllers;
pub use report::{AxisShadow, ShadowReport};

/// Reads one flight log (MCAP, rosbag2 folder, ULog, CSV or a folder of one flight's CSVs)
/// through `mapping` (`evaluate`'s source options, the same as `ingest`'s).
pub fn read_log(path: &Path, mapping: &Mapping) -> Result<LogSeries> {
    let sources = dnnctl_ingest::ingest::csv_sets(
        dnnctl_ingest::ingest::find_sources(&[path.to_path_buf()])?,
        mapping,
    );
    let source = match sources.as_slice() {
        [one] => one,
        [] => {
            return Err(LabError::NoLog {
                path: path.to_path_buf(),
            })
        }
        many => {
            return Err(LabError::ManyLogs {
                path: path.to_path_buf(),
                count: many.len(),
            })
        }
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
        return Err(LabError::ShortReference {
            path: path.to_path_buf(),
            messages: r.t_s.len(),
        });
    }
    let name = path
        .file_stem()
        .map_or("log".into(), |s| s.to_string_lossy().into_owned());
    reference_table(
        &log,
        format!("replay of {name}"),
        &path.display().to_string(),
    )
}

/// The reference of `series` as a trajectory named `name`; `log` names the log in an error.
pub(crate) fn reference_table(series: &LogSeries, name: String, log: &str) -> Result<Table> {
    let r = &series.reference;
    Table::new(
        name,
        r.t_s.clone(),
        r.position_m.clone(),
        r.velocity_world_m_s.clone(),
    )
    .map_err(|source| LabError::Unflyable {
        log: log.to_string(),
        source,
    })
}

/// What shadow mode reads and where it writes.
pub struct ShadowConfig {
    /// The flight log, and how to read it.
    pub log: PathBuf,
    pub mapping: Mapping,
    /// DNN0's model file (named in the report).
    pub model: PathBuf,
    /// The report is written to `<reports>/<name>/`.
    pub reports: PathBuf,
    pub name: String,
    /// Write the online DNN's weights at the end of the log to this directory.
    pub save_online: Option<PathBuf>,
}

/// What a shadow-mode report directory is: a `shadow.json` of this format. It never
/// replaces a closed-loop report, nor one a closed-loop report.
pub const SHADOW_DIR: dnnctl_io::DirKind = dnnctl_io::DirKind {
    description: "a dnnctl shadow-mode report (a shadow.json of format dnnctl-shadow/N)",
    marker: "shadow.json",
    format_prefix: "dnnctl-shadow/",
};

/// The columns of `steps.csv`: per control step the segment, the time, the errors and rates
/// fed (heading frame), the recorded commands and DNN0's and the online DNN's, each number
/// printed shortest-round-trip (read back, the same bits).
const STEPS_HEADER: &str = "segment,t_s,e_x_m,e_y_m,e_z_m,edot_x_m_s,edot_y_m_s,edot_z_m_s,\
     u_log_x,u_log_y,u_log_z,u_dnn0_x,u_dnn0_y,u_dnn0_z,u_online_x,u_online_y,u_online_z\n";

/// A log replayed through DNN0 and the online DNN, ready to be written.
pub struct Replay {
    pub report: ShadowReport,
    /// `steps.csv`.
    steps_csv: String,
    /// The online DNN at the end of the log.
    online: dnnctl_online::NetController,
}

/// Per axis, per step: `|u_dnn0 - u_log|` and `|u_online - u_log|`; and `|u_log|`.
#[derive(Default)]
struct Differences {
    diffs: [Vec<(f64, f64)>; 3],
    recorded: [Vec<f64>; 3],
}

/// Feeds every control step of `resampled` through DNN0 and the online DNN.
fn feed(
    resampled: &Resampled,
    nets: &NetControllers,
) -> (Differences, String, dnnctl_online::NetController) {
    let mut frozen = nets.controller(false);
    let mut online = nets.controller(true);
    let mut d = Differences::default();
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
                d.diffs[a].push(((u0[a] - seg.u[k][a]).abs(), (u1[a] - seg.u[k][a]).abs()));
                d.recorded[a].push(seg.u[k][a].abs());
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
    (d, steps_csv, online)
}

/// Refuses a log whose commands run at another rate than the model was trained at
/// ([`dnnctl_nn::rate::check`]).
fn check_rate(config: &ShadowConfig, log: &LogSeries, nets: &NetControllers) -> Result<()> {
    let log_hz = log.roles[2].rate_hz;
    let what = format!("the log's commands ({})", log.roles[2].source);
    dnnctl_nn::rate::check(&config.model, nets.control_rate(), &what, log_hz).map_err(|mismatch| {
        LabError::RateMismatch {
            log: config.log.clone(),
            mismatch,
        }
    })
}

/// Shadow mode: the log of `config` fed through `nets`, open loop.
pub fn replay(config: &ShadowConfig, nets: &NetControllers) -> Result<Replay> {
    let log = read_log(&config.log, &config.mapping)?;
    if let Some(why) = &log.no_commands {
        return Err(LabError::NoCommands {
            path: config.log.clone(),
            why: why.clone(),
        });
    }
    check_rate(config, &log, nets)?;
    let what = format!("the log {}", config.log.display());
    let kind = dnnctl_ingest::plausible::z_command_of(&log);
    crate::zcommand::check(&config.model, nets, &what, kind)?;
    let resampled =
        dnnctl_ingest::resample::resample(&log, &config.mapping.options).map_err(|what| {
            LabError::Resample {
                path: config.log.clone(),
                what,
            }
        })?;
    if resampled.segments.iter().all(|s| s.t_s.len() < 3) {
        return Err(LabError::NothingToReplay {
            path: config.log.clone(),
        });
    }
    let (differences, steps_csv, online) = feed(&resampled, nets);
    let limits = nets.command_limits();
    let axes = (0..3)
        .map(|a| {
            AxisShadow::new(
                a,
                &differences.diffs[a],
                &differences.recorded[a],
                limits[a],
            )
        })
        .collect();
    let report = ShadowReport::new(config, resampled.segments.len(), axes, online.events());
    Ok(Replay {
        report,
        steps_csv,
        online,
    })
}

impl Replay {
    /// The axes whose recorded commands go beyond the model's command limit.
    pub fn over_limit(&self) -> impl Iterator<Item = &AxisShadow> {
        self.report
            .axes
            .iter()
            .filter(|a| a.recorded_steps_over_limit > 0)
    }

    /// `shadow.md`.
    pub fn markdown(&self) -> String {
        self.report.markdown()
    }

    /// Writes the online DNN's weights (when asked) and `<reports>/<name>/`: `shadow.json`,
    /// `shadow.md` and `steps.csv`; returns the report's directory.
    pub fn write(&self, config: &ShadowConfig) -> Result<PathBuf> {
        if let Some(dir) = &config.save_online {
            crate::save_online::write(dir, &[(slug_of(&config.log), self.online.learned_model())])?;
        }
        let md = self.markdown();
        let json = serde_json::to_string_pretty(&self.report)? + "\n";
        let dir = config.reports.join(&config.name);
        let staged = dnnctl_io::StagedDir::create(&dir, SHADOW_DIR)?;
        staged.write("shadow.json", json.as_bytes())?;
        staged.write("shadow.md", md.as_bytes())?;
        staged.write("steps.csv", self.steps_csv.as_bytes())?;
        staged.commit()?;
        Ok(dir)
    }
}

/// A log's file stem, the name of its saved online weights.
fn slug_of(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map_or("log".into(), |s| s.to_string_lossy().into_owned());
    dnnctl_report::slug(&stem)
}
