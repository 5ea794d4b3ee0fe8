//! Tests that `dnnctl evaluate` never loses a report to one controller: with no tuned gains
//! the report stands without the two tuned rows and says why; `--log` scores the log's own
//! duration unless `--duration` is given.

use std::fs;
use std::path::Path;

use serde_json::Value;

use crate::util::*;

/// `evaluate --quiet --repetitions 1` with the test model into `reports/name`, the tuned
/// rows from the test binary's cache.
fn evaluate_cmd(reports: &Path, name: &str, extra: &[&str]) -> std::process::Command {
    let mut cmd = dnnctl();
    cmd.args(["--quiet", "evaluate", "--repetitions", "1"])
        .args(["--name", name, "--model"])
        .arg(model())
        .arg("--reports")
        .arg(reports)
        .args(extra);
    cached(&mut cmd);
    cmd
}

/// [`evaluate_cmd`] with `--json`: the report.
fn evaluate_once(reports: &Path, name: &str, extra: &[&str]) -> Value {
    let out = ok(&mut evaluate_cmd(
        reports,
        name,
        &[&["--json"], extra].concat(),
    ));
    serde_json::from_slice(&out.stdout).expect("evaluate --json prints the report")
}

fn controllers(report: &Value) -> Vec<String> {
    report["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["controller"].as_str().unwrap().to_string())
        .collect()
}

/// A 3 kg payload picked up at 2.5 s: every training flight of the tuning grid (180 s)
/// crashes, so no gains of the grid finish (on main: the whole evaluation fails, "no PID
/// gains of the search grid finished the training flights"); the flight evaluated ends at
/// 3 s, before the vehicle comes down. The report is written with every other row, and its
/// notes say why the tuned rows are missing.
#[test]
fn a_grid_without_stable_gains_leaves_every_other_row_standing() {
    let dir = tempdir();
    let r = evaluate_once(
        dir.path(),
        "untuned",
        &[
            "--trajectory",
            "circle",
            "--hover",
            "2",
            "--duration",
            "1",
            "--payload",
            "2.5,3",
        ],
    );
    assert_eq!(
        controllers(&r),
        ["PID", "DNN0", "DNN", "PID+FF"],
        "{:#}",
        r["groups"]
    );
    assert!(r["spec"]["settings"]["pid_tuned_gains"].is_null());
    let md = fs::read_to_string(dir.path().join("untuned/report.md")).unwrap();
    assert!(md.contains("PID tuned and PID tuned+FF: not flown. No PID gains of the search grid finished the training flights"), "{md}");
}

/// `--log` without `--duration` scores the log's reference as long as it lasts after the
/// hover (a 30 s log, 2 s of hover: 27.99 s; on main 120 s whatever the log); `--duration`
/// still says otherwise; a log no longer than the hover is refused, naming the log.
#[test]
fn evaluate_log_flies_the_logs_own_duration() {
    let dir = tempdir();
    let log = dir.path().join("l30.mcap");
    fly_to(&log, &["--trajectory", "eight"]);
    let l = log.to_str().unwrap();
    let scored = |r: &Value| number(&r["spec"]["settings"]["scored_duration_s"]);
    let own = evaluate_once(dir.path(), "own", &["--log", l, "--hover", "2"]);
    assert!((scored(&own) - 27.99).abs() < 0.011, "{}", scored(&own));
    let told = evaluate_once(
        dir.path(),
        "told",
        &["--log", l, "--hover", "2", "--duration", "3"],
    );
    assert_eq!(scored(&told), 3.0);
    let out = fails(&mut evaluate_cmd(
        dir.path(),
        "long",
        &["--log", l, "--hover", "35"],
    ));
    let e = stderr(&out);
    assert!(
        e.contains("l30.mcap") && e.contains("give --duration"),
        "{e}"
    );
    assert!(!dir.path().join("long").exists());
}
