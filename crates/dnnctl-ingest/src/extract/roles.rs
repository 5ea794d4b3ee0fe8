//! One role's series from the decoded rows of its topic: the row rule applied ([`crate::rows`]:
//! a row with a non-finite field or whose time goes back is left out, counted per topic and
//! reason, and ends the segment; forward time jumps are counted), then the command, or the
//! pose with its yaw, orientation and velocity in the world frame.

use super::*;

/// Where a row of one role's topic is, for messages: its message's index on the topic, and the
/// child frame kept from a transform topic (a row is one transform of a message there).
struct Place<'a> {
    topic: &'a TopicData,
    /// `, child frame `NAME`` when the role reads one child frame of a transform topic.
    child_note: String,
}

impl Place<'_> {
    fn msg_at(&self, m: usize) -> String {
        format!("message {}{}", self.topic.row_msg[m], self.child_note)
    }

    fn at(&self, m: usize) -> String {
        format!("topic {}, {}", self.topic.topic, self.msg_at(m))
    }
}

/// The rows of a role's topic kept by the row rule: their times and their indices.
struct Kept {
    times: Vec<f64>,
    rows: Vec<usize>,
}

/// Reads role `role` (the `k`-th) of `series` from topic `t`.
pub(super) fn read_role(
    pass: &Pass,
    t: &TopicData,
    role: Role,
    k: usize,
    series: &mut LogSeries,
) -> Result<(), IngestError> {
    let (_, slots) = t.decoder.as_ref().expect("checked above");
    let child = role_child(t, pass.mapping, role);
    let place = Place {
        topic: t,
        child_note: match (child, slots.child_frame) {
            (Some(c), Some(_)) => format!(", child frame `{}`", t.children[c]),
            _ => String::new(),
        },
    };
    let kept = keep_rows(pass, slots, child, &place, role, series)?;
    count_jumps(pass, &kept, &place, series)?;
    let (rate, span) = rate_and_span(&kept.times);
    series.roles[k].rate_hz = rate;
    series.roles[k].span_s = span;
    if role == Role::Command {
        let c = slots.command.expect("capable");
        let w = t.width;
        series.command = CommandSeries {
            u: kept
                .rows
                .iter()
                .map(|&m| &t.rows[m * w + 1..(m + 1) * w])
                .map(|r| [r[c[0]], r[c[1]], r[c[2]]])
                .collect(),
            t_s: kept.times,
        };
    } else {
        let ps = pose_series(pass, slots, &place, role, k, kept, series);
        if role == Role::Pose {
            series.pose = ps;
        } else {
            series.reference = ps;
        }
    }
    Ok(())
}

fn time_source(pass: &Pass) -> &'static str {
    if pass.use_header {
        "header"
    } else {
        "log_time"
    }
}

/// The row rule on the topic's rows (of the role's child frame): the rows kept, and the rows
/// left out counted in `series.gaps`, with a warning naming the first.
fn keep_rows(
    pass: &Pass,
    slots: &Slots,
    child: Option<usize>,
    place: &Place,
    role: Role,
    series: &mut LogSeries,
) -> Result<Kept, IngestError> {
    let t = place.topic;
    let time_source = time_source(pass);
    let use_header = pass.use_header;
    // The fields used: all the topic's numbers but a header stamp that is not the clock.
    let checked: Vec<usize> = (0..slots.paths.len())
        .filter(|&j| use_header || Some(j) != slots.stamp)
        .collect();
    let row_time = |r: &[f64]| {
        if use_header {
            r[1 + slots.stamp.expect("stamped")]
        } else {
            r[0]
        }
    };
    let mine = |m: usize| child.is_none_or(|c| usize::from(t.row_child[m]) == c);
    let all_times: Vec<f64> = (t.rows.chunks(t.width).enumerate())
        .filter(|(m, _)| mine(*m))
        .map(|(_, r)| row_time(r))
        .collect();
    let spikes = rows::time_outliers(&all_times, pass.mapping.options.gap_periods);
    let mut odd = rows::OddTimes::default();
    let mut times = Vec::with_capacity(t.count as usize);
    let mut kept: Vec<usize> = Vec::with_capacity(t.count as usize);
    let mut back: Option<(usize, f64, f64, u64)> = None;
    let mut nonfinite: BTreeMap<&str, u64> = BTreeMap::new();
    let mut first_nonfinite: Option<(usize, &str)> = None;
    let mut spike = spikes.iter();
    for (m, r) in t.rows.chunks(t.width).enumerate() {
        if !mine(m) {
            continue; // the other role's child frame
        }
        let is_spike = *spike.next().unwrap_or(&false);
        if let Some(&j) = checked.iter().find(|&&j| !r[1 + j].is_finite()) {
            let field = slots.paths[j].as_str();
            if pass.strict {
                return Err(IngestError::NonFinite {
                    path: pass.path.clone(),
                    place: format!("{}, field {field}", place.at(m)),
                });
            }
            rows::leave_out(&times, &mut series.breaks_s);
            *nonfinite.entry(field).or_insert(0) += 1;
            first_nonfinite.get_or_insert((m, field));
            continue;
        }
        let time = row_time(r);
        if is_spike {
            if pass.strict {
                return Err(outlier_error(pass, place, m, time, 1, all_times.len()));
            }
            rows::leave_out(&times, &mut series.breaks_s);
            odd.outlier(m, time);
            continue;
        }
        if let rows::Order::Repeats { .. } = rows::order(&times, time) {
            if pass.strict {
                return Err(IngestError::DuplicateTime {
                    path: pass.path.clone(),
                    place: format!("{} ({time_source})", place.at(m)),
                    time_s: time,
                });
            }
            let before = kept
                .last()
                .map(|&k| &t.rows[k * t.width + 1..(k + 1) * t.width]);
            odd.duplicate(m, time, before != Some(&r[1..]));
            continue;
        }
        if let rows::Order::Back { previous_s: prev } = rows::order(&times, time) {
            if pass.strict {
                return Err(IngestError::TimeBackwards {
                    path: pass.path.clone(),
                    place: format!("{} ({time_source})", place.at(m)),
                    previous_s: prev,
                    found_s: time,
                });
            }
            rows::leave_out(&times, &mut series.breaks_s);
            back.get_or_insert((m, prev, time, 0)).3 += 1;
            continue;
        }
        times.push(time);
        kept.push(m);
    }
    report_nonfinite(
        pass,
        place,
        role,
        &nonfinite,
        first_nonfinite,
        kept.is_empty(),
        series,
    )?;
    report_back(pass, place, back, series);
    report_odd(&odd, pass, place, all_times.len(), series)?;
    Ok(Kept { times, rows: kept })
}

/// The rows left out for a non-finite field: counted per field in `series.gaps`, with a
/// warning naming the first; an error when no row of the topic is left (`none_kept`).
fn report_nonfinite(
    pass: &Pass,
    place: &Place,
    role: Role,
    nonfinite: &BTreeMap<&str, u64>,
    first_nonfinite: Option<(usize, &str)>,
    none_kept: bool,
    series: &mut LogSeries,
) -> Result<(), IngestError> {
    let t = place.topic;
    let child_note = &place.child_note;
    if let Some((m, field)) = first_nonfinite {
        let n: u64 = nonfinite.values().sum();
        let counts = nonfinite
            .iter()
            .map(|(f, k)| format!("{f} in {k}"))
            .collect::<Vec<_>>()
            .join(", ");
        if none_kept {
            let noun = match role {
                Role::Pose => "poses",
                Role::Reference => "references",
                Role::Command => "commands",
            };
            return Err(IngestError::Topic {
                path: pass.path.clone(),
                what: format!(
                    "the log has no usable {noun}: every one of the {n} {} of the {} topic \
                 {}{child_note} has a non-finite field (NaN or infinity: {counts}) and \
                 was left out",
                    if child_note.is_empty() {
                        "messages"
                    } else {
                        "transforms"
                    },
                    role.name(),
                    t.topic,
                ),
                topics: listing(pass.topics),
            });
        }
        for (f, n) in nonfinite {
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
            place.msg_at(m)
        ));
    }
    Ok(())
}

/// The rows left out because their time goes back (`back`: the first row, the time before
/// it, its time, and the count): counted in `series.gaps`, with a warning naming the first.
fn report_back(
    pass: &Pass,
    place: &Place,
    back: Option<(usize, f64, f64, u64)>,
    series: &mut LogSeries,
) {
    let t = place.topic;
    let child_note = &place.child_note;
    let time_source = time_source(pass);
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
         split segments; the first: {}, {} s after {} s",
            t.topic,
            place.msg_at(m),
            dnnctl_io::seconds(time),
            dnnctl_io::seconds(prev)
        ));
    }
}

/// The error for the time outlier at row `m` (`count` of them among `rows`).
fn outlier_error(
    pass: &Pass,
    place: &Place,
    m: usize,
    time: f64,
    count: u64,
    rows: usize,
) -> IngestError {
    let at = format!("{} ({})", place.at(m), time_source(pass));
    rows::outlier_error(pass.path, at, time, count, rows)
}

/// The counts of `odd` into `series` ([`rows::OddTimes::report`]); too many outliers are
/// the error.
fn report_odd(
    odd: &rows::OddTimes,
    pass: &Pass,
    place: &Place,
    rows: usize,
    series: &mut LogSeries,
) -> Result<(), IngestError> {
    let names = rows::SeriesNames {
        topic: &place.topic.topic,
        child_note: &place.child_note,
        time_source: time_source(pass),
    };
    odd.report(&names, |m| place.msg_at(m), rows, series)
        .map_err(|(m, time, n)| outlier_error(pass, place, m, time, n, rows))
}

/// Forward time jumps of more than `gap_periods` median periods: counted (the resampling ends
/// segments there), or the error under `--strict`.
fn count_jumps(
    pass: &Pass,
    kept: &Kept,
    place: &Place,
    series: &mut LogSeries,
) -> Result<(), IngestError> {
    let t = place.topic;
    let child_note = &place.child_note;
    let time_source = time_source(pass);
    let times = &kept.times;
    if let Some(per) = dnnctl_frames::clock::median_period(times) {
        let limit = pass.mapping.options.gap_periods * per;
        let mut jumps = times
            .windows(2)
            .enumerate()
            .filter(|(_, w)| w[1] - w[0] > limit);
        if let Some((j, w)) = jumps.next() {
            if pass.strict {
                return Err(IngestError::TimeJump {
                    path: pass.path.clone(),
                    place: format!("{} ({time_source})", place.at(kept.rows[j + 1])),
                    previous_s: w[0],
                    found_s: w[1],
                    periods: (w[1] - w[0]) / per,
                    limit_periods: pass.mapping.options.gap_periods,
                });
            }
            *series
                .gaps
                .entry(format!(
                    "time jumps in {}{child_note} (more than {} median periods)",
                    t.topic, pass.mapping.options.gap_periods
                ))
                .or_insert(0) += 1 + jumps.count() as u64;
        }
    }
    Ok(())
}

/// The pose-like series (pose or reference) of the kept rows: position, yaw (of the
/// orientation, else a yaw field), orientation, and the velocity in the world frame (a body-frame
/// twist rotated by the orientation), with the warnings and frame notes these need.
fn pose_series(
    pass: &Pass,
    slots: &Slots,
    place: &Place,
    role: Role,
    k: usize,
    kept: Kept,
    series: &mut LogSeries,
) -> PoseSeries {
    let t = place.topic;
    let mapping = pass.mapping;
    let w = t.width;
    let rows = || kept.rows.iter().map(|&m| &t.rows[m * w + 1..(m + 1) * w]);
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
        frame_of(t, mapping, role)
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
        let all = kept.rows.len();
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
        series.frames.push(format!(
            "{} {}: twist {how}; frames: {}",
            role.name(),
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
    series.roles[k].has_velocity = vel.is_some();
    PoseSeries {
        t_s: kept.times,
        position_m: rows().map(|r| [r[p[0]], r[p[1]], r[p[2]]]).collect(),
        yaw_rad: yaw,
        velocity_world_m_s: vel,
        orientation_xyzw: quats,
    }
}
