//! `dnnctl pretrain`: DNN0 per axis from the ingested dataset. Glue only: flags into a
//! [`dnnctl_nn::TrainConfig`], [`dnnctl_dataset::read_dataset`] in, [`dnnctl_nn::train_axes`]
//! (three axes in parallel), a progress bar per axis, the model file written atomically,
//! a summary on stderr and, with `--json`, on stdout.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use clap::ValueEnum;
use dnnctl_dataset::AXES;
use dnnctl_nn::model::{AxisModel, ControlMeta, ModelFile};
use dnnctl_nn::robust::{drop_outlier_rows, KeptRows};
use dnnctl_nn::train::{
    train_axes, AxisData, AxisTraining, ModelOptions, Optimizer, Progress, ProgressFn, TrainConfig,
};
use dnnctl_nn::{InputOutlierRecord, NnError, OutlierRecord, ScalingMethod, TrainingRecord};
use dnnctl_sim::params::VehicleParams;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use crate::Global;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OptimizerArg {
    /// Full-matrix BFGS (the paper's quasi-Newton method).
    Bfgs,
    /// Limited-memory BFGS (`--lbfgs-memory` pairs).
    Lbfgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScalingArg {
    /// Minimum-maximum to [-1, 1] (OpenNN's default).
    MinMax,
    /// Mean and standard deviation.
    MeanStd,
}

#[derive(clap::Args)]
pub struct Args {
    /// The dataset written by `dnnctl ingest` (its manifest beside it, as .json).
    #[arg(long, default_value = "data/dataset.parquet")]
    pub dataset: PathBuf,
    /// The model file to write.
    #[arg(short, long, default_value = "models/dnn0.json")]
    pub output: PathBuf,
    /// Hidden layer sizes, comma-separated (the paper: 6,6; the authors' code: 64,64).
    #[arg(long, value_delimiter = ',', default_value = "6,6")]
    pub hidden: Vec<usize>,
    /// Seed of every random choice (initialization, validation split).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Optimizer iterations at most, per axis (1 to 1,000,000).
    #[arg(long, default_value_t = 1000)]
    pub max_iters: u64,
    /// Stop each axis's optimizer after this many seconds (the result then depends on speed;
    /// at most a week, 604800).
    #[arg(long)]
    pub time_limit_s: Option<f64>,
    #[arg(long, value_enum, default_value = "bfgs")]
    pub optimizer: OptimizerArg,
    /// With --optimizer lbfgs: curvature pairs kept, 1 to 100 [default: 10].
    #[arg(long)]
    pub lbfgs_memory: Option<usize>,
    #[arg(long, value_enum, default_value = "min-max")]
    pub scaling: ScalingArg,
    /// Weight of the L2 penalty on the parameters, 0 to 1000 (the authors used 1e-3).
    #[arg(long, default_value_t = 0.0)]
    pub l2: f64,
    /// Fraction of the segments held out for validation, in [0, 1).
    #[arg(long, default_value_t = 0.2)]
    pub validation_fraction: f64,
    /// Random-search iterations before the optimizer, 0 to 1,000,000 (OpenNN: 100).
    #[arg(long, default_value_t = 100)]
    pub random_search_iters: usize,
    /// Gradient-norm tolerance (finite, >= 0).
    #[arg(long, default_value_t = 1e-9)]
    pub tol_grad: f64,
    /// Pitch and roll command limit stored in the model, degrees, in (0, 60] [default: the
    /// --vehicle file's, else the built-in vehicle's 25 or the data's largest command if
    /// larger (command outliers left out; beyond 60 refused)].
    #[arg(long)]
    pub tilt_limit_deg: Option<f64>,
    /// Vertical-velocity command limit stored in the model, m/s, in (0, 10] [default: as
    /// --tilt-limit-deg, 1 m/s built in].
    #[arg(long)]
    pub vz_limit: Option<f64>,
    /// The vehicle whose command limits the model stores (TOML vehicle file).
    #[arg(long, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
    /// Fuzzy-mapping error scale E (m) stored in the model, in (0, 100].
    #[arg(long, default_value_t = ControlMeta::DEFAULT_E_SCALE)]
    pub fuzzy_e_scale: f64,
    /// Fuzzy-mapping error-rate scale Ed (m/s) stored in the model, in (0, 100].
    #[arg(long, default_value_t = ControlMeta::DEFAULT_EDOT_SCALE)]
    pub fuzzy_edot_scale: f64,
    /// Axes trained at the same time, each on its own thread (1: one after another).
    /// The model does not depend on it. 0 to 3 (0: all three at once).
    #[arg(long, default_value_t = 3, value_parser = crate::ranges::count::<usize, 0, 3>)]
    pub jobs: usize,
    /// Threads per axis for the loss and gradient (0: the machine's cores shared among the
    /// axes trained at once). The model does not depend on it. 0 to 1024.
    #[arg(long, default_value_t = 0, value_parser = crate::ranges::count::<usize, 0, 1024>)]
    pub threads: usize,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct AxisSummary {
    axis: String,
    samples: usize,
    train_rows: usize,
    validation_rows: usize,
    iterations: u64,
    best_iteration: u64,
    termination: String,
    initial_nse: f64,
    train_nse: f64,
    validation_nse: Option<f64>,
    seconds: f64,
}

#[derive(Serialize)]
struct Summary {
    model: String,
    dataset: String,
    dataset_sha256: String,
    seed: u64,
    hidden: Vec<usize>,
    max_iterations: u64,
    axes: Vec<AxisSummary>,
    /// The command limits stored in the model and where they came from.
    command_limits: Vec<dnnctl_lab::limits::Limit>,
    /// The axes whose command outliers were left out of training, limits and ranges.
    outliers: Vec<OutlierSummary>,
    /// The axes whose samples with an outlier input were left out of training, the input
    /// scaling and the ranges.
    input_outliers: Vec<InputOutlierSummary>,
    seconds: f64,
}

/// One axis's outliers of one kind (`OutlierRecord`, `InputOutlierRecord`), for the summary.
#[derive(Serialize)]
struct AxisOutliers<R> {
    axis: &'static str,
    #[serde(flatten)]
    record: R,
}

type OutlierSummary = AxisOutliers<OutlierRecord>;
type InputOutlierSummary = AxisOutliers<InputOutlierRecord>;

/// The axes with a record of the kind `pick` takes from their kept rows.
fn axis_outliers<R: Clone>(
    kept: &[Option<KeptRows>],
    pick: impl Fn(&KeptRows) -> &Option<R>,
) -> Vec<AxisOutliers<R>> {
    kept.iter()
        .zip(AXES)
        .filter_map(|(k, axis)| {
            let record = pick(k.as_ref()?).clone()?;
            Some(AxisOutliers { axis, record })
        })
        .collect()
}

fn outlier_summaries(kept: &[Option<KeptRows>]) -> Vec<OutlierSummary> {
    axis_outliers(kept, |k| &k.outliers)
}

fn input_outlier_summaries(kept: &[Option<KeptRows>]) -> Vec<InputOutlierSummary> {
    axis_outliers(kept, |k| &k.input_outliers)
}

/// A warning per axis with input outliers: how many rows, the worst, its column's fences.
fn warn_input_outliers(args: &Args, kept: &[Option<KeptRows>]) {
    for s in input_outlier_summaries(kept) {
        let r = &s.record;
        crate::messages::say!(
            "warning: {}: axis {}: {} samples have an outlier input (the worst {:.3e} {} in \
             {}; outside [{:.3e}, {:.3e}], the column's 0.1-99.9 % quantile range widened by \
             its width, and beyond {} {}, the largest range a model may store): left out of \
             training, the input scaling and the ranges (recorded in the model's \
             training.input_outliers)",
            args.dataset.display(),
            s.axis,
            r.samples,
            r.worst,
            if r.column.starts_with('d') {
                "m/s"
            } else {
                "m"
            },
            r.column,
            r.fences[0],
            r.fences[1],
            dnnctl_nn::robust::PLAUSIBLE_INPUT,
            if r.column.starts_with('d') {
                "m/s"
            } else {
                "m"
            },
        );
    }
}

/// A warning per axis with command outliers: how many, the worst, the fences.
fn warn_outliers(args: &Args, kept: &[Option<KeptRows>]) {
    for s in outlier_summaries(kept) {
        let r = &s.record;
        crate::messages::say!(
            "warning: {}: axis {}: {} samples have an outlier command (the worst {:.3e}; \
             outside [{:.3e}, {:.3e}], the 0.1-99.9 % quantile range widened by its width, and \
             beyond the largest limit a model may store): left out of training, the command \
             limit and the ranges (recorded in the model's training.outliers)",
            args.dataset.display(),
            s.axis,
            r.samples,
            r.worst,
            r.fences[0],
            r.fences[1]
        );
    }
}

/// `--lbfgs-memory` when not given.
const DEFAULT_LBFGS_MEMORY: usize = 10;

/// `--threads`, or with 0 the machine's cores shared among the axes trained at once.
fn threads_per_axis(threads: usize, jobs: usize) -> usize {
    if threads > 0 {
        return threads;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let at_once = if jobs == 0 { 3 } else { jobs.min(3) };
    (cores / at_once).max(1)
}

/// Checks, before training, that the model file can be written without destroying the
/// dataset or its manifest.
pub fn check_outputs(args: &Args) -> Result<()> {
    let manifest = dnnctl_dataset::manifest_path(&args.dataset);
    let inputs: Vec<&std::path::Path> = [args.dataset.as_path(), manifest.as_path()]
        .into_iter()
        .chain(args.vehicle.as_deref())
        .collect();
    crate::paths::check_reads(&inputs)?;
    Ok(dnnctl_io::check_output_file(&args.output, &inputs)?)
}

/// A training option's error in terms of the command line.
fn option_error(e: NnError) -> anyhow::Error {
    match e {
        NnError::OutOfRange {
            setting,
            value,
            requirement,
        } => {
            let flag = match setting {
                "max_iterations" => "max-iters",
                "random_search_iterations" => "random-search-iters",
                "tolerance_grad" => "tol-grad",
                "time_limit" => "time-limit-s",
                other => other,
            };
            anyhow!("--{} {value}: must {requirement}", flag.replace('_', "-"))
        }
        NnError::InvalidConfig(why) => anyhow!("--hidden: {why}"),
        other => other.into(),
    }
}

/// Every option checked, before the dataset is read.
pub fn train_config(args: &Args) -> Result<TrainConfig> {
    let config = TrainConfig {
        hidden: args.hidden.clone(),
        scaling: match args.scaling {
            ScalingArg::MinMax => ScalingMethod::MinimumMaximum,
            ScalingArg::MeanStd => ScalingMethod::MeanStandardDeviation,
        },
        l2: args.l2,
        seed: args.seed,
        random_search_iterations: args.random_search_iters,
        optimizer: match args.optimizer {
            OptimizerArg::Bfgs => Optimizer::Bfgs,
            OptimizerArg::Lbfgs => Optimizer::Lbfgs {
                memory: args.lbfgs_memory.unwrap_or(DEFAULT_LBFGS_MEMORY),
            },
        },
        max_iterations: args.max_iters,
        tolerance_grad: args.tol_grad,
        time_limit: args
            .time_limit_s
            .map(dnnctl_nn::train::time_limit)
            .transpose()
            .map_err(option_error)?,
        validation_fraction: args.validation_fraction,
        threads: threads_per_axis(args.threads, args.jobs),
        ..TrainConfig::default()
    };
    config.check().map_err(option_error)?;
    if let Some(p) = &args.vehicle {
        dnnctl_sim::vehicle::Vehicle::read(p)?;
    }
    if let (OptimizerArg::Bfgs, Some(m)) = (args.optimizer, args.lbfgs_memory) {
        // Its range first (a bad value is a mistake either way), then: it would be ignored
        // without a word.
        TrainConfig {
            optimizer: Optimizer::Lbfgs { memory: m },
            ..config.clone()
        }
        .check()
        .map_err(option_error)?;
        anyhow::bail!(
            "--lbfgs-memory {m} is L-BFGS's: give --optimizer lbfgs, or leave --lbfgs-memory out"
        );
    }
    ModelOptions {
        tilt_limit_deg: args
            .tilt_limit_deg
            .unwrap_or(VehicleParams::default().max_tilt_rad.to_degrees()),
        vz_limit_m_s: args
            .vz_limit
            .unwrap_or(VehicleParams::default().max_vertical_speed_m_s),
        fuzzy_e_scale_m: args.fuzzy_e_scale,
        fuzzy_edot_scale_m_s: args.fuzzy_edot_scale,
    }
    .validate()
    .map_err(option_error)?;
    Ok(config)
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    let started = Instant::now();
    // The paths first: checking the options reads the vehicle file.
    check_outputs(&args)?;
    let config = train_config(&args)?;

    let ds = read_dataset(&args)?;
    // Command and input outliers (dnnctl_nn::robust) are left out of training, limits,
    // scaling and ranges.
    let kept: Vec<Option<KeptRows>> = ds
        .axes
        .iter()
        .enumerate()
        .map(|(k, a)| drop_outlier_rows(k, &a.inputs, &a.targets, &a.segment))
        .collect();
    let data: Vec<AxisData<'_>> = ds
        .axes
        .iter()
        .zip(&kept)
        .zip(AXES)
        .map(|((a, k), name)| match k {
            Some(k) => AxisData {
                name,
                inputs: &k.inputs,
                targets: &k.targets,
                segments: &k.segments,
            },
            None => AxisData {
                name,
                inputs: &a.inputs,
                targets: &a.targets,
                segments: &a.segment,
            },
        })
        .collect();
    warn_outliers(&args, &kept);
    warn_input_outliers(&args, &kept);
    let (bars, progress) = training_bars(&args, global)?;
    let trained = train_axes(&data, &config, Some(progress), args.jobs)?;
    for b in &bars {
        b.finish();
    }

    let mut seen = [0.0f64; 3];
    for (s, a) in seen.iter_mut().zip(&data) {
        *s = a.targets.iter().fold(0.0, |m, u| m.max(u.abs()));
    }
    let limits = dnnctl_lab::limits::command_limits(
        args.tilt_limit_deg,
        args.vz_limit,
        args.vehicle.as_deref(),
        seen,
    )?;
    let (axes, summaries) = axis_models(&args, &ds, &data, &kept, &trained, &limits);
    // The dataset's control rate travels with the nets: `evaluate` flies them at it, and
    // shadow mode and the C library refuse another.
    let mut model = ModelFile::new(Some(ds.sha256.clone()), args.seed, axes);
    if let Some(hz) = ds.manifest.control_rate_hz() {
        model = model.at_rate(hz);
    }
    // So does its z command kind: `evaluate`, shadow mode and the C library refuse a
    // vehicle or log of the other kind.
    if let Some(kind) = ds.manifest.z_command {
        model = model.with_z_command(kind);
    }
    model
        .save(&args.output)
        .with_context(|| format!("writing the model {}", args.output.display()))?;

    let summary = Summary {
        model: args.output.display().to_string(),
        dataset: args.dataset.display().to_string(),
        dataset_sha256: ds.sha256.clone(),
        seed: args.seed,
        hidden: args.hidden.clone(),
        max_iterations: args.max_iters,
        axes: summaries,
        command_limits: limits.to_vec(),
        outliers: outlier_summaries(&kept),
        input_outliers: input_outlier_summaries(&kept),
        seconds: started.elapsed().as_secs_f64(),
    };
    if !global.quiet {
        print_summary(&summary, &args);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}

/// The dataset, with a warning when the manifest copy beside it is another run's.
fn read_dataset(args: &Args) -> Result<dnnctl_dataset::Dataset> {
    let ds = dnnctl_dataset::read_dataset(&args.dataset)
        .with_context(|| format!("reading the dataset {}", args.dataset.display()))?;
    if let dnnctl_dataset::ManifestCopy::Stale { recorded_sha256 } = &ds.manifest_copy {
        crate::messages::say!(
            "warning: {}: this manifest copy is not the dataset's (it records dataset_sha256 {:?}, the file's is {}): \
             written by another run, or by a run killed before it; the manifest embedded in {} is used",
            dnnctl_dataset::manifest_path(&args.dataset).display(),
            recorded_sha256,
            ds.sha256,
            args.dataset.display()
        );
    }
    Ok(ds)
}

/// A bar per axis (hidden with `--quiet`), and the training's progress callback that moves
/// them.
fn training_bars(args: &Args, global: &Global) -> Result<(Vec<ProgressBar>, ProgressFn)> {
    let multi = MultiProgress::with_draw_target(if global.quiet {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    });
    let style = ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
        .context("progress template")?
        .progress_chars("=> ");
    let bars: Vec<ProgressBar> = AXES
        .iter()
        .map(|a| {
            let b = multi.add(ProgressBar::new(args.max_iters));
            b.set_style(style.clone());
            b.set_prefix(format!("axis {a}"));
            b
        })
        .collect();
    let progress_bars = bars.clone();
    let progress: ProgressFn = Arc::new(move |p: &Progress| {
        let b = &progress_bars[p.axis];
        if p.finished {
            b.set_length(p.iteration.max(1));
            b.set_position(p.iteration);
        } else {
            // indicatif limits its own redraw rate, so every iteration may update.
            b.set_position(p.iteration);
            let val = p
                .validation_nse
                .map(|v| format!(", validation NSE {v:.3e}"))
                .unwrap_or_default();
            b.set_message(format!("loss {:.3e}{val}", p.loss));
        }
    });
    Ok((bars, progress))
}

/// Each axis's model (its net and control facts) and summary.
fn axis_models(
    args: &Args,
    ds: &dnnctl_dataset::Dataset,
    data: &[AxisData],
    kept: &[Option<KeptRows>],
    trained: &[AxisTraining],
    limits: &[dnnctl_lab::limits::Limit; 3],
) -> (Vec<AxisModel>, Vec<AxisSummary>) {
    let mut axes = Vec::new();
    let mut summaries = Vec::new();
    for ((((t, name), a), lim), k) in trained.iter().zip(AXES).zip(data).zip(limits).zip(kept) {
        let report = ds.manifest.axes.get(name);
        let limit = lim.limit;
        // The sign and ranges ingest computed (the dataset's manifest), or, for a dataset
        // without them or with outliers left out, read off the rows trained on (the sign
        // stays the manifest's).
        let control = match report {
            Some(r) if k.is_some() => ControlMeta {
                sign: if r.control_sign < 0 { -1.0 } else { 1.0 },
                fuzzy_e_scale: args.fuzzy_e_scale,
                fuzzy_edot_scale: args.fuzzy_edot_scale,
                ..ControlMeta::from_data(a.inputs, a.targets, Some(limit))
            },
            Some(r) => ControlMeta {
                sign: if r.control_sign < 0 { -1.0 } else { 1.0 },
                command_limit: limit,
                e_range: [r.e.min, r.e.max],
                edot_range: [r.edot.min, r.edot.max],
                u_range: [r.u.min, r.u.max],
                fuzzy_e_scale: args.fuzzy_e_scale,
                fuzzy_edot_scale: args.fuzzy_edot_scale,
            },
            None => ControlMeta {
                fuzzy_e_scale: args.fuzzy_e_scale,
                fuzzy_edot_scale: args.fuzzy_edot_scale,
                ..ControlMeta::from_data(a.inputs, a.targets, Some(limit))
            },
        };
        let record = TrainingRecord {
            outliers: k.as_ref().and_then(|k| k.outliers.clone()),
            input_outliers: k.as_ref().and_then(|k| k.input_outliers.clone()),
            ..t.record.clone()
        };
        axes.push(AxisModel::new(name, &t.net, control, record));
        summaries.push(AxisSummary {
            axis: name.to_string(),
            samples: a.targets.len(),
            train_rows: t.record.train_rows,
            validation_rows: t.record.validation_rows,
            iterations: t.record.iterations,
            best_iteration: t.record.best_iteration,
            termination: t.record.termination.as_str().to_string(),
            initial_nse: t.record.initial_nse,
            train_nse: t.record.train_nse,
            validation_nse: t.record.validation_nse,
            seconds: t.seconds,
        });
    }
    (axes, summaries)
}

fn print_summary(summary: &Summary, args: &Args) {
    for a in &summary.axes {
        let val = a
            .validation_nse
            .map(|v| format!("{v:.4e}"))
            .unwrap_or_else(|| "-".into());
        crate::messages::say!(
            "axis {}: {} rows ({} validation), {} iterations ({}), NSE train {:.4e} validation {val}, {:.1} s",
            a.axis,
            a.samples,
            a.validation_rows,
            a.iterations,
            a.termination,
            a.train_nse,
            a.seconds
        );
    }
    for l in &summary.command_limits {
        crate::messages::say!("axis {} command limit {:.4}: {}", l.axis, l.limit, l.source);
    }
    crate::messages::say!(
        "wrote {} in {:.1} s",
        args.output.display(),
        summary.seconds
    );
}
