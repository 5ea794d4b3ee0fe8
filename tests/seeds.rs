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
