//! `dnnctl reproduce`: the paper end to end on the defaults, as the sequence of subcommands a
//! user would type (each printed before it runs): fly the training set, ingest it, pretrain
//! DNN0, evaluate on the paper's test set, then the same evaluation with a heavier vehicle in
//! wind (robustness) and a long flight (stability of the online learner); the learner beyond
//! the paper (`--learner ff`) on the test set and the long flight; the pretrain-seed study
//! (`dnnctl seeds`: DNN0 pretrained with seeds 0-19, both learners, on the test set: seeds
//! 0-9, on which the defaults were chosen, and 10-19, held out, reported apart; five of them
//! with the heavier vehicle in wind); and the robustness study (`dnnctl seeds --scenarios
//! all`: five DNN0s in every disturbance scenario). The tuned reference rows are cached in
//! `--tune-cache` (`data/tuned`), so each vehicle's grids are searched once.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::{Cli, Global};

#[derive(clap::Args)]
pub struct Args {
    /// Where the training logs go.
    #[arg(long, default_value = "data/logs")]
    pub logs: PathBuf,
    /// The dataset file.
    #[arg(long, default_value = "data/dataset.parquet")]
    pub dataset: PathBuf,
    /// The model file.
    #[arg(long, default_value = "models/dnn0.json")]
    pub model: PathBuf,
    /// Directory of reports (the main report is `<reports>/paper/`).
    #[arg(long, default_value = "reports")]
    pub reports: PathBuf,
    /// Where the seed study's DNN0s go (`dnn0-seed<S>.json`).
    #[arg(long, default_value = "models/seeds")]
    pub seed_models: PathBuf,
    /// Seed of the training flights and of training.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Skip the robustness, long-flight and seed-study evaluations.
    #[arg(long)]
    pub quick: bool,
    /// Fly and evaluate this vehicle file instead of the built-in Bebop 2-class vehicle.
    #[arg(long, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
    /// Where the evaluations keep the tuned reference rows (see `evaluate --tune-cache`);
    /// remove it to search the grids again.
    #[arg(long, value_name = "DIR", default_value = "data/tuned")]
    pub tune_cache: PathBuf,
}

/// Pretraining seeds of the seed study: the first [`CHOSEN_ON`] are those the defaults were
/// chosen on, the rest are held out and reported apart.
const STUDY_SEEDS: std::ops::Range<u64> = 0..20;
const CHOSEN_ON: usize = 10;
/// How many of them the mismatch and robustness studies fly.
const MISMATCH_SEEDS: usize = 5;

/// `evaluate --model <model> --name <name> --reports <reports>` and `extra`.
fn evaluate_step(args: &Args, name: &str, extra: &[&str]) -> Vec<String> {
    let mut step: Vec<String> = [
        "evaluate",
        "--model",
        &args.model.display().to_string(),
        "--name",
        name,
        "--reports",
        &args.reports.display().to_string(),
    ]
    .map(String::from)
    .to_vec();
    step.extend(extra.iter().map(|s| s.to_string()));
    step
}

/// The path as an argument.
fn arg(p: &Path) -> String {
    p.display().to_string()
}

/// Every step, in order: the paper's (fly, ingest, pretrain, evaluate, beyond) and, unless
/// `--quick`, the robustness and long-flight evaluations and the seed studies; with
/// `--vehicle`, every fly and evaluate step flies that vehicle.
fn steps(args: &Args) -> Vec<Vec<String>> {
    let mut steps = paper_steps(args);
    if !args.quick {
        steps.extend(robustness_steps(args));
        steps.extend(seed_study_steps(args));
    }
    for step in steps
        .iter_mut()
        .filter(|s| s[0] == "seeds" || s[0] == "evaluate")
    {
        step.extend(["--tune-cache".to_string(), arg(&args.tune_cache)]);
    }
    if let Some(v) = &args.vehicle {
        for step in steps
            .iter_mut()
            .filter(|s| s[0] == "fly" || s[0] == "evaluate")
        {
            step.extend(["--vehicle".to_string(), arg(v)]);
        }
    }
    steps
}

/// Fly the training set, ingest it, pretrain DNN0, evaluate it with both learners.
fn paper_steps(args: &Args) -> Vec<Vec<String>> {
    let seed = args.seed.to_string();
    vec![
        vec![
            "fly".into(),
            "--training-set".into(),
            "--seed".into(),
            seed.clone(),
            "-o".into(),
            arg(&args.logs),
        ],
        vec![
            "ingest".into(),
            arg(&args.logs),
            "-o".into(),
            arg(&args.dataset),
        ],
        vec![
            "pretrain".into(),
            "--dataset".into(),
            arg(&args.dataset),
            "--seed".into(),
            seed,
            "-o".into(),
            arg(&args.model),
        ],
        evaluate_step(args, "paper", &[]),
        evaluate_step(args, "beyond", &["--learner", "ff"]),
    ]
}

/// The heavier vehicle in wind, and the long flights with both learners.
fn robustness_steps(args: &Args) -> Vec<Vec<String>> {
    vec![
        evaluate_step(
            args,
            "paper-mismatch",
            &["--mass-factor", "1.3", "--wind", "1,0,0"],
        ),
        evaluate_step(
            args,
            "paper-300s",
            &["--duration", "300", "--repetitions", "2"],
        ),
        evaluate_step(
            args,
            "beyond-300s",
            &["--learner", "ff", "--duration", "300", "--repetitions", "2"],
        ),
    ]
}

/// DNN0 pretrained with each study seed, then the seed study on them and on the first few
/// with the heavier vehicle in wind.
fn seed_study_steps(args: &Args) -> Vec<Vec<String>> {
    let models: Vec<String> = STUDY_SEEDS
        .map(|s| arg(&args.seed_models.join(format!("dnn0-seed{s}.json"))))
        .collect();
    let mut steps = Vec::new();
    for (s, model) in STUDY_SEEDS.zip(&models) {
        steps.push(
            [
                "pretrain",
                "--dataset",
                &arg(&args.dataset),
                "--seed",
                &s.to_string(),
                "-o",
                model,
            ]
            .map(String::from)
            .to_vec(),
        );
    }
    let study = |name: &str, models: &[String], extra: &[&str]| {
        let mut step: Vec<String> = ["seeds", "--name", name, "--reports", &arg(&args.reports)]
            .map(String::from)
            .to_vec();
        step.extend(extra.iter().map(|s| s.to_string()));
        step.push("--models".into());
        step.extend(models.iter().cloned());
        step
    };
    steps.push(study("seeds", &models[..CHOSEN_ON], &[]));
    steps.push(study("seeds-heldout", &models[CHOSEN_ON..], &[]));
    steps.push(study(
        "seeds-mismatch",
        &models[..MISMATCH_SEEDS],
        &["--mass-factor", "1.3", "--wind", "1,0,0"],
    ));
    steps.push(study(
        "robustness",
        &models[..MISMATCH_SEEDS],
        &["--scenarios", "all", "--repetitions", "1"],
    ));
    steps
}

/// Every step parsed and checked before the first runs.
fn parse_all(steps: Vec<Vec<String>>, global: &Global) -> Result<Vec<(Vec<String>, Cli)>> {
    let mut parsed = Vec::with_capacity(steps.len());
    for step in steps {
        let mut argv = vec!["dnnctl".to_string()];
        if global.quiet {
            argv.push("--quiet".into());
        }
        argv.extend(step);
        let cli =
            Cli::parse_args(&argv).with_context(|| format!("internal: {argv:?} does not parse"))?;
        crate::check_before_work(&cli).with_context(|| {
            format!(
                "before any work: step {}: {}",
                parsed.len() + 1,
                argv.join(" ")
            )
        })?;
        parsed.push((argv, cli));
    }
    Ok(parsed)
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    let parsed = parse_all(steps(&args), global)?;
    let total = parsed.len();
    for (i, (argv, cli)) in parsed.into_iter().enumerate() {
        if !global.quiet {
            crate::messages::say!("[{}/{total}] {}", i + 1, argv.join(" "));
        }
        crate::dispatch(cli)
            .with_context(|| format!("step {} of {total} failed: {}", i + 1, argv.join(" ")))?;
    }
    if !global.quiet {
        crate::messages::say!(
            "done: the paper's report is {}",
            args.reports.join("paper").join("report.md").display()
        );
    }
    Ok(())
}
