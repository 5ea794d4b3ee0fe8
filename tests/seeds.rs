//! `dnnctl seeds`, end to end on a small DNN0: the study's table agrees with its own counts
//! and with the report it writes beside it, and bad options or a missing model are refused
//! before any flight with a message naming them.

use serde_json::Value;

use crate::util::*;

#[test]
fn a_small_study_counts_what_its_table_says() {
    let dir = tempdir();
    let d = dir.path();
    let dataset = small_dataset(d);
    let models: Vec<_> = [0, 1]
        .map(|s| {
            let m = d.join(format!("dnn0-seed{s}.json"));
            ok(dnnctl()
                .args(["--quiet", "pretrain", "--max-iters", "30", "--seed"])
                .arg(s.to_string())
                .arg("--dataset")
                .arg(&dataset)
                .arg("-o")
                .arg(&m));
            m
        })
        .to_vec();
    let out = ok(dnnctl()
        .args([
            "--quiet",
            "seeds",
            "--json",
            "--repetitions",
            "1",
            "--duration",
            "20",
        ])
        .args(["--pid-tuned-xy", "0.09,0.7", "--name", "study", "--reports"])
        .arg(d.join("reports"))
        .arg("--models")
        .args(&models));
    let study: Value = serde_json::from_slice(&out.stdout).unwrap();
    let seeds = study["seeds"].as_array().unwrap();
    assert_eq!(seeds.len(), 2);
    assert_eq!(seeds[0]["model"], "dnn0-seed0");
    let pid = study["reference_mae_m"]["PID"].as_array().unwrap();
    for learner in ["DNN", "DNN ff"] {
        let wins = seeds
            .iter()
            .filter(|s| {
                (0..3).all(|t| {
                    let m = s["mae_m"][learner][t].as_f64().unwrap_or(f64::INFINITY);
                    m < pid[t].as_f64().unwrap() && m < s["mae_m"]["DNN0"][t].as_f64().unwrap()
                })
            })
            .count();
        assert_eq!(
            study["beat_pid_and_dnn0"][learner], wins as u64,
            "{learner}"
        );
    }
    let report = d.join("reports/study");
    for f in [
        "seeds.md",
        "seeds.json",
        "report.md",
        "report.json",
        "mae-box.svg",
    ] {
        assert!(report.join(f).is_file(), "{f} missing");
    }
    let md = std::fs::read_to_string(report.join("seeds.md")).unwrap();
    assert!(md.contains("| dnn0-seed1 |"), "{md}");
}

#[test]
fn bad_study_options_and_missing_models_are_refused() {
    let dir = tempdir();
    let d = dir.path();
    let missing = d.join("nope.json");
    let cases: [(&[&str], &str); 5] = [
        (&["--pid-tuned-xy", "0.1"], "--pid-tuned-xy"),
        // Both learners are flown: a --learner would be ignored.
        (
            &["--learner", "paper", "--ff-leak", "0.1"],
            "--learner paper: seeds flies both learners",
        ),
        (
            &["--learner", "ff"],
            "--learner ff: seeds flies both learners",
        ),
        (&["--ff-preview", "5"], "--ff-preview"),
        (&["--ff-acceleration-rate", "nan"], "--ff-acceleration-rate"),
    ];
    for (extra, expected) in cases {
        let out = fails(
            dnnctl()
                .args(["--quiet", "seeds", "--reports"])
                .arg(d)
                .args(extra)
                .arg("--models")
                .arg(&missing),
        );
        let err = stderr(&out);
        assert!(err.contains(expected), "{extra:?}: {err}");
    }
    let out = fails(
        dnnctl()
            .args([
                "--quiet",
                "seeds",
                "--pid-tuned-xy",
                "0.09,0.7",
                "--reports",
            ])
            .arg(d)
            .arg("--models")
            .arg(&missing),
    );
    let err = stderr(&out);
    assert!(err.contains("nope.json"), "{err}");
    assert!(!d.join("seeds").exists(), "nothing written");
}

/// The robustness study on one small DNN0 in two scenarios: its table has a row per scenario
/// and trajectory with every controller, the payload step's three minutes and two return
/// times (also where the flight did not finish, as `-`; this weak DNN0's learners may leave
/// the box), its figure, and refuses an unknown scenario before any flight.
#[test]
fn a_small_robustness_study_tabulates_every_scenario_and_controller() {
    let dir = tempdir();
    let d = dir.path();
    let dataset = small_dataset(d);
    let model = d.join("dnn0-seed0.json");
    ok(dnnctl()
        .args(["--quiet", "pretrain", "--max-iters", "30", "--seed", "0"])
        .arg("--dataset")
        .arg(&dataset)
        .arg("-o")
        .arg(&model));
    let out = fails(
        dnnctl()
            .args([
                "--quiet",
                "seeds",
                "--scenarios",
                "wind-3,wind-2",
                "--reports",
            ])
            .arg(d.join("reports"))
            .arg("--models")
            .arg(&model),
    );
    assert!(
        stderr(&out).contains("--scenario wind-2: no such scenario"),
        "{}",
        stderr(&out)
    );
    let out = ok(dnnctl()
        .args(["--quiet", "seeds", "--json", "--repetitions", "1"])
        .args([
            "--scenarios",
            "payload-step,wind-3",
            "--pid-tuned-xy",
            "0.09,0.7",
        ])
        .args(["--name", "robust", "--reports"])
        .arg(d.join("reports"))
        .arg("--models")
        .arg(&model));
    let table: Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for r in rows {
        let cells = r["cells"].as_array().unwrap();
        assert_eq!(cells.len(), 7, "{r}");
        let payload = r["scenario"] == "payload-step";
        for c in cells {
            assert_eq!(c["flights"], 1, "{c}");
            let minutes = c["minute_mae_mean_m"].as_array().unwrap();
            assert_eq!(minutes.len(), if payload { 3 } else { 2 }, "{c}");
            assert_eq!(
                c["return_mean_s"].as_array().unwrap().len(),
                if payload { 2 } else { 0 },
                "{c}"
            );
        }
    }
    // The payload weighs on the PID in the second minute.
    let pid_minutes = &rows[1]["cells"][0]["minute_mae_mean_m"];
    assert_eq!(rows[1]["trajectory"], "fast circle");
    assert!(
        pid_minutes[1].as_f64().unwrap() > pid_minutes[0].as_f64().unwrap(),
        "{pid_minutes}"
    );
    let report = d.join("reports/robust");
    for f in ["robustness.md", "robustness.json", "payload-step.svg"] {
        assert!(report.join(f).is_file(), "{f} missing");
    }
    let md = std::fs::read_to_string(report.join("robustness.md")).unwrap();
    assert!(md.contains("| wind-3 | square |"), "{md}");
    assert!(md.contains("## Payload step: time to return"), "{md}");
}
