//! Errors (and dropouts) of the MCAP reader that name the topic, the message and the field.

use crate::common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use dnnctl_ingest::extract::read_mcap_bytes;
use dnnctl_ingest::series::LogSeries;
use dnnctl_ingest::{IngestError, Mapping};
use dnnctl_logs::Ros2McapWriter;

fn read(path: &std::path::Path, m: &Mapping, strict: bool) -> Result<LogSeries, IngestError> {
    let bytes = std::fs::read(path).unwrap();
    read_mcap_bytes("x", &[(PathBuf::from(path), bytes)], m, strict, &mut |_| {}).map(|r| r.0)
}

/// A NaN in a role's message is a counted dropout that splits segments; `--strict` refuses
/// it, naming the topic, the message and the field.
#[test]
fn nan_in_a_message_is_a_dropout_and_a_strict_error_naming_topic_message_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.mcap");
    let (poses, mut steps) = common::synthetic_flight(1.0);
    steps[5].estimate.position_m[1] = f64::NAN;
    steps[7].truth.position_m[0] = f64::INFINITY; // not a role: not counted
    let mut w = Ros2McapWriter::create(&path, &BTreeMap::new()).unwrap();
    common::write_flight(&mut w, &poses, &steps);
    w.finish().unwrap();
    let s = read(&path, &Mapping::default(), false).unwrap();
    let key = "non-finite field pose.pose.position.y in /odom (NaN or infinity; the messages \
               are left out)";
    assert_eq!(s.gaps.get(key), Some(&1), "{:?}", s.gaps);
    assert_eq!(s.gaps.len(), 1, "{:?}", s.gaps);
    assert_eq!(s.pose.t_s.len(), steps.len() - 1);
    // Split at the latest pose kept before it: message 4's time.
    assert_eq!(s.breaks_s, vec![s.pose.t_s[4]]);
    let e = read(&path, &Mapping::default(), true)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("topic /odom, message 5, field pose.pose.position.y: expected a finite number"),
        "{e}"
    );
}

#[test]
fn a_field_path_that_does_not_exist_lists_the_fields() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let (poses, steps) = common::synthetic_flight(0.5);
    let mut w = Ros2McapWriter::create(&path, &BTreeMap::new()).unwrap();
    common::write_flight(&mut w, &poses, &steps);
    w.finish().unwrap();
    let mut m = Mapping::default();
    m.command.topic = Some("/cmd_vel".into());
    m.command.fields = Some(vec![
        "linear.x".into(),
        "linear.y".into(),
        "lienar.z".into(),
    ]);
    let e = read(&path, &m, false).unwrap_err().to_string();
    assert!(e.contains("no field `lienar`"), "{e}");
    assert!(e.contains("its fields are: linear, angular"), "{e}");
}
