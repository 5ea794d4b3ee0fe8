//! The CLI's learner options: parsing, defaults and refusals.

use super::*;
use clap::Parser;
use serde_json::{json, Value};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    learner: LearnerArgs,
}

fn cli(flags: &str) -> Settings {
    let args = std::iter::once("dnnctl").chain(flags.split_whitespace());
    Cli::parse_from(args).learner.settings().unwrap()
}

/// The C ABI's and the Python module's settings JSON (`Settings::from_json`) take every
/// `--learner ff` option under its name with the CLI's defaults: one option at a time
/// (the others at their defaults) and all together.
#[test]
fn the_settings_json_is_the_ff_learners_flags() {
    let pairs = [
        ("", "{}"),
        ("--learner ff", r#"{"learner": "ff"}"#),
        (
            "--learner ff --ff-acceleration-rate 0.3",
            r#"{"learner": "ff", "feedforward": {"acceleration_rate": 0.3}}"#,
        ),
        (
            "--learner ff --ff-velocity-rate 0.1",
            r#"{"learner": "ff", "feedforward": {"velocity_rate": 0.1}}"#,
        ),
        (
            "--learner ff --ff-preview 0.25",
            r#"{"learner": "ff", "feedforward": {"preview_s": 0.25}}"#,
        ),
        (
            "--learner ff --ff-leak 0.001",
            r#"{"learner": "ff", "feedforward": {"leak": 0.001}}"#,
        ),
        (
            "--learner ff --ff-weight-bound 1.5",
            r#"{"learner": "ff", "feedforward": {"weight_bound": 1.5}}"#,
        ),
        (
            "--learner ff --ff-velocity-small-m 0.1 --ff-drag-bound 0.05",
            r#"{"learner": "ff", "feedforward": {"velocity_small_m": 0.1, "drag_bound": 0.05}}"#,
        ),
        (
            "--learner ff --ff-velocity-still-m-s 0.2",
            r#"{"learner": "ff", "feedforward": {"velocity_still_m_s": 0.2}}"#,
        ),
        (
            "--learner ff --bias-rate 0.1",
            r#"{"learner": "ff", "bias": {"rate": 0.1}}"#,
        ),
        (
            "--learner ff --bias-bound 0.5 --bias-axes all",
            r#"{"learner": "ff", "bias": {"bound": 0.5, "axes": "all"}}"#,
        ),
        (
            "--learner ff --bias-smoothing-steps 10",
            r#"{"learner": "ff", "bias": {"smoothing_steps": 10}}"#,
        ),
        (
            "--learner ff --bounding dead-zone --dead-zone 0.5",
            r#"{"learner": "ff", "bounding": {"kind": "dead_zone", "radius": 0.5}}"#,
        ),
        (
            "--learner ff --bounding e-modification --alpha 0.2 --leak 0.001",
            r#"{"learner": "ff", "bounding": {"kind": "e_modification"}, "alpha": 0.2,
                "leak": 0.001}"#,
        ),
        (
            "--learner ff --update quasi-newton --window 5 --scales 0.3,0.7 \
             --beyond-range clamp --normalize false --weight-bound inf",
            r#"{"learner": "ff", "rule": {"rule": "quasi_newton", "window": 5},
                "scales": [0.3, 0.7], "beyond_range": "clamp", "normalize": false,
                "weight_bound": "inf"}"#,
        ),
    ];
    for (flags, json) in pairs {
        assert_eq!(cli(flags), Settings::from_json(json).unwrap(), "{flags}");
    }
}

fn options_in_use(args: &[&str]) -> Value {
    let argv = std::iter::once("evaluate").chain(args.iter().copied());
    Cli::try_parse_from(argv)
        .unwrap()
        .learner
        .options_in_use()
        .unwrap()
}

#[test]
fn the_report_shows_the_bias_and_bounding_in_use_given_or_not() {
    let paper = options_in_use(&[]);
    assert_eq!(paper["bounding"], "sigma");
    assert!(paper["bias_rate"].is_null() && paper["dead_zone"].is_null());

    let bias = LearnerConfig::beyond_paper().bias.unwrap();
    let ff = options_in_use(&["--learner", "ff"]);
    assert_eq!(ff["bias_rate"], json!(bias.rate));
    assert_eq!(ff["bias_bound"], json!(bias.bound));
    assert_eq!(ff["bias_smoothing_steps"], json!(bias.smoothing_steps));
    assert!(ff["bias_axes"].is_string() && ff["bounding"].is_string());

    let given = options_in_use(&[
        "--learner",
        "ff",
        "--bounding",
        "dead-zone",
        "--dead-zone",
        "0.5",
        "--bias-axes",
        "all",
        "--bias-rate",
        "0.25",
    ]);
    assert_eq!(given["bounding"], "dead-zone");
    assert_eq!(given["dead_zone"], json!(0.5));
    assert_eq!(given["bias_axes"], "all");
    assert_eq!(given["bias_rate"], json!(0.25));
}
