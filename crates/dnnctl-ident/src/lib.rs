//! Identifies a vehicle from its own flight logs, by linear least squares (faer, QR with
//! the conditioning checked): the command latency and the attitude loop ([`attitude`]), the
//! vertical-velocity loop with the mass factor and the linear drag ([`translate`]), the sensor
//! noise, the rates and the command limits seen, and the PID that flew the logs ([`pid_fit`]).
//!
//! Every value comes with its fit quality; a value the data cannot determine (no attitude,
//! no excitation, a degenerate fit) is left at the base vehicle's and marked so, with the
//! reason: never invented. [`identify`] returns the [`Report`]; [`Report::vehicle`] is the
//! base vehicle with the identified values and their sources.
//!
//! The input is plain data ([`FlightLog`]): the CLI reads logs through the same source API
//! as `dnnctl ingest`, so every container it reads works here.

pub mod align;
pub mod attitude;
mod error;
pub mod lsq;
pub mod pid_fit;
pub mod translate;

use dnnctl_sim::pid::PidGains;
use dnnctl_sim::vehicle::{in_range, Vehicle, VehiclePid, KEYS};
use serde::Serialize;

pub use error::IdentError;
pub use pid_fit::PidSegment;

/// Fewest control steps a log must have.
pub const MIN_STEPS: usize = 200;

/// The physics rate of the simulator, Hz: an identified control rate is rounded to one that
/// divides it.
pub const PHYSICS_RATE_HZ: f64 = 1000.0;

/// One log, as read.
#[derive(Debug, Clone, Default)]
pub struct FlightLog {
    pub name: String,
    /// Times of the measured pose, s.
    pub pose_t_s: Vec<f64>,
    pub position_m: Vec<[f64; 3]>,
    /// `[roll, pitch, yaw]`, rad, when the log has the orientation.
    pub attitude_rad: Option<Vec<[f64; 3]>>,
    /// Times of the commands, s.
    pub command_t_s: Vec<f64>,
    /// `[pitch rad, roll rad, vertical velocity m/s]`.
    pub command: Vec<[f64; 3]>,
    /// The controller's errors and commands (as `ingest` resamples them), for the PID fit.
    pub pid_segments: Vec<PidSegment>,
}

/// How a value of the vehicle file was decided.
#[derive(Debug, Clone, Serialize)]
pub struct Decided {
    pub key: &'static str,
    pub value: Vec<f64>,
    /// `identified`, `seen` (read off the logs), or `base` (not determined by the data).
    pub status: &'static str,
    pub source: String,
}

/// Everything `identify` found.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub logs: Vec<String>,
    pub control_steps: usize,
    pub segments: usize,
    pub control_rate_hz: f64,
    pub pose_rate_hz: f64,
    pub attitude: Option<attitude::AttitudeFit>,
    pub vertical: Option<translate::VerticalFit>,
    pub drag: Option<translate::DragFit>,
    pub pid: Vec<pid_fit::PidAxisFit>,
    pub position_noise_std_m: Option<f64>,
    /// Largest |command| seen: pitch rad, roll rad, vertical m/s.
    pub largest_command: [f64; 3],
    /// What could not be identified, and why.
    pub not_identified: Vec<(String, String)>,
    /// Every key of the vehicle file as decided.
    pub values: Vec<Decided>,
    #[serde(skip)]
    vehicle: Vehicle,
}

impl Report {
    /// The identified vehicle (the base's values where the data said nothing).
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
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

/// Robust standard deviation of the position noise from second differences of the pose
/// where the vehicle is nearly still (below 0.25 m/s), m; `None` without such samples.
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
            if speed < 0.25 {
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

/// Identifies the vehicle that flew `logs`, starting from `base`.
pub fn identify(logs: &[FlightLog], base: &Vehicle) -> Result<Report, IdentError> {
    if logs.is_empty() {
        return Err(IdentError::NoLogs);
    }
    let mut all_periods = Vec::new();
    for log in logs {
        if log.command_t_s.len() < MIN_STEPS {
            return Err(IdentError::NoCommands {
                log: log.name.clone(),
                steps: log.command_t_s.len(),
            });
        }
        all_periods.push(
            align::median_period(&log.command_t_s).ok_or(IdentError::NoRate {
                log: log.name.clone(),
            })?,
        );
    }
    all_periods.sort_by(f64::total_cmp);
    let period = all_periods[all_periods.len() / 2];
    let mut pose_periods: Vec<f64> = logs
        .iter()
        .filter_map(|l| align::median_period(&l.pose_t_s))
        .collect();
    pose_periods.sort_by(f64::total_cmp);
    let pose_rate = pose_periods
        .get(pose_periods.len() / 2)
        .map_or(0.0, |p| 1.0 / p);
    let min_len = attitude_min_len(period);
    let segments: Vec<align::Segment> = logs
        .iter()
        .flat_map(|l| align::segments(l, period, min_len))
        .collect();
    let control_steps = segments.iter().map(|s| s.t_s.len()).sum();
    let mut vehicle = base.clone();
    let mut values: Vec<Decided> = Vec::new();
    let mut not = Vec::new();
    let base_name = base.name.clone();
    let mut decide = |vehicle: &mut Vehicle,
                      key: &'static str,
                      value: Vec<f64>,
                      status: &'static str,
                      source: String| {
        let k = KEYS.iter().find(|k| k.name == key).expect("a vehicle key");
        if let Some(bad) = value.iter().find(|v| !in_range(k, **v)) {
            return Err(format!("the fit gives {bad}, outside the key's range"));
        }
        vehicle.set(key, value.clone(), source.clone());
        values.push(Decided {
            key,
            value,
            status,
            source,
        });
        Ok(())
    };

    // Rates.
    let rate = 1.0 / period;
    let ratio = (PHYSICS_RATE_HZ / rate).round().max(1.0);
    let sim_rate = PHYSICS_RATE_HZ / ratio;
    let rounded = if (sim_rate - rate).abs() > 1e-6 * rate {
        format!(
            ", simulated at {sim_rate} Hz (it must divide the {PHYSICS_RATE_HZ} Hz physics rate)"
        )
    } else {
        String::new()
    };
    let _ = decide(
        &mut vehicle,
        "control_rate_hz",
        vec![sim_rate],
        "seen",
        format!("seen: median command period of the logs, {rate:.3} Hz{rounded}"),
    );
    if pose_rate > 0.0 && (pose_rate - rate).abs() > 0.05 * rate {
        let _ = decide(
            &mut vehicle,
            "mocap_rate_hz",
            vec![(pose_rate * 10.0).round() / 10.0],
            "seen",
            "seen: median period of the measured pose".into(),
        );
    } else {
        not.push((
            "mocap_rate_hz".into(),
            "the pose is logged at the control rate, so the capture rate is not visible".into(),
        ));
    }

    // Command limits seen.
    let mut largest = [0.0f64; 3];
    for log in logs {
        for c in &log.command {
            for i in 0..3 {
                largest[i] = largest[i].max(c[i].abs());
            }
        }
    }
    let tilt_seen = largest[0].max(largest[1]);
    for (key, seen, unit) in [
        ("max_tilt_rad", tilt_seen, "rad"),
        ("max_vertical_speed_m_s", largest[2], "m/s"),
    ] {
        let b = base.get(key);
        let (v, src) = if seen > b {
            (
                seen,
                format!(
                    "seen: the logs command up to {seen:.4} {unit}, above the base's {b} {unit}"
                ),
            )
        } else {
            (
                b,
                format!("base ({base_name}): {b} {unit}; the logs command up to {seen:.4} {unit}"),
            )
        };
        let _ = decide(
            &mut vehicle,
            key,
            vec![v],
            if seen > b { "seen" } else { "base" },
            src,
        );
    }

    // Attitude and latency.
    let has_attitude = logs.iter().any(|l| l.attitude_rad.is_some());
    let att = if has_attitude {
        match attitude::fit(&segments, period, base.get("motor_time_constant_s")) {
            Ok(a) => Some(a),
            Err(attitude::AttitudeProblem::Degenerate { axis, why }) => {
                let r = degenerate_text(&format!("the {axis} command"), &why);
                for k in [
                    "latency_s",
                    "attitude_natural_frequency_rad_s",
                    "attitude_damping_ratio",
                    "drag_n_s_per_m",
                ] {
                    not.push((k.into(), r.clone()));
                }
                None
            }
            Err(attitude::AttitudeProblem::NotPhysical { axis, what }) => {
                let r = format!("the {axis} model: {what}");
                for k in [
                    "latency_s",
                    "attitude_natural_frequency_rad_s",
                    "attitude_damping_ratio",
                ] {
                    not.push((k.into(), r.clone()));
                }
                None
            }
        }
    } else {
        for k in [
            "latency_s",
            "attitude_natural_frequency_rad_s",
            "attitude_damping_ratio",
            "drag_n_s_per_m",
        ] {
            not.push((
                k.into(),
                "the logs have no attitude measurement (no orientation in the pose)".into(),
            ));
        }
        None
    };
    if let Some(a) = &att {
        let mean = |f: fn(&attitude::AxisFit) -> f64| {
            a.axes.iter().map(f).sum::<f64>() / a.axes.len() as f64
        };
        let q = |i: usize| fit_text(&a.axes[i].quality);
        let axes = format!("pitch {}; roll {}", q(0), q(1));
        let tries: [(&'static str, f64, String); 3] = [
            ("latency_s", a.latency_s, format!("identified: the delay that best explains the attitude response (scanned 0 to {} s in control steps and tenths: {:.4} s; then refined with both axes' loops by least output error on SO(3), {} Gauss-Newton iterations, output error {:.4} rad^2); {axes}", attitude::MAX_LATENCY_S, a.scan_latency_s, a.refine_iterations, a.output_error_rad2)),
            ("attitude_natural_frequency_rad_s", mean(|x| x.natural_frequency_rad_s), format!("identified: pitch {:.3}, roll {:.3} rad/s (second-order loop on SO(3) behind the base's rotor lag {} s, refined by output error; least squares alone pitch {:.3}, roll {:.3}); {axes}", a.axes[0].natural_frequency_rad_s, a.axes[1].natural_frequency_rad_s, a.rotor_time_constant_s, a.axes[0].least_squares[0], a.axes[1].least_squares[0])),
            ("attitude_damping_ratio", mean(|x| x.damping_ratio), format!("identified: pitch {:.3}, roll {:.3} (refined by output error; least squares alone pitch {:.3}, roll {:.3}); {axes}", a.axes[0].damping_ratio, a.axes[1].damping_ratio, a.axes[0].least_squares[1], a.axes[1].least_squares[1])),
        ];
        for (key, v, src) in tries {
            if let Err(why) = decide(&mut vehicle, key, vec![v], "identified", src) {
                not.push((key.into(), why));
            }
        }
    }

    // Vertical loop and mass factor, then drag.
    let known = translate::Known {
        period_s: period,
        latency_s: vehicle.get("latency_s"),
        rotor_time_constant_s: vehicle.get("motor_time_constant_s"),
        gravity_m_s2: base.get("gravity_m_s2"),
        mass_kg: base.get("mass_kg"),
    };
    let vertical = match translate::vertical(&segments, &known) {
        Ok(v) => {
            let q = fit_text(&v.quality);
            let ex = format!("vertical-velocity command std {:.3} m/s", v.command_std_m_s);
            for (key, val, what) in [
                ("mass_factor", v.mass_factor, "identified: from the hover offset of the vertical loop"),
                ("vertical_velocity_gain_1_s", v.gain_1_s, "identified: vertical acceleration against the delayed vertical-velocity command"),
            ] {
                if let Err(why) = decide(&mut vehicle, key, vec![val], "identified", format!("{what}; {q}; {ex}")) {
                    not.push((key.into(), why));
                }
            }
            Some(v)
        }
        Err(d) => {
            let r = degenerate_text("the vertical-velocity command", &d);
            not.push(("mass_factor".into(), r.clone()));
            not.push(("vertical_velocity_gain_1_s".into(), r));
            None
        }
    };
    let drag = if att.is_some() {
        let f = vehicle.get("mass_factor");
        match translate::drag(&segments, &known, f) {
            Ok(d) => {
                let src = format!(
                    "identified: horizontal acceleration against tilt and velocity, with the base mass {} kg times the mass factor {f:.3}; tilt gain {:.3}; {}; horizontal velocity std {:.3} m/s",
                    known.mass_kg, d.tilt_gain, fit_text(&d.quality), d.velocity_std_m_s
                );
                if let Err(why) = decide(
                    &mut vehicle,
                    "drag_n_s_per_m",
                    vec![d.drag_n_s_per_m.max(0.0)],
                    "identified",
                    src,
                ) {
                    not.push(("drag_n_s_per_m".into(), why));
                }
                Some(d)
            }
            Err(d) => {
                not.push((
                    "drag_n_s_per_m".into(),
                    degenerate_text("the horizontal velocity", &d),
                ));
                None
            }
        }
    } else {
        None
    };

    // Noise.
    let noise = position_noise(logs);
    match noise {
        Some(n) => {
            let _ = decide(&mut vehicle, "position_noise_std_m", vec![n], "identified",
                "identified: robust standard deviation of the pose's second differences while nearly still (below 0.25 m/s)".into());
        }
        None => not.push((
            "position_noise_std_m".into(),
            "fewer than 100 pose samples below 0.25 m/s".into(),
        )),
    }

    // The PID.
    let pid_segments: Vec<PidSegment> = logs
        .iter()
        .flat_map(|l| l.pid_segments.iter().cloned())
        .collect();
    let mut pid = Vec::new();
    let base_gains = base
        .pid
        .as_ref()
        .map_or_else(PidGains::default, |p| p.gains);
    for axis in 0..3 {
        let limit = base_gains.axes[axis].integral_limit;
        match pid_fit::fit_axis(&pid_segments, axis, period, limit) {
            Ok(f) if f.kp >= 0.0 && f.ki >= 0.0 && f.kd >= 0.0 => pid.push(f),
            Ok(f) => not.push((
                format!("pid.{}", f.axis),
                format!("the fit gives a negative gain (kp {:.4}, ki {:.4}, kd {:.4}): the log's controller is not a PID on these errors", f.kp, f.ki, f.kd),
            )),
            Err(d) => not.push((
                format!("pid.{}", ["x", "y", "z"][axis]),
                degenerate_text("the error", &d),
            )),
        }
    }
    if pid.len() == 3 {
        let mut gains = base
            .pid
            .as_ref()
            .map_or_else(PidGains::default, |p| p.gains);
        for (g, f) in gains.axes.iter_mut().zip(&pid) {
            (g.kp, g.ki, g.kd) = (f.kp, f.ki, f.kd);
        }
        let r2: Vec<String> = pid
            .iter()
            .map(|f| format!("{} {:.4}", f.axis, f.quality.r2))
            .collect();
        vehicle.pid = Some(VehiclePid {
            gains,
            source: format!(
                "identified: u = kp e + ki sum(e) dt + kd edot per axis, R^2 {}, {} samples; integral limits the base's",
                r2.join(", "),
                pid[0].quality.samples
            ),
        });
    }

    // Everything not decided is the base's.
    let decided: Vec<&'static str> = values.iter().map(|d| d.key).collect();
    for k in KEYS.iter().filter(|k| !decided.contains(&k.name)) {
        let why = not.iter().find(|(key, _)| key == k.name).map_or_else(
            || "not identifiable from kinematics and commands".to_string(),
            |(_, w)| w.clone(),
        );
        let b = &base.values[k.name];
        let source = format!(
            "base ({base_name}), not identified: {why}. Base source: {}",
            b.source
        );
        vehicle.set(k.name, b.value.clone(), source.clone());
        values.push(Decided {
            key: k.name,
            value: b.value.clone(),
            status: "base",
            source,
        });
    }
    values.sort_by_key(|d| KEYS.iter().position(|k| k.name == d.key));
    // The noise and the rates alone are no identification of the vehicle.
    if att.is_none() && vertical.is_none() && drag.is_none() && pid.len() < 3 {
        return Err(IdentError::NothingIdentified { reasons: not });
    }
    Ok(Report {
        logs: logs.iter().map(|l| l.name.clone()).collect(),
        control_steps,
        segments: segments.len(),
        control_rate_hz: rate,
        pose_rate_hz: pose_rate,
        attitude: att,
        vertical,
        drag,
        pid,
        position_noise_std_m: noise,
        largest_command: largest,
        not_identified: not,
        values,
        vehicle,
    })
}

/// Shortest segment used: the latency scan's history plus a second of data.
fn attitude_min_len(period_s: f64) -> usize {
    ((attitude::MAX_LATENCY_S + 1.0) / period_s).ceil() as usize
}
