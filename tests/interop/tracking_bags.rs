//! Tracking logs (pose and reference, no command topic) in the ROS containers and in a ULog:
//! one simulated flight of a known vehicle (`dnnctl fly` CSV, the truth) rewritten by
//! third-party writers (`tests/python/fly_to_tracking_bags.py`: Foxglove's mcap-ros2 writer,
//! rosbags' ROS 1 bag and rosbag2 sqlite3 writers; `tests/python/fly_to_px4.py --tracking`:
//! pyulog). Each is read as a tracking log, as a CSV without command columns is
//! (tests/interop/tracking.rs): `identify` takes what pose and reference give and leaves the
//! rest at the base with the reason; `evaluate --log` flies the log's reference for its own
//! duration; `ingest`, shadow mode and the open-loop prediction refuse it, naming the file and
//! the missing topic. A log without the pose or the reference is still an error naming the
//! topics it has, and `[command] none = true` says "no command" where a topic of a command
//! type is there.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::python::{python, python_script};
use crate::tracking::{
    assert_flies_every_row, assert_gives_what_a_tracking_log_gives, evaluate_log,
};
use crate::util::identify::{identify, vehicle_file};
use crate::util::*;

/// The flown vehicle's values away from the built-in bebop2's (as tests/interop/tracking.rs).
const TRUTH: [(&str, f64); 3] = [
    ("latency_s", 0.08),
    ("attitude_natural_frequency_rad_s", 12.0),
    ("drag_n_s_per_m", DRAG_N_S_PER_M),
];
const DRAG_N_S_PER_M: f64 = 0.3;
const HOVER_S: f64 = 2.0;

/// The containers `fly_to_tracking_bags.py` writes, with the file name of each.
const BAGS: [(&str, &str); 3] = [
    ("mcap", "tracking.mcap"),
    ("bag", "tracking.bag"),
    ("db3", "tracking_db3"),
];

struct Flight {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    /// The fly CSV (the truth).
    fly: PathBuf,
    /// The tracking logs: MCAP, ROS 1 bag, rosbag2 sqlite3 folder, ULog.
    logs: Vec<PathBuf>,
}

/// The known vehicle's eight (xy), 60 s after a 2 s hover, in every container; made once.
fn flight() -> &'static Flight {
    static FLIGHT: OnceLock<Flight> = OnceLock::new();
    FLIGHT.get_or_init(|| {
        let tmp = tempdir();
        let dir = tmp.path().to_path_buf();
        let truth = vehicle_file(&dir, "true", &TRUTH);
        let fly = dir.join("eight.csv");
        ok(dnnctl()
            .args(["--quiet", "fly", "--trajectory", "eight", "--plane", "xy"])
            .args(["--duration", "60", "--hover", "2", "--seed", "1"])
            .arg("--vehicle")
            .arg(&truth)
            .arg("-o")
            .arg(&fly));
        let mut logs: Vec<PathBuf> = BAGS
            .iter()
            .map(|(format, name)| write_bag(&dir, &fly, format, name, &[]))
            .collect();
        let ulog = dir.join("tracking.ulg");
        ok(python()
            .arg(python_script("fly_to_px4.py"))
            .arg("ulog")
            .arg(&fly)
            .arg(&ulog)
            .arg("--tracking"));
        logs.push(ulog);
        Flight {
            _dir: tmp,
            dir,
            fly,
            logs,
        }
    })
}

/// `fly_to_tracking_bags.py FORMAT FLY OUT ARGS`: the log written as `dir/name`.
fn write_bag(dir: &Path, fly: &Path, format: &str, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(name);
    ok(python()
        .arg(python_script("fly_to_tracking_bags.py"))
        .arg(format)
        .arg(fly)
        .arg(&out)
        .args(args));
    out
}

/// A fresh directory under the shared one.
fn sub(name: &str) -> PathBuf {
    let d = flight().dir.join(name);
    fs::create_dir(&d).unwrap();
    d
}

/// The open-loop prediction of each validated log refused with the reason "log has no
/// commands"; the closed loop (the reference flown) validated.
fn assert_open_loop_refused(report: &Value) {
    let rows = report["validation"].as_array().unwrap();
    assert!(!rows.is_empty(), "{report:#}");
    for r in rows {
        assert_eq!(r["validated"], true, "{r:#}");
        for o in r["open_loop"].as_array().unwrap() {
            let why = o["not_predicted"].as_str().unwrap_or_default();
            assert!(why.starts_with("log has no commands"), "{r:#}");
        }
    }
}

#[test]
fn identify_reads_a_log_without_a_command_topic_as_a_tracking_log_in_every_container() {
    let f = flight();
    for (k, log) in f.logs.iter().enumerate() {
        let d = sub(&format!("identify{k}"));
        // The rosbag2 folder also validated: the open-loop prediction needs commands.
        let validate: &[&str] = if k == 2 { &["--validate"] } else { &[] };
        let (_, report) = identify(&d, std::slice::from_ref(log), validate);
        assert_gives_what_a_tracking_log_gives(
            &report,
            std::slice::from_ref(&f.fly),
            DRAG_N_S_PER_M,
        );
        if k == 2 {
            assert_open_loop_refused(&report);
        }
    }
}

#[test]
fn evaluate_log_flies_a_bags_reference_for_its_own_duration() {
    let f = flight();
    let d = sub("evaluate");
    let out = ok(evaluate_log(&f.logs[1], None, &d)
        .args(["--quiet", "--json", "--repetitions", "1"])
        .args(["--hover", &HOVER_S.to_string()]));
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_flies_every_row(&r, "replay of tracking", &f.fly, HOVER_S);
}

#[test]
fn ingest_and_shadow_mode_refuse_each_tracking_log_naming_the_file_and_the_topic() {
    let f = flight();
    let d = sub("refused");
    let ds = d.join("ds.parquet");
    for log in &f.logs {
        let missing = if log.extension().is_some_and(|e| e == "ulg") {
            "no vehicle_attitude_setpoint"
        } else {
            "no /cmd_vel"
        };
        let out = fails(&mut ingest_cmd(log, None, &ds, &[]));
        let name = log.display().to_string();
        refused(
            &out,
            &[&name, "the log has no commands", missing, "--command-topic"],
        );
        assert!(!ds.exists());
    }
    let reports = d.join("reports");
    let out = fails(evaluate_log(&f.logs[0], None, &reports).arg("--open-loop"));
    let name = f.logs[0].display().to_string();
    refused(
        &out,
        &[
            &name,
            "the log has no commands",
            "no /cmd_vel",
            "without --open-loop",
        ],
    );
    assert!(!reports.join("evaluate").exists());
}

#[test]
fn a_mapping_says_no_command_where_a_topic_of_a_command_type_is_there() {
    let f = flight();
    let d = sub("mapping");
    // The measured velocity as a TwistStamped: a command's type, taken as the command unless
    // the mapping says there is none.
    let log = write_bag(&d, &f.fly, "mcap", "velocity.mcap", &["--velocity-topic"]);
    let none = write_file(&d, "none.toml", "[command]\nnone = true\n");
    let (_, report) = identify(
        &d,
        std::slice::from_ref(&log),
        &["--mapping", none.to_str().unwrap()],
    );
    assert_gives_what_a_tracking_log_gives(&report, std::slice::from_ref(&f.fly), DRAG_N_S_PER_M);
    let ds = d.join("ds.parquet");
    refused(
        &fails(&mut ingest_cmd(&log, Some(&none), &ds, &[])),
        &[
            &log.display().to_string(),
            "the log has no commands",
            "[command] none = true",
        ],
    );
    // Either a command or none, not both.
    let both = write_file(
        &d,
        "both.toml",
        "[command]\nnone = true\ntopic = \"/mocap/velocity\"\n",
    );
    refused(
        &fails(&mut ingest_cmd(&log, Some(&both), &ds, &[])),
        &["both.toml", "command.none = true", "command.topic"],
    );
    // Command fields without a command topic in the log: an error, not a tracking log.
    let fields = write_file(
        &d,
        "fields.toml",
        "[command]\nfields = [\"linear.x\", \"linear.y\", \"linear.z\"]\n",
    );
    refused(
        &fails(&mut ingest_cmd(&f.logs[0], Some(&fields), &ds, &[])),
        &[
            &f.logs[0].display().to_string(),
            "the log has no command",
            "the mapping's [command] says where one is",
            "/reference",
        ],
    );
    assert!(!ds.exists());
}

#[test]
fn a_bag_without_the_pose_or_the_reference_is_an_error_naming_its_topics() {
    let f = flight();
    let d = sub("bad");
    let out_toml = d.join("v.toml");
    let run = |log: &Path| fails(dnnctl().arg("identify").arg(log).arg("-o").arg(&out_toml));
    // (format, file, role left out, the error's role and a topic it lists with its type)
    let cases = [
        (
            "mcap",
            "no_pose.mcap",
            "pose",
            "pose",
            "/reference  geometry_msgs/msg/PoseStamped",
        ),
        (
            "bag",
            "no_ref.bag",
            "reference",
            "reference",
            "/vicon/cf/cf  geometry_msgs/TransformStamped",
        ),
        (
            "db3",
            "pose_only",
            "reference",
            "reference",
            "/odom  nav_msgs/msg/Odometry",
        ),
    ];
    for (format, name, drop, role, listed) in cases {
        let log = write_bag(&d, &f.fly, format, name, &["--drop", drop]);
        let what = format!("cannot tell which topic is the {role}");
        refused(&run(&log), &[name, &what, listed]);
    }
    assert!(!out_toml.exists());
}
