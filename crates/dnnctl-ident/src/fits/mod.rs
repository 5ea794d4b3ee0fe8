//! The steps of [`crate::identify`], one per fit: each runs its fit (or reads its value off
//! the logs), decides the vehicle file's keys it determines, and notes why for the keys it
//! cannot determine. They run in this order because each later fit takes the earlier ones'
//! values: the vertical loop the latency, the drag the mass factor.

use dnnctl_frames::clock::median_period;

use crate::align::Segment;
use crate::attitude::{self, AttitudeFit, AttitudeProblem};
use crate::decisions::{Decisions, Status};
use crate::gates;
use crate::lsq;
use crate::translate::{self, DragFit, Known, ThrustFit, VerticalFit};
use crate::{FlightLog, IdentError, MIN_STEPS, PHYSICS_RATE_HZ};
use dnnctl_sim::params::ZCommand;

mod pid_step;

pub(crate) use pid_step::pid;

/// The keys the attitude fit determines.
pub(crate) const ATTITUDE_KEYS: [&str; 3] = [
    "latency_s",
    "attitude_natural_frequency_rad_s",
    "attitude_damping_ratio",
];

/// Speed below which the vehicle counts as nearly still for the noise, m/s.
const STILL_M_S: f64 = 0.25;

/// The control period of the logs: the median of each log's median command period, s.
/// Every log must have [`MIN_STEPS`] commands and a period.
pub(crate) fn command_period_s(logs: &[FlightLog]) -> Result<f64, IdentError> {
    median_log_period_s(
        logs,
        |l| &l.command_t_s,
        |l, steps| IdentError::NoCommands {
            log: l.name.clone(),
            steps,
        },
    )
}

/// The median over the logs of each log's median period of `times`, s; `too_few` the error
/// of a log with fewer than [`MIN_STEPS`] times.
pub(crate) fn median_log_period_s(
    logs: &[FlightLog],
    times: impl Fn(&FlightLog) -> &Vec<f64>,
    too_few: impl Fn(&FlightLog, usize) -> IdentError,
) -> Result<f64, IdentError> {
    let mut all_periods = Vec::new();
    for log in logs {
        let t = times(log);
        if t.len() < MIN_STEPS {
            return Err(too_few(log, t.len()));
        }
        all_periods.push(median_period(t).ok_or(IdentError::NoRate {
            log: log.name.clone(),
        })?);
    }
    all_periods.sort_by(f64::total_cmp);
    Ok(all_periods[all_periods.len() / 2])
}

/// The rate of the measured pose: one over the median of the logs' median pose periods, Hz
/// (0 when no log has a pose period).
pub(crate) fn pose_rate_hz(logs: &[FlightLog]) -> f64 {
    let mut pose_periods: Vec<f64> = logs
        .iter()
        .filter_map(|l| median_period(&l.pose_t_s))
        .collect();
    pose_periods.sort_by(f64::total_cmp);
    pose_periods
        .get(pose_periods.len() / 2)
        .map_or(0.0, |p| 1.0 / p)
}

/// The control rate (rounded to one that divides the physics rate) and, when the pose is
/// logged at a rate of its own, the motion-capture rate.
pub(crate) fn decide_rates(
    d: &mut Decisions<'_>,
    period_s: f64,
    pose_rate_hz: f64,
    no_commands: bool,
) {
    let rate = 1.0 / period_s;
    let ratio = (PHYSICS_RATE_HZ / rate).round().max(1.0);
    let sim_rate = PHYSICS_RATE_HZ / ratio;
    let rounded = if (sim_rate - rate).abs() > 1e-6 * rate {
        format!(
            ", simulated at {sim_rate} Hz (it must divide the {PHYSICS_RATE_HZ} Hz physics rate)"
        )
    } else {
        String::new()
    };
    let _ = d.set(
        "control_rate_hz",
        vec![sim_rate],
        Status::Seen,
        if no_commands {
            format!(
                "seen: median reference period of the logs, {rate:.3} Hz{rounded} ({}: the rate \
                 the setpoints were logged at, taken as the control rate)",
                crate::NO_COMMANDS
            )
        } else {
            format!("seen: median command period of the logs, {rate:.3} Hz{rounded}")
        },
    );
    if pose_rate_hz > 0.0 && (pose_rate_hz - rate).abs() > 0.05 * rate {
        let _ = d.set(
            "mocap_rate_hz",
            vec![(pose_rate_hz * 10.0).round() / 10.0],
            Status::Seen,
            "seen: median period of the measured pose".into(),
        );
    } else {
        d.note(
            "mocap_rate_hz",
            "the pose is logged at the control rate, so the capture rate is not visible",
        );
    }
}

/// Largest |command| of the logs: pitch rad, roll rad, vertical m/s.
pub(crate) fn largest_command(logs: &[FlightLog]) -> [f64; 3] {
    let mut largest = [0.0f64; 3];
    for log in logs {
        for c in &log.command {
            for i in 0..3 {
                largest[i] = largest[i].max(c[i].abs());
            }
        }
    }
    largest
}

/// The tilt and vertical-speed limits: the largest command seen where it is above the
/// base's limit, else the base's.
pub(crate) fn decide_limits(d: &mut Decisions<'_>, largest: [f64; 3]) {
    let base_name = d.base.name.clone();
    let tilt_seen = largest[0].max(largest[1]);
    let z_limit = match d.base.z_command() {
        ZCommand::VerticalVelocity => ("max_vertical_speed_m_s", largest[2], "m/s"),
        ZCommand::Thrust => ("max_thrust_n", largest[2], "N"),
    };
    for (key, seen, unit) in [("max_tilt_rad", tilt_seen, "rad"), z_limit] {
        let b = d.base.get(key);
        let (v, status, src) = if seen > b {
            (
                seen,
                Status::Seen,
                format!(
                    "seen: the logs command up to {seen:.4} {unit}, above the base's {b} {unit}"
                ),
            )
        } else {
            (
                b,
                Status::Base,
                format!("base ({base_name}): {b} {unit}; the logs command up to {seen:.4} {unit}"),
            )
        };
        let _ = d.set(key, vec![v], status, src);
    }
}

/// The latency and the attitude loop, when the logs have the attitude.
pub(crate) fn attitude(
    d: &mut Decisions<'_>,
    logs: &[FlightLog],
    segments: &[Segment],
    period_s: f64,
) -> Option<AttitudeFit> {
    if !logs.iter().any(|l| l.attitude_rad.is_some()) {
        d.note_all(
            &ATTITUDE_KEYS,
            "the logs have no attitude measurement (no orientation in the pose)",
        );
        d.note(
            "drag_n_s_per_m",
            "the logs have no attitude measurement (no orientation in the pose)",
        );
        return None;
    }
    let known = attitude::Known {
        tau_s: d.base.get("motor_time_constant_s"),
        max_rate_rad_s: d.base.get("max_rate_rad_s"),
    };
    match attitude::fit(segments, period_s, known) {
        Ok(a) => {
            decide_attitude(d, &a, period_s);
            Some(a)
        }
        Err(AttitudeProblem::Degenerate { axis, why }) => {
            // The fit's columns are the angle's rate and the error to the command: a log
            // whose commands vary but whose attitude does not (a vehicle on a bench) names
            // the attitude, not the command.
            let what = match why {
                lsq::Degenerate::IllConditioned {
                    column: Some(0), ..
                } => format!("the {axis} attitude"),
                _ => format!("the {axis} command"),
            };
            let r = degenerate_text(&what, &why);
            d.note_all(&ATTITUDE_KEYS, &r);
            d.note("drag_n_s_per_m", r);
            None
        }
        Err(AttitudeProblem::NotPhysical { axis, what }) => {
            d.note_all(&ATTITUDE_KEYS, &format!("the {axis} model: {what}"));
            None
        }
    }
}

/// The latency and both axes' mean natural frequency and damping of the attitude fit, each
/// written as identified only when it passes its gates ([`attitude_gates`]).
fn decide_attitude(d: &mut Decisions<'_>, a: &AttitudeFit, period_s: f64) {
    let mean =
        |f: fn(&attitude::AxisFit) -> f64| a.axes.iter().map(f).sum::<f64>() / a.axes.len() as f64;
    let q = |i: usize| fit_text(&a.axes[i].quality);
    let axes = format!("pitch {}; roll {}", q(0), q(1));
    let (wn, zeta) = (
        mean(|x| x.natural_frequency_rad_s),
        mean(|x| x.damping_ratio),
    );
    let [latency_ok, wn_ok, zeta_ok] = attitude_gates(a, wn, zeta, period_s);
    let tries: [(&'static str, f64, String, Result<(), String>); 3] = [
        ("latency_s", a.latency_s, format!("identified: the delay that best explains the attitude response (scanned 0 to {} s in control steps and tenths: {:.4} s; then refined with both axes' loops by least output error on SO(3), {} Gauss-Newton iterations, output error {:.4} rad^2); {axes}", attitude::MAX_LATENCY_S, a.scan_latency_s, a.refine_iterations, a.output_error_rad2), latency_ok),
        ("attitude_natural_frequency_rad_s", wn, format!("identified: pitch {:.3}, roll {:.3} rad/s (second-order loop on SO(3) behind the base's rotor lag {} s and body-rate limit {:.3} rad/s, refined by output error; least squares alone pitch {:.3}, roll {:.3}); {axes}", a.axes[0].natural_frequency_rad_s, a.axes[1].natural_frequency_rad_s, a.rotor_time_constant_s, a.max_rate_rad_s, a.axes[0].least_squares[0], a.axes[1].least_squares[0]), wn_ok),
        ("attitude_damping_ratio", zeta, format!("identified: pitch {:.3}, roll {:.3} (refined by output error; least squares alone pitch {:.3}, roll {:.3}); {axes}", a.axes[0].damping_ratio, a.axes[1].damping_ratio, a.axes[0].least_squares[1], a.axes[1].least_squares[1]), zeta_ok),
    ];
    for (key, v, src, gate) in tries {
        d.set_gated(key, vec![v], src, gate);
    }
}

/// The gates of the attitude keys `[latency, wn, zeta]`: both axes' fits explain the
/// attitude and their commands vary (for all three); the latency inside its scan by half a
/// control step (and so within 0 to 300 ms); the damping plausible. A latency at the top of
/// the scan fails the loops as well: they were fitted with too short a delay and absorb the
/// rest (a simulated 0.35 s gives wn 7.6 for 10 rad/s); at the bottom (0 s) the loops stand.
fn attitude_gates(a: &AttitudeFit, wn: f64, zeta: f64, period_s: f64) -> [Result<(), String>; 3] {
    let fit = gates::first(a.axes.iter().flat_map(|x| {
        [
            gates::excited(
                &format!("the {} command", x.axis),
                x.command_std_rad,
                gates::ATTITUDE_MIN_COMMAND_STD_RAD,
                "rad",
            ),
            gates::fits(x.axis, x.quality.r2, gates::ATTITUDE_MIN_R2),
        ]
    }));
    let range = attitude::scan_range_s(period_s);
    let margin = 0.5 * period_s;
    let latency = fit
        .clone()
        .and_then(|()| gates::inside_scan("latency (s)", a.latency_s, range, margin));
    let loops = fit.and_then(|()| {
        if range[1] - a.latency_s > margin {
            Ok(())
        } else {
            Err(format!(
                "fitted with the latency at the top of its scan ({:.4} s of {:.2} s): the loop \
                 absorbs the rest of the delay",
                a.latency_s, range[1]
            ))
        }
    });
    let wn_ok = loops
        .clone()
        .and_then(|()| gates::positive("the natural frequency", wn, "rad/s"));
    let zeta_ok = loops.and_then(|()| gates::plausible("damping", zeta, gates::DAMPING_RANGE));
    [latency, wn_ok, zeta_ok]
}

/// What the translational fits take as known: the period, the latency as decided, the
/// rotor lag, gravity and mass of the base.
pub(crate) fn known(d: &Decisions<'_>, period_s: f64) -> Known {
    Known {
        period_s,
        latency_s: d.vehicle.get("latency_s"),
        rotor_time_constant_s: d.vehicle.get("motor_time_constant_s"),
        gravity_m_s2: d.base.get("gravity_m_s2"),
        // The base's, or a thrust-commanded vehicle's as identified ([`thrust`]).
        mass_kg: d.vehicle.get("mass_kg"),
    }
}

/// The vertical balance of a thrust-commanded vehicle: its mass (the base's mass factor
/// stands: the hover thrust is the identified mass's) and, as a check, the drag it sees.
pub(crate) fn thrust(
    d: &mut Decisions<'_>,
    segments: &[Segment],
    known: &Known,
    assumed: Option<&str>,
) -> Option<ThrustFit> {
    d.note(
        "vertical_velocity_gain_1_s",
        "not used: the base vehicle is thrust-commanded (z_command = \"thrust\")",
    );
    match translate::thrust(segments, known) {
        Ok(v) => {
            let src = format!(
                "identified: vertical acceleration against the delayed thrust command times cos(roll) cos(pitch); {}; thrust command std {:.4} N about a mean of {:.4} N",
                fit_text(&v.quality), v.command_std_n, v.command_mean_n
            );
            let gate = match assumed {
                Some(why) => Err(why.to_string()),
                None => thrust_gates(&v),
            };
            d.set_gated("mass_kg", vec![v.mass_kg], src, gate);
            Some(v)
        }
        Err(e) => {
            d.note("mass_kg", degenerate_text("the thrust command", &e));
            None
        }
    }
}

/// The gates of the thrust balance: the fit explains the velocity, the thrust varies by at
/// least [`gates::THRUST_MIN_COMMAND_STD_FRACTION`] of its mean, and the mass is within the
/// plausible mass factors of the base's.
fn thrust_gates(v: &ThrustFit) -> Result<(), String> {
    gates::first([
        gates::excited(
            "the thrust command (as a fraction of its mean)",
            v.command_std_n / v.command_mean_n.abs().max(f64::MIN_POSITIVE),
            gates::THRUST_MIN_COMMAND_STD_FRACTION,
            "",
        ),
        gates::fits("vertical thrust", v.quality.r2, gates::VERTICAL_MIN_R2),
        gates::plausible(
            "the mass over the base's",
            v.mass_factor,
            gates::MASS_FACTOR_RANGE,
        ),
    ])
}

/// The vertical-velocity loop: its gain and the mass factor.
pub(crate) fn vertical(
    d: &mut Decisions<'_>,
    segments: &[Segment],
    known: &Known,
) -> Option<VerticalFit> {
    match translate::vertical(segments, known) {
        Ok(v) => {
            let q = fit_text(&v.quality);
            let ex = format!("vertical-velocity command std {:.3} m/s", v.command_std_m_s);
            let gate = vertical_gates(&v);
            for (key, val, what) in [
                ("mass_factor", v.mass_factor, "identified: from the hover offset of the vertical loop"),
                ("vertical_velocity_gain_1_s", v.gain_1_s, "identified: vertical acceleration against the delayed vertical-velocity command"),
            ] {
                d.set_gated(key, vec![val], format!("{what}; {q}; {ex}"), gate.clone());
            }
            Some(v)
        }
        Err(e) => {
            let r = degenerate_text("the vertical-velocity command", &e);
            d.note("mass_factor", r.clone());
            d.note("vertical_velocity_gain_1_s", r);
            None
        }
    }
}

/// The gates of the vertical loop, for its gain and the mass factor together (the gain is
/// the fitted slope times the mass factor): the fit explains the velocity, the command
/// varies, the gain and the mass factor are plausible.
fn vertical_gates(v: &VerticalFit) -> Result<(), String> {
    gates::first([
        gates::excited(
            "the vertical-velocity command",
            v.command_std_m_s,
            gates::VERTICAL_MIN_COMMAND_STD_M_S,
            "m/s",
        ),
        gates::fits("vertical loop", v.quality.r2, gates::VERTICAL_MIN_R2),
        gates::plausible(
            "the vertical-velocity gain (1/s)",
            v.gain_1_s,
            gates::VERTICAL_GAIN_RANGE_1_S,
        ),
        gates::plausible("the mass factor", v.mass_factor, gates::MASS_FACTOR_RANGE),
    ])
}

/// The gates of the drag: the fit explains the horizontal velocity, the velocity varies,
/// the tilt explains the acceleration (tilt gain plausible) and the drag is positive.
fn drag_gates(f: &DragFit) -> Result<(), String> {
    gates::first([
        gates::excited(
            "the horizontal velocity",
            f.velocity_std_m_s,
            gates::DRAG_MIN_VELOCITY_STD_M_S,
            "m/s",
        ),
        gates::fits("horizontal", f.quality.r2, gates::DRAG_MIN_R2),
        gates::plausible("the tilt gain", f.tilt_gain, gates::TILT_GAIN_RANGE),
        gates::positive("the drag", f.drag_n_s_per_m, "N s/m"),
    ])
}

/// The linear drag, with the mass factor as decided (it needs the attitude).
pub(crate) fn drag(d: &mut Decisions<'_>, segments: &[Segment], known: &Known) -> Option<DragFit> {
    let f = d.vehicle.get("mass_factor");
    match translate::drag(segments, known, f) {
        Ok(fit) => {
            let src = format!(
                "identified: horizontal acceleration against tilt and velocity, with the base mass {} kg times the mass factor {f:.3}; tilt gain {:.3}; {}; horizontal velocity std {:.3} m/s",
                known.mass_kg, fit.tilt_gain, fit_text(&fit.quality), fit.velocity_std_m_s
            );
            d.set_gated(
                "drag_n_s_per_m",
                vec![fit.drag_n_s_per_m],
                src,
                drag_gates(&fit),
            );
            Some(fit)
        }
        Err(e) => {
            d.note(
                "drag_n_s_per_m",
                degenerate_text("the horizontal velocity", &e),
            );
            None
        }
    }
}

/// The position noise of the motion capture.
pub(crate) fn noise(d: &mut Decisions<'_>, logs: &[FlightLog]) -> Option<f64> {
    let noise = position_noise(logs);
    match noise {
        Some(n) => {
            let _ = d.set("position_noise_std_m", vec![n], Status::Identified,
                "identified: robust standard deviation of the pose's second differences while nearly still (below 0.25 m/s)".into());
        }
        None => d.note(
            "position_noise_std_m",
            "fewer than 100 pose samples below 0.25 m/s",
        ),
    }
    noise
}

/// Robust standard deviation of the position noise from second differences of the pose
/// where the vehicle is nearly still (below [`STILL_M_S`]), m; `None` without such samples.
fn position_noise(logs: &[FlightLog]) -> Option<f64> {
    let mut d2 = Vec::new();
    for log in logs {
        let p = &log.position_m;
        let t = &log.pose_t_s;
        for k in 1..p.len().saturating_sub(1) {
            let dt = t[k + 1] - t[k - 1];
            if dt.is_nan() || dt <= 0.0 {
                continue;
            }
            let speed = (0..3)
                .map(|i| ((p[k + 1][i] - p[k - 1][i]) / dt).powi(2))
                .sum::<f64>()
                .sqrt();
            if speed < STILL_M_S {
                d2.extend((0..3).map(|i| (p[k + 1][i] - 2.0 * p[k][i] + p[k - 1][i]).abs()));
            }
        }
    }
    if d2.len() < 300 {
        return None;
    }
    let mid = d2.len() / 2;
    let (_, m, _) = d2.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    // Median absolute value of N(0, 6 s^2) is 0.6745 sqrt(6) s.
    Some(*m / (0.674_489_75 * 6f64.sqrt()))
}

fn fit_text(q: &lsq::Quality) -> String {
    format!(
        "R^2 {:.4}, residual {:.3e}, {} samples, condition {:.0}",
        q.r2, q.residual_std, q.samples, q.condition
    )
}

fn degenerate_text(what: &str, d: &lsq::Degenerate) -> String {
    match d {
        lsq::Degenerate::TooFewSamples {
            samples,
            parameters,
        } => format!("{samples} samples for {parameters} parameters (at least 10 per parameter)"),
        lsq::Degenerate::IllConditioned {
            column: Some(_), ..
        } => {
            format!("no excitation: {what} does not vary in the logs")
        }
        lsq::Degenerate::IllConditioned { condition, .. } => format!(
            "degenerate fit: condition number {condition:.3e} (at most {:.0e}); {what} does not \
             vary enough to tell the parameters apart",
            lsq::MAX_CONDITION
        ),
    }
}
