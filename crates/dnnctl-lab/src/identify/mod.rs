//! Identify: flight logs read through the same source API as `ingest`
//! (`dnnctl_ingest::ingest::find_sources` and `read_source`, so every container ingest reads
//! works here), the vehicle fitted by `dnnctl-ident`, and the vehicle file written with
//! `<stem>.identify.md`, `.json` and `.svg` beside it, all or none. Validation, when asked,
//! has two parts per log: the open-loop prediction (`open_loop`: the recorded commands through
//! the identified vehicle and the base, from the log's state at many start times) and the
//! closed loop (the log's own reference flown with the identified vehicle and PID, the
//! simulated tracking error beside the recorded one, `<stem>.validate.svg`).

mod markdown;
pub mod open_loop;

use std::path::{Path, PathBuf};

use dnnctl_frames::rotation::euler_of;
use dnnctl_ident::{FlightLog, Report};
use dnnctl_ingest::mapping::Mapping;
use dnnctl_ingest::series::LogSeries;
use dnnctl_report::Series;
use dnnctl_sim::params::ZCommand;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{simulate, SimConfig, StopReason};
use dnnctl_sim::vehicle::Vehicle;
use serde::Serialize;

use crate::error::{LabError, Result};
use crate::progress::{Progress, Stage};
use open_loop::OpenLoop;

/// What to identify from, and where the vehicle file goes.
pub struct IdentifyConfig {
    /// Flight logs, or directories of them.
    pub logs: Vec<PathBuf>,
    /// The vehicle file to write (TOML); the report is written beside it.
    pub vehicle_file: PathBuf,
    /// Which topic or column is what.
    pub mapping: Mapping,
    /// The vehicle whose values stand where the logs say nothing, and its file (none: the
    /// built-in bebop2).
    pub base: Vehicle,
    pub base_file: Option<PathBuf>,
    /// Also fly each log's reference with the identified vehicle and PID.
    pub validate: bool,
}

/// The files identify writes: the vehicle file and, beside it, `<stem>.identify.md`,
/// `.identify.json`, `.identify.svg` and `.validate.svg`.
pub struct IdentifyFiles {
    pub vehicle: PathBuf,
    pub markdown: PathBuf,
    pub json: PathBuf,
    pub fit_svg: PathBuf,
    pub validate_svg: PathBuf,
}

impl IdentifyFiles {
    pub fn beside(vehicle: &Path) -> IdentifyFiles {
        let stem = vehicle
            .file_stem()
            .map_or("vehicle".into(), |s| s.to_string_lossy().into_owned());
        let with = |ext: &str| vehicle.with_file_name(format!("{stem}.{ext}"));
        IdentifyFiles {
            vehicle: vehicle.to_path_buf(),
            markdown: with("identify.md"),
            json: with("identify.json"),
            fit_svg: with("identify.svg"),
            validate_svg: with("validate.svg"),
        }
    }

    /// The report files beside the vehicle file, each with what dnnctl writes in it (its
    /// heading, format or figure title), by which an existing one is known as identify's.
    pub fn marks(&self) -> [(&Path, Vec<&'static [u8]>); 4] {
        [
            (
                self.markdown.as_path(),
                vec![&b"# Vehicle identification: "[..]],
            ),
            (self.json.as_path(), vec![&b"\"dnnctl-identify/"[..]]),
            (self.fit_svg.as_path(), vec![&b"the identified model"[..]]),
            (
                self.validate_svg.as_path(),
                vec![&b"the identified vehicle and PID"[..]],
            ),
        ]
    }

    /// Every file, the vehicle file first.
    pub fn all(&self) -> [&Path; 5] {
        [
            &self.vehicle,
            &self.markdown,
            &self.json,
            &self.fit_svg,
            &self.validate_svg,
        ]
    }
}

/// The simulated and recorded tracking error of one log.
#[derive(Serialize)]
pub struct Validation {
    pub log: String,
    /// Mean |error| per axis x, y, z (heading frame), m.
    pub recorded_mae_m: [f64; 3],
    /// The simulated flight's; `None` when it did not finish (crashed, diverged, left the
    /// flight box): the gap is then not validated.
    pub simulated_mae_m: Option<[f64; 3]>,
    /// How the simulated flight ended (`finished`, or crashed / left the box and when).
    pub stop: String,
    /// Whether the simulated flight finished, so that the gap is measured.
    pub validated: bool,
    /// The open-loop prediction with the identified vehicle, then with the base.
    pub open_loop: Vec<OpenLoop>,
}

impl Validation {
    /// The summary's lines: the open-loop prediction per vehicle, then the closed loop.
    pub fn lines(&self) -> Vec<String> {
        let mut lines: Vec<String> = self
            .open_loop
            .iter()
            .map(|o| format!("open loop {}, {}", self.log, o.line()))
            .collect();
        lines.push(self.line());
        lines
    }

    /// The closed loop's line: both errors, or that the gap is not validated and why.
    pub fn line(&self) -> String {
        let [a, b, c] = self.recorded_mae_m;
        match self.simulated_mae_m {
            Some([d, e, f]) => format!(
                "validate {}: MAE x/y/z recorded {a:.3}/{b:.3}/{c:.3} m, simulated {d:.3}/{e:.3}/{f:.3} m",
                self.log
            ),
            None => format!(
                "validate {}: not validated: the simulated flight with the identified vehicle and PID {} (recorded MAE x/y/z {a:.3}/{b:.3}/{c:.3} m)",
                self.log, self.stop
            ),
        }
    }
}

/// What identify found, as written.
pub struct Identified {
    pub report: Report,
    pub vehicle: Vehicle,
    pub validation: Vec<Validation>,
    /// `<stem>.identify.json`.
    pub json: String,
}

/// The main values of the summary line: key, label, unit.
const SUMMARY: [(&str, &str, &str); 6] = [
    ("latency_s", "latency", "s"),
    ("attitude_natural_frequency_rad_s", "attitude wn", "rad/s"),
    ("attitude_damping_ratio", "zeta", ""),
    ("vertical_velocity_gain_1_s", "vertical gain", "1/s"),
    ("mass_factor", "mass factor", ""),
    ("drag_n_s_per_m", "drag", "N s/m"),
];

impl Identified {
    /// The summary: the main values as written, each not identified one marked with its
    /// reason; the PID's axes left at the base's; each validation flight's line.
    pub fn summary(&self, output: &Path) -> Vec<String> {
        let mut parts = Vec::new();
        for (key, label, unit) in SUMMARY {
            let v = self.vehicle.get(key);
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            let mark = match self.report.values.iter().find(|d| d.key == key) {
                Some(d) if d.status == dnnctl_ident::Status::Identified => String::new(),
                _ => format!(" (base: {})", self.reason(key)),
            };
            parts.push(format!("{label} {v:.3}{unit}{mark}"));
        }
        if let Some([x, y, z]) = self
            .report
            .logged_tracking_mae_m
            .filter(|_| self.report.no_commands)
        {
            parts.push(format!("logged tracking MAE x/y/z {x:.3}/{y:.3}/{z:.3} m"));
        }
        let mut lines = vec![format!("{}: {}", output.display(), parts.join(", "))];
        for axis in ["x", "y", "z"] {
            let key = format!("pid.{axis}");
            let fitted = self.report.pid.iter().find(|f| f.axis == axis);
            let noted = self.report.not_identified.iter().any(|(k, _)| *k == key);
            if fitted.map_or(noted, |f| f.rejected.is_some()) {
                lines.push(format!("{key}: the base's gains ({})", self.reason(&key)));
            }
        }
        lines.extend(self.validation.iter().flat_map(Validation::lines));
        lines
    }

    fn reason(&self, key: &str) -> &str {
        self.report
            .not_identified
            .iter()
            .find(|(k, _)| k == key)
            .map_or("not identified", |(_, w)| w.as_str())
    }
}

#[derive(Serialize)]
struct Output<'a> {
    format: &'static str,
    vehicle_file: String,
    #[serde(flatten)]
    report: &'a Report,
    validation: &'a [Validation],
}

/// Reads the logs, fits the vehicle, validates it when asked, and writes every file.
pub fn identify(config: &IdentifyConfig, progress: &dyn Progress) -> Result<Identified> {
    let read = read_logs(config, progress)?;
    let logs: Vec<FlightLog> = read.iter().map(|(_, l)| l.clone()).collect();
    let report = dnnctl_ident::identify(&logs, &config.base)?;
    let vehicle = report.vehicle().clone();
    let mut validation = Vec::new();
    let mut validation_figure = Vec::new();
    if config.validate {
        let gains = vehicle
            .pid
            .as_ref()
            .map_or_else(PidGains::default, |p| p.gains);
        for (series, log) in &read {
            let (mut v, fig) = validate(series, log, &vehicle, gains)?;
            v.open_loop = vec![
                open_loop::predict_log(log, &vehicle, "identified"),
                open_loop::predict_log(log, &config.base, "base"),
            ];
            if validation_figure.is_empty() {
                validation_figure = fig;
            }
            validation.push(v);
        }
    }
    let files = IdentifyFiles::beside(&config.vehicle_file);
    let toml = vehicle_toml(config, &report, &files)?;
    let json = serde_json::to_string_pretty(&Output {
        format: "dnnctl-identify/1",
        vehicle_file: config.vehicle_file.display().to_string(),
        report: &report,
        validation: &validation,
    })?;
    let md = markdown::markdown(&report, &validation, &files);
    let mut writes: Vec<(&Path, Vec<u8>)> = vec![
        (&files.vehicle, toml.into_bytes()),
        (&files.markdown, md.into_bytes()),
        (&files.json, json.clone().into_bytes()),
    ];
    writes.extend(figures(&report, &validation_figure, &files)?);
    write_together(&writes)?;
    Ok(Identified {
        report,
        vehicle,
        validation,
        json,
    })
}

/// Every log of `config`, as read and as `dnnctl-ident` takes it.
fn read_logs(
    config: &IdentifyConfig,
    progress: &dyn Progress,
) -> Result<Vec<(LogSeries, FlightLog)>> {
    let sources = dnnctl_ingest::ingest::find_sources(&config.logs)?;
    let total = dnnctl_ingest::ingest::total_bytes(&sources);
    let bar = progress.start(Stage::ReadLogs, total);
    let mut done = 0u64;
    let mut read = Vec::new();
    let mapping = with_base_hover(config);
    for s in &sources {
        let series = dnnctl_ingest::ingest::read_source(s, &mapping, false, &mut |b| {
            bar.set_position(done + b)
        })?;
        done += dnnctl_ingest::ingest::total_bytes(std::slice::from_ref(s));
        let log = flight_log(&series, &s.files[0], &mapping)?;
        read.push((series, log));
    }
    bar.finish();
    Ok(read)
}

/// The mapping, with a thrust-commanded base's hover thrust (its mass times the mass factor
/// and gravity) as `[ulog] hover_thrust_n` when the mapping gives none, so that a ULog's
/// normalised thrust is read in N as the vehicle file takes it.
fn with_base_hover(config: &IdentifyConfig) -> Mapping {
    let mut m = config.mapping.clone();
    let b = &config.base;
    if b.z_command() == ZCommand::Thrust && m.ulog.hover_thrust_n.is_none() {
        m.ulog.hover_thrust_n =
            Some(b.get("mass_kg") * b.get("mass_factor") * b.get("gravity_m_s2"));
    }
    m
}

/// Why a log's thrust command cannot give the mass: a ULog's or CSV's normalised thrust read
/// in N is scaled by an assumed hover thrust (the reader says so,
/// `LogSeries::assumed_hover`), and the thrust balance returns that mass.
fn thrust_assumed(series: &LogSeries) -> Option<String> {
    let h = series.assumed_hover?;
    Some(format!(
        "the thrust command of {} is a normalised thrust scaled to N by an assumed hover \
         thrust ({} N at the normalised thrust {:.4}): the thrust balance can only return the \
         mass that hover thrust assumes",
        series.name, h.hover_thrust_n, h.hover_throttle
    ))
}

fn flight_log(series: &LogSeries, path: &Path, mapping: &Mapping) -> Result<FlightLog> {
    let resampled =
        dnnctl_ingest::resample::resample(series, &mapping.options).map_err(|what| {
            LabError::Resample {
                path: path.to_path_buf(),
                what,
            }
        })?;
    Ok(FlightLog {
        name: series.name.clone(),
        pose_t_s: series.pose.t_s.clone(),
        position_m: series.pose.position_m.clone(),
        attitude_rad: series
            .pose
            .orientation_xyzw
            .as_ref()
            .map(|q| q.iter().map(euler_of).collect()),
        command_t_s: series.command.t_s.clone(),
        command: series.command.u.clone(),
        pid_segments: resampled.segments,
        thrust_assumed: thrust_assumed(series),
        no_commands: !series.has_commands(),
        reference_t_s: series.reference.t_s.clone(),
        reference_position_m: series.reference.position_m.clone(),
    })
}

fn mae(errors: &[[f64; 3]]) -> [f64; 3] {
    let n = errors.len().max(1) as f64;
    let mut m = [0.0; 3];
    for e in errors {
        for i in 0..3 {
            m[i] += e[i].abs() / n;
        }
    }
    m
}

/// The log's reference flown with `vehicle` and the PID of `gains`: the tracking errors, and
/// the figure of both errors' norms.
fn validate(
    series: &LogSeries,
    log: &FlightLog,
    vehicle: &Vehicle,
    gains: PidGains,
) -> Result<(Validation, Vec<Series>)> {
    let table =
        crate::shadow::reference_table(series, format!("replay of {}", series.name), &series.name)?;
    let r = &series.reference;
    let t0 = r.t_s[0];
    let span = r.t_s[r.t_s.len() - 1] - t0;
    let mut config = SimConfig {
        duration_s: span.min(dnnctl_sim::sim::MAX_DURATION_S),
        ..SimConfig::default()
    };
    vehicle.apply(&mut config);
    let mut pid = Pid::new(gains, &config.vehicle, 1.0 / config.control_rate_hz);
    let flight = simulate(&config, &table, &mut pid, &mut |_| {})?;
    let sim_e: Vec<[f64; 3]> = flight.steps.iter().map(|s| s.error_m).collect();
    let rec_e: Vec<[f64; 3]> = log
        .pid_segments
        .iter()
        .flat_map(|s| s.e_m.iter().copied())
        .collect();
    let rec_t: Vec<f64> = log
        .pid_segments
        .iter()
        .flat_map(|s| s.t_s.iter().map(|t| t - t0))
        .collect();
    let norm = |e: &[f64; 3]| (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
    let figure = vec![
        Series {
            name: format!("recorded ({})", series.name),
            t_s: rec_t,
            values: rec_e.iter().map(norm).collect(),
        },
        Series {
            name: "simulated, identified vehicle and PID".into(),
            t_s: flight.steps.iter().map(|s| s.t_s).collect(),
            values: sim_e.iter().map(norm).collect(),
        },
    ];
    let finished = flight.stop == StopReason::Finished;
    Ok((
        Validation {
            log: series.name.clone(),
            recorded_mae_m: mae(&rec_e),
            simulated_mae_m: finished.then(|| mae(&sim_e)),
            stop: flight.stop.to_string(),
            validated: finished,
            open_loop: Vec::new(),
        },
        figure,
    ))
}

/// The vehicle file's text, checked to read back (no NaN, every key in range).
fn vehicle_toml(config: &IdentifyConfig, report: &Report, files: &IdentifyFiles) -> Result<String> {
    let header = vec![
        format!(
            "dnnctl vehicle file, identified by `dnnctl identify` {}",
            env!("CARGO_PKG_VERSION")
        ),
        format!(
            "from {} log(s): {}",
            report.logs.len(),
            report.logs.join(", ")
        ),
        format!(
            "base: {}",
            config
                .base_file
                .as_ref()
                .map_or("the built-in bebop2".into(), |p| p.display().to_string())
        ),
        format!(
            "fits and figures: {}",
            files
                .markdown
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
        ),
    ];
    let toml = report.vehicle().to_toml(&header);
    Vehicle::parse(&toml, &config.vehicle_file)?;
    Ok(toml)
}

/// The figures: the attitude fit (when identified) and the validation flights (when flown).
fn figures<'f>(
    report: &Report,
    validation_figure: &[Series],
    files: &'f IdentifyFiles,
) -> Result<Vec<(&'f Path, Vec<u8>)>> {
    let mut writes = Vec::new();
    if let Some(a) = &report.attitude {
        let trace = &a.trace;
        let t = |i: usize| trace.iter().map(move |r| r[i]);
        let svg = dnnctl_report::time_series_svg(
            "identify.svg",
            &format!(
                "Pitch: measured and the identified model's response to the delayed command (latency {:.3} s)",
                a.latency_s
            ),
            "pitch (rad)",
            &[
                Series { name: "measured".into(), t_s: t(0).collect(), values: t(1).collect() },
                Series { name: "identified model".into(), t_s: t(0).collect(), values: t(2).collect() },
            ],
        )?;
        writes.push((files.fit_svg.as_path(), svg.into_bytes()));
    }
    if !validation_figure.is_empty() {
        let svg = dnnctl_report::time_series_svg(
            "validate.svg",
            "Tracking error: the log against the simulator with the identified vehicle and PID",
            "|error| (m)",
            validation_figure,
        )?;
        writes.push((files.validate_svg.as_path(), svg.into_bytes()));
    }
    Ok(writes)
}

/// Writes every file, all or none.
fn write_together(writes: &[(&Path, Vec<u8>)]) -> Result<()> {
    let mut staged = Vec::new();
    for (path, bytes) in writes {
        let mut f = dnnctl_io::AtomicFile::create(path)?;
        std::io::Write::write_all(f.as_file_mut(), bytes)
            .map_err(|e| dnnctl_io::OutputError::io(path, "writing", e))?;
        staged.push(f);
    }
    dnnctl_io::commit_together(staged)?;
    Ok(())
}
