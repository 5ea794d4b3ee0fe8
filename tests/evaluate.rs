//! Tests of `dnnctl evaluate` (and the chain before it): a small DNN0 made once through the
//! real `fly --training-set`, `ingest` and `pretrain`, then evaluations that must be complete,
//! reproducible and honest about bad input.

use std::fs;

use serde_json::Value;

use crate::util::*;

fn evaluate(reports: &std::path::Path, name: &str, extra: &[&str]) -> Value {
    evaluate_n(reports, name, 2, extra)
}

/// `evaluate --json` of the test model for 30 s into `reports/name`, the tuned rows read
/// from the test binary's cache ([`tune_cache`]: searched once per binary).
fn evaluate_n(reports: &std::path::Path, name: &str, repetitions: u32, extra: &[&str]) -> Value {
    let cache = tune_cache().to_str().expect("a UTF-8 temporary directory");
    let extra = [extra, &["--tune-cache", cache]].concat();
    evaluate_searching(reports, name, repetitions, &extra)
}

/// [`evaluate_n`] that searches the tuned rows itself or in its own `--tune-cache` (the
/// tests of the search and of the cache).
fn evaluate_searching(
    reports: &std::path::Path,
    name: &str,
    repetitions: u32,
    extra: &[&str],
) -> Value {
    let out = ok(dnnctl()
        .args([
            "--quiet",
            "evaluate",
            "--json",
            "--duration",
            "30",
            "--name",
            name,
            "--repetitions",
            &repetitions.to_string(),
            "--model",
        ])
        .arg(model())
        .arg("--reports")
        .arg(reports)
        .args(extra));
    serde_json::from_slice(&out.stdout).expect("evaluate --json prints the report")
}

fn mae_table(report: &Value) -> Vec<(String, String, f64)> {
    report["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            (
                g["trajectory"].as_str().unwrap().to_string(),
                g["controller"].as_str().unwrap().to_string(),
                g["mae_m"]["mean"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_paper_test_set_gives_every_controller_on_every_trajectory_reproducibly() {
    let dir = tempdir();
    let a = evaluate(dir.path(), "a", &[]);
    let table = mae_table(&a);
    for t in ["slow circle", "fast circle", "square"] {
        for c in ["PID", "DNN0", "DNN", "PID tuned", "PID+FF", "PID tuned+FF"] {
            let m = table
                .iter()
                .find(|(tt, cc, _)| tt == t && cc == c)
                .map(|x| x.2);
            let m = m.unwrap_or_else(|| panic!("no {c} on {t}: {table:?}"));
            assert!(m.is_finite() && m > 0.0 && m < 1.5, "{c} on {t}: {m}");
        }
    }
    let report_dir = dir.path().join("a");
    let md = fs::read_to_string(report_dir.join("report.md")).unwrap();
    assert!(
        md.contains("slow circle") && md.contains("0.241"),
        "the paper's numbers are beside ours"
    );
    let svgs = fs::read_dir(&report_dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert!(svgs >= 10, "{svgs} figures");
    // Same seeds, same numbers.
    let b = evaluate(dir.path(), "b", &[]);
    assert_eq!(table, mae_table(&b));
    // The feed-forward reference is much better than the plain PID on the circles.
    let get = |t: &str, c: &str| {
        table
            .iter()
            .find(|(tt, cc, _)| tt == t && cc == c)
            .unwrap()
            .2
    };
    assert!(get("slow circle", "PID+FF") < 0.5 * get("slow circle", "PID"));
}

#[test]
fn a_heavier_vehicle_in_wind_does_not_diverge() {
    let dir = tempdir();
    let r = evaluate(
        dir.path(),
        "mismatch",
        &[
            "--mass-factor",
            "1.3",
            "--wind",
            "1,0,0",
            "--trajectory",
            "circle",
            "--speed",
            "1",
        ],
    );
    for (t, c, m) in mae_table(&r) {
        assert!(m < 1.0, "{c} on {t}: {m}");
    }
    let md = fs::read_to_string(dir.path().join("mismatch/report.md")).unwrap();
    assert!(!md.contains("stopped:"), "a flight did not finish:\n{md}");
}

/// `PID tuned+FF` is tuned on the training flights only: other test trajectories (and another
/// number of repetitions) leave its gains and preview as they were, and they are in the report.
#[test]
fn the_tuned_feed_forward_row_is_tuned_on_the_training_flights_only() {
    let dir = tempdir();
    let hover = evaluate_searching(dir.path(), "hover", 1, &["--trajectory", "hover"]);
    let circle = evaluate_searching(
        dir.path(),
        "circle",
        2,
        &["--trajectory", "circle", "--speed", "1.5"],
    );
    for key in ["pid_tuned_ff", "pid_tuned_gains"] {
        let a = &hover["spec"]["settings"][key];
        assert!(
            a.is_object(),
            "{key} missing: {}",
            hover["spec"]["settings"]
        );
        assert_eq!(a, &circle["spec"]["settings"][key], "{key}");
    }
    let ff = &circle["spec"]["settings"]["pid_tuned_ff"];
    for field in ["acceleration_gain", "velocity_gain", "preview_s"] {
        assert!(ff[field].as_f64().is_some(), "{field}: {ff}");
    }
    // The row flies, and on a fast circle the reference ahead pays: below the PID tuned.
    let table = mae_table(&circle);
    let get = |c: &str| table.iter().find(|(_, cc, _)| cc == c).unwrap().2;
    assert!(get("PID tuned+FF") < get("PID tuned"), "{table:?}");
    let saved: Value =
        serde_json::from_slice(&fs::read(dir.path().join("circle").join("report.json")).unwrap())
            .unwrap();
    assert_eq!(&saved["spec"]["settings"]["pid_tuned_ff"], ff);
}

/// The tuned rows come from the cache when it holds this vehicle's: a scenario flies with the
/// nominal vehicle's gains (read back, no second file), in its own disturbances; a changed
/// vehicle is tuned again (a second file).
#[test]
fn a_scenario_flies_with_the_cached_gains_and_a_changed_vehicle_is_tuned_again() {
    let dir = tempdir();
    let d = dir.path();
    let cache = d.join("tuned");
    let c = cache.display().to_string();
    let files = || fs::read_dir(&cache).unwrap().count();
    let circle = ["--trajectory", "circle", "--tune-cache", &c];
    let nominal = evaluate_searching(d, "nominal", 1, &circle);
    assert_eq!(files(), 1);
    let mut windy_args = circle.to_vec();
    windy_args.extend(["--scenario", "wind-3"]);
    let windy = evaluate_searching(d, "windy", 1, &windy_args);
    assert_eq!(files(), 1, "the scenario read the nominal vehicle's gains");
    let settings = |r: &Value, k: &str| r["spec"]["settings"][k].clone();
    for key in ["pid_tuned_ff", "pid_tuned_gains"] {
        assert_eq!(settings(&nominal, key), settings(&windy, key), "{key}");
    }
    assert_eq!(settings(&windy, "scenario"), "wind-3");
    assert_eq!(
        settings(&windy, "disturbances")["wind_mean_m_s"],
        serde_json::json!([3.0, 0.0, 0.0])
    );
    let pid = |r: &Value| {
        mae_table(r)
            .into_iter()
            .find(|(_, c, _)| c == "PID")
            .unwrap()
            .2
    };
    assert!(
        pid(&windy) > pid(&nominal),
        "{} vs {}",
        pid(&windy),
        pid(&nominal)
    );
    let mut heavier = circle.to_vec();
    heavier.extend(["--mass-factor", "1.1"]);
    evaluate_searching(d, "heavier", 1, &heavier);
    assert_eq!(files(), 2, "a changed vehicle is tuned again");
}

#[test]
fn bad_scenarios_and_cache_paths_are_refused_before_flying() {
    let dir = tempdir();
    let d = dir.path();
    let file = d.join("a-file");
    fs::write(&file, "x").unwrap();
    let f = file.display().to_string();
    let cases: [(&[&str], &str); 4] = [
        (&["--scenario", "wind-2"], "expected one of nominal, wind-0"),
        (&["--scenario", "payload-step"], "give --duration above 120"),
        (&["--scenario", "gusts", "--wind", "1,0,0"], "--wind"),
        (&["--tune-cache", &f], "not a directory"),
    ];
    for (extra, expected) in cases {
        let out = fails(
            dnnctl()
                .args(["--quiet", "evaluate", "--name", "x", "--duration", "30"])
                .arg("--model")
                .arg(model())
                .arg("--reports")
                .arg(d)
                .args(extra),
        );
        let err = stderr(&out);
        assert!(err.contains(expected), "{extra:?}: {err}");
        assert!(!d.join("x").exists(), "{extra:?}: a report was written");
    }
}

#[test]
fn mcap_of_each_flight_on_request() {
    let dir = tempdir();
    evaluate_n(
        dir.path(),
        "withmcap",
        1,
        &["--trajectory", "hover", "--mcap"],
    );
    let flights = fs::read_dir(dir.path().join("withmcap/flights"))
        .unwrap()
        .count();
    assert_eq!(flights, 6);
}

#[test]
fn bad_input_is_refused_and_nothing_is_written() {
    let dir = tempdir();
    let reports = dir.path().join("reports");
    let bad_version = dir.path().join("v99.json");
    let text = fs::read_to_string(model()).unwrap().replacen(
        "\"format_version\": 1",
        "\"format_version\": 99",
        1,
    );
    assert!(
        text.contains("99"),
        "the fixture model has a format_version field"
    );
    fs::write(&bad_version, text).unwrap();
    let not_json = dir.path().join("garbage.json");
    fs::write(&not_json, "{ this is not a model").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "--model".into(),
                dir.path().join("missing.json").display().to_string(),
            ],
            "missing.json",
        ),
        (
            vec!["--model".into(), bad_version.display().to_string()],
            "version",
        ),
        (
            vec!["--model".into(), not_json.display().to_string()],
            "garbage.json",
        ),
        (
            vec!["--trajectory".into(), "spiral".into()],
            "invalid value 'spiral'",
        ),
        (
            vec!["--repetitions".into(), "0".into()],
            "it must be 1 to 1000",
        ),
        (
            vec!["--name".into(), "../escape".into()],
            "--name \"../escape\": contains a path separator",
        ),
    ];
    for (args, expected) in cases {
        let mut cmd = dnnctl();
        cmd.args(["evaluate", "--duration", "5", "--reports"])
            .arg(&reports);
        if args[0] != "--model" {
            cmd.arg("--model").arg(model());
        }
        let out = fails(cmd.args(&args));
        let err = stderr(&out);
        assert!(
            err.contains(expected),
            "{args:?}: expected {expected:?} in:\n{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(
        !reports.exists() || fs::read_dir(&reports).unwrap().count() == 0,
        "nothing written"
    );
}

#[test]
fn a_recorded_log_is_replayed_and_shadowed() {
    let dir = tempdir();
    let log = dir.path().join("flown.mcap");
    ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--trajectory",
            "square",
            "--duration",
            "25",
            "-o",
        ])
        .arg(&log));
    // Replay: the log's reference flown again by every controller.
    let r = evaluate_n(dir.path(), "replay", 1, &["--log", log.to_str().unwrap()]);
    let table = mae_table(&r);
    assert_eq!(table.len(), 6, "{table:?}");
    assert!(
        table
            .iter()
            .all(|(t, _, m)| t.starts_with("replay of flown") && *m < 1.0),
        "{table:?}"
    );
    // Shadow mode: DNN0 fed the recorded errors commands almost what the PID did.
    ok(dnnctl()
        .args([
            "--quiet",
            "evaluate",
            "--open-loop",
            "--name",
            "shadow",
            "--model",
        ])
        .arg(model())
        .arg("--log")
        .arg(&log)
        .arg("--reports")
        .arg(dir.path()));
    let shadow: Value =
        serde_json::from_slice(&fs::read(dir.path().join("shadow/shadow.json")).unwrap()).unwrap();
    let axes = shadow["axes"].as_array().unwrap();
    assert_eq!(axes.len(), 3);
    for a in axes {
        assert!(a["steps"].as_u64().unwrap() > 2000, "{a}");
        let diff = a["dnn0_mean_abs_diff"].as_f64().unwrap();
        assert!(
            diff < 0.05 * a["command_limit"].as_f64().unwrap(),
            "DNN0 far from the PID it mimics: {a}"
        );
    }
    assert!(fs::read_to_string(dir.path().join("shadow/shadow.md"))
        .unwrap()
        .contains("| x |"));
}

/// Shadow mode feeds no reference ahead, so the learner beyond the paper is refused there
/// (it would silently run as the paper's), before anything is read or written.
#[test]
fn shadow_mode_refuses_the_feed_forward_learner() {
    let dir = tempdir();
    let log = dir.path().join("absent.mcap");
    let out = fails(
        dnnctl()
            .args(["evaluate", "--open-loop", "--learner", "ff", "--model"])
            .arg(model())
            .arg("--log")
            .arg(&log)
            .arg("--reports")
            .arg(dir.path().join("r")),
    );
    let err = stderr(&out);
    assert!(
        err.contains("--open-loop with --learner ff") && err.contains("--learner paper"),
        "{err}"
    );
    assert!(!dir.path().join("r").exists());
}

#[test]
fn a_log_without_a_reference_is_a_clear_error() {
    let dir = tempdir();
    let csv = dir.path().join("flight_log.csv");
    let header = "t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,cmd_pitch_rad,cmd_roll_rad,cmd_vz_m_s";
    fs::write(&csv, format!("{header}\n0.0,0.0,0.0,1.0,0.0,0.0,0.0,0.0,0.0,0.0\n0.01,0.0,0.0,1.0,0.0,0.0,0.0,0.0,0.0,0.0\n")).unwrap();
    for extra in [&[][..], &["--open-loop"][..]] {
        let out = fails(
            dnnctl()
                .args(["evaluate", "--model"])
                .arg(model())
                .arg("--log")
                .arg(&csv)
                .arg("--reports")
                .arg(dir.path().join("r"))
                .args(extra),
        );
        let err = stderr(&out);
        assert!(
            err.contains("flight_log.csv") && err.contains("ref_x_m"),
            "the error names the file and the missing reference: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(!dir.path().join("r").exists());
}

/// The `--ff-*` options are the feed-forward learner's: with the paper's (the default, or
/// given), they would be ignored without a word, so they are refused before any work; with
/// `--learner ff` they are taken.
#[test]
fn feed_forward_options_with_the_papers_learner_are_refused() {
    let dir = tempdir();
    let cases: [(&[&str], &str); 3] = [
        (
            &["--ff-preview", "0.3"],
            "--ff-preview 0.3 is the feed-forward",
        ),
        (
            &[
                "--learner",
                "paper",
                "--ff-leak",
                "0.1",
                "--ff-weight-bound",
                "1",
            ],
            "--ff-leak 0.1, --ff-weight-bound 1 are the feed-forward",
        ),
        (
            &["--ff-acceleration-rate", "0.5"],
            "(--learner paper, the default)",
        ),
    ];
    for (extra, expected) in cases {
        let out = fails(
            dnnctl()
                .args(["evaluate", "--model"])
                .arg(model())
                .args(extra)
                .arg("--reports")
                .arg(dir.path().join("r")),
        );
        let err = stderr(&out);
        assert!(
            err.contains(expected) && err.contains("give --learner ff"),
            "{extra:?}: {err}"
        );
        assert!(!dir.path().join("r").exists());
    }
}
