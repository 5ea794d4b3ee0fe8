//! The headline, guarded: `dnnctl reproduce --quick` from nothing (its own training flights,
//! dataset and DNN0 at the default seed), and on that DNN0 the online DNN beats the PID and
//! DNN0 on each of the paper's three test trajectories with both learners, as
//! `reports/paper/` and `reports/beyond/` say; the learner beyond the paper is also below the
//! PID tuned to the limit on all three. A change that breaks the result the README reports
//! fails here. Also: the flights `beyond` has in common with `paper` (every row but the
//! online DNN) are flown once and shared, and its report is the one `evaluate` writes alone,
//! to the bit but for the compute times.

use std::collections::BTreeMap;

use serde_json::Value;

use crate::util::*;

#[test]
fn reproduce_gives_the_headline_online_dnn_beats_pid_and_dnn0_on_all_three() {
    let dir = tempdir();
    let d = dir.path();
    let out = ok(dnnctl()
        .args(["--quiet", "reproduce", "--quick", "--json", "--logs"])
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
    shared_as_flown_alone(d, &out.stdout);
}

/// `reproduce --json`: each step's CPU time, and `beyond` reusing `paper`'s flights of the
/// four PID rows (3 trajectories x 5 repetitions x 4, but the PID flight of the DNN0 figure,
/// which is flown again: 59; `paper` keeps those and its 15 DNN0 flights, `beyond` its own 15
/// DNN0 flights, with the other learner's settings: 89 kept); its report equal to
/// `evaluate`'s alone but for the compute times.
fn shared_as_flown_alone(d: &std::path::Path, stdout: &[u8]) {
    let timings: Value = serde_json::from_slice(stdout).unwrap();
    let steps = timings["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 5, "{timings}");
    let pretrain = &steps[2];
    assert!(pretrain["step"].as_str().unwrap().contains(" pretrain "));
    assert!(pretrain["cpu_s"].as_f64().unwrap() > 0.1, "{timings}");
    assert_eq!(timings["shared_flights"], 89, "{timings}");
    assert_eq!(timings["reused_flights"], 59, "{timings}");
    ok(dnnctl()
        .args(["--quiet", "evaluate", "--learner", "ff", "--name", "beyond"])
        .arg("--model")
        .arg(d.join("dnn0.json"))
        .arg("--reports")
        .arg(d.join("alone"))
        .arg("--tune-cache")
        .arg(d.join("tuned")));
    let report = |dir: &str| {
        let path = d.join(dir).join("beyond").join("report.json");
        let mut v: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        without_compute_times(&mut v);
        v
    };
    assert!(report("reports") == report("alone"));
}

/// `v` without its `compute` members (the controllers' times per step, which no two runs
/// share).
fn without_compute_times(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.remove("compute");
            m.values_mut().for_each(without_compute_times);
        }
        Value::Array(a) => a.iter_mut().for_each(without_compute_times),
        _ => {}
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
