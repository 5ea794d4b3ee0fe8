//! Issue 22's two bounded-flight measurements, one JSON line per flight on stdout
//! (`docs/experiments.md`, "Issue 22: 300 s flights and held-out shapes in every scenario"):
//!
//! - `long_flights long [--duration S] [--scenarios A,B] [--ff-learning-rate R] MODEL...`:
//!   every scenario (or those named), the paper's test set, 300 s (or S) after the hover,
//!   both learners on each DNN0 watched step by step ([`dnnctl_lab::watch`]), and the PID:
//!   MAE per minute, guards, peaks of the learnt terms against their bounds;
//!   `--ff-learning-rate` sets the net's rate of the learner beyond the paper (the paper
//!   rule beside its feed-forward) in place of its default.
//! - `long_flights shapes REFERENCE.csv TUNE_CACHE_DIR MODEL...`: every scenario for its
//!   own time, the figure-eight (`evaluate --trajectory eight`'s defaults) and the reference
//!   file, every controller of `evaluate` with both learners.
//!
//! Every flight is `evaluate`'s first repetition (noise seed 1, hover 5 s, the built-in
//! vehicle): the numbers are those `evaluate --scenario NAME` reports for it.

use std::path::{Path, PathBuf};

use dnnctl_lab::flying::{fly, Pilot};
use dnnctl_lab::watch::{fly_watched, minute_mae_m};
use dnnctl_lab::{NetControllers, Runner, Scenario, TuneCache};
use dnnctl_online::settings::{Learner, Settings};
use dnnctl_sim::pid::PidGains;
use dnnctl_sim::sim::SimConfig;
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape, Trajectory};
use serde_json::json;

const HOVER_S: f64 = 5.0;
const LONG_S: f64 = 300.0;

/// What `long` flies: how long, in which scenarios.
struct Long {
    scored_s: f64,
    scenarios: Vec<Scenario>,
    ff_learning_rate: Option<f64>,
}

/// `long`'s options, then its model files.
fn long_options(args: &[String]) -> (Long, Vec<PathBuf>) {
    let mut long = Long {
        scored_s: LONG_S,
        scenarios: Scenario::ALL.to_vec(),
        ff_learning_rate: None,
    };
    let mut rest = args;
    loop {
        match rest {
            [flag, value, tail @ ..] if flag == "--duration" => {
                long.scored_s = value.parse().expect("--duration S, seconds");
                rest = tail;
            }
            [flag, value, tail @ ..] if flag == "--ff-learning-rate" => {
                long.ff_learning_rate = Some(value.parse().expect("--ff-learning-rate R"));
                rest = tail;
            }
            [flag, value, tail @ ..] if flag == "--scenarios" => {
                long.scenarios = value
                    .split(',')
                    .map(|n| Scenario::from_name(n).expect("a scenario name"))
                    .collect();
                rest = tail;
            }
            _ => return (long, rest.iter().map(PathBuf::from).collect()),
        }
    }
}

type Shapes = Vec<(String, Box<dyn Trajectory>)>;

fn base(scored_s: f64) -> SimConfig {
    SimConfig {
        duration_s: HOVER_S + scored_s,
        ..SimConfig::default()
    }
}

fn load(model: &Path, learner: Learner) -> NetControllers {
    load_with(model, learner.defaults())
}

fn load_with(model: &Path, settings: Settings) -> NetControllers {
    NetControllers::load(model, settings).expect("a DNN0 model file")
}

fn label(learner: Learner) -> &'static str {
    match learner {
        Learner::Paper => "DNN",
        Learner::Ff => "DNN ff",
    }
}

/// The PID and both learners on each model, 300 s in every scenario.
fn long(options: &Long, models: &[PathBuf]) {
    let test_set = dnnctl_lab::flying::paper_test_set(HOVER_S).expect("the test set");
    for &scenario in &options.scenarios {
        let config = scenario.apply(&base(options.scored_s), HOVER_S);
        let pid = PidGains::for_vehicle(&config.vehicle);
        for (name, trajectory) in &test_set {
            let f = fly(&config, trajectory.as_ref(), Pilot::Pid(pid), false).expect("PID");
            let line = json!({"scenario": scenario.name(), "trajectory": name,
                "controller": "PID", "minute_mae_m": minute_mae_m(&f.flight, HOVER_S),
                "stop": f.flight.stop.to_string()});
            println!("{line}");
        }
        for model in models {
            for learner in [Learner::Paper, Learner::Ff] {
                let mut settings = learner.defaults();
                if let (Learner::Ff, Some(rate)) = (learner, options.ff_learning_rate) {
                    settings.learner.learning_rate = rate;
                }
                let nets = load_with(model, settings);
                for (name, trajectory) in &test_set {
                    let w = fly_watched(&config, HOVER_S, trajectory.as_ref(), &nets)
                        .expect("a watched flight");
                    let line = json!({"scenario": scenario.name(), "trajectory": name,
                        "controller": label(learner), "model": model, "watched": w});
                    println!("{line}");
                }
            }
        }
    }
}

/// The eight of `evaluate --trajectory eight` and the reference file.
fn shapes_of(reference: &Path) -> Shapes {
    let eight = Shape::Eight {
        size_m: 1.0,
        speed_m_s: 1.0,
    };
    let eight = BuiltIn::new(eight, Plane::Xy, [0.0, 0.0, 2.0], HOVER_S).expect("the eight");
    let file = dnnctl_lab::reference::read_reference_csv(reference).expect("a reference file");
    vec![
        ("eight".into(), Box::new(eight)),
        ("reference".into(), Box::new(file)),
    ]
}

/// Every controller of `evaluate` on the held-out shapes in every scenario.
fn shapes(reference: &Path, cache: &Path, models: &[PathBuf]) {
    let cache = TuneCache::for_this_program(cache.to_path_buf()).expect("a cache directory");
    for scenario in Scenario::ALL {
        let plain = base(scenario.scored_s());
        let config = scenario.apply(&plain, HOVER_S);
        let pid = PidGains::for_vehicle(&config.vehicle);
        let tuned = dnnctl_lab::tune_cache::tune_cached(
            &plain,
            &pid,
            HOVER_S,
            Some(&cache),
            Runner::silent(),
        )
        .expect("tuned gains");
        for (name, trajectory) in &shapes_of(reference) {
            let fixed = [
                ("PID", Pilot::Pid(pid)),
                ("PID tuned", Pilot::Pid(tuned.pid)),
                ("PID+FF", Pilot::PidFf(pid)),
                ("PID tuned+FF", Pilot::PidPreview(tuned)),
            ];
            for (controller, pilot) in fixed {
                let t = trajectory.as_ref();
                let line = shape_json(&config, scenario, name, t, controller, pilot);
                println!("{}", json!({ "flight": line }));
            }
            for model in models {
                let paper = load(model, Learner::Paper);
                let ff = load(model, Learner::Ff);
                let flown = [
                    ("DNN0", Pilot::Frozen(&paper)),
                    ("DNN", Pilot::Online(&paper)),
                    ("DNN ff", Pilot::Online(&ff)),
                ];
                for (controller, pilot) in flown {
                    let t = trajectory.as_ref();
                    let line = shape_json(&config, scenario, name, t, controller, pilot);
                    println!("{}", json!({"model": model, "flight": line}));
                }
            }
        }
    }
}

fn shape_json(
    config: &SimConfig,
    scenario: Scenario,
    name: &str,
    trajectory: &dyn Trajectory,
    controller: &str,
    pilot: Pilot<'_>,
) -> serde_json::Value {
    let f = fly(config, trajectory, pilot, false).expect("a flight");
    json!({"scenario": scenario.name(), "trajectory": name, "controller": controller,
        "minute_mae_m": minute_mae_m(&f.flight, HOVER_S), "events": f.events,
        "stop": f.flight.stop.to_string()})
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let paths = |from: usize| args[from..].iter().map(PathBuf::from).collect::<Vec<_>>();
    match args.first().map(String::as_str) {
        Some("long") if args.len() > 1 => {
            let (options, models) = long_options(&args[1..]);
            long(&options, &models)
        }
        Some("shapes") if args.len() > 3 => {
            shapes(Path::new(&args[1]), Path::new(&args[2]), &paths(3))
        }
        _ => {
            eprintln!(
                "usage: long_flights long [--duration S] [--scenarios A,B] MODEL... | \
                 long_flights shapes REFERENCE.csv TUNE_CACHE_DIR MODEL..."
            );
            std::process::exit(2);
        }
    }
}
