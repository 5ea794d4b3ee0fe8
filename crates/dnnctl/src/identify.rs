//! `dnnctl identify`: reads flight logs through the same source API as `ingest`
//! (`dnnctl_ingest::ingest::find_sources` and `read_source`, so every container ingest reads
//! works here), fits the vehicle with `dnnctl-ident`, and writes the vehicle file with
//! `<stem>.identify.md`, `.json` and `.svg` beside it; `--validate` also flies each log's own
//! reference with the identified vehicle and PID and reports the simulated tracking error
//! beside the recorded one.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dnnctl_ident::{FlightLog, PidSegment, Report};
use dnnctl_ingest::mapping::Mapping;
use dnnctl_ingest::series::LogSeries;
use dnnctl_report::Series;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{simulate, SimConfig};
use dnnctl_sim::trajectory::Table;
use dnnctl_sim::vehicle::Vehicle;
use serde::Serialize;

use crate::Global;

#[derive(clap::Args)]
pub struct Args {
    /// Flight logs: MCAP files, rosbag2 folders, CSV files (the `fly` columns), or
    /// directories of them, as for `ingest`.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// The identified vehicle file (TOML); the report is written beside it.
    #[arg(short, long)]
    pub output: PathBuf,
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

/// The files written beside the vehicle file.
fn outputs(args: &Args) -> Vec<PathBuf> {
    let stem = args
        .output
        .file_stem()
        .map_or("vehicle".into(), |s| s.to_string_lossy().into_owned());
    let mut v = vec![args.output.clone()];
    for ext in [
        "identify.md",
        "identify.json",
        "identify.svg",
        "validate.svg",
    ] {
        v.push(args.output.with_file_name(format!("{stem}.{ext}")));
    }
    v
}

pub fn check_outputs(args: &Args) -> Result<()> {
    let mut inputs: Vec<&Path> = args.logs.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.mapping.as_deref());
    inputs.extend(args.base.as_deref());
    for o in outputs(args) {
        dnnctl_io::check_output_file(&o, &inputs)?;
    }
    Ok(())
}

/// `[roll, pitch, yaw]` of a unit quaternion `[x, y, z, w]` (ZYX).
fn euler(q: &[f64; 4]) -> [f64; 3] {
    let [x, y, z, w] = *q;
    [
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)),
    ]
}

fn flight_log(series: &LogSeries, path: &Path, mapping: &Mapping) -> Result<FlightLog> {
    let resampled = dnnctl_ingest::resample::resample(series, &mapping.options)
        .map_err(|what| anyhow::anyhow!("{}: {what}", path.display()))?;
    Ok(FlightLog {
        name: series.name.clone(),
        pose_t_s: series.pose.t_s.clone(),
        position_m: series.pose.position_m.clone(),
        attitude_rad: series
            .pose
            .orientation_xyzw
            .as_ref()
            .map(|q| q.iter().map(euler).collect()),
        command_t_s: series.command.t_s.clone(),
        command: series.command.u.clone(),
        pid_segments: resampled
            .segments
            .into_iter()
            .map(|s| PidSegment {
                t_s: s.t_s,
                e_m: s.e_m,
                edot_m_s: s.edot_m_s,
                u: s.u,
            })
            .collect(),
    })
}

/// The simulated and recorded tracking error of one log.
#[derive(Serialize)]
pub struct Validation {
    pub log: String,
    /// Mean |error| per axis x, y, z (heading frame), m.
    pub recorded_mae_m: [f64; 3],
    pub simulated_mae_m: [f64; 3],
    pub stop: String,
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

fn validate(
    series: &LogSeries,
    log: &FlightLog,
    vehicle: &Vehicle,
    gains: PidGains,
) -> Result<(Validation, Vec<Series>)> {
    let r = &series.reference;
    let table = Table::new(
        format!("replay of {}", series.name),
        r.t_s.clone(),
        r.position_m.clone(),
        r.velocity_world_m_s.clone(),
    )
    .with_context(|| format!("{}: the recorded reference cannot be flown", series.name))?;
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
    Ok((
        Validation {
            log: series.name.clone(),
            recorded_mae_m: mae(&rec_e),
            simulated_mae_m: mae(&sim_e),
            stop: flight.stop.to_string(),
        },
        figure,
    ))
}

#[derive(Serialize)]
struct Output<'a> {
    format: &'static str,
    vehicle_file: String,
    #[serde(flatten)]
    report: &'a Report,
    validation: Vec<Validation>,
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
    let sources = dnnctl_ingest::ingest::find_sources(&args.logs)?;
    let total = dnnctl_ingest::ingest::total_bytes(&sources);
    let bar = crate::progress::bar(global, total, "identify (reading logs)");
    let mut done = 0u64;
    let mut read = Vec::new();
    for s in &sources {
        let series = dnnctl_ingest::ingest::read_source(s, &mapping, false, &mut |b| {
            bar.set_position(done + b)
        })?;
        done += dnnctl_ingest::ingest::total_bytes(std::slice::from_ref(s));
        let log = flight_log(&series, &s.files[0], &mapping)?;
        read.push((series, log));
    }
    bar.finish_and_clear();
    let logs: Vec<FlightLog> = read.iter().map(|(_, l)| l.clone()).collect();
    let report = dnnctl_ident::identify(&logs, &base)?;
    let vehicle = report.vehicle().clone();

    let mut validation = Vec::new();
    let mut validation_figure = Vec::new();
    if args.validate {
        let gains = vehicle
            .pid
            .as_ref()
            .map_or_else(PidGains::default, |p| p.gains);
        for (series, log) in &read {
            let (v, fig) = validate(series, log, &vehicle, gains)?;
            if validation_figure.is_empty() {
                validation_figure = fig;
            }
            validation.push(v);
        }
    }

    let files = outputs(&args);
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
            args.base
                .as_ref()
                .map_or("the built-in bebop2".into(), |p| p.display().to_string())
        ),
        format!(
            "fits and figures: {}",
            files[1].file_name().unwrap_or_default().to_string_lossy()
        ),
    ];
    let toml = vehicle.to_toml(&header);
    // The file must read back (no NaN, every key in range) before it is written.
    Vehicle::parse(&toml, &args.output)?;
    let out = Output {
        format: "dnnctl-identify/1",
        vehicle_file: args.output.display().to_string(),
        report: &report,
        validation,
    };
    let json = serde_json::to_string_pretty(&out)?;
    let md = crate::identify_md::markdown(&report, &out.validation, &files);
    let mut writes: Vec<(PathBuf, Vec<u8>)> = vec![
        (files[0].clone(), toml.into_bytes()),
        (files[1].clone(), md.into_bytes()),
        (files[2].clone(), json.clone().into_bytes()),
    ];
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
        writes.push((files[3].clone(), svg.into_bytes()));
    }
    if !validation_figure.is_empty() {
        let svg = dnnctl_report::time_series_svg(
            "validate.svg",
            "Tracking error: the log against the simulator with the identified vehicle and PID",
            "|error| (m)",
            &validation_figure,
        )?;
        writes.push((files[4].clone(), svg.into_bytes()));
    }
    let mut staged = Vec::new();
    for (path, bytes) in &writes {
        let mut f = dnnctl_io::AtomicFile::create(path)?;
        std::io::Write::write_all(f.as_file_mut(), bytes)
            .map_err(|e| dnnctl_io::OutputError::io(path, "writing", e))?;
        staged.push(f);
    }
    dnnctl_io::commit_together(staged)?;
    if args.json {
        println!("{json}");
    }
    if !global.quiet {
        for (what, why) in &report.not_identified {
            eprintln!("not identified: {what}: {why}");
        }
        let g = |k: &str| vehicle.get(k);
        eprintln!(
            "{}: latency {:.3} s, attitude wn {:.2} rad/s zeta {:.2}, vertical gain {:.2} 1/s, mass factor {:.3}, drag {:.3} N s/m",
            args.output.display(),
            g("latency_s"),
            g("attitude_natural_frequency_rad_s"),
            g("attitude_damping_ratio"),
            g("vertical_velocity_gain_1_s"),
            g("mass_factor"),
            g("drag_n_s_per_m"),
        );
        for v in &out.validation {
            eprintln!(
                "validate {}: MAE x/y/z recorded {:.3}/{:.3}/{:.3} m, simulated {:.3}/{:.3}/{:.3} m",
                v.log,
                v.recorded_mae_m[0],
                v.recorded_mae_m[1],
                v.recorded_mae_m[2],
                v.simulated_mae_m[0],
                v.simulated_mae_m[1],
                v.simulated_mae_m[2]
            );
        }
    }
    Ok(())
}
