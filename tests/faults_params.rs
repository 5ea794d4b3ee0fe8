//! Issue 9's parameter faults, end to end: every bad option is refused before any work with
//! a message naming the option and its valid range (no panic, nothing written, nothing
//! flown), huge values are refused instead of aborting on allocation, `evaluate` finishes
//! on short and early-stopping flights (it hung), and a model file with absurd weights is
//! refused. Every run has a watchdog, so a regression fails instead of hanging the suite.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use crate::util::*;

/// The watchdog of a refused command: past it the command is killed and counted as hung. A
/// hang detector, not a timing: a refusal takes milliseconds, and a loaded machine must not
/// fail the test (that nothing was flown or written is checked on the files).
const REFUSED_WITHIN: Duration = Duration::from_secs(300);
/// The watchdog of a short evaluation (it hung for ever before issue 9); about 10 s alone,
/// minutes beside the other test binaries on two loaded cores.
const EVALUATE_WITHIN: Duration = Duration::from_secs(1200);

/// A small DNN0 (two short flights, 3000 samples, 30 iterations), made once per run (also
/// used by `faults_paths`).
pub fn model() -> PathBuf {
    static MODEL: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            let dir = tempdir();
            let dataset = small_dataset(dir.path());
            let model = dir.path().join("dnn0.json");
            ok(dnnctl()
                .args(["--quiet", "pretrain", "--max-iters", "30", "--dataset"])
                .arg(&dataset)
                .arg("-o")
                .arg(&model));
            (dir, model)
        })
        .1
        .clone()
}

/// Runs `dnnctl <args>` and checks it is refused the way issue 9 asks: non-zero exit 2 (not
/// an abort or a panic), quickly, with every `expected` text in its message.
fn refused(args: &[&str], expected: &[&str]) -> String {
    let mut cmd = dnnctl();
    cmd.args(args);
    let (out, _) = run_within(&mut cmd, REFUSED_WITHIN);
    let err = stderr(&out);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: {}\n{err}",
        out.status
    );
    for e in expected {
        assert!(err.contains(e), "{args:?}: expected {e:?} in:\n{err}");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    err
}

/// Each case (its options after `prefix`) refused by [`refused`], and `output` not written.
fn refuse_each(prefix: &[&str], cases: &[(&[&str], &[&str])], output: &Path) {
    for (args, expected) in cases {
        let mut all = prefix.to_vec();
        all.extend_from_slice(args);
        refused(&all, expected);
        assert!(
            !output.exists(),
            "{args:?}: {} was written",
            output.display()
        );
    }
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn bad_fly_options_are_refused_before_flying() {
    let dir = tempdir();
    let out = dir.path().join("out.mcap");
    let o = s(&out);
    let cases: &[(&[&str], &[&str])] = &[
        // Issue 9, defect 9: this aborted on a 13 TB allocation.
        (&["--duration", "1e9"], &["--duration", "(0, 1800] s"]),
        (&["--duration", "20000"], &["--duration", "(0, 1800] s"]),
        (&["--duration", "NaN"], &["--duration", "(0, 1800] s"]),
        (&["--duration", "-5"], &["--duration", "(0, 1800] s"]),
        (&["--latency", "5"], &["--latency", "[0, 2] s"]),
        (&["--latency", "NaN"], &["--latency", "[0, 2] s"]),
        (
            &["--control-rate", "300"],
            &["--control-rate", "divide the physics rate"],
        ),
        (
            &["--control-rate", "0"],
            &["--control-rate", "(0, 1000] Hz"],
        ),
        (
            &["--physics-rate", "1e12"],
            &["--physics-rate", "(0, 10000] Hz"],
        ),
        (&["--mocap-rate", "1e6"], &["--mocap-rate", "(0, 1000] Hz"]),
        (
            &["--position-noise", "-1"],
            &["--position-noise", "[0, 1] m"],
        ),
        (
            &["--position-noise", "inf"],
            &["--position-noise", "[0, 1] m"],
        ),
        (&["--drag", "NaN"], &["--drag", "[0, 10] N s/m"]),
        (&["--wind", "1e300,0,0"], &["--wind", "[-30, 30] m/s"]),
        (&["--gusts", "-1"], &["--gusts", "[0, 10] m/s"]),
        (&["--mass-factor", "NaN"], &["--mass-factor", "(0, 1.9]"]),
        (&["--mass-factor", "5"], &["--mass-factor", "(0, 1.9]"]),
        (&["--payload", "10,1e9"], &["--payload", "[0, 10] kg"]),
        (
            &["--payload", "10,0.1,5"],
            &["--payload", "after the payload's pick-up"],
        ),
        (
            &["--payload", "10,0.1,5,6"],
            &["--payload", "time_s,mass_kg,drop_s"],
        ),
        (&["--pid-xy", "1e9,0,0"], &["--pid-xy", "[0, 1000]"]),
        (&["--pid-z", "NaN,0,0"], &["--pid-z", "[0, 1000]"]),
        (&["--radius", "0"], &["--radius", "(0, 100] m"]),
        (&["--radius", "1e300"], &["--radius", "(0, 100] m"]),
        (&["--speed", "-1"], &["--speed", "(0, 50] m/s"]),
        (
            &["--size", "NaN", "--trajectory", "eight"],
            &["--size", "(0, 100] m"],
        ),
        (
            &["--side", "inf", "--trajectory", "square"],
            &["--side", "(0, 100] m"],
        ),
        (&["--hover", "1e9"], &["--hover", "[0, 1800] s"]),
        (&["--centre", "0,0,1e9"], &["--centre", "[-1000, 1000] m"]),
    ];
    refuse_each(&["fly", "-o", &o], cases, &out);
    // --training-set flies its own durations, but the options are still checked first.
    let set = dir.path().join("set");
    refused(
        &["fly", "--training-set", "-o", &s(&set), "--hover=-1"],
        &["--hover", "[0, 1800] s"],
    );
    assert!(!set.exists());
}

#[test]
fn bad_evaluate_options_are_refused_before_flying() {
    let dir = tempdir();
    let reports = dir.path().join("reports");
    let r = s(&reports);
    // A model that does not exist: an option checked after reading it (or after flying the
    // PID tuning, as --learning-rate -1 was) would give another message.
    let missing = s(&dir.path().join("missing.json"));
    let cases: &[(&[&str], &[&str])] = &[
        (&["--learning-rate", "NaN"], &["--learning-rate", "0 to 1"]),
        (&["--learning-rate=-1"], &["--learning-rate", "0 to 1"]),
        (&["--alpha", "NaN"], &["--alpha", "0 to 1"]),
        (&["--alpha=-1"], &["--alpha", "0 to 1"]),
        (&["--alpha", "1e9"], &["--alpha", "0 to 1"]),
        (&["--leak", "2"], &["--leak", "0 to 1"]),
        (
            &["--weight-bound", "0"],
            &["--weight-bound", "greater than 0"],
        ),
        (
            &["--weight-bound=-1"],
            &["--weight-bound", "greater than 0"],
        ),
        (
            &["--gradient-steps", "0"],
            &["--gradient-steps", "1 to 100"],
        ),
        (&["--window", "0"], &["--window", "1 to 1000"]),
        (
            &["--window", "0", "--update", "quasi-newton"],
            &["--window", "1 to 1000"],
        ),
        (&["--scales", "1e300,1"], &["--scales", "(0, 100]"]),
        (&["--bias-rate", "2"], &["--bias-rate", "0 to 1"]),
        (&["--bias-rate", "NaN"], &["--bias-rate", "0 to 1"]),
        (&["--bias-bound", "0"], &["--bias-bound", "greater than 0"]),
        (
            &["--learner", "ff", "--bias-bound", "1.5"],
            &["--bias-bound", "at most 1"],
        ),
        (
            &["--bounding", "dead-zone", "--dead-zone=-1"],
            &["--dead-zone", "0 or more"],
        ),
        (
            &["--bounding", "projection", "--weight-bound", "inf"],
            &["--weight-bound", "finite with the projection"],
        ),
        (&["--repetitions", "0"], &["--repetitions", "1 to 1000"]),
        (
            &["--repetitions", "4000000000"],
            &["--repetitions", "1 to 1000"],
        ),
        (&["--duration", "1e9"], &["--duration", "(0, 1800] s"]),
        // The scored time plus the hover is the flight.
        (
            &["--duration", "1800"],
            &["--duration", "--hover", "1800 s"],
        ),
        (&["--duration", "NaN"], &["--duration", "(0, 1800] s"]),
        // Every flight's trace is held for the report: 15,000 flights of 125 s are too many.
        (
            &["--repetitions", "1000"],
            &["--repetitions", "--duration", "at most 20 million"],
        ),
        (&["--mass-factor", "-1"], &["--mass-factor", "(0, 1.9]"]),
        (&["--hover", "NaN"], &["--hover", "[0, 1800] s"]),
        (
            &["--radius", "-1", "--trajectory", "circle"],
            &["--radius", "(0, 100] m"],
        ),
        // --log replays the log's reference: a trajectory beside it would be ignored.
        (
            &["--log", "x.mcap", "--trajectory", "circle"],
            &["--log", "--trajectory", "cannot be used with"],
        ),
        (
            &["--log", "x.mcap", "--reference", "r.csv"],
            &["--log", "--reference", "cannot be used with"],
        ),
    ];
    refuse_each(
        &[
            "evaluate",
            "--reports",
            &r,
            "--name",
            "e",
            "--model",
            &missing,
        ],
        cases,
        &reports,
    );
}

#[test]
fn bad_pretrain_and_ingest_options_are_refused_before_reading() {
    let dir = tempdir();
    let model = dir.path().join("m.json");
    let m = s(&model);
    // A dataset that does not exist: an option checked after reading it would fail on that.
    let missing = s(&dir.path().join("missing.parquet"));
    let cases: &[(&[&str], &[&str])] = &[
        // Issue 9: this wrote an untrained model.
        (
            &["--max-iters", "0", "--random-search-iters", "0"],
            &["--max-iters", "1 to 1000000"],
        ),
        (
            &["--max-iters", "1000000000000"],
            &["--max-iters", "1 to 1000000"],
        ),
        (
            &["--random-search-iters", "100000000000"],
            &["--random-search-iters", "0 to 1000000"],
        ),
        (
            &["--tilt-limit-deg", "1000"],
            &["--tilt-limit-deg", "(0, 60] degrees"],
        ),
        (
            &["--tilt-limit-deg", "NaN"],
            &["--tilt-limit-deg", "(0, 60] degrees"],
        ),
        (&["--vz-limit", "0"], &["--vz-limit", "(0, 10] m/s"]),
        (
            &["--fuzzy-e-scale", "inf"],
            &["--fuzzy-e-scale", "(0, 100] m"],
        ),
        (
            &["--fuzzy-edot-scale=-1"],
            &["--fuzzy-edot-scale", "(0, 100] m/s"],
        ),
        (&["--l2", "NaN"], &["--l2", "[0, 1000]"]),
        (&["--l2=-1"], &["--l2", "[0, 1000]"]),
        (
            &["--validation-fraction", "1"],
            &["--validation-fraction", "[0, 1)"],
        ),
        (&["--tol-grad", "NaN"], &["--tol-grad", "finite and >= 0"]),
        (
            &["--time-limit-s", "1e30"],
            &["--time-limit-s", "(0, 604800] s"],
        ),
        (
            &["--time-limit-s", "0"],
            &["--time-limit-s", "(0, 604800] s"],
        ),
        (
            &["--optimizer", "lbfgs", "--lbfgs-memory", "0"],
            &["--lbfgs-memory", "1 to 100"],
        ),
        (
            &["--lbfgs-memory", "1000000000"],
            &["--lbfgs-memory", "1 to 100"],
        ),
        (&["--hidden", "6,0"], &["--hidden", "at least one neuron"]),
        (
            &["--hidden", "100,100"],
            &["--hidden", "at most 6000 parameters for BFGS"],
        ),
        (
            &["--hidden", "4096,4096", "--optimizer", "lbfgs"],
            &["--hidden", "at most 100000 parameters"],
        ),
        (&["--jobs", "7"], &["--jobs", "0 to 3"]),
        (&["--threads", "100000"], &["--threads", "0 to 1024"]),
    ];
    refuse_each(
        &["pretrain", "--dataset", &missing, "-o", &m],
        cases,
        &model,
    );

    let dataset = dir.path().join("d.parquet");
    let d = s(&dataset);
    for n in ["0", "1000000000000"] {
        refused(
            &["ingest", "--samples-per-axis", n, "-o", &d, "."],
            &["--samples-per-axis", "1 to 100000000"],
        );
        assert!(!dataset.exists());
    }
}

/// Issue 9, defect 10: evaluate's --duration is the scored time after the hover, and its
/// help must say so (it said "including the initial hover", which is fly's meaning).
#[test]
fn evaluate_duration_help_says_what_it_is() {
    let out = ok(dnnctl().args(["evaluate", "--help"]));
    let help = String::from_utf8_lossy(&out.stdout).into_owned();
    let line = help
        .lines()
        .skip_while(|l| !l.contains("--duration"))
        .take(3)
        .collect::<Vec<_>>()
        .join(" ");
    assert!(line.contains("after the hover"), "{line}");
    assert!(!line.contains("including the initial hover"), "{line}");
    let out = ok(dnnctl().args(["fly", "--help"]));
    let help = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(help.contains("including the initial hover"), "{help}");
}

fn evaluate_within(reports: &Path, name: &str, args: &[&str]) -> (std::process::Output, String) {
    let mut cmd = dnnctl();
    cmd.args(["--quiet", "evaluate", "--repetitions", "1", "--name", name])
        .arg("--model")
        .arg(model())
        .arg("--reports")
        .arg(reports)
        .args(args);
    let (out, _) = run_within(cached(&mut cmd), EVALUATE_WITHIN);
    assert!(
        out.status.success(),
        "{args:?}: {}\n{}",
        out.status,
        stderr(&out)
    );
    let md = fs::read_to_string(reports.join(name).join("report.md")).expect("report.md");
    (out, md)
}

/// Issue 9, defect 4: `evaluate --duration 10` hung at 100 % CPU: the DNN0-against-PID
/// figure's window (20-30 s) held no sample, and plotters never finished laying out an axis
/// over an empty (infinite) range.
#[test]
fn a_short_evaluation_finishes() {
    let dir = tempdir();
    for duration in ["10", "1"] {
        let name = format!("short-{duration}");
        let (_, md) = evaluate_within(
            dir.path(),
            &name,
            &["--trajectory", "circle", "--duration", duration],
        );
        assert!(md.contains("PID"), "{md}");
        assert!(dir.path().join(&name).join("dnn0-vs-pid.svg").exists());
    }
}

/// Issue 9, defect 4: a flight that stops early (a reference stepping 1 km away leaves the
/// flight box) hung evaluate the same way; now the report is written and says which flights
/// stopped early and why.
#[test]
fn an_early_stopping_flight_is_reported_not_hung() {
    let dir = tempdir();
    let reference = dir.path().join("step.csv");
    let mut csv = String::from("t_s,x_m,y_m,z_m\n");
    for k in 0..=40 {
        let x = if k < 8 { 0.0 } else { 1000.0 };
        csv.push_str(&format!("{k},{x},0,2\n"));
    }
    fs::write(&reference, csv).unwrap();
    let (out, md) = evaluate_within(
        dir.path(),
        "step",
        &["--reference", &s(&reference), "--duration", "30"],
    );
    assert!(md.contains("stopped: left flight box"), "{md}");
    for c in ["PID", "DNN0", "DNN"] {
        let finding =
            format!("**{c}** on the step (repetition 1, seed 1) stopped early: left flight box");
        assert!(md.contains(&finding), "{finding:?} in:\n{md}");
    }
    let err = stderr(&out);
    assert!(err.contains("left the flight box at t ="), "{err}");
}

/// Issue 9, defect 10: weights of 1e308 (or any absurd magnitude) were flown without a word;
/// the loader names the file, axis, layer and index.
#[test]
fn a_model_with_absurd_weights_is_refused() {
    let dir = tempdir();
    let text = fs::read_to_string(model()).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (value, name) in [(1e308, "huge"), (-3e7, "large")] {
        json["axes"][1]["layers"][0]["weights"][2][4] = serde_json::json!(value);
        let path = dir.path().join(format!("{name}.json"));
        fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
        let reports = dir.path().join("reports");
        refused(
            &[
                "evaluate",
                "--model",
                &s(&path),
                "--reports",
                &s(&reports),
                "--duration",
                "5",
            ],
            &[
                &format!("{name}.json"),
                "axis y",
                "layer 0",
                "weights[2][4]",
                "at most 1000000 in magnitude",
            ],
        );
        assert!(!reports.exists());
    }
    // Non-finite numbers are not JSON; one too large for a double is refused as unreadable.
    let path = dir.path().join("overflow.json");
    fs::write(
        &path,
        text.replacen("\"biases\": [", "\"biases\": [1e999, ", 1),
    )
    .unwrap();
    refused(
        &["evaluate", "--model", &s(&path), "--duration", "5"],
        &["overflow.json"],
    );
}
