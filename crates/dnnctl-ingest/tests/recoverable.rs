//! Input that used to be refused although nothing in it is lost (issue 20, item 8): an MCAP
//! whose messages are not in log-time order (the format allows it) is read as the same
//! messages in order, with a warning; a ULog sample with a glitched timestamp (one flipped
//! byte) is a counted dropout, not the end of the flight; `strict` refuses the glitch,
//! naming the topic and the message.

use crate::scan;

use std::io::Cursor;
use std::path::{Path, PathBuf};

use dnnctl_ingest::extract::read_mcap_bytes;
use dnnctl_ingest::series::LogSeries;
use dnnctl_ingest::ulog::read_ulog_log;
use dnnctl_ingest::{IngestError, Mapping};

/// A 3 s flight as `dnnctl fly` writes it, in time order.
fn flight() -> Vec<u8> {
    scan::flight_mcap(3.0)
}

/// The messages of `b` written again in the order `order` puts them in (chunked, indexed).
fn reordered(b: &[u8], order: impl FnOnce(&mut Vec<mcap::Message<'static>>)) -> Vec<u8> {
    let mut msgs: Vec<_> = mcap::MessageStream::new(b)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            mcap::Message {
                data: std::borrow::Cow::Owned(m.data.into_owned()),
                ..m
            }
        })
        .collect();
    order(&mut msgs);
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(16_000))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    for m in &msgs {
        w.write(m).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn read(b: &[u8], strict: bool) -> Result<LogSeries, IngestError> {
    let files = [(PathBuf::from("f.mcap"), b.to_vec())];
    read_mcap_bytes("f", &files, &Mapping::default(), strict, &mut |_| {}).map(|(s, _)| s)
}

/// The series as the test compares them: times, positions, commands, segment breaks and
/// what was left out.
fn key(s: &LogSeries) -> impl PartialEq + std::fmt::Debug {
    (
        s.pose.t_s.clone(),
        s.pose.position_m.clone(),
        s.reference.t_s.clone(),
        s.command.t_s.clone(),
        s.command.u.clone(),
        s.breaks_s.clone(),
        s.gaps.clone(),
        s.lost.clone(),
    )
}

#[test]
fn an_mcap_out_of_time_order_reads_as_the_same_messages_in_order() {
    let clean = flight();
    let want = read(&clean, true).unwrap();
    assert!(want.warnings.iter().all(|w| !w.contains("log-time order")));
    let reversed = reordered(&clean, |m| m.reverse());
    // Every channel's messages in a block of its own, the blocks in reverse channel order
    // (a recorder that buffers per topic).
    let by_channel = reordered(&clean, |m| {
        m.sort_by_key(|m| std::cmp::Reverse(m.channel.id))
    });
    // Blocks of 40 messages, every other one reversed (threads flushing out of turn).
    let blocks = reordered(&clean, |m| {
        for (k, b) in m.chunks_mut(40).enumerate() {
            if k % 2 == 1 {
                b.reverse();
            }
        }
    });
    for (name, b) in [
        ("reversed", &reversed),
        ("by channel", &by_channel),
        ("blocks", &blocks),
    ] {
        for strict in [false, true] {
            let got = read(b, strict).unwrap_or_else(|e| panic!("{name} (strict {strict}): {e}"));
            assert_eq!(key(&got), key(&want), "{name}");
            // Each role's topic that was out of order is named, with how many messages;
            // topics in blocks of their own are each in order.
            let w = got.warnings.join("\n");
            assert_eq!(
                w.contains("topic /odom: ") && w.contains("read in log-time order"),
                name != "by channel",
                "{name}: {w}"
            );
        }
    }
}

/// The PX4 fixture, and the byte offsets of the `timestamp` fields of one topic's samples.
fn px4() -> (Vec<u8>, Vec<usize>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../dnnctl-logs/tests/data/px4.ulg");
    let b = std::fs::read(path).unwrap();
    let log = dnnctl_logs::ulog::parse(&b).unwrap();
    let t = log
        .topics
        .iter()
        .find(|t| t.label() == "vehicle_local_position")
        .unwrap();
    let f = t.field("timestamp").unwrap();
    let at = t.samples.iter().map(|s| s.0 + f.offset).collect();
    (b, at)
}

fn read_ulog(b: &[u8], strict: bool) -> Result<LogSeries, IngestError> {
    read_ulog_log("px4", Path::new("px4.ulg"), b, &Mapping::default(), strict)
}

#[test]
fn a_glitched_ulog_timestamp_is_a_counted_dropout_and_a_strict_error() {
    let (clean, at) = px4();
    let want = read_ulog(&clean, true).unwrap();
    let k = at.len() / 2;
    // One flipped byte: the time of sample k jumps 2^40 us (12.7 days) ahead (a time
    // outlier, counted as in every format), or goes back by 2^16 us (65 ms, behind the
    // samples before it at the fixture's 50 Hz and more: a glitch).
    for (byte, bit, key, warning, error) in [
        (
            5usize,
            0u8,
            "time outliers in vehicle_local_position (timestamp times far ahead of both \
             neighbours; the messages are left out)",
            "vehicle_local_position: 1 messages whose time (timestamp) is far ahead",
            "a time outlier",
        ),
        (
            2,
            0,
            "timestamp glitches in vehicle_local_position (a time behind the latest kept, or \
             a jump the next sample comes back from; the samples are left out)",
            "vehicle_local_position: 1 samples with a glitched timestamp",
            "time goes backwards",
        ),
    ] {
        let mut b = clean.clone();
        let before = u64::from_le_bytes(b[at[k]..at[k] + 8].try_into().unwrap());
        b[at[k] + byte] ^= 1 << bit;
        let after = u64::from_le_bytes(b[at[k]..at[k] + 8].try_into().unwrap());
        let got = read_ulog(&b, false).unwrap_or_else(|e| panic!("byte {byte}: {e}"));
        assert_eq!(
            got.gaps.get(key),
            Some(&1),
            "{before} -> {after}: {:?} {:?}",
            got.gaps,
            got.warnings
        );
        assert_eq!(got.pose.t_s.len(), want.pose.t_s.len() - 1);
        // The glitch ends the segment, at the sample before it.
        let i = want
            .pose
            .t_s
            .iter()
            .position(|&t| t == before as f64 * 1e-6);
        let prev = want.pose.t_s[i.unwrap() - 1];
        assert!(got.breaks_s.contains(&prev), "{:?} {prev}", got.breaks_s);
        assert!(
            got.warnings.iter().any(|w| w.contains(warning)),
            "{:?}",
            got.warnings
        );
        assert!(after != before);
        let e = read_ulog(&b, true).unwrap_err().to_string();
        assert!(
            e.contains("px4.ulg") && e.contains("topic vehicle_local_position, message"),
            "{e}"
        );
        assert!(e.contains(error), "{e}");
    }
}

/// ULog gets the duplicate and time-outlier rules of MCAP, bags, rosbag2 and CSV, worded and
/// counted the same (`rows::OddTimes`): a sample that repeats the time of the one before is
/// left out (the first kept) and the segment goes on; a sample far ahead of both neighbours
/// is left out and the segment split; `strict` refuses the first of them.
#[test]
fn a_ulog_duplicate_or_time_outlier_is_counted_as_in_every_format() {
    let (clean, at) = px4();
    let want = read_ulog(&clean, true).unwrap();
    let stamp = |b: &[u8], i: usize| u64::from_le_bytes(b[at[i]..at[i] + 8].try_into().unwrap());
    let set =
        |b: &mut Vec<u8>, i: usize, v: u64| b[at[i]..at[i] + 8].copy_from_slice(&v.to_le_bytes());
    let k = at.len() / 3;
    let mut b = clean.clone();
    // Sample k repeats sample k-1's time; sample 2k is 1e6 s (11.6 days) ahead.
    let prev = stamp(&b, k - 1);
    set(&mut b, k, prev);
    let far = stamp(&b, 2 * k) + 1_000_000_000_000;
    set(&mut b, 2 * k, far);
    let got = read_ulog(&b, false).unwrap();
    let dup = "duplicate times in vehicle_local_position (timestamp times repeating the message \
               before; the first is kept, the repeats left out)";
    let out = "time outliers in vehicle_local_position (timestamp times far ahead of both \
               neighbours; the messages are left out)";
    assert_eq!(got.gaps.get(dup), Some(&1), "{:?}", got.gaps);
    assert_eq!(got.gaps.get(out), Some(&1), "{:?}", got.gaps);
    assert_eq!(got.pose.t_s.len(), want.pose.t_s.len() - 2);
    let w = got.warnings.join("\n");
    assert!(
        w.contains(&format!(
            "topic vehicle_local_position: 1 messages repeat the time (timestamp) of the \
             message before them (1 of them with other values): the first at each time is \
             kept, the repeats are left out; the first: message {k}"
        )),
        "{w}"
    );
    assert!(
        w.contains(&format!(
            "left out as time outliers and split segments; the first: message {}",
            2 * k
        )),
        "{w}"
    );
    // The outlier splits the segment at the sample before it; the duplicate does not.
    let t = |i: usize| stamp(&clean, i) as f64 * 1e-6;
    assert!(got.breaks_s.contains(&t(2 * k - 1)), "{:?}", got.breaks_s);
    assert!(!got.breaks_s.contains(&t(k - 1)), "{:?}", got.breaks_s);
    // --strict: the duplicate (first in the file) is the error, naming topic and message.
    let e = read_ulog(&b, true).unwrap_err().to_string();
    assert!(
        e.contains(&format!(
            "topic vehicle_local_position, message {k}, field timestamp"
        )) && e.contains("repeats that of the message before it"),
        "{e}"
    );
    let mut only_outlier = clean.clone();
    set(&mut only_outlier, 2 * k, far);
    let e = read_ulog(&only_outlier, true).unwrap_err().to_string();
    assert!(
        e.contains("a time outlier") && e.contains(&format!("message {}", 2 * k)),
        "{e}"
    );
}
