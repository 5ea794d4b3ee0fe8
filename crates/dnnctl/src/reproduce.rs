//! `dnnctl reproduce`: the paper end to end on the defaults, as the sequence of subcommands a
//! user would type (each printed before it runs): fly the training set, ingest it, pretrain
//! DNN0, evaluate on the paper's test set, then the same evaluation with a heavier vehicle in
//! wind (robustness) and a long flight (stability of the online learner); the learner beyond
//! the paper (`--learner ff`) on the test set and the long flight; the pretrain-seed study
//! (`dnnctl seeds`: DNN0 pretrained with seeds 0-19, both learners, on the test set: seeds
//! 0-9, on which the defaults were chosen, and 10-19, held out, reported apart; five of them
//! with the heavier vehicle in wind); and the robustness study (`dnnctl seeds --scenarios
//! all`: the twenty DNN0s in every disturbance scenario, 0-9 and 10-19 apart). The tuned reference rows are cached in
//! `--tune-cache` (`data/tuned`), so each vehicle's grids are searched once.
//!
//! What repeats is done once (issue 22): the seed study's DNN0 of seed `--seed` is the
//! paper's DNN0 (same dataset, seed and settings), so it is copied, not pretrained again; and
//! the flights the steps have in common (the PID rows, the tuned rows and DNN0 on the same
//! vehicle, trajectory, duration and noise seed) are flown once and shared
//! ([`dnnctl_lab::shared_flights`]) within their scope (the steps on the same simulator
//! settings, [`share_scope`]), and freed after the scope's last step. Each step's CPU and
//! wall time are printed after it (and with `--json`, the list on stdout), so that where the
//! time goes is measured, not guessed.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use dnnctl_lab::{ScopedShares, SharedFlights};
use serde::Serialize;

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
    /// Print each step's CPU and wall time, and the flights shared, as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Pretraining seeds of the seed study: the first [`CHOSEN_ON`] are those the defaults were
/// chosen on, the rest are held out and reported apart.
const STUDY_SEEDS: std::ops::Range<u64> = 0..20;
const CHOSEN_ON: usize = 10;
/// How many of them the mismatch study flies (the robustness study, whose scenarios include
/// the mismatch, flies all of them: those chosen on and those held out, apart).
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

/// DNN0 pretrained with each study seed, then the seed study on them (those the defaults
/// were chosen on and those held out, apart), on the first few with the heavier vehicle in
/// wind, and the robustness study on all of them (again apart).
fn seed_study_steps(args: &Args) -> Vec<Vec<String>> {
    let models: Vec<String> = STUDY_SEEDS
        .map(|s| arg(&args.seed_models.join(format!("dnn0-seed{s}.json"))))
        .collect();
    let mut steps = Vec::new();
    for (s, model) in STUDY_SEEDS.zip(&models) {
        if s == args.seed {
            // The paper's DNN0, copied by [`copies`].
            continue;
        }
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
    let scenarios = ["--scenarios", "all", "--repetitions", "1"];
    steps.push(study("robustness", &models[..CHOSEN_ON], &scenarios));
    steps.push(study(
        "robustness-heldout",
        &models[CHOSEN_ON..],
        &scenarios,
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

/// One step of the run: a subcommand, parsed, or a model an earlier step made, copied.
enum Step {
    Command(Vec<String>, Box<Cli>),
    Copy { from: PathBuf, to: PathBuf },
}

impl Step {
    fn describe(&self) -> String {
        match self {
            Step::Command(argv, _) => argv.join(" "),
            Step::Copy { from, to } => format!("copy {} {}", from.display(), to.display()),
        }
    }
}

/// The seed study's DNN0 of seed `--seed`: the paper's model, pretrained by the same command
/// (same dataset, seed and settings; the file does not record its path), so a copy of it.
fn seed_model_copy(args: &Args) -> Option<Step> {
    (!args.quick && STUDY_SEEDS.contains(&args.seed)).then(|| Step::Copy {
        from: args.model.clone(),
        to: args
            .seed_models
            .join(format!("dnn0-seed{}.json", args.seed)),
    })
}

/// Every step parsed and checked before the first runs; the copy of the paper's DNN0 right
/// after the step that pretrains it.
fn plan(args: &Args, global: &Global) -> Result<Vec<Step>> {
    let mut plan: Vec<Step> = parse_all(steps(args), global)?
        .into_iter()
        .map(|(argv, cli)| Step::Command(argv, Box::new(cli)))
        .collect();
    if let Some(copy) = seed_model_copy(args) {
        let Step::Copy { from, to } = &copy else {
            unreachable!("a copy")
        };
        dnnctl_io::check_output_file(to, &[from.as_path(), args.dataset.as_path()])
            .with_context(|| format!("before any work: {}", copy.describe()))?;
        let pretrain = plan
            .iter()
            .position(
                |s| matches!(s, Step::Command(argv, _) if argv.contains(&"pretrain".to_string())),
            )
            .context("internal: reproduce has no pretrain step")?;
        plan.insert(pretrain + 1, copy);
    }
    Ok(plan)
}

/// The options of `evaluate` and `seeds` that do not change the simulator's settings (the
/// paper's test set, the noise seeds of the repetitions, the vehicle and its disturbances),
/// each with its value: what a step names, writes and which controllers it learns with.
const NOT_SIMULATOR: [&str; 6] = [
    "--name",
    "--reports",
    "--model",
    "--learner",
    "--tune-cache",
    "--repetitions",
];

/// The scope in which a step shares its flights: its other options, in order (steps that fly
/// the same simulator settings, e.g. `paper`, `beyond` and the seed studies, have the same
/// scope); none for a step that flies no shared flights.
fn share_scope(argv: &[String]) -> Option<String> {
    let at = argv.iter().position(|a| a == "evaluate" || a == "seeds")?;
    let mut scope = Vec::new();
    let mut rest = argv[at + 1..].iter().peekable();
    while let Some(a) = rest.next() {
        if NOT_SIMULATOR.contains(&a.as_str()) {
            rest.next();
        } else if a == "--models" {
            while rest.next_if(|m| !m.starts_with("--")).is_some() {}
        } else {
            scope.push(a.as_str());
        }
    }
    Some(scope.join(" "))
}

impl Step {
    /// Its [`share_scope`]; none for a copy.
    fn share_scope(&self) -> Option<String> {
        match self {
            Step::Command(argv, _) => share_scope(argv),
            Step::Copy { .. } => None,
        }
    }
}

/// Runs one step, its flights shared through `shared` with the other steps of its scope.
fn run_step(step: Step, shared: Option<Arc<SharedFlights>>) -> Result<()> {
    match step {
        Step::Command(_, cli) => crate::dispatch_sharing(*cli, shared),
        Step::Copy { from, to } => {
            let bytes =
                std::fs::read(&from).with_context(|| format!("reading {}", from.display()))?;
            if let Some(dir) = to.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating the directory {}", dir.display()))?;
            }
            Ok(dnnctl_io::write_file(&to, &bytes)?)
        }
    }
}

/// What a step cost.
#[derive(Serialize)]
struct StepTime {
    step: String,
    /// CPU time of the process over the step (user and system, every thread), s.
    cpu_s: f64,
    wall_s: f64,
}

/// The process's CPU time so far (user and system, every thread), s; 0 where unknown.
fn cpu_time_s() -> f64 {
    #[cfg(unix)]
    {
        let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
        // SAFETY: getrusage writes the whole struct it is given and reads nothing else.
        let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, usage.as_mut_ptr()) };
        if rc == 0 {
            // SAFETY: initialised by the successful call above.
            let u = unsafe { usage.assume_init() };
            let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            return s(u.ru_utime) + s(u.ru_stime);
        }
    }
    0.0
}

/// The run's times and sharing, as `--json` prints them.
#[derive(Serialize)]
struct Timings {
    steps: Vec<StepTime>,
    cpu_s: f64,
    wall_s: f64,
    /// Different flights kept for sharing, and flights handed back instead of flown.
    shared_flights: usize,
    reused_flights: u64,
}

pub fn run(args: Args, global: &Global) -> Result<()> {
    let plan = plan(&args, global)?;
    let total = plan.len();
    let mut shares = ScopedShares::new(plan.iter().map(Step::share_scope).collect());
    let (started, cpu_started) = (Instant::now(), cpu_time_s());
    let mut steps = Vec::with_capacity(total);
    for (i, step) in plan.into_iter().enumerate() {
        let what = step.describe();
        if !global.quiet {
            crate::messages::say!("[{}/{total}] {what}", i + 1);
        }
        let (t0, cpu0) = (Instant::now(), cpu_time_s());
        run_step(step, shares.for_step(i))
            .with_context(|| format!("step {} of {total} failed: {what}", i + 1))?;
        shares.after_step(i);
        let time = StepTime {
            step: what,
            cpu_s: cpu_time_s() - cpu0,
            wall_s: t0.elapsed().as_secs_f64(),
        };
        if !global.quiet {
            crate::messages::say!("    CPU {:.1} s, wall {:.1} s", time.cpu_s, time.wall_s);
        }
        steps.push(time);
    }
    let timings = Timings {
        steps,
        cpu_s: cpu_time_s() - cpu_started,
        wall_s: started.elapsed().as_secs_f64(),
        shared_flights: shares.flown(),
        reused_flights: shares.reused(),
    };
    if !global.quiet {
        crate::messages::say!(
            "done in CPU {:.0} s, wall {:.0} s ({} flights shared, flown once, reused {} times): \
             the paper's report is {}",
            timings.cpu_s,
            timings.wall_s,
            timings.shared_flights,
            timings.reused_flights,
            args.reports.join("paper").join("report.md").display()
        );
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&timings)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(extra: &[&str]) -> Args {
        let argv = ["dnnctl", "reproduce"].iter().chain(extra);
        match Cli::parse_args(argv).unwrap().command {
            crate::Command::Reproduce(a) => a,
            _ => unreachable!("reproduce parses as reproduce"),
        }
    }

    /// The pretraining commands of the steps, by their `--seed` and `-o`.
    fn pretrains(args: &Args) -> Vec<(String, String)> {
        steps(args)
            .into_iter()
            .filter(|s| s[0] == "pretrain")
            .map(|s| {
                let after = |flag: &str| s[s.iter().position(|a| a == flag).unwrap() + 1].clone();
                (after("--seed"), after("-o"))
            })
            .collect()
    }

    /// The seed study's DNN0 of the paper's seed is copied from the paper's model, not
    /// pretrained again: 20 pretrainings for 21 models; another seed pretrains all 21.
    #[test]
    fn the_papers_dnn0_is_pretrained_once() {
        let a = args(&[]);
        let p = pretrains(&a);
        assert_eq!(p.len(), 20);
        assert_eq!(p.iter().filter(|(s, _)| s == "1").count(), 1);
        assert!(!p.iter().any(|(_, o)| o.ends_with("dnn0-seed1.json")));
        let Some(Step::Copy { from, to }) = seed_model_copy(&a) else {
            panic!("no copy of the paper's DNN0")
        };
        assert_eq!(from, PathBuf::from("models/dnn0.json"));
        assert_eq!(to, PathBuf::from("models/seeds/dnn0-seed1.json"));
        // The seed study still reads all 20 models.
        let study = steps(&a).into_iter().find(|s| s[0] == "seeds").unwrap();
        assert!(study.contains(&"models/seeds/dnn0-seed1.json".to_string()));
        let other = args(&["--seed", "25"]);
        assert_eq!(pretrains(&other).len(), 21);
        assert!(seed_model_copy(&other).is_none());
        assert!(seed_model_copy(&args(&["--quick"])).is_none());
    }

    /// The evaluations and seed studies on the same simulator settings share a scope (the
    /// paper's test set on the nominal vehicle, the heavier vehicle in wind, the 300 s
    /// flights), whatever they name, write or learn with; the robustness study's scenarios
    /// have their own; the other steps fly nothing shared.
    #[test]
    fn steps_on_the_same_simulator_settings_share_a_scope() {
        let steps = steps(&args(&[]));
        let scope_of = |name: &str| {
            let step = steps.iter().find(|s| s.contains(&name.to_string()));
            share_scope(step.unwrap())
        };
        let nominal = scope_of("paper");
        assert_eq!(nominal.as_deref(), Some(""));
        for same in ["beyond", "seeds", "seeds-heldout"] {
            assert_eq!(scope_of(same), nominal, "{same}");
        }
        let mismatch = scope_of("paper-mismatch");
        assert_eq!(scope_of("seeds-mismatch"), mismatch);
        assert_eq!(scope_of("beyond-300s"), scope_of("paper-300s"));
        let scopes = [
            nominal,
            mismatch,
            scope_of("paper-300s"),
            scope_of("robustness"),
        ];
        assert_eq!(scope_of("robustness-heldout"), scope_of("robustness"));
        let distinct: std::collections::BTreeSet<_> = scopes.iter().collect();
        assert_eq!(distinct.len(), 4, "{scopes:?}");
        let unscoped = steps.iter().filter(|s| share_scope(s).is_none()).count();
        assert_eq!(unscoped, 1 + 1 + 1 + 19, "fly, ingest, the pretrainings");
    }

    /// The process's CPU time moves with work (on a loaded machine, slower than the clock).
    #[test]
    fn the_cpu_time_grows_with_work() {
        let before = cpu_time_s();
        assert!(before > 0.0);
        let mut x = 0u64;
        let t0 = Instant::now();
        while cpu_time_s() - before < 0.05 && t0.elapsed().as_secs_f64() < 60.0 {
            for _ in 0..100_000 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
        }
        std::hint::black_box(x);
        assert!(cpu_time_s() - before >= 0.05);
    }
}
