//! PX4 ULog flights (`.ulg`) read directly: the uORB topics PX4's position and attitude
//! controllers publish, mapped onto ingest's three roles.
//!
//! | role | topic (instance 0 unless `name:N` is given) | fields |
//! |---|---|---|
//! | pose | `vehicle_local_position` | `x, y, z` (m), `vx, vy, vz` (m/s), `heading` (rad); samples whose `xy_valid`/`z_valid` is false are left out |
//! | pose orientation | `vehicle_attitude` (instance 0), when present | `q[4]` at the pose's times ([`attitude`]: identify's roll and pitch; the yaw only when `heading` is missing) |
//! | reference | `trajectory_setpoint`, else `vehicle_local_position_setpoint` | `position[3]` or `x, y, z`; `velocity[3]` or `vx, vy, vz` |
//! | command | `vehicle_attitude_setpoint` | pitch and roll from `q_d` (else `pitch_body`, `roll_body`); z from `vehicle_local_position_setpoint.vz` (the position loop's velocity setpoint), else the collective thrust `-thrust_body[2]` |
//!
//! Frames: PX4 logs in NED (x north, y east, z down) with FRD body axes; dnnctl's world is ENU
//! with FLU body axes (REP 103). So `x_enu = y_ned`, `y_enu = x_ned`, `z_enu = -z_ned` (the
//! same for velocities), yaw `= pi/2 - heading`, the orientation as [`attitude`] says, and from the ZYX Euler angles of `q_d`
//! (`w, x, y, z`): pitch command `= -pitch_frd` (nose down is positive, as dnnctl's pitch
//! command, which accelerates along +x), roll command `= roll_frd`; the z command is the
//! vertical velocity up, `-vz_ned`.
//!
//! Times: each message's `timestamp` field (us since boot, one clock for every topic). The z
//! command and the flight mode are the latest sample at or before each attitude setpoint.
//! Setpoints that are NaN (PX4 writes NaN where a mode does not control position: manual,
//! altitude, stabilized) are left out, so those stretches are gaps that split segments; a
//! stretch where a topic is not published at all is a gap the same way. The flight mode of
//! every command step (`vehicle_status.nav_state`) is reported with the steps kept in it.

use std::collections::BTreeMap;
use std::path::Path;

use crate::mapping::{Mapping, UlogZCommand};
use crate::series::{CommandSeries, LogSeries, PoseSeries, RoleSource, ZCommandKind};
use crate::{rows, IngestError, TopicListing};
use dnnctl_frames::clock::rate_and_span;
use dnnctl_frames::rotation::{euler_of, ned_to_enu};
use dnnctl_logs::LogError;

pub mod attitude;
mod clock;
mod command;
mod modes;
pub mod throttle;
pub use dnnctl_logs::ulog as parse;

pub use modes::{flight_mode, flight_modes, nav_state_name};

pub use parse::MAGIC;
use parse::{Topic, Ulog};

/// The values of `fields` (first found of each alternative list) for every sample.
struct Columns<'a> {
    topic: &'a Topic,
    bytes: &'a [u8],
}

impl<'t> Columns<'t> {
    fn find(&self, names: &[&str]) -> Option<&'t parse::Field> {
        names.iter().find_map(|n| self.topic.field(n))
    }

    fn get(&self, i: usize, f: &parse::Field) -> f64 {
        let (a, _) = self.topic.samples[i];
        f.scalar.read(&self.bytes[a + f.offset..])
    }
}

struct Reader<'a> {
    path: &'a Path,
    log: &'a Ulog,
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn listing(&self) -> Vec<TopicListing> {
        self.log
            .topics
            .iter()
            .map(|t| TopicListing {
                topic: t.label(),
                schema: "ulog".into(),
                encoding: "ulog".into(),
                count: t.samples.len() as u64,
            })
            .collect()
    }

    /// The topic named `want` (`name` or `name:N`), or the first default present.
    fn topic(
        &self,
        want: Option<&str>,
        defaults: &[&str],
        role: &str,
    ) -> Result<(Columns<'a>, String), IngestError> {
        let by = |label: &str| self.log.topics.iter().find(|t| t.label() == label);
        let found = match want {
            Some(w) => by(w).map(|t| (t, "flag or mapping".to_string())),
            None => defaults
                .iter()
                .find_map(|d| by(d).map(|t| (t, format!("default (PX4's {d})")))),
        };
        let Some((t, why)) = found else {
            let what = match want {
                Some(w) => format!("the {role} topic {w} is not in the log"),
                None => format!(
                    "no {role} in this ULog (expected the topic {})",
                    defaults.join(" or ")
                ),
            };
            return Err(IngestError::Topic {
                path: self.path.to_path_buf(),
                what,
                topics: self.listing(),
            });
        };
        let c = Columns {
            topic: t,
            bytes: self.bytes,
        };
        if c.find(&["timestamp"]).is_none() {
            return Err(self.field_error(t, "timestamp"));
        }
        Ok((c, why))
    }

    fn field_error(&self, t: &Topic, want: &str) -> IngestError {
        IngestError::Log(LogError::Schema {
            path: self.path.to_path_buf(),
            topic: t.label(),
            schema: "ulog".into(),
            what: format!(
                "no field {want} (expected by dnnctl's PX4 mapping; the topic has: {})",
                t.fields
                    .iter()
                    .map(|f| f.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })
    }

    fn need<'c>(&self, c: &Columns<'c>, names: &[&str]) -> Result<&'c parse::Field, IngestError> {
        c.find(names)
            .ok_or_else(|| self.field_error(c.topic, &names.join(" or ")))
    }

    /// Times in s, checked non-decreasing.
    fn times(&self, c: &Columns) -> Result<Vec<f64>, IngestError> {
        let f = self.need(c, &["timestamp"])?;
        let mut out = Vec::with_capacity(c.topic.samples.len());
        for i in 0..c.topic.samples.len() {
            let t = c.get(i, f) * 1e-6;
            if let Some(&p) = out.last() {
                if t < p {
                    return Err(IngestError::TimeBackwards {
                        path: self.path.to_path_buf(),
                        place: format!("topic {}, message {i}, field timestamp", c.topic.label()),
                        previous_s: p,
                        found_s: t,
                    });
                }
            }
            out.push(t);
        }
        Ok(out)
    }
}

fn role(c: &Columns, why: String, t: &[f64], fields: Vec<String>, vel: bool) -> RoleSource {
    let (rate_hz, span_s) = rate_and_span(t);
    RoleSource {
        source: c.topic.label(),
        schema: "ulog".into(),
        fields,
        chosen_by: why,
        messages: c.topic.samples.len() as u64,
        rate_hz,
        span_s,
        has_velocity: vel,
    }
}

/// Index of the latest time at or before `t` (times non-decreasing), moving `j` forward.
fn latest(ts: &[f64], j: &mut usize, t: f64) -> Option<usize> {
    while *j < ts.len() && ts[*j] <= t {
        *j += 1;
    }
    (*j > 0).then(|| *j - 1)
}

/// Reads a ULog flight into the three role series.
pub fn read_ulog_log(
    name: &str,
    path: &Path,
    bytes: &[u8],
    mapping: &Mapping,
    strict: bool,
) -> Result<LogSeries, IngestError> {
    let mut log = parse::parse(bytes).map_err(|e| IngestError::Ulog {
        path: path.to_path_buf(),
        offset: e.offset as u64,
        what: e.what,
    })?;
    let mut series = LogSeries {
        name: name.to_string(),
        time_source: "ULog timestamp fields (us since boot)".into(),
        ..Default::default()
    };
    count_damage(&log, path, strict, &mut series)?;
    let gap_periods = mapping.options.gap_periods;
    clock::drop_time_glitches(&mut log, bytes, path, (strict, gap_periods), &mut series)?;
    let r = Reader {
        path,
        log: &log,
        bytes,
    };
    let mut gaps: BTreeMap<String, u64> = BTreeMap::new();
    let (pose, pose_role) = read_pose(&r, mapping, &mut series, &mut gaps)?;
    let (reference, ref_role) = read_reference(&r, mapping, &mut series, &mut gaps)?;
    series.no_commands = command::no_commands(&r, mapping);
    let (mut command, mut cmd_role, modes) = match &series.no_commands {
        Some(why) => command::none(why),
        None => command::read_command(&r, mapping, &mut series, &mut gaps)?,
    };
    for (what, s) in [
        ("pose", &pose.t_s),
        ("reference", &reference.t_s),
        ("command", &command.t_s),
    ] {
        if s.is_empty() && (what != "command" || series.has_commands()) {
            return Err(IngestError::Topic {
                path: r.path.to_path_buf(),
                what: format!(
                    "no usable {what} sample in this ULog (every one is NaN, not valid, or the \
                     topic has no messages)"
                ),
                topics: r.listing(),
            });
        }
    }
    if cmd_role.fields.get(2).is_some_and(|f| f.contains("thrust")) {
        let z = throttle::read_thrust(mapping.ulog.hover_keys(), &pose, &mut command).map_err(
            |what| IngestError::Topic {
                path: r.path.to_path_buf(),
                what,
                topics: r.listing(),
            },
        )?;
        cmd_role.fields[2] = z.field(&cmd_role.fields[2]);
        series.warnings.push(z.warning(&cmd_role.fields[2]));
        series.assumed_hover = z.assumed_hover();
    }
    series.pose = pose;
    series.reference = reference;
    series.command = command;
    series.roles = [pose_role, ref_role, cmd_role];
    series.gaps.extend(gaps);
    series.step_modes = modes;
    Ok(series)
}

/// The damage the parser recovered from and the logger's own dropouts: counted as lost, with
/// a warning each (the first damage an error under `--strict`).
fn count_damage(
    log: &Ulog,
    path: &Path,
    strict: bool,
    series: &mut LogSeries,
) -> Result<(), IngestError> {
    for (why, d) in &log.damage {
        let what = format!(
            "{why}: {} time(s), {} bytes, first at byte offset {}",
            d.times, d.bytes, d.first_offset
        );
        if strict {
            return Err(IngestError::Ulog {
                path: path.to_path_buf(),
                offset: d.first_offset as u64,
                what: format!(
                    "{why} ({} bytes; without --strict the rest is used)",
                    d.bytes
                ),
            });
        }
        series.warnings.push(what);
        series.lost.insert(why.clone(), d.times);
    }
    if log.dropouts.0 > 0 {
        series.warnings.push(format!(
            "the logger dropped data {} time(s), {} ms in all (ULog dropout messages); the \
             stretches are gaps",
            log.dropouts.0, log.dropouts.1
        ));
        series.lost.insert(
            "logger dropouts (ULog dropout messages)".into(),
            log.dropouts.0,
        );
    }
    Ok(())
}

/// The measured pose: `vehicle_local_position` in ENU, its yaw from `heading` (else the
/// attitude's), its orientation from `vehicle_attitude`; invalid samples left out.
fn read_pose(
    r: &Reader,
    mapping: &Mapping,
    series: &mut LogSeries,
    gaps: &mut BTreeMap<String, u64>,
) -> Result<(PoseSeries, RoleSource), IngestError> {
    let (pc, pwhy) = r.topic(
        mapping.pose.topic.as_deref(),
        &["vehicle_local_position"],
        "pose",
    )?;
    let pt = r.times(&pc)?;
    let pf = [
        r.need(&pc, &["x"])?,
        r.need(&pc, &["y"])?,
        r.need(&pc, &["z"])?,
    ];
    let vf = [pc.find(&["vx"]), pc.find(&["vy"]), pc.find(&["vz"])];
    let heading = pc.find(&["heading"]);
    // The yaw stays `heading` where the log has it: EKF2 publishes it as the yaw of the same
    // attitude estimate, sampled with the position; vehicle_attitude's yaw stands in only
    // when the field is missing.
    let att = match attitude::Attitudes::read(r, mapping.options.gap_periods) {
        Ok(a) => a,
        Err(e) => {
            series.warnings.push(format!(
                "vehicle_attitude is not used (the orientation is unavailable): {e}"
            ));
            None
        }
    };
    let yaw_from_att = heading.is_none() && att.is_some();
    let mut ja = 0usize;
    let mut no_att = 0u64;
    let valid: Vec<&parse::Field> = ["xy_valid", "z_valid", "v_xy_valid", "v_z_valid"]
        .iter()
        .filter_map(|n| pc.find(&[n]))
        .collect();
    let has_v = vf.iter().all(Option::is_some);
    let mut pose = PoseSeries {
        velocity_world_m_s: has_v.then(Vec::new),
        yaw_rad: (heading.is_some() || yaw_from_att).then(Vec::new),
        orientation_xyzw: att.is_some().then(Vec::new),
        ..Default::default()
    };
    for (i, &t) in pt.iter().enumerate() {
        let p = [pc.get(i, pf[0]), pc.get(i, pf[1]), pc.get(i, pf[2])];
        let v = vf.map(|f| f.map_or(0.0, |f| pc.get(i, f)));
        let h = heading.map_or(0.0, |f| pc.get(i, f));
        let ok = valid.iter().all(|f| pc.get(i, f) != 0.0)
            && p.iter().chain(v.iter()).all(|x| x.is_finite())
            && h.is_finite();
        if !ok {
            *gaps
                .entry(format!(
                    "{} samples not valid (NaN, or a *_valid flag false)",
                    pc.topic.label()
                ))
                .or_insert(0) += 1;
            rows::leave_out(&pose.t_s, &mut series.breaks_s);
            continue;
        }
        let q = att.as_ref().map(|a| a.at(t, &mut ja));
        if yaw_from_att && q.flatten().is_none() {
            *gaps
                .entry(format!(
                    "{} samples without a vehicle_attitude around them (no heading field, so \
                     the yaw is the attitude's)",
                    pc.topic.label()
                ))
                .or_insert(0) += 1;
            rows::leave_out(&pose.t_s, &mut series.breaks_s);
            continue;
        }
        if let Some(o) = pose.orientation_xyzw.as_mut() {
            let q = q.flatten();
            no_att += u64::from(q.is_none());
            o.push(q.unwrap_or([f64::NAN; 4]));
        }
        pose.t_s.push(t);
        pose.position_m.push(ned_to_enu(p));
        if let Some(vs) = pose.velocity_world_m_s.as_mut() {
            vs.push(ned_to_enu(v));
        }
        if let Some(y) = pose.yaw_rad.as_mut() {
            y.push(match q.flatten() {
                Some(q) if yaw_from_att => dnnctl_frames::rotation::yaw_of(&q),
                _ => std::f64::consts::FRAC_PI_2 - h,
            });
        }
    }
    if no_att > 0 {
        series.warnings.push(format!(
            "{no_att} of {} {} samples have no vehicle_attitude around them (none within {} \
             attitude periods): no orientation there (identify's attitude fit skips them)",
            pose.t_s.len(),
            pc.topic.label(),
            mapping.options.gap_periods
        ));
    }
    if yaw_from_att {
        series.warnings.push(format!(
            "{} has no heading field: the yaw is vehicle_attitude's",
            pc.topic.label()
        ));
    } else if heading.is_none() {
        series.warnings.push(format!(
            "{} has no heading field: yaw is unavailable and taken as 0, so the errors are in \
             the world frame, not the heading frame",
            pc.topic.label()
        ));
    }
    let mut pfields: Vec<String> = ["x", "y", "z"].map(String::from).to_vec();
    if has_v {
        pfields.extend(["vx", "vy", "vz"].map(String::from));
    }
    if heading.is_some() {
        pfields.push("heading".into());
    }
    if att.is_some() {
        pfields.push("vehicle_attitude.q".into());
    }
    let pose_role = role(&pc, pwhy, &pose.t_s, pfields, has_v);

    Ok((pose, pose_role))
}

/// The reference: the position (and velocity) setpoint in ENU; NaN setpoints (modes without
/// position control) left out.
fn read_reference(
    r: &Reader,
    mapping: &Mapping,
    series: &mut LogSeries,
    gaps: &mut BTreeMap<String, u64>,
) -> Result<(PoseSeries, RoleSource), IngestError> {
    let (rc, rwhy) = r.topic(
        mapping.reference.topic.as_deref(),
        &["trajectory_setpoint", "vehicle_local_position_setpoint"],
        "reference",
    )?;
    let rt = r.times(&rc)?;
    let rpf = [
        r.need(&rc, &["position[0]", "x"])?,
        r.need(&rc, &["position[1]", "y"])?,
        r.need(&rc, &["position[2]", "z"])?,
    ];
    let rvf = [
        rc.find(&["velocity[0]", "vx"]),
        rc.find(&["velocity[1]", "vy"]),
        rc.find(&["velocity[2]", "vz"]),
    ];
    let mut reference = PoseSeries::default();
    let mut rvel: Vec<[f64; 3]> = Vec::new();
    let mut rvel_ok = rvf.iter().all(Option::is_some);
    for (i, &t) in rt.iter().enumerate() {
        let p = rpf.map(|f| rc.get(i, f));
        if !p.iter().all(|x| x.is_finite()) {
            *gaps
                .entry(format!(
                    "{} samples without a position setpoint (NaN: a mode without position \
                     control)",
                    rc.topic.label()
                ))
                .or_insert(0) += 1;
            rows::leave_out(&reference.t_s, &mut series.breaks_s);
            continue;
        }
        let v = rvf.map(|f| f.map_or(f64::NAN, |f| rc.get(i, f)));
        rvel_ok &= v.iter().all(|x| x.is_finite());
        reference.t_s.push(t);
        reference.position_m.push(ned_to_enu(p));
        rvel.push(ned_to_enu(v));
    }
    if rvel_ok {
        reference.velocity_world_m_s = Some(rvel);
    } else if rvf.iter().all(Option::is_some) {
        series.warnings.push(format!(
            "{}: some velocity setpoints are NaN where the position is set; the reference \
             velocity is differentiated from its positions instead",
            rc.topic.label()
        ));
    }
    let rfields: Vec<String> = rpf
        .iter()
        .chain(rvf.iter().flatten().filter(|_| rvel_ok))
        .map(|f| f.name.clone())
        .collect();
    let ref_role = role(&rc, rwhy, &reference.t_s, rfields, rvel_ok);

    Ok((reference, ref_role))
}
