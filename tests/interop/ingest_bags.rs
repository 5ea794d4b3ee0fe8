//! `dnnctl ingest` on ROS 1 bags and rosbag2 folders with sqlite3 storage or zstd
//! compression, each written by `rosbags` (a third-party writer), the numbers checked against
//! the independent numpy computation of `tests/python/expected_dataset.py` (which reads the
//! same files with `rosbags`' own readers). The flights are yawed (yaw 0.5 sin(0.2 t) rad).

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::logs::{assert_matches, chunk_offsets, make_log_args, matches_independent};
use crate::python::python;
use crate::util::{dnnctl, fails, ingest_cmd, manifest, ok, stderr, tempdir};

const N: usize = 2000;

fn ingest_ok(input: &Path, ds: &Path) -> String {
    let out = ok(&mut ingest_cmd(
        input,
        None,
        ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    stderr(&out)
}

#[test]
fn ros1_bags_with_the_papers_topics_match_an_independent_computation() {
    let dir = tempdir();
    for comp in ["none", "bz2", "lz4"] {
        let bag = make_log_args(dir.path(), "bag1", &format!("{comp}.bag"), &[comp]);
        let ds = dir.path().join(format!("{comp}.parquet"));
        // No flags: vicon_bridge's pose, bebop_autonomy's command, the reference by its name;
        // the Bebop's own odometry and the camera are left alone.
        let err = ingest_ok(&bag, &ds);
        assert!(err.contains("the paper's Bebop/Vicon name"), "{err}");
        assert!(err.contains("times: log_time"), "{err}");
        matches_independent(
            &bag,
            &ds,
            ["/vicon/bebop/bebop", "/bebop/reference", "/bebop/cmd_vel"],
            "log_time",
            N,
        );
        let m = manifest(&ds);
        let log = &m["logs"][0];
        assert_eq!(log["kind"], "ros1 bag", "{comp}");
        assert_eq!(log["pose"]["source"], "/vicon/bebop/bebop");
        assert_eq!(log["segments"], 2, "the mocap dropout splits the log");
        for (axis, sign) in [("x", 1), ("y", -1), ("z", 1)] {
            assert_eq!(m["axes"][axis]["control_sign"], sign, "{comp} axis {axis}");
        }
    }
}

#[test]
fn rosbag2_sqlite3_and_compressed_folders_match_an_independent_computation() {
    let dir = tempdir();
    for (kind, comp) in [
        ("db3", "none"),
        ("db3", "file"),
        ("db3", "message"),
        ("db3-humble", "none"),
        ("mcap2", "file"),
        ("mcap2", "message"),
    ] {
        let bag = make_log_args(dir.path(), kind, &format!("{kind}_{comp}"), &[comp]);
        let ds = dir.path().join(format!("{kind}_{comp}.parquet"));
        ingest_ok(&bag, &ds);
        matches_independent(
            &bag,
            &ds,
            ["/drone/odom", "/drone/reference", "/drone/cmd"],
            "header",
            N,
        );
        let m = manifest(&ds);
        assert_eq!(m["logs"][0]["kind"], "rosbag2", "{kind} {comp}");
        assert_eq!(m["logs"][0]["pose"]["has_velocity"], true);
    }
}

#[test]
fn a_log_with_no_command_says_so_and_lists_its_topics() {
    let dir = tempdir();
    let bag = make_log_args(dir.path(), "db3", "nocmd", &["none"]);
    let db = find_db3(&bag);
    let code = "import sqlite3, sys; d = sqlite3.connect(sys.argv[1]); \
                d.execute(\"DELETE FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/drone/cmd')\"); \
                d.execute(\"DELETE FROM topics WHERE name = '/drone/cmd'\"); d.commit()";
    ok(python().args(["-c", code]).arg(&db));
    let ds = dir.path().join("d.parquet");
    // A tracking log (tests/interop/tracking_bags.rs): ingest refuses it, naming the topics.
    let out = fails(&mut ingest_cmd(&bag, None, &ds, &[]));
    let err = stderr(&out);
    assert!(err.contains("the log has no commands"), "{err}");
    assert!(
        err.contains("/drone/odom (nav_msgs/msg/Odometry, 7081 messages)"),
        "{err}"
    );
    assert!(!ds.exists());
}

fn find_db3(bag: &Path) -> PathBuf {
    std::fs::read_dir(bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "db3"))
        .expect("a .db3 in the bag")
}

/// The JSON summary of a clean bag has no losses; a counted loss is in the summary and the
/// manifest, by reason.
#[test]
fn a_damaged_bag_chunk_is_counted_in_the_summary_and_the_manifest() {
    let dir = tempdir();
    let bag = make_log_args(dir.path(), "bag1", "cam.bag", &["bz2", "6", "30000"]);
    let mut b = std::fs::read(&bag).unwrap();
    // The second chunk record's compressed data: one byte flipped (bzip2's CRC catches it).
    let at = chunk_offsets(&b)[1] + 2000;
    b[at] ^= 0x55;
    std::fs::write(&bag, &b).unwrap();
    let ds = dir.path().join("d.parquet");
    let out = ok(dnnctl()
        .args(["ingest", "--json", "--samples-per-axis", "300"])
        .arg(&bag)
        .arg("-o")
        .arg(&ds));
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let lost = &summary["logs"][0]["lost_messages"];
    let n = lost[dnnctl_logs::bag1::lost::BAD_CHUNK]
        .as_u64()
        .unwrap_or(0);
    assert!(n > 0, "{summary}");
    assert_eq!(manifest(&ds)["logs"][0]["lost_messages"], *lost);
    let strict = fails(
        dnnctl()
            .args(["ingest", "--strict", "--samples-per-axis", "300"])
            .arg(&bag)
            .arg("-o")
            .arg(dir.path().join("s.parquet")),
    );
    assert!(
        stderr(&strict).contains("ROS 1 bag, byte offset"),
        "{}",
        stderr(&strict)
    );
}

/// The extension `make_logs.py odom-FMT` / `tf-FMT` expects for each container.
fn frames_log(dir: &Path, kind: &str, fmt: &str, name: &str, args: &[&str]) -> PathBuf {
    let ext = match fmt {
        "bag1" => ".bag",
        "ros1mcap" | "json" => ".mcap",
        _ => "",
    };
    make_log_args(dir, &format!("{kind}-{fmt}"), &format!("{name}{ext}"), args)
}

fn summary_of(input: &Path, ds: &Path, extra: &[&str]) -> Value {
    let out = ok(dnnctl()
        .args(["ingest", "--json", "--samples-per-axis", &N.to_string()])
        .args(extra)
        .arg(input)
        .arg("-o")
        .arg(ds));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// nav_msgs/Odometry's `child_frame_id` says the twist's frame (REP 105): empty or equal to
/// `header.frame_id`, the header's (world) frame; otherwise the body frame. A yawed flight
/// (up to 0.5 rad) in ROS 2 CDR (sqlite3), a ROS 1 bag, a ROS 1 MCAP and JSON channels (an
/// empty child_frame_id left out, as JSON writers do), each written with the twist in the
/// frame its child_frame_id names; the velocities (de0..de2) match the independent
/// computation only when the frame is honoured.
#[test]
fn odometry_child_frame_id_decides_the_twist_frame_in_cdr_and_ros1() {
    let dir = tempdir();
    for fmt in ["db3", "bag1", "ros1mcap", "json"] {
        for (child, how) in [
            ("-", "in the header's frame"),
            ("world", "in the header's frame"),
            ("base_link", "in the body frame"),
        ] {
            let log = frames_log(dir.path(), "odom", fmt, &format!("{fmt}_{child}"), &[child]);
            let ds = dir.path().join(format!("{fmt}_{child}.parquet"));
            let s = summary_of(&log, &ds, &[]);
            let frames = s["logs"][0]["frames"].to_string();
            assert!(
                frames.contains(&format!("pose /odom: twist {how}")),
                "{fmt} {child}: {s}"
            );
            assert_eq!(manifest(&ds)["logs"][0]["frames"], s["logs"][0]["frames"]);
            matches_independent(
                &log,
                &ds,
                ["/odom", "/reference", "/cmd_vel"],
                "log_time",
                N,
            );
            assert_eq!(manifest(&ds)["logs"][0]["pose"]["has_velocity"], true);
        }
    }
}

/// /tf (tf2_msgs/TFMessage; sqlite3 CDR, ROS 1 bag, ROS 1 MCAP, JSON) with several child
/// frames per message and messages of other frames only: `--child-frame quad` reads the flight's transforms with their rotation
/// (yawed), checked against the independent computation; without the option, or with a
/// frame that never appears, the error names the frames present; a child frame whose
/// rotation is unset (all zeros) gives a warning that its yaw is taken as 0.
#[test]
fn tf_messages_give_the_chosen_child_frame_with_its_rotation() {
    let dir = tempdir();
    for fmt in ["db3", "bag1", "ros1mcap", "json"] {
        let log = frames_log(dir.path(), "tf", fmt, &format!("tf_{fmt}"), &[]);
        let ds = dir.path().join(format!("tf_{fmt}.parquet"));
        let s = summary_of(&log, &ds, &["--child-frame", "quad"]);
        assert!(
            s["logs"][0]["frames"]
                .to_string()
                .contains("pose /tf: child frame `quad` (7081 of"),
            "{s}"
        );
        let out = ok(python()
            .arg(crate::python::python_script("expected_dataset.py"))
            .arg(&log)
            .arg(&ds)
            .args(["--pose", "/tf", "--reference", "/reference"])
            .args(["--command", "/cmd_vel", "--time", "log_time"])
            .args(["--n", &N.to_string(), "--child-frame", "quad"]));
        assert_matches(&serde_json::from_slice(&out.stdout).unwrap(), N);
        let w = s["logs"][0]["warnings"].to_string();
        assert!(!w.contains("taken as 0"), "{w}");

        let bad = dir.path().join(format!("bad_{fmt}.parquet"));
        for extra in [&[][..], &["--child-frame", "base"][..]] {
            let out = fails(
                dnnctl()
                    .arg("ingest")
                    .args(extra)
                    .arg(&log)
                    .arg("-o")
                    .arg(&bad),
            );
            let err = stderr(&out);
            for want in [
                "child frames present: ",
                "`quad` (in `world`, 7081 times)",
                "`camera`",
                "`odom` (in `world`, 899 times)",
            ] {
                assert!(err.contains(want), "{fmt} {extra:?}: {err}");
            }
            let why = if extra.is_empty() {
                "choose one with --child-frame NAME"
            } else {
                "the child frame `base` chosen for the pose never appears in topic /tf"
            };
            assert!(err.contains(why), "{err}");
            assert!(!err.contains("panicked"), "{err}");
            assert_eq!(out.status.code(), Some(2), "{err}");
            assert!(!bad.exists());
        }

        let s = summary_of(&log, &ds, &["--child-frame", "marker"]);
        let w = s["logs"][0]["warnings"].to_string();
        assert!(
            w.contains("topic /tf: 7081 of 7081 orientations are not unit quaternions")
                && w.contains("taken as 0"),
            "{w}"
        );
    }
}

/// Messages out of log-time order in a bag or an MCAP (three pose messages written at 20 s
/// with the log times of 18 s: both formats allow it) are read in log-time order, as a
/// sorting reader gives them, with a warning naming the topic (issue 20: they used to be
/// left out as a clock going back); the 0.5 s mocap dropout is a counted forward jump, per
/// reason in the summary and the manifest, and the MCAP's dataset matches the independent
/// computation. `--strict` accepts the order (nothing is lost) and refuses the dropout,
/// naming the topic and the message.
#[test]
fn messages_out_of_order_in_bags_are_sorted_and_time_jumps_counted() {
    let dir = tempdir();
    for fmt in ["bag1", "ros1mcap"] {
        let log = frames_log(
            dir.path(),
            "odom",
            fmt,
            &format!("late_{fmt}"),
            &["base_link", "late"],
        );
        let ds = dir.path().join(format!("late_{fmt}.parquet"));
        let s = summary_of(&log, &ds, &[]);
        let l = &s["logs"][0];
        let back = "time jumps back in /odom (log_time times; the messages behind are left out)";
        assert!(l["gaps"].get(back).is_none(), "{fmt}: {s}");
        assert_eq!(
            l["gaps"]["time jumps in /odom (more than 4 median periods)"], 1,
            "{s}"
        );
        // Only the dropout at 10 s splits the flight.
        assert_eq!(l["segments"], 2, "{s}");
        assert_eq!(manifest(&ds)["logs"][0]["gaps"], l["gaps"]);
        assert!(
            l["warnings"].to_string().contains(
                "topic /odom: 3 messages come after a message with a later log time in the file"
            ),
            "{s}"
        );
        // The independent computation, with the same rule, agrees segment by segment.
        if fmt == "ros1mcap" {
            let rep = matches_independent(
                &log,
                &ds,
                ["/odom", "/reference", "/cmd_vel"],
                "log_time",
                N,
            );
            assert_eq!(rep["segments"], 2, "{rep}");
        }
        // Without the late messages: the same, with no warning about the order.
        let clean = frames_log(
            dir.path(),
            "odom",
            fmt,
            &format!("clean_{fmt}"),
            &["base_link"],
        );
        let s = summary_of(&clean, &ds, &[]);
        assert_eq!(s["logs"][0]["segments"], 2, "{s}");
        assert!(
            !s["logs"][0]["warnings"]
                .to_string()
                .contains("later log time"),
            "{s}"
        );

        let out = dir.path().join("strict.parquet");
        // The late messages repeat the times of messages already there: once sorted in, they
        // are duplicates, which --strict refuses first; the clean log fails at its jump.
        let jump = "topic /odom, message 2401 (log_time): time jumps from 1700000010 s to \
                    1700000010.5 s (120.0 median periods";
        let repeat = "repeats that of the message before it (a duplicate";
        for (input, want) in [(&log, repeat), (&clean, jump)] {
            let o = fails(
                dnnctl()
                    .args(["ingest", "--strict"])
                    .arg(input)
                    .arg("-o")
                    .arg(&out),
            );
            let err = stderr(&o);
            assert!(err.contains(want), "{fmt}: {err}");
            assert!(
                err.contains(input.file_name().unwrap().to_str().unwrap()),
                "{err}"
            );
            assert_eq!(o.status.code(), Some(2));
            assert!(!out.exists());
        }
    }
}

/// A garbage /tf message (an array count of 2^32 - 1 in 14 bytes) is an error naming the
/// file, the topic and the message, in CDR and ROS 1; nothing is written, nothing panics.
#[test]
fn a_garbage_tf_message_is_an_error_naming_its_place() {
    let dir = tempdir();
    for fmt in ["db3", "bag1"] {
        let log = frames_log(dir.path(), "tf", fmt, &format!("bad_{fmt}"), &["bad"]);
        let ds = dir.path().join("d.parquet");
        let out = fails(
            dnnctl()
                .args(["ingest", "--child-frame", "quad"])
                .arg(&log)
                .arg("-o")
                .arg(&ds),
        );
        let err = stderr(&out);
        assert!(
            err.contains(&format!("bad_{fmt}"))
                && err.contains("topic /tf, message 3931: array of 4294967295 elements cannot fit"),
            "{fmt}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(out.status.code(), Some(2));
        assert!(!ds.exists());
    }
}

/// The `gaps` key of a non-finite field (`make_logs.py`'s `nan`).
fn nonfinite_gap(field: &str, topic: &str) -> String {
    format!("non-finite field {field} in {topic} (NaN or infinity; the messages are left out)")
}

/// NaN or infinite values in messages are dropouts: `make_logs.py odom-FMT ... nan` writes
/// (with rosbags' serializers: a ROS 1 bag, a rosbag2 sqlite3 folder in CDR; and JSON
/// channels with null) a NaN position x at 5 s, a NaN orientation z at 7 s, a NaN twist y in
/// two consecutive messages at 12 s, a NaN command x at 15 s and an infinite command z at
/// 20.5 s. Each message is left out, counted per topic and field in the summary's and the
/// manifest's `gaps`, and splits the segment: 2 segments (the mocap dropout at 10 s) + 5.
/// The dataset matches the independent computation, which applies the same rule, segment by
/// segment. `--strict` refuses the first, naming the file, topic, message and field.
#[test]
fn non_finite_fields_in_bags_are_counted_dropouts_and_strict_errors() {
    let dir = tempdir();
    for fmt in ["bag1", "db3", "json"] {
        let log = frames_log(
            dir.path(),
            "odom",
            fmt,
            &format!("nan_{fmt}"),
            &["base_link", "nan"],
        );
        let ds = dir.path().join(format!("nan_{fmt}.parquet"));
        let s = summary_of(&log, &ds, &[]);
        let l = &s["logs"][0];
        for (field, topic, n) in [
            ("pose.pose.position.x", "/odom", 1),
            ("pose.pose.orientation.z", "/odom", 1),
            ("twist.twist.linear.y", "/odom", 2),
            ("linear.x", "/cmd_vel", 1),
            ("linear.z", "/cmd_vel", 1),
        ] {
            assert_eq!(
                l["gaps"][nonfinite_gap(field, topic)],
                n,
                "{fmt} {field}: {s}"
            );
        }
        assert_eq!(l["segments"], 7, "{fmt}: {s}");
        assert_eq!(manifest(&ds)["logs"][0]["gaps"], l["gaps"]);
        let w = l["warnings"].to_string();
        assert!(
            w.contains("topic /odom: 4 messages with a non-finite field")
                && w.contains("the first: message 1200, field pose.pose.position.x")
                && w.contains("topic /cmd_vel: 2 messages with a non-finite field"),
            "{fmt}: {w}"
        );
        let rep = matches_independent(
            &log,
            &ds,
            ["/odom", "/reference", "/cmd_vel"],
            "log_time",
            N,
        );
        assert_eq!(rep["segments"], 7, "{rep}");

        let out = dir.path().join("strict.parquet");
        let o = fails(
            dnnctl()
                .args(["ingest", "--strict"])
                .arg(&log)
                .arg("-o")
                .arg(&out),
        );
        let err = stderr(&o);
        assert!(
            err.contains(&format!("nan_{fmt}"))
                && err.contains(
                    "topic /odom, message 1200, field pose.pose.position.x: expected a finite \
                     number, found NaN or infinity"
                ),
            "{fmt}: {err}"
        );
        assert_eq!(o.status.code(), Some(2));
        assert!(!out.exists());
    }
}

/// A log whose every command has a NaN field has no usable commands: the error says so,
/// with the topic and the field, and lists the log's topics; nothing is written.
#[test]
fn a_log_with_only_nan_commands_says_it_has_no_usable_commands() {
    let dir = tempdir();
    for fmt in ["bag1", "db3"] {
        let log = frames_log(
            dir.path(),
            "odom",
            fmt,
            &format!("nancmd_{fmt}"),
            &["base_link", "nancmd"],
        );
        let ds = dir.path().join("d.parquet");
        let o = fails(&mut ingest_cmd(&log, None, &ds, &[]));
        let err = stderr(&o);
        for want in [
            "the log has no usable commands: every one of the 3000 messages of the command \
             topic /cmd_vel has a non-finite field (NaN or infinity: linear.x in 3000)",
            "topics in the log:",
            "/odom  nav_msgs",
        ] {
            assert!(err.contains(want), "{fmt}: {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(o.status.code(), Some(2));
        assert!(!ds.exists());
    }
}

/// A non-finite transform on /tf: counted with its child frame; `--strict` names the
/// message's index on the topic (1350: the 1200 earlier `quad` transforms share the topic
/// with 150 messages of `odom` alone), not the transform's row (1200), and the child frame.
#[test]
fn a_non_finite_tf_transform_is_named_by_message_and_child_frame() {
    let dir = tempdir();
    let log = frames_log(dir.path(), "tf", "bag1", "tf_nan", &["nan"]);
    let ds = dir.path().join("d.parquet");
    let s = summary_of(&log, &ds, &["--child-frame", "quad"]);
    let l = &s["logs"][0];
    let key = nonfinite_gap(
        "transforms.transform.translation.x",
        "/tf, child frame `quad`",
    );
    assert_eq!(l["gaps"][&key], 1, "{s}");
    assert_eq!(l["segments"], 3, "{s}");
    let out = ok(python()
        .arg(crate::python::python_script("expected_dataset.py"))
        .arg(&log)
        .arg(&ds)
        .args(["--pose", "/tf", "--reference", "/reference"])
        .args(["--command", "/cmd_vel", "--time", "log_time"])
        .args(["--n", &N.to_string(), "--child-frame", "quad"]));
    assert_matches(&serde_json::from_slice(&out.stdout).unwrap(), N);
    let o = fails(
        dnnctl()
            .args(["ingest", "--strict", "--child-frame", "quad"])
            .arg(&log)
            .arg("-o")
            .arg(dir.path().join("s.parquet")),
    );
    let err = stderr(&o);
    assert!(
        err.contains(
            "tf_nan.bag: topic /tf, message 1350, child frame `quad`, field \
             transforms.transform.translation.x: expected a finite number"
        ),
        "{err}"
    );
}

/// The pose and the reference as two child frames of one /tf topic (`make_logs.py tf-FMT
/// ... tfref`: the reference as child frame `target`, no /reference topic): `--child-frame`
/// and `--reference-child-frame` read each with its own times, checked against the
/// independent computation. The same topic and child frame for both is an error (the error
/// would be zero at every step).
#[test]
fn the_pose_and_the_reference_can_be_two_child_frames_of_one_tf_topic() {
    let dir = tempdir();
    for fmt in ["db3", "bag1"] {
        let log = frames_log(dir.path(), "tf", fmt, &format!("tfref_{fmt}"), &["tfref"]);
        let ds = dir.path().join(format!("tfref_{fmt}.parquet"));
        let both = ["--pose-topic", "/tf", "--reference-topic", "/tf"];
        let mut args = both.to_vec();
        args.extend(["--child-frame", "quad", "--reference-child-frame", "target"]);
        let s = summary_of(&log, &ds, &args);
        let f = s["logs"][0]["frames"].to_string();
        assert!(
            f.contains("pose /tf: child frame `quad` (7081 of")
                && f.contains("reference /tf: child frame `target` (3000 of"),
            "{fmt}: {s}"
        );
        let out = ok(python()
            .arg(crate::python::python_script("expected_dataset.py"))
            .arg(&log)
            .arg(&ds)
            .args(["--pose", "/tf", "--reference", "/tf"])
            .args(["--command", "/cmd_vel", "--time", "log_time"])
            .args(["--n", &N.to_string(), "--child-frame", "quad"])
            .args(["--reference-child-frame", "target"]));
        assert_matches(&serde_json::from_slice(&out.stdout).unwrap(), N);

        let bad = dir.path().join("bad.parquet");
        let mut args = both.to_vec();
        args.extend(["--child-frame", "quad"]);
        let o = fails(
            dnnctl()
                .arg("ingest")
                .args(&args)
                .arg(&log)
                .arg("-o")
                .arg(&bad),
        );
        let err = stderr(&o);
        assert!(
            err.contains(
                "the pose and the reference are both topic /tf with child frame `quad`: the \
                 error would be zero"
            ),
            "{fmt}: {err}"
        );
        assert_eq!(o.status.code(), Some(2));
        assert!(!bad.exists());
    }
}
