//! From MCAP messages to the three role series: which topic is what (flags, mapping file,
//! `dnnctl fly`'s names, or the schemas when they leave one choice), and the fields of each
//! supported type. One pass over the file decodes every topic whose type is known; the
//! roles are chosen afterwards, so that the error for a missing or ambiguous role can list
//! every topic with its schema and message count.
//!
//! Dropouts, not aborts: a message with a non-finite value in a field used, or whose time goes
//! back, is left out, counted per topic and reason in [`LogSeries::gaps`] and splits the
//! segment ([`LogSeries::breaks_s`]); forward time jumps are counted. Real logs have them (a
//! tracker losing the body publishes NaN), and one bad message should not cost the flight;
//! `--strict` makes each an error naming the file, topic, message index and field.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::mapping::{Frame, Mapping, PoseMapping, TimeSource};
use crate::rows;
use crate::series::{CommandSeries, LogSeries, PoseSeries};
use crate::IngestError;
use dnnctl_frames::clock::rate_and_span;
use dnnctl_frames::rotation::{body_to_world, yaw_of};
use dnnctl_logs::container::{ChannelRec, Message, ScanReport, Visitor};
use dnnctl_logs::mcap_in;
use dnnctl_logs::rosmsg::{EmitRow, Layout, Plan, Wire};
use dnnctl_logs::{container, LogError};

mod collect;
mod role_choice;
mod roles;
mod types;

use collect::{Collector, TopicData};
use role_choice::{frame_of, listing, role_child, role_rows, Role};

pub use role_choice::NO_COMMAND_SOURCE;
pub use types::SUPPORTED_TYPES;
use types::*;

/// The files of one log: MCAP bytes in memory, or files read by [`container::scan_file`].
#[derive(Clone, Copy)]
enum Files<'a> {
    Bytes(&'a [(PathBuf, Vec<u8>)]),
    Paths(&'a [PathBuf]),
}

impl Files<'_> {
    fn paths(&self) -> Vec<PathBuf> {
        match self {
            Files::Bytes(f) => f.iter().map(|f| f.0.clone()).collect(),
            Files::Paths(p) => p.to_vec(),
        }
    }

    /// Scans file `i`; returns its report and its size in bytes.
    fn scan(
        &self,
        i: usize,
        strict: bool,
        v: &mut dyn Visitor,
    ) -> Result<(ScanReport, u64), IngestError> {
        match self {
            Files::Bytes(f) => Ok((
                mcap_in::scan(&f[i].0, &f[i].1, strict, v)?,
                f[i].1.len() as u64,
            )),
            Files::Paths(p) => {
                let size = std::fs::metadata(&p[i]).map(|m| m.len()).unwrap_or(0);
                Ok((container::scan_file(&p[i], strict, v)?, size))
            }
        }
    }
}

/// Reads one log made of one or more files (a rosbag2 folder's splits are one log), each
/// streamed from disk whatever its container (MCAP, ROS 1 bag, sqlite3, zstd-compressed);
/// `message_zstd`: every message's bytes are zstd-compressed (rosbag2 message mode).
pub fn read_log(
    name: &str,
    files: &[PathBuf],
    message_zstd: bool,
    mapping: &Mapping,
    strict: bool,
    progress: &mut dyn FnMut(u64),
) -> Result<(LogSeries, Vec<ScanReport>), IngestError> {
    let log = LogFiles {
        name,
        files: Files::Paths(files),
        message_zstd,
        strict,
    };
    read_files(log, mapping, progress)
}

/// [`read_log`] on MCAP files already in memory: `(path for messages, bytes)`.
pub fn read_mcap_bytes(
    name: &str,
    files: &[(PathBuf, Vec<u8>)],
    mapping: &Mapping,
    strict: bool,
    progress: &mut dyn FnMut(u64),
) -> Result<(LogSeries, Vec<ScanReport>), IngestError> {
    let log = LogFiles {
        name,
        files: Files::Bytes(files),
        message_zstd: false,
        strict,
    };
    read_files(log, mapping, progress)
}

/// One log's files and how they are read.
#[derive(Clone, Copy)]
struct LogFiles<'a> {
    name: &'a str,
    files: Files<'a>,
    /// Every message's bytes are zstd-compressed (rosbag2 message mode).
    message_zstd: bool,
    strict: bool,
}

fn read_files(
    log: LogFiles,
    mapping: &Mapping,
    progress: &mut dyn FnMut(u64),
) -> Result<(LogSeries, Vec<ScanReport>), IngestError> {
    // Fields of a role whose topic is not named apply to the topic chosen for the role: the
    // roles are chosen in a first pass, then the log is read with those topics named, so that
    // the fields are used (or the error lists the fields the type has), never ignored.
    let unnamed = [
        mapping.pose.topic.is_none() && mapping.pose.fields_given(),
        mapping.reference.topic.is_none() && mapping.reference.fields_given(),
        mapping.command.topic.is_none()
            && (mapping.command.fields.is_some() || mapping.command.stamp.is_some()),
    ];
    if unnamed.iter().any(|u| *u) {
        let mut plain = mapping.clone();
        if unnamed[0] {
            plain.pose = Default::default();
        }
        if unnamed[1] {
            plain.reference = Default::default();
        }
        if unnamed[2] {
            plain.command = Default::default();
        }
        let (first, _) = read_pass(log, &plain, &mut |_| {})?;
        let mut named = mapping.clone();
        // Command fields but no command topic: the second pass refuses it, with the topics.
        let unnamed = [unnamed[0], unnamed[1], unnamed[2] && first.has_commands()];
        let [pose, reference, command] = &first.roles;
        if unnamed[0] {
            named.pose.topic = Some(pose.source.clone());
        }
        if unnamed[1] {
            named.reference.topic = Some(reference.source.clone());
        }
        if unnamed[2] {
            named.command.topic = Some(command.source.clone());
        }
        return read_pass(log, &named, progress);
    }
    read_pass(log, mapping, progress)
}

fn read_pass(
    log: LogFiles,
    mapping: &Mapping,
    progress: &mut dyn FnMut(u64),
) -> Result<(LogSeries, Vec<ScanReport>), IngestError> {
    let LogFiles {
        name,
        files,
        message_zstd,
        strict,
    } = log;
    let paths = files.paths();
    let mut c = Collector {
        mapping,
        topics: Vec::new(),
        by_topic: BTreeMap::new(),
        by_channel: vec![None; 1 << 16],
        path: paths.first().cloned().unwrap_or_default(),
        scratch: Vec::new(),
        progress,
        base: 0,
        message_zstd,
        unzipped: Vec::new(),
    };
    let (warnings, lost, reports) = scan_all(files, &paths, strict, &mut c)?;
    let path = paths.first().cloned().unwrap_or_default();
    let mut topics = c.topics;
    let role_choice::Choice {
        sources: role_sources,
        picks,
        no_commands,
    } = role_choice::choose(&path, &topics, mapping)?;
    let warnings = [warnings, sort_by_log_time(&mut topics, &picks)].concat();
    refuse_one_topic_for_two_roles(&path, &topics, &picks, mapping)?;
    let frames = child_frames(&path, &topics, &picks, mapping)?;
    let use_header = header_clock(&path, &topics, &picks, mapping)?;
    let time_source = if use_header { "header" } else { "log_time" };
    let mut series = LogSeries {
        name: name.to_string(),
        time_source: time_source.into(),
        warnings,
        lost,
        roles: role_sources,
        frames,
        no_commands,
        ..Default::default()
    };
    let pass = Pass {
        path: &path,
        topics: &topics,
        mapping,
        strict,
        use_header,
    };
    // A tracking log's picks are the pose's and the reference's only.
    for (k, role) in [Role::Pose, Role::Reference, Role::Command]
        .into_iter()
        .enumerate()
        .take(picks.len())
    {
        roles::read_role(&pass, &topics[picks[k]], role, k, &mut series)?;
    }
    Ok((series, reports))
}

/// The roles' topics put in log-time order ([`TopicData::sort_by_log_time`]); a warning for
/// each that was not in order in the file. Nothing is lost: the messages are read as a
/// reader that sorts by log time gives them.
fn sort_by_log_time(topics: &mut [TopicData], picks: &[usize]) -> Vec<String> {
    let mut warnings = Vec::new();
    let mut done = Vec::new();
    for &k in picks {
        if done.contains(&k) {
            continue;
        }
        done.push(k);
        if let Some((n, first)) = topics[k].sort_by_log_time() {
            warnings.push(format!(
                "topic {}: {n} messages come after a message with a later log time in the file \
                 (the first: message {first}); they were read in log-time order (MCAP and bags \
                 do not require time order)",
                topics[k].topic
            ));
        }
    }
    warnings
}

/// What every role of one pass is read with.
struct Pass<'a> {
    path: &'a PathBuf,
    topics: &'a [TopicData],
    mapping: &'a Mapping,
    strict: bool,
    /// Times are the header stamps (else the log times).
    use_header: bool,
}

/// Every file of the log scanned through `c`: the warnings of its findings and losses, the
/// messages lost by reason, and each file's report.
#[allow(clippy::type_complexity)]
fn scan_all(
    files: Files,
    paths: &[PathBuf],
    strict: bool,
    c: &mut Collector,
) -> Result<(Vec<String>, BTreeMap<String, u64>, Vec<ScanReport>), IngestError> {
    let mut reports = Vec::new();
    let mut warnings = Vec::new();
    let mut lost = BTreeMap::new();
    for (i, f) in paths.iter().enumerate() {
        c.path = f.clone();
        c.by_channel.iter_mut().for_each(|x| *x = None);
        let (rep, size) = files.scan(i, strict, c)?;
        c.base += size;
        (c.progress)(c.base);
        for x in &rep.findings {
            warnings.push(rep.warning(f, x));
        }
        for (why, n) in &rep.lost {
            warnings.push(format!("{}: {n} messages lost: {why}", f.display()));
            *lost.entry(why.clone()).or_default() += n;
        }
        if let Some(at) = rep.truncated_at {
            warnings.push(format!(
                "{}: truncated at byte offset {at}; the {} complete messages before it were \
                 used, the messages after it are lost (their number is not known: the summary \
                 or index is cut off)",
                f.display(),
                rep.messages
            ));
        }
        reports.push(rep);
    }
    Ok((warnings, lost, reports))
}

/// One topic as both the pose and the reference is meaningful only as two child frames of
/// a transform topic: otherwise the error would be zero at every step.
fn refuse_one_topic_for_two_roles(
    path: &Path,
    topics: &[TopicData],
    picks: &[usize],
    mapping: &Mapping,
) -> Result<(), IngestError> {
    if picks[0] == picks[1] {
        let t = &topics[picks[0]];
        let pose = role_child(t, mapping, Role::Pose);
        if pose.is_none() || pose == role_child(t, mapping, Role::Reference) {
            return Err(IngestError::Topic {
                path: path.to_path_buf(),
                what: format!(
                    "the pose and the reference are both topic {}{}: the error would be zero (a \
                     topic is read with one set of fields); \
                     name another reference topic (--reference-topic), or on a transform topic \
                     the reference's child frame (--reference-child-frame NAME, or child_frame \
                     in the mapping's [reference])",
                    t.topic,
                    pose.map(|c| format!(" with child frame `{}`", t.children[c]))
                        .unwrap_or_default()
                ),
                topics: listing(topics),
            });
        }
    }
    Ok(())
}

/// The child frame kept for each role read from a transform topic (a line per role for the
/// manifest), or the error when a topic needs one and none is chosen, or the chosen one is
/// never there.
fn child_frames(
    path: &Path,
    topics: &[TopicData],
    picks: &[usize],
    mapping: &Mapping,
) -> Result<Vec<String>, IngestError> {
    let roles = [Role::Pose, Role::Reference, Role::Command];
    let mut frames = Vec::new();
    for (k, &i) in picks.iter().enumerate() {
        let t = &topics[i];
        if t.error.is_some() {
            continue; // reported below, with the message
        }
        let present = if t.frames.is_empty() {
            "none (the topic has no messages)".to_string()
        } else {
            t.frames_text()
        };
        let want = role_child(t, mapping, roles[k]).map(|c| &t.children[c]);
        match want {
            None if t.needs_child => {
                return Err(IngestError::Topic {
                    path: path.to_path_buf(),
                    what: format!(
                        "the {} topic {} ({}) carries transforms of several child frames; choose \
                         one with --child-frame NAME (or child_frame in the mapping's [{}]); \
                         child frames present: {present}",
                        roles[k].name(),
                        t.topic,
                        t.schema,
                        roles[k].name()
                    ),
                    topics: listing(topics),
                })
            }
            Some(want) if role_rows(t, mapping, roles[k]) == 0 => {
                return Err(IngestError::Topic {
                    path: path.to_path_buf(),
                    what: format!(
                        "the child frame `{want}` chosen for the {} never appears in topic {} \
                         ({}); child frames present: {present}",
                        roles[k].name(),
                        t.topic,
                        t.schema
                    ),
                    topics: listing(topics),
                })
            }
            Some(want) => frames.push(format!(
                "{} {}: child frame `{want}` ({} of the topic's transforms)",
                roles[k].name(),
                t.topic,
                role_rows(t, mapping, roles[k])
            )),
            None => {}
        }
    }
    Ok(frames)
}

/// One clock for all roles: whether the times are the header stamps (every selected topic has
/// them, or the mapping says so) rather than the log times.
fn header_clock(
    path: &Path,
    topics: &[TopicData],
    picks: &[usize],
    mapping: &Mapping,
) -> Result<bool, IngestError> {
    let all_stamped = picks.iter().all(|&i| {
        let t = &topics[i];
        let s = t.decoder.as_ref().ok().and_then(|(_, s)| s.stamp);
        match s {
            Some(col) => t.rows.chunks(t.width).any(|r| r[1 + col] != 0.0),
            None => false,
        }
    });
    Ok(match mapping.options.time {
        TimeSource::Auto => all_stamped,
        TimeSource::Header => {
            if !all_stamped {
                return Err(IngestError::Mapping {
                    path: path.to_path_buf(),
                    what: "options.time = \"header\", but a selected topic has no header stamps \
                           (use \"log_time\" or \"auto\")"
                        .into(),
                });
            }
            true
        }
        TimeSource::LogTime => false,
    })
}

/// Whether a quaternion is (close to) unit length, so that its yaw means something.
fn unit_quaternion(q: &[f64; 4]) -> bool {
    let n2: f64 = q.iter().map(|x| x * x).sum();
    (n2 - 1.0).abs() < 0.1
}
