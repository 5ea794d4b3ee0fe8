//! A bag or MCAP read as a tracking log (pose and reference, no commands) when the mapping
//! says `[command] none = true`, in process and without Python: the synthetic flight as
//! `dnnctl fly`'s writer writes it (which has a `/cmd_vel`). A log without any command topic
//! takes the same path by the default rule; `tests/interop/tracking_bags.rs` checks that one
//! with third-party writers.

use crate::common;

use std::path::PathBuf;

use dnnctl_ingest::extract::{read_mcap_bytes, NO_COMMAND_SOURCE};
use dnnctl_ingest::mapping::NONE_BY_MAPPING;
use dnnctl_ingest::Mapping;

#[test]
fn command_none_reads_a_flight_with_commands_as_a_tracking_log() {
    let bytes = crate::scan::flight_mcap(1.0);
    let (_, steps) = common::synthetic_flight(1.0);
    let m = Mapping::from_toml("m.toml".as_ref(), "[command]\nnone = true\n").unwrap();
    let files = [(PathBuf::from("f.mcap"), bytes)];
    let (s, _) = read_mcap_bytes("f", &files, &m, true, &mut |_| {}).unwrap();
    assert_eq!(s.no_commands.as_deref(), Some(NONE_BY_MAPPING));
    assert!(s.command.t_s.is_empty() && s.command.u.is_empty());
    assert_eq!(s.roles[2].source, NO_COMMAND_SOURCE);
    assert_eq!(s.roles[0].source, "/odom");
    assert_eq!(s.roles[1].source, "/reference");
    assert_eq!(s.pose.t_s.len(), steps.len());
    assert_eq!(s.reference.t_s.len(), steps.len());
    // Resampled at the reference's times, with no command.
    let r = dnnctl_ingest::resample::resample(&s, &m.options).unwrap();
    let n: usize = r.segments.iter().map(|g| g.t_s.len()).sum();
    assert!(n + 2 >= steps.len(), "{n} of {}", steps.len());
}

#[test]
fn command_none_beside_a_key_that_reads_a_command_is_a_mapping_error() {
    for key in [
        "topic = \"/cmd_vel\"",
        "fields = [\"linear.x\", \"linear.y\", \"linear.z\"]",
        "control_sign = [1, -1, 1]",
    ] {
        let text = format!("[command]\nnone = true\n{key}\n");
        let e = Mapping::from_toml("m.toml".as_ref(), &text)
            .unwrap_err()
            .to_string();
        let name = key.split(' ').next().unwrap();
        assert!(
            e.contains("m.toml")
                && e.contains("command.none = true")
                && e.contains(&format!("command.{name}")),
            "{e}"
        );
    }
}
