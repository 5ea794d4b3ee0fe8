//! The headline, guarded: `dnnctl reproduce --quick` from nothing (its own training flights,
//! dataset and DNN0 at the default seed), and on that DNN0 the online DNN beats the PID and
//! DNN0 on each of the paper's three test trajectories with both learners, as
//! `reports/paper/` and `reports/beyond/` say; the learner beyond the paper is also below the
//! PID tuned to the limit on all three. A change that breaks the result the README reports
//! fails here.

use std::collections::BTreeMap;

use serde_json::Value;

use crate::util::*;

#[test]
fn reproduce_gives_the_headline_online_dnn_beats_pid_and_dnn0_on_all_three() {
    let dir = tempdir();
    let d = dir.path();
    ok(dnnctl()
        .args(["--quiet", "reproduce", "--quick", "--logs"])
        .arg(d.join("logs"))
        .arg("--dataset")
        .arg(d.join("dataset.parquet"))
        .arg("--model")
        .arg(d.join("dnn0.json"))
        .arg("--reports")
        .arg(d.join("reports"))
        .arg("--tune-cache")
        .arg(d.join("tuned")));
    // Both evaluations fly the same vehicle: the second read the first's tuned gains, one
    // cache file for both.
    let cached: Vec<_> = std::fs::read_dir(d.join("tuned")).unwrap().collect();
    assert_eq!(cached.len(), 1, "{cached:?}");
    for (name, below_tuned) in [("paper", false), ("beyond", true)] {
        headline(
            &d.join("reports").join(name).join("report.json"),
            below_tuned,
        );
    }
}

/// Asserts the headline on an `evaluate` report; returns its mean MAE per (trajectory,
/// controller), in m.
pub(crate) fn headline(
    report: &std::path::Path,
    below_tuned: bool,
) -> BTreeMap<(String, String), f64> {
    let report: Value = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
    let mut mae: BTreeMap<(String, String), f64> = BTreeMap::new();
    for g in report["groups"].as_array().unwrap() {
        mae.insert(
            (
                g["trajectory"].as_str().unwrap().to_string(),
                g["controller"].as_str().unwrap().to_string(),
            ),
            g["mae_m"]["mean"].as_f64().unwrap(),
        );
    }
    for trajectory in ["slow circle", "fast circle", "square"] {
        let of = |c: &str| mae[&(trajectory.to_string(), c.to_string())];
        let (pid, dnn0, dnn, tuned) = (of("PID"), of("DNN0"), of("DNN"), of("PID tuned"));
        assert!(
            dnn < pid && dnn < dnn0 && (!below_tuned || dnn < tuned),
            "{trajectory}: online DNN {dnn:.3} m, PID {pid:.3} m, DNN0 {dnn0:.3} m, PID tuned \
             {tuned:.3} m"
        );
    }
    mae
}
