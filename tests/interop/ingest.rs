//! `dnnctl ingest`: interop with logs written by third-party libraries (Foxglove's
//! mcap-ros2-support and mcap-ros1-support, rosbags, plain mcap with JSON channels), the
//! numbers checked against an independent numpy computation from the same messages
//! (`tests/python/expected_dataset.py`); the round trip with `dnnctl fly --training-set`;
//! and every kind of bad input, each a clear error with a non-zero exit and no output.

use std::path::Path;

use serde_json::Value;

use crate::logs::{make_log, matches_independent};
use crate::python::python;
use crate::util::{dnnctl, fails, ingest_cmd, manifest, ok, stderr, tempdir};

fn sha256_of(p: &Path) -> String {
    let code =
        "import hashlib, sys; print(hashlib.sha256(open(sys.argv[1], 'rb').read()).hexdigest())";
    let out = ok(python().args(["-c", code]).arg(p));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// BLAKE3 by the reference implementation's Python binding (`blake3` on PyPI).
fn blake3_of(p: &Path) -> String {
    let code =
        "import blake3, sys; print(blake3.blake3(open(sys.argv[1], 'rb').read()).hexdigest())";
    let out = ok(python().args(["-c", code]).arg(p));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

const N: usize = 2000;

#[test]
fn ros2_log_from_mcap_ros2_support_matches_an_independent_computation() {
    let dir = tempdir();
    let log = make_log(dir.path(), "ros2", "flight.mcap");
    let ds = dir.path().join("out/dataset.parquet");
    // No dnnctl names: the command and pose are picked from the schemas, the reference by
    // its name; the summary says so.
    let out = ok(&mut ingest_cmd(
        &log,
        None,
        &ds,
        &["--samples-per-axis", &N.to_string(), "--json"],
    ));
    let err = stderr(&out);
    assert!(err.contains("auto (the only candidate"), "{err}");
    assert!(err.contains("pose dropout"), "{err}");
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["samples_per_axis"], N);
    let rep = matches_independent(
        &log,
        &ds,
        ["/vicon/quad", "/setpoint", "/control/cmd"],
        "header",
        N,
    );
    let m = manifest(&ds);
    assert_eq!(m["logs"][0]["files"][0]["blake3"], blake3_of(&log));
    assert_eq!(m["dataset_sha256"], sha256_of(&ds));
    assert_eq!(m["logs"][0]["time_source"], "header");
    assert_eq!(m["logs"][0]["segments"], 2, "the dropout splits the log");
    assert_eq!(m["logs"][0]["dropped"]["pose dropout"], 50);
    for (axis, sign) in [("x", 1), ("y", -1), ("z", 1)] {
        assert_eq!(m["axes"][axis]["control_sign"], sign, "axis {axis}");
        assert_eq!(rep["control_sign"][axis], sign);
        let r = &m["axes"][axis];
        assert!(r["e"]["p95_abs"].as_f64().unwrap() > 0.0);
        assert!(r["u"]["max_abs"].as_f64().unwrap() >= r["u"]["p95_abs"].as_f64().unwrap());
    }
    assert_eq!(m["command_line"][1], "ingest");
    // The Parquet's bytes depend on the inputs and settings, not on the flags or the output
    // path: a quiet run elsewhere gives the same file.
    let again = dir.path().join("elsewhere.parquet");
    ok(dnnctl()
        .arg("--quiet")
        .arg("ingest")
        .arg(&log)
        .arg("-o")
        .arg(&again)
        .args(["--samples-per-axis", &N.to_string()]));
    assert_eq!(sha256_of(&again), sha256_of(&ds), "same inputs, same bytes");
    // It loads as-is in pandas too.
    let code = "import pandas as pd, sys; d = pd.read_parquet(sys.argv[1]); print(len(d), sorted(d['axis'].unique()), str(d['segment'].dtype))";
    let out = ok(python().args(["-c", code]).arg(&ds));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("{} ['x', 'y', 'z'] uint32", 3 * N)
    );
}

#[test]
fn ros1_log_from_mcap_ros1_support_matches_an_independent_computation() {
    let dir = tempdir();
    let log = make_log(dir.path(), "ros1", "ros1.mcap");
    let ds = dir.path().join("dataset.parquet");
    let out = ok(dnnctl()
        .args([
            "ingest",
            "--pose-topic",
            "/mocap",
            "--command-topic",
            "/cmd",
        ])
        .arg(&log)
        .arg("-o")
        .arg(&ds)
        .args(["--samples-per-axis", &N.to_string()]));
    // The command is a plain Twist (no header): every role then uses the log times.
    assert!(stderr(&out).contains("times: log_time"), "{}", stderr(&out));
    matches_independent(
        &log,
        &ds,
        ["/mocap", "/reference_pose", "/cmd"],
        "log_time",
        N,
    );
}

#[test]
fn rosbag2_folder_from_rosbags_matches_an_independent_computation() {
    let dir = tempdir();
    let bag = make_log(dir.path(), "rosbags", "bag");
    assert!(bag.join("metadata.yaml").exists());
    let ds = dir.path().join("dataset.parquet");
    // Given the directory above the bag: the rosbag2 folder inside is found.
    ok(dnnctl()
        .arg("ingest")
        .arg(dir.path())
        .arg("-o")
        .arg(&ds)
        .args(["--samples-per-axis", &N.to_string(), "--quiet"]));
    // Odometry twist (body frame) is used for the velocity, the reference is differentiated.
    matches_independent(
        &bag,
        &ds,
        ["/drone/odom", "/drone/reference", "/drone/cmd"],
        "header",
        N,
    );
    let m = manifest(&ds);
    assert_eq!(m["logs"][0]["kind"], "rosbag2");
    assert_eq!(m["logs"][0]["pose"]["has_velocity"], true);
    let files = m["logs"][0]["files"].as_array().unwrap();
    assert!(files
        .iter()
        .any(|f| f["path"].as_str().unwrap().ends_with("metadata.yaml")));
}

#[test]
fn json_channels_through_a_mapping_file() {
    let dir = tempdir();
    let log = make_log(dir.path(), "json", "json.mcap");
    let map = dir.path().join("map.toml");
    std::fs::write(
        &map,
        r#"
[pose]
topic = "/mocap/pose"
[reference]
topic = "/plan/pose"
[command]
topic = "/ctrl"
fields = ["pitch", "roll", "climb"]
stamp = "log_time"
[options]
time = "log_time"
"#,
    )
    .unwrap();
    let ds = dir.path().join("d.parquet");
    ok(&mut ingest_cmd(
        &log,
        Some(&map),
        &ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    matches_independent(
        &log,
        &ds,
        ["/mocap/pose", "/plan/pose", "/ctrl"],
        "log_time",
        N,
    );
}

#[test]
fn lz4_and_uncompressed_chunks() {
    let dir = tempdir();
    for kind in ["lz4", "none"] {
        let log = make_log(dir.path(), kind, &format!("{kind}.mcap"));
        let ds = dir.path().join(format!("{kind}.parquet"));
        ok(&mut ingest_cmd(
            &log,
            None,
            &ds,
            &["--samples-per-axis", &N.to_string()],
        ));
        matches_independent(
            &log,
            &ds,
            ["/vicon/quad", "/setpoint", "/control/cmd"],
            "header",
            N,
        );
    }
}

#[test]
fn csv_with_a_column_mapping() {
    let dir = tempdir();
    let csv = dir.path().join("px4.csv");
    // Times in ms, yaw as a column, no velocities: they are differentiated.
    let mut s = String::from("timestamp;x;y;z;yaw;xr;yr;zr;pitch;roll;vz\n");
    for k in 0..500 {
        let t = k as f64 * 0.01;
        s.push_str(&format!(
            "{};{};{};1;{};{};0;1;{};{};0\n",
            t * 1000.0,
            0.5 * t,
            0.0,
            std::f64::consts::FRAC_PI_2,
            0.5 * t + 0.1,
            0.2,
            -0.1
        ));
    }
    std::fs::write(&csv, s).unwrap();
    let map = dir.path().join("m.toml");
    std::fs::write(
        &map,
        r#"[csv]
time = "timestamp"
time_unit = "ms"
delimiter = ";"
position = ["x", "y", "z"]
yaw = "yaw"
reference_position = ["xr", "yr", "zr"]
command = ["pitch", "roll", "vz"]
"#,
    )
    .unwrap();
    let ds = dir.path().join("d.parquet");
    ok(&mut ingest_cmd(
        &csv,
        Some(&map),
        &ds,
        &["--samples-per-axis", "100", "--quiet"],
    ));
    // World error (0.1, 0, 0) seen with yaw 90 degrees: heading-frame error (0, -0.1, 0);
    // both move at 0.5 m/s along x, so the error rate is zero.
    let code = "import polars as pl, sys, json; d = pl.read_parquet(sys.argv[1]); \
                print(json.dumps({a: [d.filter(pl.col('axis') == a)[c].to_list() for c in ['e0', 'de0', 'u', 't']] for a in 'xyz'}))";
    let out = ok(python().args(["-c", code]).arg(&ds));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let expect = [("x", 0.0, 0.2), ("y", -0.1, -0.1), ("z", 0.0, 0.0)];
    for (axis, e, u) in expect {
        let cols = &v[axis];
        for i in 0..100 {
            assert!((cols[0][i].as_f64().unwrap() - e).abs() < 1e-9, "{axis} e0");
            assert!(cols[1][i].as_f64().unwrap().abs() < 1e-9, "{axis} de0");
            assert_eq!(cols[2][i].as_f64().unwrap(), u);
        }
        let t0 = cols[3][0].as_f64().unwrap();
        assert!((0.02..0.1).contains(&t0), "time in seconds: {t0}");
    }
}

#[test]
fn bad_inputs_are_clear_errors_and_leave_the_previous_dataset_untouched() {
    let dir = tempdir();
    let d = dir.path();
    let good = make_log(d, "ros2", "good.mcap");
    let ds = d.join("data/dataset.parquet");
    ok(&mut ingest_cmd(
        &good,
        None,
        &ds,
        &["--samples-per-axis", "500", "--quiet"],
    ));
    let before = (
        std::fs::read(&ds).unwrap(),
        std::fs::read(ds.with_extension("json")).unwrap(),
    );
    let json = make_log(d, "json", "json.mcap");

    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let fly_header = dnnctl_logs::FLIGHT_CSV_COLUMNS.join(",");
    // Zeros but the time, x and the unit quaternion's w (a zero quaternion is left out).
    let row = |t: f64, x: &str| {
        let mut cells = vec![t.to_string(), x.to_string()];
        cells.extend(
            dnnctl_logs::FLIGHT_CSV_COLUMNS[2..]
                .iter()
                .map(|c| if c.ends_with("qw") { "1" } else { "0" }.to_string()),
        );
        cells.join(",")
    };
    let csv_rows = |rows: &[String]| format!("{fly_header}\n{}\n", rows.join("\n"));
    let not_mcap = write("notes.mcap", "this is not a flight log\n");
    let bag = write("old.bag", "#ROSBAG V2.0\nxxxx");
    let nan = write(
        "nan.csv",
        &csv_rows(&[row(0.0, "0"), row(0.01, "NaN"), row(0.02, "0")]),
    );
    let inf = write("inf.csv", &csv_rows(&[row(0.0, "0"), row(0.01, "inf")]));
    let back = write(
        "back.csv",
        &csv_rows(&[row(0.0, "0"), row(0.02, "0"), row(0.01, "0")]),
    );
    let short = write(
        "short.csv",
        &format!("{fly_header}\n{}\n0.01,1,2\n", row(0.0, "0")),
    );
    let map = write(
        "map.toml",
        "[pose]\ntopic = \"/vicon/quad\"\npositon = \"pose.position\"\n",
    );

    let cases: Vec<(Vec<std::ffi::OsString>, &str)> = vec![
        (vec![not_mcap.into()], "not a log dnnctl reads"),
        (
            vec![bag.into()],
            "ROS 1 bag, byte offset 13: the file ends inside the bag header record",
        ),
        (
            vec![good.clone().into(), "--pose-topic".into(), "/nope".into()],
            "/vicon/quad  geometry_msgs/msg/PoseStamped (cdr), 7081 messages",
        ),
        (
            vec![
                json.into(),
                "--pose-topic".into(),
                "/mocap/pose".into(),
                "--reference-topic".into(),
                "/plan/pose".into(),
                "--command-topic".into(),
                "/ctrl".into(),
            ],
            "type my.Command is not one ingest reads",
        ),
        // Dropouts without --strict (tests/faults_logs.rs); errors with it.
        (
            vec![nan.into(), "--strict".into()],
            "line 3, column x_m: expected a finite number",
        ),
        (
            vec![inf.into(), "--strict".into()],
            "line 3, column x_m: expected a finite number",
        ),
        (
            vec![back.into(), "--strict".into()],
            "line 4, column t_s: time goes backwards",
        ),
        (
            vec![short.into()],
            "line 3: the row has 3 fields, the header has 44",
        ),
        (
            vec![good.clone().into(), "--mapping".into(), map.into()],
            "unknown field `positon`",
        ),
        (
            vec![
                good.clone().into(),
                "--samples-per-axis".into(),
                "1000000".into(),
            ],
            "2945 per axis available",
        ),
    ];
    for (args, want) in cases {
        let out = fails(dnnctl().arg("ingest").args(&args).arg("-o").arg(&ds));
        let err = stderr(&out);
        assert!(err.contains(want), "{args:?}: expected `{want}` in:\n{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(out.status.code(), Some(2));
        assert_eq!(
            std::fs::read(&ds).unwrap(),
            before.0,
            "{args:?} changed the dataset"
        );
        assert_eq!(std::fs::read(ds.with_extension("json")).unwrap(), before.1);
        let stray: Vec<_> = std::fs::read_dir(ds.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(stray.len(), 2, "no temporary files left: {stray:?}");
    }
}

/// Replays the simulator's PID (from the gains in the log's metadata) over the dataset's
/// errors: `u` is what the PID commanded for exactly those errors.
fn replay_pid(meta: &Value, rows: &Value, axis: usize) -> f64 {
    let gains: Value = serde_json::from_str(meta["pid_gains"].as_str().unwrap()).unwrap();
    let vehicle: Value = serde_json::from_str(meta["vehicle"].as_str().unwrap()).unwrap();
    let g = &gains["axes"][axis];
    let (kp, ki, kd, ilim) = (
        g["kp"].as_f64().unwrap(),
        g["ki"].as_f64().unwrap(),
        g["kd"].as_f64().unwrap(),
        g["integral_limit"].as_f64().unwrap(),
    );
    let limit = if axis < 2 {
        vehicle["max_tilt_rad"].as_f64().unwrap()
    } else {
        vehicle["max_vertical_speed_m_s"].as_f64().unwrap()
    };
    let sign = [1.0, -1.0, 1.0][axis];
    let dt = 0.01;
    let col = |c: &str| {
        rows[c]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let (e0, e1, e2, de0, de1, de2, u) = (
        col("e0"),
        col("e1"),
        col("e2"),
        col("de0"),
        col("de1"),
        col("de2"),
        col("u"),
    );
    let mut integral = 0.0;
    let mut worst: f64 = 0.0;
    let mut step = |e: f64, ed: f64| {
        let un = |i: f64| sign * (kp * e + ki * i + kd * ed);
        let lim = if ki > 0.0 { ilim / ki } else { 0.0 };
        let cand = (integral + e * dt).clamp(-lim, lim);
        let u_new = un(cand);
        if !(u_new.abs() > limit && u_new.signum() == (sign * e).signum()) {
            integral = cand;
        }
        un(integral).clamp(-limit, limit)
    };
    // The first two steps of the flight are the history of the first sample.
    step(e2[0], de2[0]);
    step(e1[0], de1[0]);
    for i in 0..u.len() {
        let got = step(e0[i], de0[i]);
        worst = worst.max((got - u[i]).abs());
    }
    worst
}

#[test]
fn round_trip_with_fly() {
    let dir = tempdir();
    let logs = dir.path().join("logs");
    ok(dnnctl()
        .args(["--quiet", "fly", "--training-set", "-o"])
        .arg(&logs));
    let ds = dir.path().join("dataset.parquet");
    ok(dnnctl()
        .arg("ingest")
        .arg(&logs)
        .arg("-o")
        .arg(&ds)
        .arg("--quiet"));
    let m = manifest(&ds);
    assert_eq!(m["samples_per_axis"], 100_000);
    let code = "import polars as pl, sys; d = pl.read_parquet(sys.argv[1]); print(d.group_by('axis').len().sort('axis')['len'].to_list(), d['segment'].n_unique())";
    let out = ok(python().args(["-c", code]).arg(&ds));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "[100000, 100000, 100000] 6"
    );
    for (axis, sign) in [("x", 1), ("y", -1), ("z", 1)] {
        assert_eq!(m["axes"][axis]["control_sign"], sign);
    }

    // u is the PID's output for those errors: one flight, every sample, replayed.
    let one = logs.join("train_circle_xy.mcap");
    let ds1 = dir.path().join("one.parquet");
    let out = ok(&mut ingest_cmd(
        &one,
        None,
        &ds1,
        &["--samples-per-axis", "1", "--json", "--quiet"],
    ));
    let avail = serde_json::from_slice::<Value>(&out.stdout).unwrap()["axes"]["x"]["available"]
        .as_u64()
        .unwrap();
    ok(&mut ingest_cmd(
        &one,
        None,
        &ds1,
        &["--samples-per-axis", &avail.to_string(), "--quiet"],
    ));
    let code = "import sys, json; from mcap.reader import make_reader; \
                r = make_reader(open(sys.argv[1], 'rb')); \
                print(json.dumps({m.name: dict(m.metadata) for m in r.iter_metadata()}))";
    let out = ok(python().args(["-c", code]).arg(&one));
    let meta = serde_json::from_slice::<Value>(&out.stdout).unwrap()["dnnctl"].clone();
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        let code = format!(
            "import polars as pl, sys, json; d = pl.read_parquet(sys.argv[1]).filter(pl.col('axis') == '{axis}').sort('t'); \
             print(json.dumps({{c: d[c].to_list() for c in ['e0','e1','e2','de0','de1','de2','u']}}))"
        );
        let out = ok(python().args(["-c", &code]).arg(&ds1));
        let rows: Value = serde_json::from_slice(&out.stdout).unwrap();
        let worst = replay_pid(&meta, &rows, a);
        assert!(
            worst < 1e-9,
            "axis {axis}: u differs from the replayed PID by {worst}"
        );
    }

    // The CSV form of the same flight gives the same samples.
    let csv = dir.path().join("one.csv");
    ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--trajectory",
            "circle",
            "--plane",
            "xy",
            "--radius",
            "1",
            "--speed",
            "1",
        ])
        .args(["--duration", "20", "--seed", "3", "--format", "csv", "-o"])
        .arg(&csv));
    let mcap = dir.path().join("one20.mcap");
    ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--trajectory",
            "circle",
            "--plane",
            "xy",
            "--radius",
            "1",
            "--speed",
            "1",
        ])
        .args(["--duration", "20", "--seed", "3", "-o"])
        .arg(&mcap));
    let (a, b) = (dir.path().join("a.parquet"), dir.path().join("b.parquet"));
    ok(&mut ingest_cmd(
        &csv,
        None,
        &a,
        &["--samples-per-axis", "1500", "--quiet"],
    ));
    ok(&mut ingest_cmd(
        &mcap,
        None,
        &b,
        &["--samples-per-axis", "1500", "--quiet"],
    ));
    let code = "import polars as pl, sys; a = pl.read_parquet(sys.argv[1]); b = pl.read_parquet(sys.argv[2]); \
                print(max(float((a[c] - b[c]).abs().max()) for c in ['t','e0','e1','e2','de0','de1','de2','u']))";
    let out = ok(python().args(["-c", code]).arg(&a).arg(&b));
    let diff: f64 = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap();
    assert!(diff < 1e-9, "CSV and MCAP of one flight differ by {diff}");
}
