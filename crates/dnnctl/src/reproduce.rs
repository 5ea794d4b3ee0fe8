//! `dnnctl reproduce`: the paper end to end on the defaults, as the sequence of subcommands a
//! user would type (each printed before it runs): fly the training set, ingest it, pretrain
//! DNN0, evaluate on the paper's test set, then the same evaluation with a heavier vehicle in
//! wind (robustness) and a long flight (stability of the online learner).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;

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
    /// Seed of the training flights and of training.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Skip the robustness and long-flight evaluations.
    #[arg(long)]
    pub quick: bool,
    /// Fly and evaluate this vehicle file instead of the built-in Bebop 2-class vehicle.
    #[arg(long, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    let p = |p: &PathBuf| p.display().to_string();
    let seed = args.seed.to_string();
    let mut steps: Vec<Vec<String>> = vec![
        vec![
            "fly".into(),
            "--training-set".into(),
            "--seed".into(),
            seed.clone(),
            "-o".into(),
            p(&args.logs),
        ],
        vec![
            "ingest".into(),
            p(&args.logs),
            "-o".into(),
            p(&args.dataset),
        ],
        vec![
            "pretrain".into(),
            "--dataset".into(),
            p(&args.dataset),
            "--seed".into(),
            seed,
            "-o".into(),
            p(&args.model),
        ],
        vec![
            "evaluate".into(),
            "--model".into(),
            p(&args.model),
            "--name".into(),
            "paper".into(),
            "--reports".into(),
            p(&args.reports),
        ],
    ];
    if !args.quick {
        steps.push(
            [
                "evaluate",
                "--model",
                &p(&args.model),
                "--name",
                "paper-mismatch",
                "--reports",
                &p(&args.reports),
                "--mass-factor",
                "1.3",
                "--wind",
                "1,0,0",
            ]
            .map(String::from)
            .to_vec(),
        );
        steps.push(
            [
                "evaluate",
                "--model",
                &p(&args.model),
                "--name",
                "paper-300s",
                "--reports",
                &p(&args.reports),
                "--duration",
                "300",
                "--repetitions",
                "2",
            ]
            .map(String::from)
            .to_vec(),
        );
    }
    if let Some(v) = &args.vehicle {
        for step in steps
            .iter_mut()
            .filter(|s| s[0] == "fly" || s[0] == "evaluate")
        {
            step.extend(["--vehicle".to_string(), p(v)]);
        }
    }
    let total = steps.len();
    let mut parsed = Vec::with_capacity(total);
    for step in steps {
        let mut argv = vec!["dnnctl".to_string()];
        if global.quiet {
            argv.push("--quiet".into());
        }
        argv.extend(step);
        let cli = Cli::try_parse_from(&argv)
            .with_context(|| format!("internal: {argv:?} does not parse"))?;
        crate::check_before_work(&cli).with_context(|| {
            format!(
                "before any work: step {}: {}",
                parsed.len() + 1,
                argv.join(" ")
            )
        })?;
        parsed.push((argv, cli));
    }
    for (i, (argv, cli)) in parsed.into_iter().enumerate() {
        if !global.quiet {
            eprintln!("[{}/{total}] {}", i + 1, argv.join(" "));
        }
        crate::dispatch(cli)
            .with_context(|| format!("step {} of {total} failed: {}", i + 1, argv.join(" ")))?;
    }
    if !global.quiet {
        eprintln!(
            "done: the paper's report is {}",
            args.reports.join("paper").join("report.md").display()
        );
    }
    Ok(())
}
