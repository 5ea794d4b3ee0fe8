//! The command role of a ULog flight: the attitude setpoint's pitch and roll, the z command
//! (vertical-velocity setpoint, else collective thrust) and the flight mode of each step.

use super::*;

/// PX4's command topic: the attitude setpoint.
const COMMAND_TOPIC: &str = "vehicle_attitude_setpoint";

/// Why the ULog has no command (a tracking log: pose and reference only), or `None` when it
/// has one: the mapping says so (`[command] none = true`), or it names no command topic and
/// `vehicle_attitude_setpoint` is not in the log.
pub(super) fn no_commands(r: &Reader, mapping: &Mapping) -> Option<String> {
    if mapping.command.none {
        return Some(crate::mapping::NONE_BY_MAPPING.into());
    }
    let present = r.log.topics.iter().any(|t| t.name == COMMAND_TOPIC);
    (!present && !mapping.command.expects_command()).then(|| {
        format!(
            "no command topic: no {COMMAND_TOPIC} in this ULog: a tracking log, pose and \
             reference only"
        )
    })
}

/// The command role of a tracking log: no command, the source saying why.
pub(super) fn none(why: &str) -> (CommandSeries, RoleSource, Vec<String>) {
    let role = RoleSource {
        source: crate::extract::NO_COMMAND_SOURCE.into(),
        chosen_by: why.into(),
        ..Default::default()
    };
    (CommandSeries::default(), role, Vec::new())
}

/// The commands: pitch and roll of the attitude setpoint, the z command of the latest fresh
/// sample of its topic, and the flight mode of each step; steps without a finite command or
/// in a mode not kept left out.
pub(super) fn read_command(
    r: &Reader,
    mapping: &Mapping,
    series: &mut LogSeries,
    gaps: &mut BTreeMap<String, u64>,
) -> Result<(CommandSeries, RoleSource, Vec<String>), IngestError> {
    let (cc, cwhy) = r.topic(
        mapping.command.topic.as_deref(),
        &[COMMAND_TOPIC],
        "command",
    )?;
    let ct = r.times(&cc)?;
    let q = ["q_d[0]", "q_d[1]", "q_d[2]", "q_d[3]"].map(|n| cc.find(&[n]));
    let euler = [cc.find(&["pitch_body"]), cc.find(&["roll_body"])];
    let use_q = q.iter().all(Option::is_some);
    if !use_q && !euler.iter().all(Option::is_some) {
        return Err(r.field_error(cc.topic, "q_d[4] (or pitch_body and roll_body)"));
    }
    let (zc, zf, zname) = z_command(r, &cc, mapping)?;
    series.z_command = if zf.name == "vz" {
        ZCommandKind::VerticalVelocity
    } else {
        ZCommandKind::Thrust
    };
    let zt = r.times(&zc)?;
    let zsign = if zf.name == "thrust" { 1.0 } else { -1.0 };
    let status = r.log.topics.iter().find(|t| t.label() == "vehicle_status");
    let (st, sf) = match status.and_then(|t| t.field("nav_state").map(|f| (t, f))) {
        Some((t, f)) => (
            r.times(&Columns {
                topic: t,
                bytes: r.bytes,
            })?,
            Some((
                Columns {
                    topic: t,
                    bytes: r.bytes,
                },
                f,
            )),
        ),
        None => (Vec::new(), None),
    };
    let (mut jz, mut js) = (0, 0);
    let zperiod = dnnctl_frames::clock::median_period(&zt).unwrap_or(f64::INFINITY);
    let mut command = CommandSeries::default();
    let mut modes = Vec::new();
    let keep_modes = match &mapping.ulog.flight_modes {
        Some(names) => Some(flight_modes(names).map_err(|what| IngestError::Mapping {
            path: r.path.to_path_buf(),
            what,
        })?),
        None => None,
    };
    if keep_modes.is_some() && sf.is_none() {
        return Err(IngestError::Topic {
            path: r.path.to_path_buf(),
            what: "flight modes are to be kept (ulog.flight_modes, --flight-modes) but the log \
                   has no vehicle_status with nav_state"
                .into(),
            topics: r.listing(),
        });
    }
    for (i, &t) in ct.iter().enumerate() {
        let (pitch, roll) = if use_q {
            let [w, x, y, z] = q.map(|f| cc.get(i, f.expect("checked")));
            // Normalized first: q_d is stored as float, its norm is 1 only to ~1e-7.
            let n = (w * w + x * x + y * y + z * z).sqrt();
            let [w, x, y, z] = [w / n, x / n, y / n, z / n];
            let [roll, pitch, _] = euler_of(&[x, y, z, w]);
            (pitch, roll)
        } else {
            (
                cc.get(i, euler[0].expect("checked")),
                cc.get(i, euler[1].expect("checked")),
            )
        };
        let zv = latest(&zt, &mut jz, t)
            .filter(|&k| t - zt[k] <= mapping.options.gap_periods * zperiod)
            .map(|k| zsign * zc.get(k, zf));
        let mode = match &sf {
            Some((c, f)) => latest(&st, &mut js, t).map(|k| c.get(k, f) as u8),
            None => None,
        };
        let u = [-pitch, roll, zv.unwrap_or(f64::NAN)];
        let mode = match (mode, &sf) {
            (Some(m), _) => nav_state_name(m),
            (None, Some(_)) => "before the first vehicle_status".into(),
            (None, None) => "unknown (no vehicle_status)".into(),
        };
        if !u.iter().all(|x| x.is_finite()) {
            *gaps
                .entry(format!(
                    "{} steps without a finite command (NaN attitude setpoint, or no fresh z \
                     command), flight mode {mode}",
                    cc.topic.label()
                ))
                .or_insert(0) += 1;
            rows::leave_out(&command.t_s, &mut series.breaks_s);
            continue;
        }
        if keep_modes.as_ref().is_some_and(|k| !k.contains(&mode)) {
            *gaps
                .entry(format!(
                    "{} steps in flight mode {mode}, not among the modes kept (--flight-modes)",
                    cc.topic.label()
                ))
                .or_insert(0) += 1;
            rows::leave_out(&command.t_s, &mut series.breaks_s);
            continue;
        }
        command.t_s.push(t);
        command.u.push(u);
        modes.push(mode);
    }
    let cfields = vec![
        if use_q {
            "-pitch(q_d)".to_string()
        } else {
            "-pitch_body".into()
        },
        if use_q {
            "roll(q_d)".to_string()
        } else {
            "roll_body".into()
        },
        zname,
    ];
    let cmd_role = role(&cc, cwhy, &command.t_s, cfields, false);
    Ok((command, cmd_role, modes))
}

/// Where the z command comes from: the position loop's vertical-velocity setpoint, else (or
/// when `ulog.z_command` says so) the collective thrust; its columns and its name.
fn z_command<'a>(
    r: &Reader<'a>,
    cc: &Columns<'a>,
    mapping: &Mapping,
) -> Result<(Columns<'a>, &'a parse::Field, String), IngestError> {
    let z_kind = mapping.ulog.z_command;
    let lps = r
        .log
        .topics
        .iter()
        .find(|t| t.label() == "vehicle_local_position_setpoint" && t.field("vz").is_some());
    let (zc, zf, zname): (Columns, &parse::Field, String) = match (z_kind, lps) {
        (UlogZCommand::Velocity | UlogZCommand::Auto, Some(t)) => {
            let c = Columns {
                topic: t,
                bytes: r.bytes,
            };
            let f = t.field("vz").expect("checked above");
            (c, f, format!("-{}.vz (m/s up)", t.label()))
        }
        (UlogZCommand::Velocity, None) => {
            return Err(IngestError::Topic {
                path: r.path.to_path_buf(),
                what: "no vertical-velocity command in this ULog (expected the topic \
                       vehicle_local_position_setpoint with a vz field, as ulog.z_command = \
                       \"velocity\" asks)"
                    .into(),
                topics: r.listing(),
            })
        }
        _ => {
            let f = r.need(cc, &["thrust_body[2]", "thrust"])?;
            (
                Columns {
                    topic: cc.topic,
                    bytes: r.bytes,
                },
                f,
                format!("-{}.{}", cc.topic.label(), f.name),
            )
        }
    };
    Ok((zc, zf, zname))
}
