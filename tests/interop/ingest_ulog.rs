//! `dnnctl ingest` on PX4 ULog files written by pyulog's writer (`tests/python/make_ulog.py`),
//! the numbers checked against an independent computation from the topics as pyulog reads them
//! (`tests/python/expected_ulog.py`): a yawed flight with a manual stretch (NaN setpoints), a
//! logger dropout, a second instance of the pose topic, flight modes; without a heading; with
//! appended data; and damaged files (cut, flipped bytes, garbage).

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::logs::assert_matches;
use crate::python::{python, python_script};
use crate::util::{dnnctl, fails, ingest, ingest_cmd, manifest, ok, stderr, tempdir};

fn make_ulog(dir: &Path, name: &str, flags: &[&str]) -> PathBuf {
    let out = dir.join(name);
    ok(python()
        .arg(python_script("make_ulog.py"))
        .arg(&out)
        .args(flags));
    out
}

fn expected(log: &Path, ds: &Path, n: usize) -> Value {
    let out = ok(python()
        .arg(python_script("expected_ulog.py"))
        .arg(log)
        .arg(ds)
        .args(["--n", &n.to_string()]));
    serde_json::from_slice(&out.stdout).expect("json from expected_ulog.py")
}

const N: usize = 1500;

#[test]
fn ulog_from_pyulog_matches_an_independent_computation() {
    let dir = tempdir();
    let log = make_ulog(dir.path(), "flight.ulg", &[]);
    let ds = dir.path().join("dataset.parquet");
    let out = ok(&mut ingest_cmd(
        &log,
        None,
        &ds,
        &["--samples-per-axis", &N.to_string(), "--json"],
    ));
    let err = stderr(&out);
    assert!(
        err.contains("default (PX4's vehicle_local_position)"),
        "{err}"
    );
    assert!(err.contains("flight mode MANUAL: 0 of"), "{err}");
    assert!(
        err.contains("400 ms in all"),
        "the logger dropout is said: {err}"
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let rep = expected(&log, &ds, N);
    assert_eq!(
        summary["logs"][0]["flight_modes"]["POSCTL"]["steps"],
        rep["modes"]["POSCTL"]
    );
    assert_matches(&rep, N);
    let m = manifest(&ds);
    let l = &m["logs"][0];
    assert_eq!(l["kind"], "ulog");
    assert_eq!(l["pose"]["source"], "vehicle_local_position");
    assert_eq!(l["reference"]["source"], "trajectory_setpoint");
    assert_eq!(l["reference"]["has_velocity"], true);
    assert_eq!(l["command"]["source"], "vehicle_attitude_setpoint");
    // The manual stretch (12 to 15 s) is a gap: NaN setpoints left out, no z command there.
    assert_eq!(
        l["gaps"]["trajectory_setpoint samples without a position setpoint (NaN: a mode without position control)"],
        150
    );
    assert_eq!(
        l["gaps"]["vehicle_local_position samples not valid (NaN, or a *_valid flag false)"],
        30
    );
    assert_eq!(
        l["lost_messages"]["logger dropouts (ULog dropout messages)"],
        1
    );
    // Segments: split at the manual stretch, the dropout at 20 s and the invalid pose at 25 s.
    assert_eq!(l["segments"], 4, "{l}");
    // Modes: every command step counted in its mode, as pyulog's vehicle_status says.
    for (mode, steps) in rep["modes"].as_object().unwrap() {
        assert_eq!(&l["flight_modes"][mode]["steps"], steps, "{mode}: {l}");
    }
    assert_eq!(l["flight_modes"]["MANUAL"]["kept"], 0);
    assert!(l["flight_modes"]["OFFBOARD"]["kept"].as_u64().unwrap() > 900);
    for (axis, sign) in [("x", 1), ("y", -1), ("z", 1)] {
        assert_eq!(m["axes"][axis]["control_sign"], sign, "axis {axis}");
        assert_eq!(rep["control_sign"][axis], sign);
    }
    // A ULog under another name is recognised by its magic bytes.
    let other = dir.path().join("flight.log");
    std::fs::copy(&log, &other).unwrap();
    let ds2 = dir.path().join("again.parquet");
    ok(dnnctl()
        .args(["--quiet", "ingest"])
        .arg(&other)
        .arg("-o")
        .arg(&ds2)
        .args(["--samples-per-axis", &N.to_string()]));
    assert_matches(&expected(&other, &ds2, N), N);
}

#[test]
fn ulog_without_heading_warns_that_yaw_is_taken_as_zero() {
    let dir = tempdir();
    let log = make_ulog(dir.path(), "nohead.ulg", &["--no-heading"]);
    let ds = dir.path().join("dataset.parquet");
    let out = ok(&mut ingest_cmd(
        &log,
        None,
        &ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    let err = stderr(&out);
    assert!(
        err.contains("warning") && err.contains("yaw is unavailable and taken as 0"),
        "{err}"
    );
    assert_matches(&expected(&log, &ds, N), N);
}

#[test]
fn ulog_with_appended_data_reads_both_parts() {
    let dir = tempdir();
    let whole = make_ulog(dir.path(), "whole.ulg", &[]);
    let log = make_ulog(dir.path(), "appended.ulg", &["--appended"]);
    let ds = dir.path().join("dataset.parquet");
    let out = ok(&mut ingest_cmd(
        &log,
        None,
        &ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    // The message cut where the appended data starts is counted; the data after it is the
    // same flight as the file without appended data (which pyulog reads whole).
    let err = stderr(&out);
    assert!(
        err.contains("a message cut short") && err.contains("byte offset"),
        "{err}"
    );
    assert_matches(&expected(&whole, &ds, N), N);
    let strict = dir.path().join("strict.parquet");
    let o = fails(&mut ingest_cmd(
        &log,
        None,
        &strict,
        &["--samples-per-axis", &N.to_string(), "--strict"],
    ));
    assert!(
        stderr(&o).contains("PX4 ULog at byte offset"),
        "{}",
        stderr(&o)
    );
    assert!(!strict.exists());
}

/// Message starts of a ULog (after the 16-byte header), for the fault cases.
fn messages(b: &[u8]) -> Vec<(usize, u8)> {
    let mut out = Vec::new();
    let mut pos = 16;
    while pos + 3 <= b.len() {
        out.push((pos, b[pos + 2]));
        pos += 3 + u16::from_le_bytes([b[pos], b[pos + 1]]) as usize;
    }
    out
}

#[test]
fn damaged_ulogs_give_a_clear_error_or_a_counted_loss() {
    let dir = tempdir();
    let d = dir.path();
    let good = std::fs::read(make_ulog(d, "good.ulg", &[])).unwrap();
    let msgs = messages(&good);
    let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
    // Cut inside the header, inside the definitions, inside a subscription, inside data.
    for kind in [b'B', b'F', b'I', b'A', b'D', b'O'] {
        let &(pos, _) = msgs.iter().find(|m| m.1 == kind).unwrap();
        cases.push((
            format!("cut inside the first {}", kind as char),
            good[..pos + 5].to_vec(),
        ));
    }
    cases.push(("cut in the magic".into(), good[..5].to_vec()));
    let &(late, _) = msgs.iter().rev().find(|m| m.1 == b'D').unwrap();
    cases.push((
        "cut inside the last message".into(),
        good[..late + 7].to_vec(),
    ));
    // A flipped byte in the size, type and message id of messages of every kind.
    for kind in [b'B', b'F', b'A', b'D', b'O'] {
        let &(pos, _) = msgs
            .iter()
            .filter(|m| m.1 == kind)
            .nth(1)
            .unwrap_or(msgs.iter().find(|m| m.1 == kind).unwrap());
        for at in [pos, pos + 1, pos + 2, pos + 3, pos + 4] {
            let mut b = good.clone();
            b[at] ^= 0x5A;
            cases.push((
                format!("{} message at {pos}: byte {at} flipped", kind as char),
                b,
            ));
        }
    }
    let mut magic = good.clone();
    magic[3] ^= 0xFF;
    cases.push(("magic flipped".into(), magic));
    let mut state = 0x2545F491u64;
    let garbage: Vec<u8> = (0..5000)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state as u8
        })
        .collect();
    cases.push(("garbage".into(), garbage.clone()));
    let mut g = good[..16].to_vec();
    g.extend(&garbage);
    cases.push(("header, then garbage".into(), g));
    let (mut recovered, mut refused) = (0, 0);
    for (i, (case, bytes)) in cases.iter().enumerate() {
        let file = d.join(format!("case{i}.ulg"));
        std::fs::write(&file, bytes).unwrap();
        for strict in [false, true] {
            let out = d.join(format!("out{i}_{strict}.parquet"));
            let mut args = vec!["--samples-per-axis", "100"];
            if strict {
                args.push("--strict");
            }
            let o = ingest(&file, &out, &args);
            let err = stderr(&o);
            let ctx = format!(
                "{case} (strict {strict}): exit {:?}\n{err}",
                o.status.code()
            );
            assert!(!err.contains("panicked"), "{ctx}");
            if o.status.success() {
                // Damage in a header is seen (or the cut was at a message end); a flipped
                // byte inside a value is not detectable in ULog, which has no checksums.
                assert!(out.exists(), "{ctx}");
                recovered += 1;
            } else {
                assert_eq!(o.status.code(), Some(2), "{ctx}");
                assert!(err.contains(&format!("case{i}.ulg")), "file named: {ctx}");
                assert!(
                    err.contains("byte offset") || err.contains("topic") || err.contains("message"),
                    "place named: {ctx}"
                );
                assert!(
                    !out.exists() && !out.with_extension("json").exists(),
                    "{ctx}"
                );
                refused += 1;
            }
            if err.contains("cut short") || err.contains("next sync message") {
                assert!(err.contains("byte offset"), "a loss names its place: {ctx}");
            }
        }
    }
    assert!(
        refused > 10 && recovered > 2,
        "{refused} refused, {recovered} recovered"
    );
}

/// `vehicle_attitude` (yawed and tilted, 200 Hz, offset from the pose's times, with a 0.5 s
/// stretch unpublished) read as the pose's orientation: FLU in ENU at the pose's times, as
/// scipy computes it from pyulog's reading with rotation matrices and Slerp.
#[test]
fn ulog_attitude_is_flu_in_enu_at_the_pose_times() {
    let dir = tempdir();
    let log = make_ulog(dir.path(), "att.ulg", &["--attitude"]);
    let bytes = std::fs::read(&log).unwrap();
    let series = dnnctl_ingest::ulog::read_ulog_log(
        "att",
        &log,
        &bytes,
        &dnnctl_ingest::Mapping::default(),
        false,
    )
    .unwrap();
    let out = ok(python()
        .arg(python_script("expected_ulog.py"))
        .arg(&log)
        .arg("--attitude"));
    let want: Value = serde_json::from_slice(&out.stdout).unwrap();
    let wt = want["t_s"].as_array().unwrap();
    let wq = want["xyzw"].as_array().unwrap();
    let got = series
        .pose
        .orientation_xyzw
        .as_ref()
        .expect("an orientation");
    assert_eq!(series.pose.t_s.len(), wt.len());
    assert_eq!(got.len(), wq.len());
    let (mut missing, mut worst, mut max_tilt) = (0, 0.0f64, 0.0f64);
    for (i, (g, w)) in got.iter().zip(wq).enumerate() {
        assert!((series.pose.t_s[i] - wt[i].as_f64().unwrap()).abs() < 1e-9);
        if w.is_null() {
            assert!(g.iter().all(|v| v.is_nan()), "sample {i}: {g:?}");
            missing += 1;
            continue;
        }
        let w: Vec<f64> = w
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        // q and -q are the same rotation.
        let dot: f64 = g.iter().zip(&w).map(|(a, b)| a * b).sum();
        worst = worst.max(1.0 - dot.abs());
        let [x, y, z, w] = *g;
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        max_tilt = max_tilt.max(pitch.abs()).max(roll.abs());
    }
    assert!(worst < 1e-10, "1 - |q . q_scipy| up to {worst:e}");
    // Without attitude (as scipy says too): the 51 pose samples of 31.00-31.50 s, the first
    // (before the first attitude) and the first after the logger dropout; said in a warning.
    assert_eq!(missing, 53);
    assert!(
        series
            .warnings
            .iter()
            .any(|w| w.contains(&format!("{missing} of")) && w.contains("vehicle_attitude")),
        "{:?}",
        series.warnings
    );
    assert!(max_tilt > 0.2, "tilted: {max_tilt}");
    // The yaw is still the heading's (the ingest results of the file without attitude).
    let plain = make_ulog(dir.path(), "plain.ulg", &[]);
    let pb = std::fs::read(&plain).unwrap();
    let p = dnnctl_ingest::ulog::read_ulog_log(
        "plain",
        &plain,
        &pb,
        &dnnctl_ingest::Mapping::default(),
        false,
    )
    .unwrap();
    assert_eq!(p.pose.yaw_rad, series.pose.yaw_rad);
    assert!(p.pose.orientation_xyzw.is_none());
}

/// Without a heading field but with vehicle_attitude, the yaw is the attitude's; the
/// dataset matches the independent computation, which takes it from scipy's reading.
#[test]
fn ulog_without_heading_takes_the_yaw_from_vehicle_attitude() {
    let dir = tempdir();
    let log = make_ulog(
        dir.path(),
        "nohead_att.ulg",
        &["--no-heading", "--attitude"],
    );
    let ds = dir.path().join("dataset.parquet");
    let out = ok(&mut ingest_cmd(
        &log,
        None,
        &ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    let err = stderr(&out);
    assert!(err.contains("the yaw is vehicle_attitude's"), "{err}");
    assert!(!err.contains("taken as 0"), "{err}");
    assert_matches(&expected(&log, &ds, N), N);
}

/// `--flight-modes`: only the command steps flown in the modes named are kept; the others
/// are gaps, counted per mode; an unknown mode is an error naming the known ones.
#[test]
fn ulog_flight_modes_keep_only_the_modes_named() {
    let dir = tempdir();
    let log = make_ulog(dir.path(), "modes.ulg", &[]);
    let ds = dir.path().join("offboard.parquet");
    ok(&mut ingest_cmd(
        &log,
        None,
        &ds,
        &["--samples-per-axis", "500", "--flight-modes", "offboard"],
    ));
    let all = dir.path().join("all.parquet");
    ok(&mut ingest_cmd(
        &log,
        None,
        &all,
        &["--samples-per-axis", "500"],
    ));
    let (m, a) = (manifest(&ds), manifest(&all));
    let (l, la) = (&m["logs"][0], &a["logs"][0]);
    let modes = l["flight_modes"].as_object().unwrap();
    assert_eq!(modes.len(), 1, "{l}");
    // The OFFBOARD steps as without the option; the rest counted as gaps, per mode.
    assert_eq!(
        l["flight_modes"]["OFFBOARD"],
        la["flight_modes"]["OFFBOARD"]
    );
    for mode in ["POSCTL", "MANUAL"] {
        let key = format!(
            "vehicle_attitude_setpoint steps in flight mode {mode}, not among the modes kept \
             (--flight-modes)"
        );
        assert_eq!(
            l["gaps"][&key], la["flight_modes"][mode]["steps"],
            "{mode}: {l}"
        );
    }
    // POSCTL and OFFBOARD by their names and an alias keep both.
    let two = dir.path().join("two.parquet");
    ok(&mut ingest_cmd(
        &log,
        None,
        &two,
        &[
            "--samples-per-axis",
            "500",
            "--flight-modes",
            "position,OFFBOARD",
        ],
    ));
    let t = manifest(&two);
    assert_eq!(
        t["logs"][0]["flight_modes"].as_object().unwrap().len(),
        2,
        "{t}"
    );
    let bad = dir.path().join("bad.parquet");
    let o = fails(&mut ingest_cmd(
        &log,
        None,
        &bad,
        &["--flight-modes", "offbaord"],
    ));
    let e = stderr(&o);
    assert!(
        e.contains("unknown flight mode \"offbaord\"") && e.contains("OFFBOARD"),
        "{e}"
    );
    assert!(!bad.exists());
}
