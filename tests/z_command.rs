//! The z command kind travels as the control rate does (issue 21, item 2): the dataset's
//! manifest records its logs' kind (vertical velocity in m/s or thrust in N) and ingest
//! refuses logs of two kinds; the model stores it; `evaluate` refuses, before any flight, a
//! model of the other kind than the vehicle it flies (a vehicle file's or the built-in one)
//! and shadow mode one of the other kind than the log; an older model file without the key
//! has its kind inferred, and the message says so. Flights are short (10 s).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::util::thrust::x500;
use crate::util::*;

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A vertical-velocity DNN0 (two 25 s Bebop flights, 5 iterations) and its dataset, made
/// once per test binary.
fn vv() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static VV: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    VV.get_or_init(|| {
        let dir = tempdir();
        let dataset = small_dataset(dir.path());
        let model = dir.path().join("dnn0.json");
        ok(&mut pretrain_cmd(&dataset, &model));
        (dir, dataset, model)
    })
}

/// A 10 s flight of the built-in vehicle, or of the thrust-commanded x500, into `path`.
fn fly_short(path: &Path, thrust: bool) {
    let mut cmd = dnnctl();
    cmd.args(["--quiet", "fly", "--duration", "10", "-o"])
        .arg(path);
    if thrust {
        cmd.arg("--vehicle").arg(x500());
    }
    ok(&mut cmd);
}

/// `evaluate` of `model` on one short circle, on `vehicle` (the built-in one when `None`),
/// report `name` under `reports`.
fn evaluate(
    model: &Path,
    vehicle: Option<&Path>,
    reports: &Path,
    name: &str,
) -> std::process::Output {
    let mut cmd = dnnctl();
    cmd.args([
        "--quiet",
        "evaluate",
        "--trajectory",
        "circle",
        "--duration",
        "3",
    ])
    .args(["--repetitions", "1", "--name", name, "--model"])
    .arg(model)
    .arg("--reports")
    .arg(reports);
    if let Some(v) = vehicle {
        cmd.arg("--vehicle").arg(v);
    }
    cmd.output().unwrap()
}

/// `model` with its `z_command` set to `kind`, or removed (an older file) when `None`.
fn model_as(model: &Path, kind: Option<&str>, out: &Path) -> PathBuf {
    let mut m = json(model);
    match kind {
        Some(k) => m["z_command"] = k.into(),
        None => {
            m.as_object_mut().unwrap().remove("z_command");
        }
    }
    std::fs::write(out, serde_json::to_vec(&m).unwrap()).unwrap();
    out.to_path_buf()
}

#[test]
fn the_manifest_and_the_model_record_the_z_command_kind() {
    let (_, dataset, model) = vv();
    let m = manifest(dataset);
    assert_eq!(m["z_command"], "vertical_velocity", "{m:#}");
    for log in m["logs"].as_array().unwrap() {
        assert_eq!(log["z_command"], "vertical_velocity", "{log:#}");
    }
    assert_eq!(json(model)["z_command"], "vertical_velocity");
}

#[test]
fn ingest_refuses_logs_of_two_z_command_kinds() {
    let dir = tempdir();
    let d = dir.path();
    let (bebop, px4) = (d.join("bebop.mcap"), d.join("x500.mcap"));
    fly_short(&bebop, false);
    fly_short(&px4, true);
    let out_path = d.join("mixed.parquet");
    let out = fails(
        dnnctl()
            .args(["--quiet", "ingest", "--samples-per-axis", "500", "-o"])
            .arg(&out_path)
            .arg(&bebop)
            .arg(&px4),
    );
    let err = stderr(&out);
    for needle in [
        "bebop.mcap",
        "x500.mcap",
        "thrust (N)",
        "vertical_velocity (m/s)",
        "one z command kind",
    ] {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out_path.exists() && !out_path.with_extension("json").exists());
}

#[test]
fn evaluate_refuses_a_model_of_the_other_kind_before_any_flight() {
    let (_, _, model) = vv();
    let dir = tempdir();
    let reports = dir.path().join("reports");
    // A vertical-velocity model on the thrust-commanded vehicle file.
    let out = evaluate(model, Some(&x500()), &reports, "vv_on_x500");
    let err = stderr(&out);
    assert!(!out.status.success(), "{err}");
    let (x500_path, model_path) = (x500().display().to_string(), model.display().to_string());
    for needle in [
        model_path.as_str(),
        "the vehicle file",
        x500_path.as_str(),
        "commands vertical_velocity (its z_command",
        "takes thrust (N)",
    ] {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    // An older file without z_command: its kind is inferred, and the message says so.
    let old = model_as(model, None, &dir.path().join("old.json"));
    let err = stderr(&evaluate(&old, Some(&x500()), &reports, "old_on_x500"));
    assert!(
        err.contains("inferred: the file has no z_command") && err.contains("both signs"),
        "{err}"
    );
    // A thrust model on the built-in (vertical-velocity) vehicle.
    let thrust = model_as(model, Some("thrust"), &dir.path().join("thrust.json"));
    let out = evaluate(&thrust, None, &reports, "thrust_on_bebop");
    let err = stderr(&out);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("commands thrust (its z_command")
            && err.contains("the built-in vehicle")
            && err.contains("takes vertical_velocity (m/s)"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !reports.exists(),
        "a refused evaluation wrote {}",
        reports.display()
    );
}

#[test]
fn shadow_mode_refuses_a_model_of_another_kind_than_the_log_and_replays_its_own() {
    let (_, _, model) = vv();
    let dir = tempdir();
    let d = dir.path();
    let reports = d.join("reports");
    let (bebop, px4) = (d.join("bebop.mcap"), d.join("x500.mcap"));
    fly_short(&bebop, false);
    fly_short(&px4, true);
    let out = shadow::shadow_cmd("refused", model, &px4, &reports)
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("the log")
            && err.contains("x500.mcap")
            && err.contains("takes thrust (N)")
            && err.contains("commands vertical_velocity"),
        "{err}"
    );
    assert!(!reports.join("refused").exists());
    // Matching kinds replay: the model on the Bebop's log, a thrust-stated one on the x500's.
    ok(&mut shadow::shadow_cmd("vv", model, &bebop, &reports));
    let thrust = model_as(model, Some("thrust"), &d.join("thrust.json"));
    ok(&mut shadow::shadow_cmd("thrust", &thrust, &px4, &reports));
    assert!(reports.join("vv").is_dir() && reports.join("thrust").is_dir());
}
