//! The vertical-velocity loop with the mass factor, and the linear drag, from the measured
//! positions (velocities by central differences at the control rate).
//!
//! Vertical: the inner loop asks for the acceleration `g + kv (w* - w)` with the mass it
//! assumes, `m / f`; with the true mass and drag `c`,
//! `w' = g (1/f - 1) + (kv/f) w*(t - L) - ((kv + c/m_nom) / f) w`.
//! Thrust-commanded (the vehicle takes a collective thrust `T`, N): with the true mass
//! `m = f m_nom` and drag `c`, `w' = T(t - L) cos(roll) cos(pitch) / m - g - (c/m) w`.
//! Horizontal, world frame: `a_h = (T/m) h(roll, pitch, yaw) - (c/m) v_h`, with `T/m` from
//! the vertical balance, `(w' + g + (c/m) w) / (cos roll cos pitch)`.
//! Both are fitted over windows of [`WINDOW_STEPS`] control steps in integrated form,
//! `v(t + h) - v(t) = integral of the right side` (trapezoid rule), so that no
//! acceleration is differentiated from noisy positions. The commands and the velocity inside
//! the thrust are delayed by the rotors' lag as well (taken as a delay: the loop is slow
//! against it).
//!
//! The vertical-velocity loop is fitted by instrumental variables when the logs have a
//! reference ([`vertical`]): its regressors (the integrated velocity, and the command, which
//! the closed loop computes from the same noisy positions) share the target's position noise,
//! and least squares was biased by it (1 mm of noise: the gain 4.49 1/s for the true 4.0).

use serde::Serialize;

use crate::align::Segment;
use crate::lsq::{self, Degenerate, Quality};

/// Steps per integration window (0.1 s at 100 Hz).
pub const WINDOW_STEPS: usize = 10;

/// The vertical fit.
#[derive(Debug, Clone, Serialize)]
pub struct VerticalFit {
    pub mass_factor: f64,
    pub gain_1_s: f64,
    /// Drag as the vertical fit sees it (a check on the horizontal one), N s/m.
    pub drag_n_s_per_m: f64,
    /// Of the velocity change over a window, m/s.
    pub quality: Quality,
    /// Standard deviation of the vertical-velocity command, m/s (the excitation).
    pub command_std_m_s: f64,
}

/// The vertical fit of a thrust-commanded vehicle.
#[derive(Debug, Clone, Serialize)]
pub struct ThrustFit {
    /// True mass over the base's (`1 / (fitted 1/m) / m_nom`).
    pub mass_factor: f64,
    /// The true mass, kg.
    pub mass_kg: f64,
    /// Drag as the vertical fit sees it, N s/m.
    pub drag_n_s_per_m: f64,
    /// Of the velocity change over a window, m/s.
    pub quality: Quality,
    /// Standard deviation of the thrust command, N (the excitation).
    pub command_std_n: f64,
    /// Mean thrust command, N (the hover thrust, give or take the manoeuvres).
    pub command_mean_n: f64,
}

/// The horizontal fit.
#[derive(Debug, Clone, Serialize)]
pub struct DragFit {
    pub drag_n_s_per_m: f64,
    /// Gain of the thrust-tilt term (1 when the tilt explains the acceleration).
    pub tilt_gain: f64,
    /// Of the horizontal velocity change over a window, m/s.
    pub quality: Quality,
    /// Standard deviation of the horizontal velocity, m/s (the excitation).
    pub velocity_std_m_s: f64,
}

/// What the fits need to know.
pub struct Known {
    pub period_s: f64,
    pub latency_s: f64,
    pub rotor_time_constant_s: f64,
    pub gravity_m_s2: f64,
    pub mass_kg: f64,
}

/// Per segment: velocities by central differences (index 1..n-1 valid).
fn velocities(s: &Segment, period_s: f64) -> Vec<[f64; 3]> {
    let n = s.t_s.len();
    let mut v = vec![[0.0; 3]; n];
    for (k, vk) in v.iter_mut().enumerate().take(n.saturating_sub(1)).skip(1) {
        for (i, vi) in vk.iter_mut().enumerate() {
            *vi = (s.position_m[k + 1][i] - s.position_m[k - 1][i]) / (2.0 * period_s);
        }
    }
    v
}

/// `x` delayed by `steps` (fractional: interpolated), at `k`.
fn delayed(x: &[f64], k: usize, steps: f64) -> f64 {
    let d = steps.floor() as usize;
    let f = steps - d as f64;
    (1.0 - f) * x[k - d] + f * x[k - d - 1]
}

/// Trapezoid integral of `g(j)` over `j = k..=k+h`, times the period.
fn trap(period_s: f64, k: usize, h: usize, g: impl Fn(usize) -> f64) -> f64 {
    let inner: f64 = (k + 1..k + h).map(&g).sum();
    period_s * (0.5 * g(k) + inner + 0.5 * g(k + h))
}

/// The vertical loop and the mass factor: by instrumental variables, the instruments the
/// reference's (`h T`, the integrated reference height delayed as the command is, its change
/// over the window delayed as the velocity is; noise-free, and driving the closed loop),
/// when every segment has one and they are not degenerate (a constant reference height);
/// else by least squares.
pub fn vertical(segments: &[Segment], known: &Known) -> Result<VerticalFit, Degenerate> {
    let t = known.period_s;
    let lag = known.rotor_time_constant_s / t;
    let cmd_delay = known.latency_s / t + lag;
    let first = (cmd_delay.ceil() as usize) + 2;
    let h = WINDOW_STEPS;
    let mut rows = Vec::new();
    let mut y = Vec::new();
    let mut cmds = Vec::new();
    let mut instruments = Vec::new();
    let instrumented = segments.iter().all(|s| s.reference_m.len() == s.t_s.len());
    for s in segments {
        let v = velocities(s, t);
        let w: Vec<f64> = v.iter().map(|v| v[2]).collect();
        let u: Vec<f64> = s.command.iter().map(|c| c[2]).collect();
        let r: Vec<f64> = s.reference_m.iter().map(|p| p[2]).collect();
        let n = s.t_s.len();
        let mut k = first;
        while k + h + 1 < n {
            rows.push(vec![
                h as f64 * t,
                trap(t, k, h, |j| delayed(&u, j, cmd_delay)),
                trap(t, k, h, |j| delayed(&w, j, lag)),
            ]);
            if instrumented {
                instruments.push(vec![
                    h as f64 * t,
                    trap(t, k, h, |j| delayed(&r, j, cmd_delay)),
                    delayed(&r, k + h, lag) - delayed(&r, k, lag),
                ]);
            }
            y.push(w[k + h] - w[k]);
            cmds.push(u[k]);
            k += h / 2;
        }
    }
    let iv = instrumented
        .then(|| lsq::solve_instrumented(&rows, &instruments, &y).ok())
        .flatten();
    let s = match iv {
        Some(s) => s,
        None => lsq::solve(&rows, &y)?,
    };
    let (alpha, b1, b2) = (s.x[0], s.x[1], s.x[2]);
    let g = known.gravity_m_s2;
    let f = g / (alpha + g);
    Ok(VerticalFit {
        mass_factor: f,
        gain_1_s: b1 * f,
        drag_n_s_per_m: known.mass_kg * f * (-b2 - b1),
        quality: s.quality,
        command_std_m_s: lsq::std(&cmds),
    })
}

/// `cos(roll) cos(pitch)` per step (1 where the log has no attitude: the tilt is taken as
/// small).
fn tilt_cos(s: &Segment) -> Vec<f64> {
    if s.attitude_rad.is_empty() {
        return vec![1.0; s.t_s.len()];
    }
    s.attitude_rad
        .iter()
        .map(|a| (a[0].cos() * a[1].cos()).max(0.5))
        .collect()
}

/// The vertical balance of a thrust-commanded vehicle: `1/m` and `c/m` by least squares of
/// `w(t + h) - w(t) + g h = (1/m) integral of T(t - L) cc - (c/m) integral of w`, the thrust
/// delayed by the latency and the rotors' lag, `cc` its vertical share.
pub fn thrust(segments: &[Segment], known: &Known) -> Result<ThrustFit, Degenerate> {
    let t = known.period_s;
    let lag = known.rotor_time_constant_s / t;
    let cmd_delay = known.latency_s / t + lag;
    let first = (cmd_delay.ceil() as usize) + 2;
    let h = WINDOW_STEPS;
    let g = known.gravity_m_s2;
    let (mut rows, mut y, mut cmds) = (Vec::new(), Vec::new(), Vec::new());
    for s in segments {
        let w: Vec<f64> = velocities(s, t).iter().map(|v| v[2]).collect();
        let lift: Vec<f64> = s
            .command
            .iter()
            .zip(tilt_cos(s))
            .map(|(c, cc)| c[2] * cc)
            .collect();
        let mut k = first;
        while k + h + 1 < s.t_s.len() {
            rows.push(vec![
                trap(t, k, h, |j| delayed(&lift, j, cmd_delay)),
                -trap(t, k, h, |j| w[j]),
            ]);
            y.push(w[k + h] - w[k] + g * h as f64 * t);
            cmds.push(s.command[k][2]);
            k += h / 2;
        }
    }
    let s = lsq::solve(&rows, &y)?;
    let mass_kg = 1.0 / s.x[0];
    Ok(ThrustFit {
        mass_factor: mass_kg / known.mass_kg,
        mass_kg,
        drag_n_s_per_m: s.x[1] * mass_kg,
        quality: s.quality,
        command_std_n: lsq::std(&cmds),
        command_mean_n: cmds.iter().sum::<f64>() / cmds.len().max(1) as f64,
    })
}

/// The linear drag (needs the attitude), with the mass factor found by [`vertical`].
pub fn drag(segments: &[Segment], known: &Known, mass_factor: f64) -> Result<DragFit, Degenerate> {
    let t = known.period_s;
    let h = WINDOW_STEPS;
    let mut rows = Vec::new();
    let mut y = Vec::new();
    let mut speeds = Vec::new();
    for s in segments.iter().filter(|s| !s.attitude_rad.is_empty()) {
        let v = velocities(s, t);
        let n = s.t_s.len();
        // Per step: the world-frame direction of the thrust over cos(roll) cos(pitch).
        let dir: Vec<[f64; 2]> = s
            .attitude_rad
            .iter()
            .map(|a| {
                let (sf, cf) = a[0].sin_cos();
                let (st, ct) = a[1].sin_cos();
                let (sp, cp) = a[2].sin_cos();
                let cc = (cf * ct).max(0.5);
                [(cf * cp * st + sf * sp) / cc, (cf * sp * st - cp * sf) / cc]
            })
            .collect();
        let g = known.gravity_m_s2;
        let mut k = 2;
        while k + h + 1 < n {
            for i in 0..2 {
                let mean_dir = (k..=k + h).map(|j| dir[j][i]).sum::<f64>() / (h + 1) as f64;
                let tilt = trap(t, k, h, |j| g * dir[j][i]) + mean_dir * (v[k + h][2] - v[k][2]);
                let drag = trap(t, k, h, |j| v[j][2] * dir[j][i] - v[j][i]);
                let mut row = vec![tilt, drag, 0.0, 0.0];
                row[2 + i] = h as f64 * t;
                rows.push(row);
                y.push(v[k + h][i] - v[k][i]);
                speeds.push(v[k][i]);
            }
            k += h / 2;
        }
    }
    let s = lsq::solve(&rows, &y)?;
    Ok(DragFit {
        drag_n_s_per_m: s.x[1] * known.mass_kg * mass_factor,
        tilt_gain: s.x[0],
        quality: s.quality,
        velocity_std_m_s: lsq::std(&speeds),
    })
}
