//! Every command duplicated at the same time with its sign flipped, in a ROS 1 bag and a
//! rosbag2 sqlite3 folder written by rosbags (`tests/python/make_duplicates.py`; the MCAP
//! case, written by dnnctl's own writer, is in `tests/faults_data.rs`): the first at each
//! time is kept, the repeats are counted and named, the control steps and samples are those
//! of the flight with each command once (issue 20, item 6). (`--strict` on these flights
//! refuses their 0.5 s motion-capture dropout first; the MCAP test checks it refuses a repeat.)

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::python::{python, python_script};
use crate::util::{dnnctl, manifest, ok, stderr, tempdir};

fn write(dir: &Path, kind: &str, name: &str, once: bool) -> PathBuf {
    let out = dir.join(name);
    let mut c = python();
    c.arg(python_script("make_duplicates.py"))
        .arg(kind)
        .arg(&out);
    if once {
        c.arg("once");
    }
    ok(&mut c);
    out
}

fn ingest(log: &Path, out: &Path) -> (Value, String) {
    let o = ok(dnnctl()
        .args(["ingest", "--samples-per-axis", "2000"])
        .arg(log)
        .arg("-o")
        .arg(out));
    (manifest(out), stderr(&o))
}

#[test]
fn every_command_twice_in_a_bag_and_a_db3_is_counted_not_doubled() {
    let dir = tempdir();
    let d = dir.path();
    for (kind, name, topic) in [
        ("bag1", "f.bag", "/bebop/cmd_vel"),
        ("db3", "f_db3", "/drone/cmd"),
    ] {
        let twice = write(d, kind, &format!("twice_{name}"), false);
        let once = write(d, kind, &format!("once_{name}"), true);
        let (m2, err) = ingest(&twice, &d.join(format!("{kind}2.parquet")));
        let (m1, _) = ingest(&once, &d.join(format!("{kind}1.parquet")));
        let (l2, l1) = (&m2["logs"][0], &m1["logs"][0]);
        assert_eq!(l2["control_steps"], l1["control_steps"], "{kind}: {l2}");
        assert_eq!(l2["samples_available"], l1["samples_available"], "{kind}");
        let dups = format!("duplicate times in {topic}");
        let n: u64 = l2["gaps"]
            .as_object()
            .unwrap()
            .iter()
            .filter(|(k, _)| k.contains(&dups))
            .map(|(_, v)| v.as_u64().unwrap())
            .sum();
        assert_eq!(n, 3000, "{kind}: {l2}");
        assert!(
            err.contains("(3000 of them with other values)"),
            "{kind}: {err}"
        );
        for a in ["x", "y", "z"] {
            assert_eq!(m2["axes"][a]["u"], m1["axes"][a]["u"], "{kind} axis {a}");
        }
    }
}
