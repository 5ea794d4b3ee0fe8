//! Open-loop prediction, the first part of identify's validation: from the log's own state at
//! many start times, the recorded commands flown through a vehicle (the identified one, and
//! the base for comparison) by the simulator's own inner loop, rotors and rigid body, with no
//! outer controller; the predicted position against the logged one after 0.5 s and 2 s, per
//! axis. Unlike the closed loop (the log's reference flown with the identified PID), nothing
//! corrects the model here: a wrong latency, attitude loop, mass or drag shows in the error.
//!
//! A window's prediction that crashes (meets the ground faster than 1 m/s or tilted more than
//! 1 rad, as the simulator's crash), stops being finite or leaves the flight box (the
//! simulator's box, centred on the window's start) is counted and named, not a number.

use dnnctl_frames::clock::median_period;
use dnnctl_frames::rotation::{world_to_heading, wrap_rad};
use dnnctl_ident::FlightLog;
use dnnctl_sim::dynamics::{rk4_step, Inputs, RigidBody, State};
use dnnctl_sim::inner::{HighLevelCommand, InnerLoop};
use dnnctl_sim::sim::SimConfig;
use dnnctl_sim::vehicle::Vehicle;
use dnnctl_sim::wind::Wind;
use serde::Serialize;

/// The horizons the position error is taken at, s.
pub const HORIZONS_S: [f64; 2] = [0.5, 2.0];
/// A window starts every this many seconds of the log (further apart in a long log, so that
/// there are at most [`MAX_WINDOWS`]).
const SPACING_S: f64 = 1.0;
const MAX_WINDOWS: usize = 200;
/// Half-width of the central differences that give the start's velocity and body rates, s.
pub const DIFF_HALF_S: f64 = 0.05;
/// Samples further apart than this many median periods are a gap: no window spans one.
const GAP_PERIODS: f64 = 5.0;

/// The error at one horizon over the windows of one log.
#[derive(Debug, Clone, Serialize)]
pub struct HorizonError {
    pub horizon_s: f64,
    /// Windows predicted to this horizon (not crashed, diverged or out of the box before).
    pub predicted: usize,
    /// Windows whose prediction failed before this horizon.
    pub failed: usize,
    /// Median and 90th percentile of |predicted - logged| position per axis (x, y in the
    /// heading frame of the window's start, z up), m; `None` when no window was predicted.
    pub median_m: Option<[f64; 3]>,
    pub p90_m: Option<[f64; 3]>,
}

/// One vehicle's open-loop prediction of one log.
#[derive(Debug, Clone, Serialize)]
pub struct OpenLoop {
    /// `identified` or `base`.
    pub vehicle: String,
    /// Windows started (each from the log's state at its start time).
    pub windows: usize,
    pub horizons: Vec<HorizonError>,
    /// The first failed window: when it started and how it ended.
    pub first_failure: Option<String>,
    /// Why no window could start, when none did.
    pub not_predicted: Option<String>,
}

impl OpenLoop {
    /// "identified: after 0.5 s x/y/z median a/b/c m (p90 d/e/f), after 2 s ...; k of n
    /// windows crashed or left the box (first: ...)".
    pub fn line(&self) -> String {
        if let Some(why) = &self.not_predicted {
            return format!("{}: not predicted: {why}", self.vehicle);
        }
        let parts: Vec<String> = self.horizons.iter().map(horizon_text).collect();
        let mut s = format!("{}: {}", self.vehicle, parts.join(", "));
        if let Some(first) = &self.first_failure {
            let failed = self.horizons.last().map_or(0, |h| h.failed);
            s.push_str(&format!(
                "; {failed} of {} windows not predicted (first: {first})",
                self.windows
            ));
        }
        s
    }
}

/// One horizon's numbers, or that no window reached it.
pub fn horizon_text(h: &HorizonError) -> String {
    match (h.median_m, h.p90_m) {
        (Some([a, b, c]), Some([d, e, f])) => format!(
            "after {} s x/y/z median {a:.3}/{b:.3}/{c:.3} m (p90 {d:.3}/{e:.3}/{f:.3})",
            h.horizon_s
        ),
        _ => format!(
            "after {} s not validated (every window crashed or left the box)",
            h.horizon_s
        ),
    }
}

/// The prediction of `log` with `vehicle` (named `label`).
pub fn predict_log(log: &FlightLog, vehicle: &Vehicle, label: &str) -> OpenLoop {
    let mut config = SimConfig::default();
    vehicle.apply(&mut config);
    let mut out = OpenLoop {
        vehicle: label.into(),
        windows: 0,
        horizons: Vec::new(),
        first_failure: None,
        not_predicted: None,
    };
    let starts = match window_starts(log, config.latency_s) {
        Ok(s) => s,
        Err(why) => {
            out.not_predicted = Some(why);
            return out;
        }
    };
    let ground_m = log.position_m.iter().map(|p| p[2]).fold(0.0_f64, f64::min);
    let mut results = Vec::new();
    for t0 in starts {
        let Some(start) = start_state(log, t0) else {
            continue;
        };
        let r = predict_window(&config, log, t0, start, ground_m);
        if let (None, Some(why)) = (&out.first_failure, &r.failure) {
            out.first_failure = Some(format!("from t = {t0:.2} s, {why}"));
        }
        results.push(r);
    }
    out.windows = results.len();
    if results.is_empty() {
        out.not_predicted = Some(
            "no start time has the log's pose, attitude and commands around it without a gap"
                .into(),
        );
        return out;
    }
    out.horizons = (0..HORIZONS_S.len())
        .map(|k| horizon_error(&results, k))
        .collect();
    out
}

/// The start times: every [`SPACING_S`] where the commands (from a latency before) and the
/// pose (to the last horizon after) are logged without a gap; an error saying why there is
/// none.
fn window_starts(log: &FlightLog, latency_s: f64) -> Result<Vec<f64>, String> {
    if log.no_commands {
        return Err(format!(
            "{} (a tracking log: the prediction flies the recorded commands)",
            dnnctl_ident::NO_COMMANDS
        ));
    }
    if log.attitude_rad.is_none() {
        return Err("the log has no measured attitude (the prediction starts from it)".into());
    }
    let (Some(cmd_period), Some(pose_period)) = (
        median_period(&log.command_t_s),
        median_period(&log.pose_t_s),
    ) else {
        return Err("too few commands or poses".into());
    };
    let horizon = HORIZONS_S[HORIZONS_S.len() - 1];
    let (Some(&c0), Some(&c1)) = (log.command_t_s.first(), log.command_t_s.last()) else {
        return Err("no commands".into());
    };
    let first = c0 + latency_s + DIFF_HALF_S + cmd_period;
    let last = c1.min(log.pose_t_s[log.pose_t_s.len() - 1]) - horizon - DIFF_HALF_S;
    if last < first {
        return Err(format!(
            "the log is shorter than the longest horizon, {horizon} s, after the latency"
        ));
    }
    let spacing = SPACING_S.max((last - first) / MAX_WINDOWS as f64);
    let n = ((last - first) / spacing).floor() as usize + 1;
    let starts: Vec<f64> = (0..n)
        .map(|i| first + i as f64 * spacing)
        .filter(|&t0| {
            let span = (t0 - latency_s - cmd_period, t0 + horizon);
            no_gap(&log.command_t_s, span, GAP_PERIODS * cmd_period)
                && no_gap(
                    &log.pose_t_s,
                    (t0 - DIFF_HALF_S, t0 + horizon),
                    GAP_PERIODS * pose_period,
                )
        })
        .collect();
    Ok(starts)
}

/// Whether the samples `t_s` cover `[from, to]` with no step longer than `gap_s`.
fn no_gap(t_s: &[f64], (from, to): (f64, f64), gap_s: f64) -> bool {
    let a = t_s.partition_point(|&t| t < from).saturating_sub(1);
    let b = t_s.partition_point(|&t| t <= to).min(t_s.len() - 1);
    t_s[a] <= from && t_s[b] >= to && t_s[a..=b].windows(2).all(|w| w[1] - w[0] <= gap_s)
}

/// The linear interpolation of `v` (at times `t_s`) at `t`; `None` outside or at a non-finite
/// sample. Angles are interpolated through their wrapped difference.
fn at(t_s: &[f64], v: &[[f64; 3]], t: f64, angles: bool) -> Option<[f64; 3]> {
    let i = t_s.partition_point(|&x| x <= t);
    if i == 0 || i >= t_s.len() {
        return None;
    }
    let (a, b) = (&v[i - 1], &v[i]);
    let f = (t - t_s[i - 1]) / (t_s[i] - t_s[i - 1]);
    let mut out = [0.0; 3];
    for k in 0..3 {
        let d = if angles {
            wrap_rad(b[k] - a[k])
        } else {
            b[k] - a[k]
        };
        out[k] = a[k] + f * d;
    }
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// The log's state at `t0`: position and attitude interpolated, the velocity and the Euler
/// rates by central differences (converted to body rates).
fn start_state(log: &FlightLog, t0: f64) -> Option<State> {
    let att = log.attitude_rad.as_ref()?;
    let p = |t| at(&log.pose_t_s, &log.position_m, t, false);
    let e = |t| at(&log.pose_t_s, att, t, true);
    let h = DIFF_HALF_S;
    let (p0, pa, pb) = (p(t0)?, p(t0 - h)?, p(t0 + h)?);
    let (e0, ea, eb) = (e(t0)?, e(t0 - h)?, e(t0 + h)?);
    let rate = |k: usize| wrap_rad(eb[k] - ea[k]) / (2.0 * h);
    let (dphi, dtheta, dpsi) = (rate(0), rate(1), rate(2));
    let (sphi, cphi) = e0[0].sin_cos();
    let (stheta, ctheta) = e0[1].sin_cos();
    Some(State {
        position_m: p0,
        euler_rad: e0,
        velocity_m_s: std::array::from_fn(|k| (pb[k] - pa[k]) / (2.0 * h)),
        body_rates_rad_s: [
            dphi - dpsi * stheta,
            dtheta * cphi + dpsi * sphi * ctheta,
            -dtheta * sphi + dpsi * cphi * ctheta,
        ],
    })
}

/// One window's prediction: the error per horizon, up to a failure.
struct WindowResult {
    errors_m: Vec<[f64; 3]>,
    failure: Option<String>,
}

/// The recorded commands from `start` at `t0` through the vehicle of `config`: each applied
/// `latency_s` after it was sent and held; the yaw-rate command the log's measured yaw rate.
fn predict_window(
    config: &SimConfig,
    log: &FlightLog,
    t0: f64,
    start: State,
    ground_m: f64,
) -> WindowResult {
    let v = config.vehicle;
    let body = RigidBody {
        mass_kg: v.mass_kg * config.disturbances.mass_factor,
        inertia_kg_m2: v.inertia_kg_m2,
        gravity_m_s2: v.gravity_m_s2,
    };
    let wind = Wind::new(config.disturbances);
    let mut inner = InnerLoop::new(v, config.inner, &start);
    let dt = 1.0 / config.physics_rate_hz;
    let mut state = start;
    let mut result = WindowResult {
        errors_m: Vec::new(),
        failure: None,
    };
    let mut n = 0usize;
    for horizon in HORIZONS_S {
        let steps = (horizon / dt).round() as usize;
        while n < steps {
            let t = t0 + n as f64 * dt;
            let cmd = command_at(log, t - config.latency_s, t).clamped(&v);
            let act = inner.update(&cmd, &state, dt);
            let inputs = Inputs {
                thrust_n: act.thrust_n,
                torque_n_m: act.torque_n_m,
                external_force_n: wind.drag_force_n(state.velocity_m_s),
            };
            state = rk4_step(&body, &state, &inputs, dt);
            n += 1;
            if let Some(why) = failure(config, &mut state, &start, ground_m) {
                result.failure = Some(format!("{why} after {:.2} s", n as f64 * dt));
                return result;
            }
        }
        let logged = at(&log.pose_t_s, &log.position_m, t0 + horizon, false);
        let Some(logged) = logged else {
            result.failure = Some("no logged pose at the horizon".into());
            return result;
        };
        let d = std::array::from_fn(|k| state.position_m[k] - logged[k]);
        result
            .errors_m
            .push(world_to_heading(d, start.euler_rad[2]).map(f64::abs));
    }
    result
}

/// The command sent last at or before `sent_s`, with the measured yaw rate at `t` as its
/// yaw-rate command.
fn command_at(log: &FlightLog, sent_s: f64, t: f64) -> HighLevelCommand {
    let i = log.command_t_s.partition_point(|&x| x <= sent_s).max(1) - 1;
    let [pitch, roll, z] = log.command[i];
    let yaw_rate = log.attitude_rad.as_ref().map_or(0.0, |att| {
        let h = DIFF_HALF_S;
        match (
            at(&log.pose_t_s, att, t - h, true),
            at(&log.pose_t_s, att, t + h, true),
        ) {
            (Some(a), Some(b)) => wrap_rad(b[2] - a[2]) / (2.0 * h),
            _ => 0.0,
        }
    });
    HighLevelCommand {
        pitch_rad: pitch,
        roll_rad: roll,
        vertical_velocity_m_s: z,
        yaw_rate_rad_s: yaw_rate,
    }
}

/// Why the prediction stops here, as the simulator's own stops: not finite, crashed on the
/// ground (the lowest of 0 and the log's lowest z; resting on it otherwise), or out of the
/// flight box around the start.
fn failure(config: &SimConfig, s: &mut State, start: &State, ground_m: f64) -> Option<String> {
    if !s.is_finite() {
        return Some("diverged (state not finite)".into());
    }
    if s.position_m[2] < ground_m {
        let speed = s.velocity_m_s.iter().map(|v| v * v).sum::<f64>().sqrt();
        let tilt = s.euler_rad[0].abs().max(s.euler_rad[1].abs());
        if speed > 1.0 || tilt > 1.0 {
            return Some(format!("crashed (ground contact at {speed:.2} m/s)"));
        }
        s.position_m[2] = ground_m;
        s.velocity_m_s = [0.0; 3];
    }
    let b = config.flight_box_m;
    let (p, p0) = (s.position_m, start.position_m);
    let out = (p[0] - p0[0]).abs() > b[0] || (p[1] - p0[1]).abs() > b[1] || p[2] - ground_m > b[2];
    out.then(|| {
        format!(
            "left the flight box at [{:.2}, {:.2}, {:.2}] m",
            p[0], p[1], p[2]
        )
    })
}

/// The median and 90th percentile per axis at horizon `k` over the windows that reached it.
fn horizon_error(results: &[WindowResult], k: usize) -> HorizonError {
    let reached: Vec<[f64; 3]> = results
        .iter()
        .filter_map(|r| r.errors_m.get(k).copied())
        .collect();
    let quantile = |q: f64| -> Option<[f64; 3]> {
        (!reached.is_empty()).then(|| {
            std::array::from_fn(|axis| {
                let mut v: Vec<f64> = reached.iter().map(|e| e[axis]).collect();
                v.sort_by(f64::total_cmp);
                let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
                v[rank - 1]
            })
        })
    };
    HorizonError {
        horizon_s: HORIZONS_S[k],
        predicted: reached.len(),
        failed: results.len() - reached.len(),
        median_m: quantile(0.5),
        p90_m: quantile(0.9),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_nearest_rank_and_failures_are_counted() {
        let r = |e: Option<f64>| WindowResult {
            errors_m: e.map_or_else(Vec::new, |x| vec![[x, 2.0 * x, 0.0]]),
            failure: e.is_none().then(|| "crashed".to_string()),
        };
        let results: Vec<WindowResult> = (1..=10)
            .map(|i| r(Some(i as f64)))
            .chain([r(None)])
            .collect();
        let h = horizon_error(&results, 0);
        assert_eq!((h.predicted, h.failed), (10, 1));
        assert_eq!(h.median_m, Some([5.0, 10.0, 0.0]));
        assert_eq!(h.p90_m, Some([9.0, 18.0, 0.0]));
        let none = horizon_error(&[r(None)], 0);
        assert!(none.median_m.is_none());
        assert!(horizon_text(&none).contains("not validated"));
    }

    /// A 10 s hover at 0.5 m, logged at 100 Hz, with the hover commands.
    fn hover_log() -> FlightLog {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        FlightLog {
            name: "hover".into(),
            pose_t_s: t.clone(),
            position_m: vec![[1.0, 2.0, 0.5]; t.len()],
            attitude_rad: Some(vec![[0.0; 3]; t.len()]),
            command_t_s: t.clone(),
            command: vec![[0.0; 3]; t.len()],
            pid_segments: Vec::new(),
            thrust_assumed: None,
            no_commands: false,
            reference_t_s: t.clone(),
            reference_position_m: vec![[1.0, 2.0, 0.5]; t.len()],
        }
    }

    #[test]
    fn a_tracking_log_is_not_predicted_and_says_why() {
        let log = FlightLog {
            command_t_s: Vec::new(),
            command: Vec::new(),
            no_commands: true,
            ..hover_log()
        };
        let r = predict_log(&log, &Vehicle::builtin(), "identified");
        let why = r.not_predicted.expect("a tracking log cannot be predicted");
        assert!(why.contains(dnnctl_ident::NO_COMMANDS), "{why}");
    }

    #[test]
    fn the_true_vehicle_predicts_a_hover_and_a_crashing_one_is_said_so() {
        let log = hover_log();
        let good = predict_log(&log, &Vehicle::builtin(), "identified");
        assert!(good.windows >= 5, "{good:?}");
        for h in &good.horizons {
            assert_eq!(h.failed, 0, "{good:?}");
            assert!(h.median_m.unwrap().iter().all(|e| *e < 1e-6), "{good:?}");
        }
        // 1.9 times the mass the vertical loop knows: it sinks towards 2 m/s, 0.43 m in
        // 0.5 s, and meets the ground 0.5 m below at 0.55 s, in every window.
        let mut heavy = Vehicle::builtin();
        heavy.set("mass_factor", vec![1.9], "test".into());
        let bad = predict_log(&log, &heavy, "base");
        assert_eq!(bad.windows, good.windows);
        let [short, long] = [&bad.horizons[0], &bad.horizons[1]];
        assert_eq!((short.predicted, short.failed), (bad.windows, 0), "{bad:?}");
        assert!(short.median_m.unwrap()[2] > 0.3, "{bad:?}");
        assert_eq!((long.predicted, long.failed), (0, bad.windows), "{bad:?}");
        assert!(long.median_m.is_none() && long.p90_m.is_none());
        let line = bad.line();
        assert!(line.contains("after 2 s not validated"), "{line}");
        assert!(line.contains("8 of 8 windows not predicted"), "{line}");
        assert!(line.contains("crashed (ground contact at"), "{line}");
        let none = FlightLog {
            attitude_rad: None,
            ..hover_log()
        };
        let not = predict_log(&none, &Vehicle::builtin(), "identified");
        assert!(not
            .line()
            .contains("not predicted: the log has no measured attitude"));
    }

    #[test]
    fn a_gap_or_an_uncovered_span_has_no_window() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        assert!(no_gap(&t, (0.1, 0.5), 0.05));
        assert!(!no_gap(&t, (0.1, 1.5), 0.05));
        let mut gappy = t.clone();
        gappy.retain(|&x| !(0.3..0.4).contains(&x));
        assert!(!no_gap(&gappy, (0.1, 0.5), 0.05));
        assert!(no_gap(&gappy, (0.45, 0.9), 0.05));
    }
}
