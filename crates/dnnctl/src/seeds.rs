//! `dnnctl seeds`: the pretrain-seed study's options, checked before any work, into
//! `dnnctl_lab::seeds`; the study run with a progress bar, and its verdict printed.

use std::path::PathBuf;

use anyhow::{bail, Result};
use dnnctl_lab::seeds::SeedsConfig;

use crate::flight_args::{SimArgs, TuneCacheArgs};
use crate::nets::{Learner, LearnerArgs};
use crate::progress::Bars;
use crate::Global;

#[derive(clap::Args)]
#[command(mut_arg("duration", |a| a.help(
    "Scored flight time after the hover, s (the hover, --hover, is flown before it)"
)))]
pub struct Args {
    /// DNN0 model files, one per pretraining seed (labelled by file stem in the tables, by the
    /// path where two share a stem; one file given twice is refused).
    #[arg(long, num_args = 1.., required = true)]
    pub models: Vec<PathBuf>,
    /// Name of the report: it is written to `<reports>/<name>/`.
    #[arg(long, default_value = "seeds")]
    pub name: String,
    /// Directory of reports.
    #[arg(long, default_value = "reports")]
    pub reports: PathBuf,
    /// Flights per trajectory, controller and model, each with its own noise seed; 1 to 100.
    #[arg(long, default_value_t = 2, value_parser = crate::ranges::count::<u32, 1, 100>)]
    pub repetitions: u32,
    /// Seconds of hover before scoring starts.
    #[arg(long, default_value_t = 5.0)]
    pub hover: f64,
    /// Gains `kp,kd` of the PID tuned row (x and y; ki = kp / 6 as the grid search sets it)
    /// instead of the grid search on the training flights, which takes most of a short study.
    #[arg(long, value_delimiter = ',')]
    pub pid_tuned_xy: Option<Vec<f64>>,
    /// Print the study's table as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub sim: SimArgs,
    /// The learners' settings; both learners are flown, so `--learner` is refused.
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// The robustness study instead: fly the study in each of these disturbance scenarios
    /// (comma-separated, see `evaluate --scenario`; `all`: every one), each for its own time
    /// (two minutes, three for the payload step), and write robustness.md / .json and
    /// payload-step.svg. Not with --duration or the disturbance options.
    #[arg(long, value_delimiter = ',', value_name = "NAMES", conflicts_with_all = [
        "duration", "drag", "wind", "gusts", "mass_factor", "payload",
    ])]
    pub scenarios: Option<Vec<String>>,
    #[command(flatten)]
    pub tune_cache: TuneCacheArgs,
}

/// The scenarios `--scenarios` names (`all`: every one), none without it.
fn scenarios(args: &Args) -> Result<Option<Vec<dnnctl_lab::Scenario>>> {
    let Some(names) = &args.scenarios else {
        return Ok(None);
    };
    if names.iter().any(|n| n == "all") {
        return Ok(Some(dnnctl_lab::Scenario::ALL.to_vec()));
    }
    let mut list = Vec::new();
    for name in names {
        let s = dnnctl_lab::Scenario::from_name(name)?;
        if list.contains(&s) {
            bail!("--scenarios: {name} is given twice; expected each scenario once");
        }
        list.push(s);
    }
    Ok(Some(list))
}

/// Most models in one study.
const MAX_MODELS: usize = 100;

pub fn check(args: &Args) -> Result<()> {
    if args.models.len() > MAX_MODELS {
        bail!(
            "--models: {} given, at most {MAX_MODELS}",
            args.models.len()
        );
    }
    // Every path it reads first (the options below read the vehicle files).
    let inputs: Vec<&std::path::Path> = args
        .models
        .iter()
        .map(PathBuf::as_path)
        .chain(args.sim.reads())
        .collect();
    crate::paths::check_reads(&inputs)?;
    dnnctl_lab::seeds::model_labels(&args.models)?;
    learners(&args.learner)?;
    // --hover first: the flight's length check below names both options.
    if !(args.hover.is_finite() && (0.0..=600.0).contains(&args.hover)) {
        bail!("--hover {}: must be 0 to 600 s", args.hover);
    }
    args.sim.config_after_hover(args.hover)?;
    args.sim.pid_gains()?;
    if let Some(g) = &args.pid_tuned_xy {
        if g.len() != 2
            || !g
                .iter()
                .all(|v| v.is_finite() && (0.0..=1000.0).contains(v))
        {
            bail!("--pid-tuned-xy {g:?}: give kp,kd, each 0 to 1000");
        }
    }
    let kind = if scenarios(args)?.is_some() {
        dnnctl_lab::robustness::ROBUSTNESS_DIR
    } else {
        dnnctl_report::REPORT_DIR
    };
    args.tune_cache.check(&inputs)?;
    dnnctl_io::check_name(&args.name, "--name")?;
    dnnctl_io::check_output_dir(&args.reports.join(&args.name), &kind, &inputs)?;
    Ok(())
}

/// The learner settings of the two learners: `args` with `--learner paper`, then `ff`.
fn learners(args: &LearnerArgs) -> Result<[LearnerArgs; 2]> {
    if let Some(l) = args.learner {
        let name = serde_json::to_value(l)?;
        bail!(
            "--learner {}: seeds flies both learners (the paper's, and ff with the --ff-* \
             options), so --learner would be ignored; leave it out",
            name.as_str().unwrap_or_default()
        );
    }
    let with = |learner| LearnerArgs {
        learner: Some(learner),
        ..args.clone()
    };
    let both = [with(Learner::Paper), with(Learner::Ff)];
    for l in &both {
        l.config()?;
    }
    Ok(both)
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    check(&args)?;
    let [paper, ff] = learners(&args.learner)?;
    let config = SeedsConfig {
        name: args.name.clone(),
        reports: args.reports.clone(),
        models: args.models.clone(),
        repetitions: args.repetitions,
        hover_s: args.hover,
        scored_s: args.sim.duration,
        sim: args.sim.config()?,
        pid: args.sim.pid_gains()?,
        pid_tuned_xy: match args.pid_tuned_xy.as_deref() {
            Some(&[kp, kd]) => Some((kp, kd)),
            _ => None,
        },
        learners: [paper.settings()?, ff.settings()?],
        changed_vehicle_or_wind: args.sim.mass_factor.is_some_and(|m| m != 1.0)
            || args.sim.vehicle.is_some()
            || args.sim.wind.is_some(),
        tune_cache: args.tune_cache.cache()?,
    };
    let bars = Bars::new(global);
    if let Some(scenarios) = scenarios(&args)? {
        let config = dnnctl_lab::robustness::RobustnessConfig {
            study: config,
            scenarios,
        };
        let done = dnnctl_lab::robustness::run(&config, bars.runner())?;
        for u in &done.table.unfinished {
            eprintln!("warning: {u}");
        }
        if args.json {
            println!("{}", done.json);
        }
        if !global.quiet {
            eprintln!("robustness report written to {}", done.dir.display());
        }
        return Ok(());
    }
    let done = dnnctl_lab::seeds::run(&config, bars.runner())?;
    let study = &done.study;
    for u in &study.unfinished {
        crate::messages::say!("warning: {u}");
    }
    if args.json {
        println!("{}", done.json);
    }
    if !global.quiet {
        crate::messages::say!("report written to {}", done.dir.display());
        for (learner, n) in &study.beat_pid_and_dnn0 {
            crate::messages::say!(
                "{learner}: {n} of {} seeds beat the PID and DNN0 on all three; {} below the PID \
                 tuned, {} below the PID tuned+FF",
                study.seeds.len(),
                study.below_pid_tuned[learner],
                study.below_pid_tuned_ff[learner]
            );
        }
    }
    Ok(())
}
