//! `dnnctl fly`'s outputs read by third-party readers: the MCAP by Foxglove's own Python
//! decoder (`tests/python/decode_fly_mcap.py`) and the CSV by polars, every number the
//! simulated one.

use std::path::Path;

use serde_json::Value;

use crate::python::{python, python_script};
use crate::util::*;

fn decode_with_python(path: &Path) -> Value {
    let out = ok(python().arg(python_script("decode_fly_mcap.py")).arg(path));
    serde_json::from_slice(&out.stdout).expect("decoder prints JSON")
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
    assert_eq!(number(&counts["/cmd_vel"]), 3000.0);
    for t in ["/odom", "/reference", "/ground_truth"] {
        assert_eq!(counts[t], counts["/cmd_vel"], "{t}");
    }
    assert_eq!(number(&counts["/pose"]), 30.0 * 240.0 + 1.0);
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
    assert_eq!(number(&table["rows"]), 3000.0);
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
        let t = number(&table["t_s"][k]);
        assert!(
            (number(&cmd[k][0]) - t).abs() < 1e-9,
            "cmd_vel log time at step {k}"
        );
        assert_eq!(
            number(&cmd[k][1]),
            number(&table["cmd_pitch_rad"][k]),
            "pitch command at step {k}"
        );
        assert_eq!(
            number(&odom[k][1]),
            number(&table["x_m"][k]),
            "estimated x at step {k}"
        );
        assert_eq!(
            number(&truth[k][1]),
            number(&table["true_x_m"][k]),
            "true x at step {k}"
        );
        assert!(
            (number(&odom[k][0]) - t).abs() < 1e-9,
            "odom stamp at step {k}"
        );
        assert_eq!(odom[k][14], "world");
        assert_eq!(odom[k][15], "base_link");
        // The reference is the analytic circle: centre (0, 0, 2), r = 1 m, 1 rad/s after 5 s of hover.
        let phase = (t - 5.0).max(0.0);
        assert!((number(&reference[k][1]) - phase.cos()).abs() < 1e-12);
        assert!((number(&reference[k][2]) - phase.sin()).abs() < 1e-12);
        assert!((number(&reference[k][3]) - 2.0).abs() < 1e-12);
        // Twist in the body frame (REP 105): rotated back, the reference velocity is tangent, 1 m/s.
        if t > 5.0 {
            let q = [4, 5, 6, 7].map(|i| number(&reference[k][i]));
            let v = rotate(q, [8, 9, 10].map(|i| number(&reference[k][i])));
            assert!(
                (v[0] + phase.sin()).abs() < 1e-9 && (v[1] - phase.cos()).abs() < 1e-9,
                "reference velocity at step {k}: {v:?}"
            );
        }
    }
    // The motion capture is noisy but close to the truth, and at 240 Hz.
    let pose = d["values"]["/pose"].as_array().unwrap();
    assert!((number(&pose[240][0]) - 1.0).abs() < 1e-9);
    assert_eq!(pose[0][8], "world");
}
