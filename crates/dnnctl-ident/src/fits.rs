//! The steps of [`crate::identify`], one per fit: each runs its fit (or reads its value off
//! the logs), decides the vehicle file's keys it determines, and notes why for the keys it
//! cannot determine. They run in this order because each later fit takes the earlier ones'
//! values: the vertical loop the latency, the drag the mass factor.

use dnnctl_frames::clock::median_period;
use dnnctl_sim::pid::PidGains;
use dnnctl_sim::vehicle::VehiclePid;

use crate::align::Segment;
use crate::attitude::{self, AttitudeFit, AttitudeProblem};
use crate::decisions::{Decisions, Status};
use crate::lsq;
use crate::pid_fit::{self, PidAxisFit};
use crate::translate::{self, DragFit, Known, VerticalFit};
use crate::{FlightLog, IdentError, MIN_STEPS, PHYSICS_RATE_HZ};
use dnnctl_frames::steps::ControlSegment;

/// The keys the attitude fit determines.
const ATTITUDE_KEYS: [&str; 3] = [
    "latency_s",
    "attitude_natural_frequency_rad_s",
    "attitude_damping_ratio",
];

/// Speed below which the vehicle counts as nearly still for the noise, m/s.
const STILL_M_S: f64 = 0.25;

/// The control period of the logs: the median of each log's median command period, s.
/// Every log must have [`MIN_STEPS`] commands and a period.
pub(crate) fn command_period_s(logs: &[FlightLog]) -> Result<f64, IdentError> {
    let mut all_periods = Vec::new();
    for log in logs {
        if log.command_t_s.len() < MIN_STEPS {
            return Err(IdentError::NoCommands {
                log: log.name.clone(),
                steps: log.command_t_s.len(),
            });
        }
        all_periods.push(median_period(&log.command_t_s).ok_or(IdentError::NoRate {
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
pub(crate) fn decide_rates(d: &mut Decisions<'_>, period_s: f64, pose_rate_hz: f64) {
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
        format!("seen: median command period of the logs, {rate:.3} Hz{rounded}"),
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
    for (key, seen, unit) in [
        ("max_tilt_rad", tilt_seen, "rad"),
        ("max_vertical_speed_m_s", largest[2], "m/s"),
    ] {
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
    match attitude::fit(segments, period_s, d.base.get("motor_time_constant_s")) {
        Ok(a) => {
            decide_attitude(d, &a);
            Some(a)
        }
        Err(AttitudeProblem::Degenerate { axis, why }) => {
            let r = degenerate_text(&format!("the {axis} command"), &why);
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

/// The latency and both axes' mean natural frequency and damping of the attitude fit.
fn decide_attitude(d: &mut Decisions<'_>, a: &AttitudeFit) {
    let mean =
        |f: fn(&attitude::AxisFit) -> f64| a.axes.iter().map(f).sum::<f64>() / a.axes.len() as f64;
    let q = |i: usize| fit_text(&a.axes[i].quality);
    let axes = format!("pitch {}; roll {}", q(0), q(1));
    let tries: [(&'static str, f64, String); 3] = [
        ("latency_s", a.latency_s, format!("identified: the delay that best explains the attitude response (scanned 0 to {} s in control steps and tenths: {:.4} s; then refined with both axes' loops by least output error on SO(3), {} Gauss-Newton iterations, output error {:.4} rad^2); {axes}", attitude::MAX_LATENCY_S, a.scan_latency_s, a.refine_iterations, a.output_error_rad2)),
        ("attitude_natural_frequency_rad_s", mean(|x| x.natural_frequency_rad_s), format!("identified: pitch {:.3}, roll {:.3} rad/s (second-order loop on SO(3) behind the base's rotor lag {} s, refined by output error; least squares alone pitch {:.3}, roll {:.3}); {axes}", a.axes[0].natural_frequency_rad_s, a.axes[1].natural_frequency_rad_s, a.rotor_time_constant_s, a.axes[0].least_squares[0], a.axes[1].least_squares[0])),
        ("attitude_damping_ratio", mean(|x| x.damping_ratio), format!("identified: pitch {:.3}, roll {:.3} (refined by output error; least squares alone pitch {:.3}, roll {:.3}); {axes}", a.axes[0].damping_ratio, a.axes[1].damping_ratio, a.axes[0].least_squares[1], a.axes[1].least_squares[1])),
    ];
    for (key, v, src) in tries {
        d.set_or_note(key, vec![v], src);
    }
}

/// What the translational fits take as known: the period, the latency as decided, the
/// rotor lag, gravity and mass of the base.
pub(crate) fn known(d: &Decisions<'_>, period_s: f64) -> Known {
    Known {
        period_s,
        latency_s: d.vehicle.get("latency_s"),
        rotor_time_constant_s: d.vehicle.get("motor_time_constant_s"),
        gravity_m_s2: d.base.get("gravity_m_s2"),
        mass_kg: d.base.get("mass_kg"),
    }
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
            for (key, val, what) in [
                ("mass_factor", v.mass_factor, "identified: from the hover offset of the vertical loop"),
                ("vertical_velocity_gain_1_s", v.gain_1_s, "identified: vertical acceleration against the delayed vertical-velocity command"),
            ] {
                d.set_or_note(key, vec![val], format!("{what}; {q}; {ex}"));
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

/// The linear drag, with the mass factor as decided (it needs the attitude).
pub(crate) fn drag(d: &mut Decisions<'_>, segments: &[Segment], known: &Known) -> Option<DragFit> {
    let f = d.vehicle.get("mass_factor");
    match translate::drag(segments, known, f) {
        Ok(fit) => {
            let src = format!(
                "identified: horizontal acceleration against tilt and velocity, with the base mass {} kg times the mass factor {f:.3}; tilt gain {:.3}; {}; horizontal velocity std {:.3} m/s",
                known.mass_kg, fit.tilt_gain, fit_text(&fit.quality), fit.velocity_std_m_s
            );
            d.set_or_note("drag_n_s_per_m", vec![fit.drag_n_s_per_m.max(0.0)], src);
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

/// The PID that flew the logs, per axis; the vehicle's PID when all three axes fit with
/// non-negative gains.
pub(crate) fn pid(d: &mut Decisions<'_>, logs: &[FlightLog], period_s: f64) -> Vec<PidAxisFit> {
    let pid_segments: Vec<ControlSegment> = logs
        .iter()
        .flat_map(|l| l.pid_segments.iter().cloned())
        .collect();
    let mut pid = Vec::new();
    let base_gains = base_gains(d);
    for axis in 0..3 {
        let limit = base_gains.axes[axis].integral_limit;
        match pid_fit::fit_axis(&pid_segments, axis, period_s, limit) {
            Ok(f) if f.kp >= 0.0 && f.ki >= 0.0 && f.kd >= 0.0 => pid.push(f),
            Ok(f) => d.note(
                format!("pid.{}", f.axis),
                format!("the fit gives a negative gain (kp {:.4}, ki {:.4}, kd {:.4}): the log's controller is not a PID on these errors", f.kp, f.ki, f.kd),
            ),
            Err(e) => d.note(
                format!("pid.{}", ["x", "y", "z"][axis]),
                degenerate_text("the error", &e),
            ),
        }
    }
    if pid.len() == 3 {
        decide_pid(d, &pid);
    }
    pid
}

/// The base vehicle's PID gains (the default PID's when it has none).
fn base_gains(d: &Decisions<'_>) -> PidGains {
    d.base
        .pid
        .as_ref()
        .map_or_else(PidGains::default, |p| p.gains)
}

/// The vehicle's PID: the three fitted axes' gains, the base's integral limits.
fn decide_pid(d: &mut Decisions<'_>, pid: &[PidAxisFit]) {
    let mut gains = base_gains(d);
    for (g, f) in gains.axes.iter_mut().zip(pid) {
        (g.kp, g.ki, g.kd) = (f.kp, f.ki, f.kd);
    }
    let r2: Vec<String> = pid
        .iter()
        .map(|f| format!("{} {:.4}", f.axis, f.quality.r2))
        .collect();
    d.vehicle.pid = Some(VehiclePid {
        gains,
        source: format!(
            "identified: u = kp e + ki sum(e) dt + kd edot per axis, R^2 {}, {} samples; integral limits the base's",
            r2.join(", "),
            pid[0].quality.samples
        ),
    });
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
