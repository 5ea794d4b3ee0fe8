//! Tests of `dnnctl fly`: the MCAP it writes is read by Foxglove's own Python decoder and the
//! numbers are the simulated ones; the CSV is read by polars; same seed, same bytes; bad
//! arguments are refused with nothing written.

use std::fs;
use std::path::Path;

use serde_json::Value;

use crate::util::*;

fn fly_to(path: &Path, extra: &[&str]) {
    fly_seeded(path, 7, extra)
}

fn fly_seeded(path: &Path, seed: u64, extra: &[&str]) {
    let mut cmd = dnnctl();
    cmd.args([
        "--quiet",
        "fly",
        "--duration",
        "30",
        "--seed",
        &seed.to_string(),
        "-o",
    ])
    .arg(path)
    .args(extra);
    ok(&mut cmd);
}

fn decode_with_python(path: &Path) -> Value {
    let out = ok(python().arg(python_script("decode_fly_mcap.py")).arg(path));
    serde_json::from_slice(&out.stdout).expect("decoder prints JSON")
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Rotates a body-frame vector into the world frame by the quaternion `[x, y, z, w]`.
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = q;
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

#[test]
fn mcap_is_decoded_by_foxglove_python_and_matches_the_simulation() {
    let dir = tempdir();
    let mcap = dir.path().join("circle.mcap");
    let csv = dir.path().join("circle.csv");
    fly_to(&mcap, &[]);
    fly_to(&csv, &[]);
    let d = decode_with_python(&mcap);
    assert_eq!(d["profile"], "ros2");
    let counts = &d["topics"];
    assert_eq!(f(&counts["/cmd_vel"]), 3000.0);
    for t in ["/odom", "/reference", "/ground_truth"] {
        assert_eq!(counts[t], counts["/cmd_vel"], "{t}");
    }
    assert_eq!(f(&counts["/pose"]), 30.0 * 240.0 + 1.0);
    assert_eq!(
        d["schemas"]["/pose"],
        serde_json::json!(["geometry_msgs/msg/PoseStamped", "ros2msg", "cdr"])
    );
    assert_eq!(
        d["schemas"]["/odom"],
        serde_json::json!(["nav_msgs/msg/Odometry", "ros2msg", "cdr"])
    );
    assert_eq!(
        d["schemas"]["/cmd_vel"],
        serde_json::json!(["geometry_msgs/msg/Twist", "ros2msg", "cdr"])
    );
    let meta = &d["metadata"]["dnnctl"];
    assert_eq!(meta["seed"], "7");
    assert_eq!(meta["trajectory"], "circle-xy-r1-v1");
    assert!(meta["pid_gains"].as_str().unwrap().contains("kp"));

    // The same flight as CSV, read by polars: every decoded number equals the simulated one.
    let out = ok(python().arg(python_script("read_csv_polars.py")).arg(&csv));
    let table: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(f(&table["rows"]), 3000.0);
    assert!(
        table["dtypes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|t| t == "Float64"),
        "{}",
        table["dtypes"]
    );
    let cmd = d["values"]["/cmd_vel"].as_array().unwrap();
    let odom = d["values"]["/odom"].as_array().unwrap();
    let truth = d["values"]["/ground_truth"].as_array().unwrap();
    let reference = d["values"]["/reference"].as_array().unwrap();
    for k in 0..3000 {
        let t = f(&table["t_s"][k]);
        assert!(
            (f(&cmd[k][0]) - t).abs() < 1e-9,
            "cmd_vel log time at step {k}"
        );
        assert_eq!(
            f(&cmd[k][1]),
            f(&table["cmd_pitch_rad"][k]),
            "pitch command at step {k}"
        );
        assert_eq!(
            f(&odom[k][1]),
            f(&table["x_m"][k]),
            "estimated x at step {k}"
        );
        assert_eq!(
            f(&truth[k][1]),
            f(&table["true_x_m"][k]),
            "true x at step {k}"
        );
        assert!((f(&odom[k][0]) - t).abs() < 1e-9, "odom stamp at step {k}");
        assert_eq!(odom[k][14], "world");
        assert_eq!(odom[k][15], "base_link");
        // The reference is the analytic circle: centre (0, 0, 2), r = 1 m, 1 rad/s after 5 s of hover.
        let phase = (t - 5.0).max(0.0);
        assert!((f(&reference[k][1]) - phase.cos()).abs() < 1e-12);
        assert!((f(&reference[k][2]) - phase.sin()).abs() < 1e-12);
        assert!((f(&reference[k][3]) - 2.0).abs() < 1e-12);
        // Twist in the body frame (REP 105): rotated back, the reference velocity is tangent, 1 m/s.
        if t > 5.0 {
            let q = [4, 5, 6, 7].map(|i| f(&reference[k][i]));
            let v = rotate(q, [8, 9, 10].map(|i| f(&reference[k][i])));
            assert!(
                (v[0] + phase.sin()).abs() < 1e-9 && (v[1] - phase.cos()).abs() < 1e-9,
                "reference velocity at step {k}: {v:?}"
            );
        }
    }
    // The motion capture is noisy but close to the truth, and at 240 Hz.
    let pose = d["values"]["/pose"].as_array().unwrap();
    assert!((f(&pose[240][0]) - 1.0).abs() < 1e-9);
    assert_eq!(pose[0][8], "world");
}

#[test]
fn the_output_folder_is_created() {
    let dir = tempdir();
    let out = dir.path().join("data/logs/circle_xy.mcap");
    fly_to(&out, &[]);
    assert!(out.is_file());
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let dir = tempdir();
    for ext in ["mcap", "csv"] {
        let (a, b, c) = (
            dir.path().join(format!("a.{ext}")),
            dir.path().join(format!("b.{ext}")),
            dir.path().join(format!("c.{ext}")),
        );
        fly_to(&a, &[]);
        fly_to(&b, &[]);
        fly_seeded(&c, 8, &[]);
        assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap(), "{ext}");
        assert_ne!(fs::read(&a).unwrap(), fs::read(&c).unwrap(), "{ext}");
    }
}

#[test]
fn training_set_has_the_paper_flights_and_enough_steps() {
    let dir = tempdir();
    let out = ok(dnnctl()
        .args(["--quiet", "fly", "--training-set", "--json", "-o"])
        .arg(dir.path()));
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let flights = summary.as_array().unwrap();
    let names: Vec<&str> = flights
        .iter()
        .map(|s| s["trajectory"].as_str().unwrap())
        .collect();
    for plane in ["xy", "xz", "yz"] {
        assert!(
            names.contains(&format!("circle-{plane}-r1-v1").as_str()),
            "{names:?}"
        );
        assert!(
            names.contains(&format!("eight-{plane}-a1-v1").as_str()),
            "{names:?}"
        );
    }
    let steps: f64 = flights.iter().map(|s| f(&s["control_steps"])).sum();
    assert!(steps >= 100_000.0, "{steps} control steps");
    assert!(flights.iter().all(|s| s["stop"]["reason"] == "finished"));
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 6);
}

#[test]
fn a_reference_csv_is_flown() {
    let dir = tempdir();
    let reference = dir.path().join("line.csv");
    let rows: String = (0..=200)
        .map(|k| format!("{},{},0,2\n", k as f64 * 0.1, 0.02 * k as f64))
        .collect();
    fs::write(&reference, format!("t_s,x_m,y_m,z_m\n{rows}")).unwrap();
    let out = ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--duration",
            "25",
            "--json",
            "--reference",
        ])
        .arg(&reference)
        .arg("-o")
        .arg(dir.path().join("f.csv")));
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary[0]["trajectory"], "line");
    assert!(f(&summary[0]["mae_m"]) < 0.3, "{summary}");
}

/// Every bad argument: clear error naming what and where, non-zero exit, nothing written, and
/// an existing output is left as it was.
#[test]
fn bad_arguments_are_refused_and_nothing_is_written() {
    let dir = tempdir();
    let out_path = dir.path().join("out.mcap");
    fs::write(&out_path, b"previous").unwrap();
    let write_ref = |name: &str, text: &str| {
        let p = dir.path().join(name);
        fs::write(&p, text).unwrap();
        p
    };
    let missing = write_ref("missing.csv", "t_s,x_m,y_m\n0,0,0\n1,1,1\n");
    let backwards = write_ref(
        "backwards.csv",
        "t_s,x_m,y_m,z_m\n0,0,0,2\n1,1,0,2\n0.5,2,0,2\n",
    );
    let nan = write_ref("nan.csv", "t_s,x_m,y_m,z_m\n0,0,0,2\n1,NaN,0,2\n");
    let short = write_ref("short.csv", "t_s,x_m,y_m,z_m\n0,0,0,2\n1,1\n");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--trajectory".into(), "triangle".into()],
            "invalid value 'triangle'",
        ),
        (
            vec!["--speed".into(), "-1".into()],
            "--speed -1: must be in (0, 50] m/s",
        ),
        (
            vec!["--radius".into(), "0".into()],
            "--radius 0: must be in (0, 100] m",
        ),
        (
            vec!["--duration".into(), "-5".into()],
            "--duration -5.0: must be in (0, 1800] s",
        ),
        (
            vec!["--latency".into(), "5".into()],
            "--latency 5.0: must be in [0, 2] s",
        ),
        (
            vec!["--control-rate".into(), "300".into()],
            "must divide the physics rate",
        ),
        (
            vec!["--reference".into(), missing.display().to_string()],
            "missing column z_m",
        ),
        (
            vec!["--reference".into(), backwards.display().to_string()],
            "row 4: time 0.5 s does not increase",
        ),
        (
            vec!["--reference".into(), nan.display().to_string()],
            "row 3, column x_m: NaN is not a finite number",
        ),
        (
            vec!["--reference".into(), short.display().to_string()],
            "row 3",
        ),
        (
            vec![
                "--reference".into(),
                dir.path().join("none.csv").display().to_string(),
            ],
            "cannot open reference file",
        ),
    ];
    for (args, expected) in cases {
        let out = fails(dnnctl().args(["fly", "-o"]).arg(&out_path).args(&args));
        let err = stderr(&out);
        assert!(
            err.contains(expected),
            "{args:?}: expected {expected:?} in:\n{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        if args[0] == "--reference" && !expected.starts_with("cannot") {
            assert!(err.contains(&args[1]), "the error names the file: {err}");
        }
        assert_eq!(
            fs::read(&out_path).unwrap(),
            b"previous",
            "{args:?} touched the output"
        );
    }
    let leftovers: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        leftovers.len(),
        5,
        "temporary files left behind: {leftovers:?}"
    );
}
