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
use std::path::PathBuf;

use mcap::records::MessageHeader;
use serde_json::Value;

use crate::mapping::{Frame, Mapping, PoseMapping, TimeSource};
use crate::mcap_in::{self, ChannelRec, McapVisitor, ScanReport};
use crate::rosmsg::{EmitRow, Layout, Plan, Wire};
use crate::series::{rate_and_span, yaw_of, CommandSeries, LogSeries, PoseSeries};
use crate::{body_to_world, container, LogError};

mod collect;
mod role_choice;
mod types;

use collect::{Collector, TopicData};
use role_choice::{frame_of, listing, role_child, role_rows, Role};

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
        v: &mut dyn McapVisitor,
    ) -> Result<(ScanReport, u64), LogError> {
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
) -> Result<(LogSeries, Vec<ScanReport>), LogError> {
    read_files(
        name,
        Files::Paths(files),
        message_zstd,
        mapping,
        strict,
        progress,
    )
}

/// [`read_log`] on MCAP files already in memory: `(path for messages, bytes)`.
pub fn read_mcap_bytes(
    name: &str,
    files: &[(PathBuf, Vec<u8>)],
    mapping: &Mapping,
    strict: bool,
    progress: &mut dyn FnMut(u64),
) -> Result<(LogSeries, Vec<ScanReport>), LogError> {
    read_files(name, Files::Bytes(files), false, mapping, strict, progress)
}

fn read_files(
    name: &str,
    files: Files,
    message_zstd: bool,
    mapping: &Mapping,
    strict: bool,
    progress: &mut dyn FnMut(u64),
) -> Result<(LogSeries, Vec<ScanReport>), LogError> {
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
        let (first, _) = read_pass(name, files, message_zstd, &plain, strict, &mut |_| {})?;
        let mut named = mapping.clone();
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
        return read_pass(name, files, message_zstd, &named, strict, progress);
    }
    read_pass(name, files, message_zstd, mapping, strict, progress)
}

fn read_pass(
    name: &str,
    files: Files,
    message_zstd: bool,
    mapping: &Mapping,
    strict: bool,
    progress: &mut dyn FnMut(u64),
) -> Result<(LogSeries, Vec<ScanReport>), LogError> {
    let paths = files.paths();
    let mut reports = Vec::new();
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
    let mut warnings = Vec::new();
    let mut lost = BTreeMap::new();
    for (i, f) in paths.iter().enumerate() {
        c.path = f.clone();
        c.by_channel.iter_mut().for_each(|x| *x = None);
        let (rep, size) = files.scan(i, strict, &mut c)?;
        c.base += size;
        (c.progress)(c.base);
        for x in &rep.findings {
            warnings.push(if rep.profile == "rosbag2 sqlite3" {
                format!("{}: {}: {}", f.display(), x.record, x.what)
            } else {
                format!(
                    "{}: byte offset {}, {} record: {}",
                    f.display(),
                    x.offset,
                    x.record,
                    x.what
                )
            });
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
    let path = paths.first().cloned().unwrap_or_default();
    let topics = c.topics;

    let (mut role_sources, picks) = role_choice::choose(&path, &topics, mapping)?;
    let roles = [Role::Pose, Role::Reference, Role::Command];
    // One topic as both the pose and the reference is meaningful only as two child frames of
    // a transform topic: otherwise the error would be zero at every step.
    if picks[0] == picks[1] {
        let t = &topics[picks[0]];
        let pose = role_child(t, mapping, Role::Pose);
        if pose.is_none() || pose == role_child(t, mapping, Role::Reference) {
            return Err(LogError::Topic {
                path: path.clone(),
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
                topics: listing(&topics),
            });
        }
    }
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
                return Err(LogError::Topic {
                    path: path.clone(),
                    what: format!(
                        "the {} topic {} ({}) carries transforms of several child frames; choose \
                         one with --child-frame NAME (or child_frame in the mapping's [{}]); \
                         child frames present: {present}",
                        roles[k].name(),
                        t.topic,
                        t.schema,
                        roles[k].name()
                    ),
                    topics: listing(&topics),
                })
            }
            Some(want) if role_rows(t, mapping, roles[k]) == 0 => {
                return Err(LogError::Topic {
                    path: path.clone(),
                    what: format!(
                        "the child frame `{want}` chosen for the {} never appears in topic {} \
                         ({}); child frames present: {present}",
                        roles[k].name(),
                        t.topic,
                        t.schema
                    ),
                    topics: listing(&topics),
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
    // One clock for all roles.
    let all_stamped = picks.iter().all(|&i| {
        let t = &topics[i];
        let s = t.decoder.as_ref().ok().and_then(|(_, s)| s.stamp);
        match s {
            Some(col) => t.rows.chunks(t.width).any(|r| r[1 + col] != 0.0),
            None => false,
        }
    });
    let use_header = match mapping.options.time {
        TimeSource::Auto => all_stamped,
        TimeSource::Header => {
            if !all_stamped {
                return Err(LogError::Mapping {
                    path: path.clone(),
                    what: "options.time = \"header\", but a selected topic has no header stamps \
                           (use \"log_time\" or \"auto\")"
                        .into(),
                });
            }
            true
        }
        TimeSource::LogTime => false,
    };
    let time_source = if use_header { "header" } else { "log_time" };

    let mut series = LogSeries {
        name: name.to_string(),
        time_source: time_source.into(),
        warnings,
        lost,
        ..Default::default()
    };
    for k in 0..3 {
        let t = &topics[picks[k]];
        let (_, slots) = t.decoder.as_ref().expect("checked above");
        // Where a row is: its message's index on the topic, and the child frame kept from a
        // transform topic (a row is one transform of a message there).
        let child = role_child(t, mapping, roles[k]);
        let child_note = match (child, slots.child_frame) {
            (Some(c), Some(_)) => format!(", child frame `{}`", t.children[c]),
            _ => String::new(),
        };
        let msg_at = |m: usize| format!("message {}{child_note}", t.row_msg[m]);
        let at = |m: usize| format!("topic {}, {}", t.topic, msg_at(m));
        // The fields used: all the topic's numbers but a header stamp that is not the clock.
        let checked: Vec<usize> = (0..slots.paths.len())
            .filter(|&j| use_header || Some(j) != slots.stamp)
            .collect();
        let mut times = Vec::with_capacity(t.count as usize);
        // Rows kept: a row with a non-finite field is left out, counted per field, and splits
        // the segment there; so is a row whose time goes back (behind the latest kept); a
        // forward jump of more than gap_periods median periods is counted (resampling splits
        // segments at it). --strict refuses all three.
        let mut kept = Vec::with_capacity(t.count as usize);
        let mut back: Option<(usize, f64, f64, u64)> = None;
        let mut nonfinite: BTreeMap<&str, u64> = BTreeMap::new();
        let mut first_nonfinite: Option<(usize, &str)> = None;
        for (m, r) in t.rows.chunks(t.width).enumerate() {
            if child.is_some_and(|c| usize::from(t.row_child[m]) != c) {
                continue; // the other role's child frame
            }
            if let Some(&j) = checked.iter().find(|&&j| !r[1 + j].is_finite()) {
                let field = slots.paths[j].as_str();
                if strict {
                    return Err(LogError::NonFinite {
                        path: path.clone(),
                        place: format!("{}, field {field}", at(m)),
                    });
                }
                if let Some(&prev) = times.last() {
                    if series.breaks_s.last() != Some(&prev) {
                        series.breaks_s.push(prev);
                    }
                }
                *nonfinite.entry(field).or_insert(0) += 1;
                first_nonfinite.get_or_insert((m, field));
                continue;
            }
            let time = if use_header {
                r[1 + slots.stamp.expect("stamped")]
            } else {
                r[0]
            };
            if let Some(&prev) = times.last() {
                if time < prev {
                    if strict {
                        return Err(LogError::TimeBackwards {
                            path: path.clone(),
                            place: format!("{} ({time_source})", at(m)),
                            previous_s: prev,
                            found_s: time,
                        });
                    }
                    if series.breaks_s.last() != Some(&prev) {
                        series.breaks_s.push(prev);
                    }
                    back.get_or_insert((m, prev, time, 0)).3 += 1;
                    continue;
                }
            }
            times.push(time);
            kept.push(m);
        }
        if let Some((m, field)) = first_nonfinite {
            let n: u64 = nonfinite.values().sum();
            let counts = nonfinite
                .iter()
                .map(|(f, k)| format!("{f} in {k}"))
                .collect::<Vec<_>>()
                .join(", ");
            if kept.is_empty() {
                let noun = match roles[k] {
                    Role::Pose => "poses",
                    Role::Reference => "references",
                    Role::Command => "commands",
                };
                return Err(LogError::Topic {
                    path: path.clone(),
                    what: format!(
                        "the log has no usable {noun}: every one of the {n} {} of the {} topic \
                         {}{child_note} has a non-finite field (NaN or infinity: {counts}) and \
                         was left out",
                        if child_note.is_empty() {
                            "messages"
                        } else {
                            "transforms"
                        },
                        roles[k].name(),
                        t.topic,
                    ),
                    topics: listing(&topics),
                });
            }
            for (f, n) in &nonfinite {
                *series
                    .gaps
                    .entry(format!(
                        "non-finite field {f} in {}{child_note} (NaN or infinity; the messages \
                         are left out)",
                        t.topic
                    ))
                    .or_insert(0) += n;
            }
            series.warnings.push(format!(
                "topic {}: {n} messages with a non-finite field (NaN or infinity: {counts}) were \
                 left out and split segments; the first: {}, field {field}",
                t.topic,
                msg_at(m)
            ));
        }
        if let Some((m, prev, time, n)) = back {
            *series
                .gaps
                .entry(format!(
                    "time jumps back in {}{child_note} ({time_source} times; the messages behind \
                     are left out)",
                    t.topic
                ))
                .or_insert(0) += n;
            series.warnings.push(format!(
                "topic {}: {n} messages whose time ({time_source}) goes back were left out and \
                 split segments; the first: {}, {time} s after {prev} s",
                t.topic,
                msg_at(m)
            ));
        }
        if let Some(per) = crate::series::median_period(&times) {
            let limit = mapping.options.gap_periods * per;
            let mut jumps = times
                .windows(2)
                .enumerate()
                .filter(|(_, w)| w[1] - w[0] > limit);
            if let Some((j, w)) = jumps.next() {
                if strict {
                    return Err(LogError::TimeJump {
                        path: path.clone(),
                        place: format!("{} ({time_source})", at(kept[j + 1])),
                        previous_s: w[0],
                        found_s: w[1],
                        periods: (w[1] - w[0]) / per,
                        limit_periods: mapping.options.gap_periods,
                    });
                }
                *series
                    .gaps
                    .entry(format!(
                        "time jumps in {}{child_note} (more than {} median periods)",
                        t.topic, mapping.options.gap_periods
                    ))
                    .or_insert(0) += 1 + jumps.count() as u64;
            }
        }
        let w = t.width;
        let rows = || kept.iter().map(|&m| &t.rows[m * w + 1..(m + 1) * w]);
        let (rate, span) = rate_and_span(&times);
        role_sources[k].rate_hz = rate;
        role_sources[k].span_s = span;
        if roles[k] == Role::Command {
            let c = slots.command.expect("capable");
            series.command = CommandSeries {
                t_s: times,
                u: rows().map(|r| [r[c[0]], r[c[1]], r[c[2]]]).collect(),
            };
        } else {
            let p = slots.position.expect("capable");
            let quats: Option<Vec<[f64; 4]>> = slots.orientation.map(|o| {
                rows()
                    .map(|r| [r[o[0]], r[o[1]], r[o[2]], r[o[3]]])
                    .collect()
            });
            let yaw = match (&quats, slots.yaw) {
                (Some(q), _) => Some(q.iter().map(yaw_of).collect()),
                (None, Some(y)) => Some(rows().map(|r| r[y]).collect()),
                _ => None,
            };
            if let Some(q) = &quats {
                let bad = q.iter().filter(|q| !unit_quaternion(q)).count();
                if bad > 0 {
                    series.warnings.push(format!(
                        "topic {}: {bad} of {} orientations are not unit quaternions (e.g. all \
                         zeros, a rotation left unset): their yaw is unavailable and taken as 0",
                        t.topic,
                        q.len()
                    ));
                }
            }
            let spec_frame = if slots.velocity.is_some() {
                // The frame is recorded in the spec only through defaults and mapping.
                frame_of(t, mapping, roles[k])
            } else {
                Frame::World
            };
            // Per message from child_frame_id (Odometry): the last column, 1 for body.
            let body_row = |r: &[f64]| {
                if t.vel_from_child {
                    r[t.width - 2] == 1.0
                } else {
                    spec_frame == Frame::Body
                }
            };
            let vel = slots.velocity.map(|vs| {
                rows()
                    .enumerate()
                    .map(|(m, r)| {
                        let v = [r[vs[0]], r[vs[1]], r[vs[2]]];
                        match (body_row(r), &quats) {
                            (true, Some(q)) => body_to_world(&q[m], &v),
                            _ => v,
                        }
                    })
                    .collect()
            });
            if t.vel_from_child && vel.is_some() {
                let body = rows().filter(|r| body_row(r)).count();
                let all = kept.len();
                let how = if body == all {
                    "in the body frame (child_frame_id differs from header.frame_id), rotated to \
                     the world by the orientation"
                } else if body == 0 {
                    "in the header's frame (child_frame_id empty or equal to header.frame_id), \
                     not rotated"
                } else {
                    series.warnings.push(format!(
                        "topic {}: the twist's frame changes within the topic ({body} of {all} \
                         messages in the body frame); each message is read in its own frame",
                        t.topic
                    ));
                    "in each message's frame (child_frame_id)"
                };
                frames.push(format!(
                    "{} {}: twist {how}; frames: {}",
                    roles[k].name(),
                    t.topic,
                    t.frames_text()
                ));
            }
            if (spec_frame == Frame::Body || t.vel_from_child) && quats.is_none() && vel.is_some() {
                series.warnings.push(format!(
                    "topic {}: velocity given in the body frame but no orientation; taken as world frame",
                    t.topic
                ));
            }
            role_sources[k].has_velocity = vel.is_some();
            let ps = PoseSeries {
                t_s: times,
                position_m: rows().map(|r| [r[p[0]], r[p[1]], r[p[2]]]).collect(),
                yaw_rad: yaw,
                velocity_world_m_s: vel,
                orientation_xyzw: quats,
            };
            if roles[k] == Role::Pose {
                series.pose = ps;
            } else {
                series.reference = ps;
            }
        }
    }
    series.roles = role_sources;
    series.frames = frames;
    Ok((series, reports))
}

/// Whether a quaternion is (close to) unit length, so that its yaw means something.
fn unit_quaternion(q: &[f64; 4]) -> bool {
    let n2: f64 = q.iter().map(|x| x * x).sum();
    (n2 - 1.0).abs() < 0.1
}
