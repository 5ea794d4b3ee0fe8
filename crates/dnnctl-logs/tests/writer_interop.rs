//! The MCAP and CSV writers, checked by third-party readers: Foxglove's Python `mcap` +
//! `mcap-ros2-support` must decode every message to the numbers that were written.

use crate::common;
use crate::interop;

use std::collections::BTreeMap;

use dnnctl_frames::rotation::world_to_body;
use dnnctl_logs::{write_flight_csv, Ros2McapWriter, FLIGHT_CSV_COLUMNS};
use serde_json::Value;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

fn vec3(v: &Value) -> [f64; 3] {
    [
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    ]
}

#[test]
fn python_mcap_ros2_decodes_what_the_writer_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    let (poses, steps) = common::synthetic_flight(3.0);
    let mut meta = BTreeMap::new();
    meta.insert("seed".to_string(), "7".to_string());
    meta.insert("trajectory".to_string(), "circle".to_string());
    let mut w = Ros2McapWriter::create(&path, &meta).unwrap();
    assert!(!path.exists(), "nothing at the destination before finish");
    common::write_flight(&mut w, &poses, &steps);
    w.finish().unwrap();
    // No temporary file left beside it.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");

    let out = interop::run_python(&[
        interop::repo_root()
            .join("tests/python/mcap_dump.py")
            .as_os_str(),
        path.as_os_str(),
    ]);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["profile"], "ros2");
    assert_eq!(doc["metadata"]["dnnctl"]["seed"], "7");
    let comp = doc["compression"].as_array().unwrap();
    assert!(
        !comp.is_empty() && comp.iter().all(|c| c == "zstd"),
        "{comp:?}"
    );
    assert_eq!(doc["schemas"]["/pose"][0], "geometry_msgs/msg/PoseStamped");
    assert_eq!(doc["schemas"]["/odom"][0], "nav_msgs/msg/Odometry");
    assert_eq!(doc["schemas"]["/cmd_vel"][0], "geometry_msgs/msg/Twist");
    assert_eq!(doc["schemas"]["/cmd_vel"][1], "ros2msg");
    assert_eq!(doc["schemas"]["/cmd_vel"][2], "cdr");

    let msgs = doc["messages"].as_array().unwrap();
    assert_eq!(msgs.len(), poses.len() + 4 * steps.len());
    let mut last = 0u64;
    let (mut ip, mut io, mut ir, mut it, mut ic) = (0, 0, 0, 0, 0);
    for m in msgs {
        let lt = m["log_time"].as_u64().unwrap();
        assert!(lt >= last, "log times non-decreasing");
        last = lt;
        assert_eq!(m["publish_time"], m["log_time"]);
        let msg = &m["msg"];
        let topic = m["topic"].as_str().unwrap();
        let stamp = |msg: &Value| {
            msg["header"]["stamp"]["sec"].as_f64().unwrap()
                + msg["header"]["stamp"]["nanosec"].as_f64().unwrap() * 1e-9
        };
        match topic {
            "/pose" => {
                let p = &poses[ip];
                ip += 1;
                assert_eq!(msg["header"]["frame_id"], "world");
                assert!((stamp(msg) - p.t_s).abs() < 1e-9);
                assert_eq!(lt, (p.t_s * 1e9).round() as u64);
                let pos = vec3(&msg["pose"]["position"]);
                assert_eq!(pos, p.position_m);
                assert_eq!(
                    msg["pose"]["orientation"]["w"].as_f64().unwrap(),
                    p.orientation_xyzw[3]
                );
                assert_eq!(
                    msg["pose"]["orientation"]["z"].as_f64().unwrap(),
                    p.orientation_xyzw[2]
                );
            }
            "/odom" | "/reference" | "/ground_truth" => {
                let (s, n) = match topic {
                    "/odom" => (&steps[io].estimate, &mut io),
                    "/reference" => (&steps[ir].reference, &mut ir),
                    _ => (&steps[it].truth, &mut it),
                };
                *n += 1;
                assert_eq!(msg["header"]["frame_id"], "world");
                assert_eq!(msg["child_frame_id"], "base_link");
                assert!((stamp(msg) - s.t_s).abs() < 1e-9);
                let pos = vec3(&msg["pose"]["pose"]["position"]);
                assert_eq!(pos, s.position_m);
                assert_eq!(msg["pose"]["covariance"].as_array().unwrap().len(), 36);
                let lin = vec3(&msg["twist"]["twist"]["linear"]);
                let want = world_to_body(&s.orientation_xyzw, &s.velocity_world_m_s);
                for k in 0..3 {
                    assert!(close(lin[k], want[k]), "{topic} twist {lin:?} vs {want:?}");
                }
                assert_eq!(
                    vec3(&msg["twist"]["twist"]["angular"]),
                    s.angular_velocity_body_rad_s
                );
            }
            "/cmd_vel" => {
                let c = &steps[ic].command;
                ic += 1;
                assert_eq!(lt, (c.t_s * 1e9).round() as u64);
                assert_eq!(
                    vec3(&msg["linear"]),
                    [c.pitch_rad, c.roll_rad, c.vertical_velocity_m_s]
                );
                assert_eq!(msg["angular"]["z"].as_f64().unwrap(), c.yaw_rate_rad_s);
            }
            t => panic!("unexpected topic {t}"),
        }
    }
    assert_eq!(
        (ip, io, ir, it, ic),
        (
            poses.len(),
            steps.len(),
            steps.len(),
            steps.len(),
            steps.len()
        )
    );
}

#[test]
fn python_polars_reads_the_flight_csv() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.csv");
    let (_, steps) = common::synthetic_flight(1.0);
    write_flight_csv(&path, &steps).unwrap();
    let code = "import sys, json, polars as pl\n\
                df = pl.read_csv(sys.argv[1])\n\
                print(json.dumps({'columns': df.columns, 'rows': df.height, \
                'x': df['x_m'].to_list(), 'cmd': df['cmd_roll_rad'].to_list(), 't': df['t_s'].to_list()}))";
    let out = interop::run_python(&["-c".as_ref(), code.as_ref(), path.as_os_str()]);
    let doc: Value = serde_json::from_str(&out).unwrap();
    let cols: Vec<&str> = doc["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(cols, FLIGHT_CSV_COLUMNS.to_vec());
    assert_eq!(doc["rows"].as_u64().unwrap() as usize, steps.len());
    for (k, s) in steps.iter().enumerate() {
        // polars' float parser may differ from the exact value by one ulp.
        assert!(close(
            doc["x"][k].as_f64().unwrap(),
            s.estimate.position_m[0]
        ));
        assert!(close(doc["cmd"][k].as_f64().unwrap(), s.command.roll_rad));
        assert_eq!(doc["t"][k].as_f64().unwrap(), s.command.t_s);
    }
}
