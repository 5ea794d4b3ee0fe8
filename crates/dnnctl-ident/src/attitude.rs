//! The command latency and the attitude loop, from measured pitch and roll against their
//! delayed commands.
//!
//! The vehicle's attitude loop is a second-order loop (natural frequency `wn`, damping
//! `zeta`) behind the rotors' first-order lag `tau`:
//! `tau y''' + y'' + 2 zeta wn y' + wn^2 y = wn^2 u(t - L)`. With `tau` known (the base
//! vehicle's), this is linear in `a = 2 zeta wn` and `b = wn^2`, and it holds as well for
//! `y` and `u` passed through any linear filter: both are filtered by the state-variable
//! filter `F(s) = lambda^3 / (s + lambda)^3`, whose states give the filtered signal's first
//! three derivatives without differentiating noisy samples, and
//! `tau y_f''' + y_f'' = -a y_f' - b (y_f - u_f)` is solved by least squares. The
//! measurement noise is only in the left side (no bias); a plain discrete fit of the samples
//! puts it in the regressors and overstates `wn` severalfold at 0.1 degree of noise.
//!
//! The latency is the `L` whose fitted model, simulated from the delayed command alone,
//! follows the measured attitude best (least squared output error over both axes): scanned over whole control steps, then refined in tenths of a step around the best.

use serde::Serialize;

use crate::align::Segment;
use crate::lsq::{self, Degenerate, Quality};

/// Longest latency scanned, s.
pub const MAX_LATENCY_S: f64 = 0.3;
/// Bandwidth of the state-variable filter, rad/s.
pub const FILTER_RAD_S: f64 = 20.0;
/// Sub-steps of the filter per control step.
const SUBSTEPS: usize = 10;
/// Filter start-up skipped at the start of each segment, s.
const SETTLE_S: f64 = 0.5;

/// The fit of one axis at the chosen latency.
#[derive(Debug, Clone, Serialize)]
pub struct AxisFit {
    pub axis: &'static str,
    pub natural_frequency_rad_s: f64,
    pub damping_ratio: f64,
    /// Of the filtered equation `tau y''' + y''`, rad/s^2.
    pub quality: Quality,
    /// Standard deviation of the command, rad (the excitation).
    pub command_std_rad: f64,
}

/// The latency and both axes.
#[derive(Debug, Clone, Serialize)]
pub struct AttitudeFit {
    pub latency_s: f64,
    /// The rotor lag assumed, s.
    pub rotor_time_constant_s: f64,
    /// Output error (sum of squares, both axes) per scanned latency `[latency_s, ssr_rad2]`.
    pub scan: Vec<[f64; 2]>,
    pub axes: Vec<AxisFit>,
    /// Measured pitch and the identified model's pitch simulated from the delayed command
    /// alone, on the first segment: `[t_s, measured_rad, model_rad]`.
    pub trace: Vec<[f64; 3]>,
    /// Mean absolute difference of the two in `trace`, rad.
    pub trace_mae_rad: f64,
}

/// Why the attitude cannot be identified.
#[derive(Debug, Clone, PartialEq)]
pub enum AttitudeProblem {
    Degenerate {
        axis: &'static str,
        why: Degenerate,
    },
    /// The fitted loop is not a damped one.
    NotPhysical {
        axis: &'static str,
        what: String,
    },
}

/// `(attitude index, command index, name)` of the two axes.
const AXES: [(usize, usize, &str); 2] = [(1, 0, "pitch"), (0, 1, "roll")];

/// Three first-order lags `lambda / (s + lambda)` in a chain.
#[derive(Default, Clone, Copy)]
struct Svf {
    x: [f64; 3],
}

impl Svf {
    fn step(&mut self, input: f64, k: f64) {
        self.x[0] += k * (input - self.x[0]);
        self.x[1] += k * (self.x[0] - self.x[1]);
        self.x[2] += k * (self.x[1] - self.x[2]);
    }
    /// `[y_f, y_f', y_f'', y_f''']` given the current input.
    fn derivatives(&self, input: f64, l: f64) -> [f64; 4] {
        let [x1, x2, x3] = self.x;
        let d1 = [l * (input - x1), l * (x1 - x2), l * (x2 - x3)];
        let d2 = [0.0, l * (d1[0] - d1[1]), l * (d1[1] - d1[2])];
        let d3 = l * (d2[1] - d2[2]);
        [x3, d1[2], d2[2], d3]
    }
}

/// Rows `[y_f', y_f - u_f]` and the left side `tau y_f''' + y_f''` of one axis.
fn rows_for(
    segments: &[Segment],
    axis: (usize, usize),
    latency_s: f64,
    tau_s: f64,
    period_s: f64,
) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>) {
    let (ai, ci) = axis;
    let dt = period_s / SUBSTEPS as f64;
    let k = 1.0 - (-FILTER_RAD_S * dt).exp();
    let skip = ((SETTLE_S.max(latency_s + 2.0 * period_s)) / period_s).ceil() as usize;
    let mut rows = Vec::new();
    let mut lhs = Vec::new();
    let mut u_all = Vec::new();
    for s in segments {
        let n = s.t_s.len();
        let (mut fy, mut fu) = (Svf::default(), Svf::default());
        let y = |i: usize, w: f64| {
            let a = s.attitude_rad[i][ai];
            let b = s.attitude_rad[(i + 1).min(n - 1)][ai];
            a + w * (b - a)
        };
        // The command in effect at `t` (held from its step, applied `latency_s` later).
        let u = |t: f64| {
            let j = ((t - latency_s - s.t_s[0]) / period_s + 1e-9).floor();
            if j < 0.0 {
                0.0
            } else {
                s.command[(j as usize).min(n - 1)][ci]
            }
        };
        for i in 0..n - 1 {
            for sub in 0..SUBSTEPS {
                let w = sub as f64 / SUBSTEPS as f64;
                let t = s.t_s[0] + (i as f64 + w) * period_s;
                if sub == 0 && i >= skip {
                    let [yf, yd, ydd, yddd] = fy.derivatives(y(i, 0.0), FILTER_RAD_S);
                    let uf = fu.x[2];
                    rows.push(vec![yd, yf - uf]);
                    lhs.push(tau_s * yddd + ydd);
                    u_all.push(u(t));
                }
                fy.step(y(i, w), k);
                fu.step(u(t), k);
            }
        }
    }
    (rows, lhs, u_all)
}

fn solve_axis(
    segments: &[Segment],
    axis: (usize, usize, &'static str),
    latency_s: f64,
    tau_s: f64,
    period_s: f64,
) -> Result<(lsq::Solution, Vec<f64>), AttitudeProblem> {
    let (rows, lhs, u) = rows_for(segments, (axis.0, axis.1), latency_s, tau_s, period_s);
    let raw: Vec<f64> = segments
        .iter()
        .flat_map(|s| s.command.iter().map(|c| c[axis.1]))
        .collect();
    if lsq::std(&raw) < 1e-9 {
        return Err(AttitudeProblem::Degenerate {
            axis: axis.2,
            why: Degenerate::IllConditioned {
                condition: f64::INFINITY,
                column: Some(1),
            },
        });
    }
    let s =
        lsq::solve(&rows, &lhs).map_err(|why| AttitudeProblem::Degenerate { axis: axis.2, why })?;
    Ok((s, u))
}

/// Output error of both axes at a latency: the squared difference between the measured
/// attitude and the fitted model's response to the delayed command alone.
fn ssr(
    segments: &[Segment],
    latency_s: f64,
    tau_s: f64,
    period_s: f64,
) -> Result<f64, AttitudeProblem> {
    let mut total = 0.0;
    for axis in AXES {
        let (s, _) = solve_axis(segments, axis, latency_s, tau_s, period_s)?;
        let (a, b) = (-s.x[0], -s.x[1]);
        if !(a > 0.0 && b > 0.0) {
            return Ok(f64::INFINITY);
        }
        let wn = b.sqrt();
        for seg in segments {
            let m = Loop {
                latency_s,
                tau_s,
                wn,
                zeta: a / (2.0 * wn),
            };
            let sim = simulate(seg, axis.1, &m, period_s, seg.attitude_rad[0][axis.0]);
            total += sim
                .iter()
                .zip(&seg.attitude_rad)
                .map(|(m, y)| (m - y[axis.0]).powi(2))
                .sum::<f64>();
        }
    }
    Ok(total)
}

/// A fitted loop: latency, rotor lag and the second-order loop.
struct Loop {
    latency_s: f64,
    tau_s: f64,
    wn: f64,
    zeta: f64,
}

/// The identified loop's response to the delayed command, at the measurement times.
fn simulate(s: &Segment, ci: usize, m: &Loop, period_s: f64, y0: f64) -> Vec<f64> {
    let (latency_s, tau_s, wn, zeta) = (m.latency_s, m.tau_s, m.wn, m.zeta);
    let dt = period_s / SUBSTEPS as f64;
    let (mut y, mut yd, mut ydd) = (y0, 0.0, 0.0);
    let mut out = Vec::with_capacity(s.t_s.len());
    for i in 0..s.t_s.len() {
        out.push(y);
        for sub in 0..SUBSTEPS {
            let t = s.t_s[0] + (i as f64 + sub as f64 / SUBSTEPS as f64) * period_s;
            let j = ((t - latency_s - s.t_s[0]) / period_s + 1e-9).floor();
            let u = if j < 0.0 {
                y0
            } else {
                s.command[(j as usize).min(s.t_s.len() - 1)][ci]
            };
            let yddd = if tau_s > 0.0 {
                (wn * wn * (u - y) - 2.0 * zeta * wn * yd - ydd) / tau_s
            } else {
                0.0
            };
            if tau_s > 0.0 {
                ydd += yddd * dt;
            } else {
                ydd = wn * wn * (u - y) - 2.0 * zeta * wn * yd;
            }
            yd += ydd * dt;
            y += yd * dt;
        }
    }
    out
}

/// Fits the latency and the attitude loop on segments with attitude, the rotor lag `tau_s`
/// given.
pub fn fit(
    segments: &[Segment],
    period_s: f64,
    tau_s: f64,
) -> Result<AttitudeFit, AttitudeProblem> {
    let max_steps = (MAX_LATENCY_S / period_s).ceil() as usize;
    let segments: Vec<Segment> = segments
        .iter()
        .filter(|s| !s.attitude_rad.is_empty())
        .cloned()
        .collect();
    let mut scan = Vec::new();
    let mut best = (f64::INFINITY, 0.0);
    for d in 0..=max_steps {
        let l = d as f64 * period_s;
        let r = ssr(&segments, l, tau_s, period_s)?;
        scan.push([l, r]);
        if r < best.0 {
            best = (r, l);
        }
    }
    let centre = best.1;
    for tenth in -9..=9 {
        let l = centre + tenth as f64 / 10.0 * period_s;
        if tenth == 0 || !(0.0..=MAX_LATENCY_S).contains(&l) {
            continue;
        }
        let r = ssr(&segments, l, tau_s, period_s)?;
        scan.push([l, r]);
        if r < best.0 {
            best = (r, l);
        }
    }
    scan.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let latency = best.1;
    let mut axes = Vec::new();
    let mut trace = Vec::new();
    let mut trace_mae = 0.0;
    for axis in AXES {
        let (s, u) = solve_axis(&segments, axis, latency, tau_s, period_s)?;
        let (a, b) = (-s.x[0], -s.x[1]);
        if !(a > 0.0 && b > 0.0) {
            return Err(AttitudeProblem::NotPhysical {
                axis: axis.2,
                what: format!(
                    "the fit gives 2 zeta wn = {a:.3} 1/s and wn^2 = {b:.3} 1/s^2 (both must be positive)"
                ),
            });
        }
        let wn = b.sqrt();
        let zeta = a / (2.0 * wn);
        if axis.2 == "pitch" {
            let seg = &segments[0];
            let y0 = seg.attitude_rad[0][axis.0];
            let m = Loop {
                latency_s: latency,
                tau_s,
                wn,
                zeta,
            };
            let sim = simulate(seg, axis.1, &m, period_s, y0);
            let n = seg.t_s.len().min(3000);
            trace = (0..n)
                .map(|k| [seg.t_s[k], seg.attitude_rad[k][axis.0], sim[k]])
                .collect();
            trace_mae = trace.iter().map(|r| (r[1] - r[2]).abs()).sum::<f64>() / n.max(1) as f64;
        }
        axes.push(AxisFit {
            axis: axis.2,
            natural_frequency_rad_s: wn,
            damping_ratio: zeta,
            quality: s.quality,
            command_std_rad: lsq::std(&u),
        });
    }
    Ok(AttitudeFit {
        latency_s: latency,
        rotor_time_constant_s: tau_s,
        scan,
        axes,
        trace,
        trace_mae_rad: trace_mae,
    })
}
