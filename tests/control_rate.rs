//! The control rate travels (issue 21, item 3): flights at 50 Hz give a dataset whose
//! manifest says 50 Hz, a model that says 50 Hz and an evaluation that flies it at 50 Hz;
//! a model of another rate (stated, or an older file's assumed 100 Hz) is refused by shadow
//! mode and warned about by `evaluate --control-rate`; logs of two rates are not one dataset.

use std::path::Path;

use serde_json::Value;

use crate::util::*;

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// `fly` for `duration_s` at `rate_hz` into `path`.
fn fly_at(path: &Path, trajectory: &str, plane: &str, rate_hz: &str, duration_s: &str) {
    ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--trajectory",
            trajectory,
            "--plane",
            plane,
        ])
        .args(["--duration", duration_s, "--control-rate", rate_hz, "-o"])
        .arg(path));
}

/// A shadow-mode run of `model` on `log`.
fn shadow(model: &Path, log: &Path, reports: &Path) -> std::process::Output {
    dnnctl()
        .args(["--quiet", "evaluate", "--open-loop", "--name", "shadow"])
        .arg("--model")
        .arg(model)
        .arg("--log")
        .arg(log)
        .arg("--reports")
        .arg(reports)
        .output()
        .unwrap()
}

#[test]
fn a_50_hz_log_gives_a_50_hz_controller() {
    let dir = tempdir();
    let d = dir.path();
    let logs = d.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    fly_at(&logs.join("circle.mcap"), "circle", "xy", "50", "40");
    fly_at(&logs.join("eight.csv"), "eight", "xz", "50", "40");
    let dataset = d.join("ds.parquet");
    ok(dnnctl()
        .args(["--quiet", "ingest", "--samples-per-axis", "1500", "-o"])
        .arg(&dataset)
        .arg(&logs));
    assert_eq!(manifest(&dataset)["control_rate_hz"], 50.0);

    let model = d.join("dnn0.json");
    ok(dnnctl()
        .args(["--quiet", "pretrain", "--max-iters", "40", "--dataset"])
        .arg(&dataset)
        .arg("-o")
        .arg(&model));
    assert_eq!(json(&model)["control_rate_hz"], 50.0);

    // evaluate flies it, and every other controller, at 50 Hz: no option says so.
    let reports = d.join("reports");
    let evaluate = |name: &str, extra: &[&str]| {
        ok(dnnctl()
            .args([
                "evaluate",
                "--json",
                "--name",
                name,
                "--trajectory",
                "circle",
            ])
            .args(["--duration", "10", "--repetitions", "1", "--model"])
            .arg(&model)
            .arg("--reports")
            .arg(&reports)
            .args(extra)
            .arg("--tune-cache")
            .arg(tune_cache()))
    };
    let out = evaluate("at-model-rate", &[]);
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["spec"]["settings"]["control_rate_hz"], 50.0);
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    // Asked for another rate, it flies that one, and says the model's is 50 Hz.
    let out = evaluate("at-100", &["--control-rate", "100"]);
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["spec"]["settings"]["control_rate_hz"], 100.0);
    let err = stderr(&out);
    assert!(
        err.contains("warning: --control-rate 100 Hz") && err.contains("trained at 50 Hz"),
        "{err}"
    );

    // Shadow mode: the 50 Hz model on its own rate's log replays; on a 100 Hz log it is
    // refused, both rates named.
    ok(dnnctl()
        .args(["--quiet", "evaluate", "--open-loop", "--name", "own"])
        .arg("--model")
        .arg(&model)
        .arg("--log")
        .arg(logs.join("circle.mcap"))
        .arg("--reports")
        .arg(&reports));
    let log_100 = d.join("circle_100.mcap");
    fly_at(&log_100, "circle", "xy", "100", "10");
    let out = shadow(&model, &log_100, &reports);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("shadow mode refuses") && err.contains("circle_100.mcap"),
        "{err}"
    );
    assert!(
        err.contains("trained at 50 Hz") && err.contains("run at 100 Hz"),
        "{err}"
    );
    assert!(!reports.join("shadow").exists());

    // A 100 Hz model on the 50 Hz log: stated, or an older file's assumed rate.
    let mut m = json(&model);
    m["control_rate_hz"] = 100.0.into();
    let stated = d.join("stated_100.json");
    std::fs::write(&stated, serde_json::to_vec(&m).unwrap()).unwrap();
    m.as_object_mut().unwrap().remove("control_rate_hz");
    let old = d.join("old.json");
    std::fs::write(&old, serde_json::to_vec(&m).unwrap()).unwrap();
    for (model, said) in [
        (&stated, "100 Hz (its control_rate_hz)"),
        (&old, "100 Hz (the paper's, assumed"),
    ] {
        let out = shadow(model, &logs.join("circle.mcap"), &reports);
        assert!(!out.status.success());
        let err = stderr(&out);
        assert!(err.contains(said) && err.contains("run at 50 Hz"), "{err}");
    }

    // Logs of two rates are not one dataset: the error names the odd log and both rates.
    std::fs::rename(&log_100, logs.join("circle_100.mcap")).unwrap();
    let out = fails(
        dnnctl()
            .args(["--quiet", "ingest", "--samples-per-axis", "1500", "-o"])
            .arg(d.join("mixed.parquet"))
            .arg(&logs),
    );
    let err = stderr(&out);
    assert!(
        err.contains("circle_100.mcap") && err.contains("100 Hz") && err.contains("50 Hz"),
        "{err}"
    );
    assert!(!d.join("mixed.parquet").exists());
}
