//! The MCAP writer's conventions without a third-party reader: the twist of an odometry is
//! in the body frame (REP 105), and a message earlier than the last (or at a NaN time) is
//! refused with nothing left at the destination. (Its output decoded by Foxglove's Python
//! readers: `writer_interop.rs`, feature `interop`.)

use crate::common;

use std::collections::BTreeMap;

use dnnctl_frames::rotation::world_to_body;
use dnnctl_logs::Ros2McapWriter;

#[test]
fn twist_in_body_frame_follows_rep_105() {
    // Yaw 90 degrees: world +x velocity is body -y.
    let q = [
        0.0,
        0.0,
        (std::f64::consts::FRAC_PI_4).sin(),
        (std::f64::consts::FRAC_PI_4).cos(),
    ];
    let b = world_to_body(&q, &[1.0, 0.0, 0.0]);
    assert!(
        b[0].abs() < 1e-12 && (b[1] + 1.0).abs() < 1e-12 && b[2].abs() < 1e-12,
        "{b:?}"
    );
}

#[test]
fn writer_rejects_time_going_back_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let (poses, _) = common::synthetic_flight(0.1);
    let mut w = Ros2McapWriter::create(&path, &BTreeMap::new()).unwrap();
    w.pose(&poses[5]).unwrap();
    let e = w.pose(&poses[1]).unwrap_err().to_string();
    assert!(e.contains("earlier than the last message"), "{e}");
    let mut nan = poses[6];
    nan.t_s = f64::NAN;
    assert!(w.pose(&nan).is_err());
    drop(w);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
