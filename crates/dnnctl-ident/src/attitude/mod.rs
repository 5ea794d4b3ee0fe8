//! The command latency and the attitude loop, from measured roll and pitch against their
//! delayed commands.
//!
//! The vehicle's attitude loop is a second-order loop per body axis (natural frequency
//! `wn`, damping `zeta`) behind the rotors' first-order lag `tau`, on SO(3) as a geometric
//! attitude controller (Lee, Leok & McClamroch, CDC 2010) or PX4's quaternion controller
//! runs it: `tau eta''' + eta'' + 2 zeta wn eta' + wn^2 e = 0`, with `eta'` the body rate
//! about the axis ([`body_angles`]: the body rates integrated along the measured attitude)
//! and `e` that axis's component of the attitude error `e_R = 1/2 vee(Rd^T R - R^T Rd)`
//! between the measured attitude `R` and the command `Rd` (roll and pitch `L` earlier, the
//! measured yaw). For small angles `eta` is the Euler angle and `e` the angle minus its
//! command; per Euler angle, though, the axes are coupled at the 20-25 degrees a slow,
//! lightly damped vehicle reaches. With `tau` known (the base vehicle's) the equation is
//! linear in `a = 2 zeta wn` and `b = wn^2`, and it holds as well for `eta` and `e` passed
//! through any linear filter: both are filtered by the state-variable filter `F(s) =
//! lambda^3 / (s + lambda)^3`, whose states give the filtered signal's first three
//! derivatives without differentiating noisy samples, and `tau eta_f''' + eta_f'' = -a
//! eta_f' - b e_f` is solved by least squares (faer). A plain discrete fit of the samples
//! puts the noise in the regressors and overstates `wn` severalfold at 0.1 degree of noise.
//!
//! The latency: scanned over whole control steps and refined in tenths of a step around the
//! best, each `L` scored by the output error of the loops fitted at it (the measured roll
//! and pitch against the loops' response to the delayed commands alone, simulated on SO(3):
//! [`simulate`]); then the latency and both axes' `wn`, `zeta` are refined together by
//! least output error ([`refine`], Gauss-Newton), which gives the reported values. The
//! least-squares values and their R^2 are reported beside them. The simulated loop limits
//! the body rate its attitude term asks for to the base's `max_rate_rad_s`, as the vehicle's
//! loop does ([`Known`]): a fast loop (the Crazyflie's 20 rad/s) hits it at a command step.

use serde::Serialize;

use dnnctl_frames::rotation::wrap_rad;
use dnnctl_sim::math::{mat_t_mat, rotation_from_euler, vee, Mat3, Vec3};

use crate::align::Segment;
use crate::lsq::{self, Degenerate, Quality};

mod response;

pub use response::Known;
use response::{simulate, Loops};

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
    /// After the joint refinement.
    pub natural_frequency_rad_s: f64,
    pub damping_ratio: f64,
    /// `[wn rad/s, zeta]` of the least-squares fit at the refined latency.
    pub least_squares: [f64; 2],
    /// Of the filtered equation `tau y''' + y''`, rad/s^2.
    pub quality: Quality,
    /// Standard deviation of the command, rad (the excitation).
    pub command_std_rad: f64,
}

/// The latency and both axes.
#[derive(Debug, Clone, Serialize)]
pub struct AttitudeFit {
    /// After the joint refinement.
    pub latency_s: f64,
    /// The scan's latency (the refinement's start).
    pub scan_latency_s: f64,
    /// Output error on SO(3) at the refined values (sum of squares, roll and pitch), rad^2.
    pub output_error_rad2: f64,
    /// Nelder-Mead iterations of the refinement.
    pub refine_iterations: u64,
    /// The rotor lag assumed, s.
    pub rotor_time_constant_s: f64,
    /// The body-rate limit assumed, rad/s.
    pub max_rate_rad_s: f64,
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

/// The body axes' angles: the body rates (from the Euler angles and their changes) integrated
/// along the measured attitude, `[x, y]` per sample. For small angles they are roll and
/// pitch; unlike them, their derivatives are the body rates at any attitude.
fn body_angles(s: &Segment) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(s.t_s.len());
    let mut eta = [0.0, 0.0];
    out.push(eta);
    for w in s.attitude_rad.windows(2) {
        let (a, b) = (w[0], w[1]);
        let mid = |i: usize| 0.5 * (a[i] + b[i]);
        let d = [b[0] - a[0], b[1] - a[1], wrap_rad(b[2] - a[2])];
        let (sf, cf) = mid(0).sin_cos();
        let (st, ct) = mid(1).sin_cos();
        // p = phi' - psi' sin(theta), q = theta' cos(phi) + psi' sin(phi) cos(theta) (ZYX).
        eta[0] += d[0] - st * d[2];
        eta[1] += cf * d[1] + sf * ct * d[2];
        out.push(eta);
    }
    out
}

/// Rows `[eta_f', e_f]` and the left side `tau eta_f''' + eta_f''` of one axis: `eta` the
/// body axis's angle ([`body_angles`]), `e` the body axis's component of the attitude error
/// `e_R` (as [`simulate`] defines it) between the measured attitude and the delayed command.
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
        let eta = body_angles(s);
        let (mut fy, mut fe) = (Svf::default(), Svf::default());
        let lerp = |i: usize, w: f64| {
            let a = s.attitude_rad[i];
            let b = s.attitude_rad[(i + 1).min(n - 1)];
            [
                a[0] + w * (b[0] - a[0]),
                a[1] + w * (b[1] - a[1]),
                a[2] + w * wrap_rad(b[2] - a[2]),
            ]
        };
        let y = |i: usize, w: f64| {
            let a = eta[i][ai];
            let b = eta[(i + 1).min(n - 1)][ai];
            a + w * (b - a)
        };
        // The command in effect at `t` (held from its step, applied `latency_s` later).
        let cmd = |t: f64| {
            let j = ((t - latency_s - s.t_s[0]) / period_s + 1e-9).floor();
            s.command[(j.max(0.0) as usize).min(n - 1)]
        };
        let err = |i: usize, w: f64, t: f64| {
            let a = lerp(i, w);
            let c = cmd(t);
            let r = rotation_from_euler(a[0], a[1], a[2]);
            let rd = rotation_from_euler(c[1], c[0], a[2]);
            attitude_error(&rd, &r)[ai]
        };
        for i in 0..n - 1 {
            for sub in 0..SUBSTEPS {
                let w = sub as f64 / SUBSTEPS as f64;
                let t = s.t_s[0] + (i as f64 + w) * period_s;
                let e = err(i, w, t);
                if sub == 0 && i >= skip {
                    let [_, yd, ydd, yddd] = fy.derivatives(y(i, 0.0), FILTER_RAD_S);
                    rows.push(vec![yd, fe.x[2]]);
                    lhs.push(tau_s * yddd + ydd);
                    u_all.push(cmd(t)[ci]);
                }
                fy.step(y(i, w), k);
                fe.step(e, k);
            }
        }
    }
    (rows, lhs, u_all)
}

/// `e_R = 1/2 vee(Rd^T R - R^T Rd)`: the rotation from the commanded attitude `rd` to the
/// current `r`, in the body frame (about the angle difference for small angles).
fn attitude_error(rd: &Mat3, r: &Mat3) -> Vec3 {
    let a = mat_t_mat(rd, r);
    let diff: Mat3 = std::array::from_fn(|p| std::array::from_fn(|q| a[p][q] - a[q][p]));
    let v = vee(&diff);
    [0.5 * v[0], 0.5 * v[1], 0.5 * v[2]]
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

/// The per-axis fits at a latency as a [`Loops`]; `None` when an axis is not a damped loop.
fn loops_at(
    segments: &[Segment],
    latency_s: f64,
    known: Known,
    period_s: f64,
) -> Result<Option<Loops>, AttitudeProblem> {
    let mut m = Loops {
        latency_s,
        known,
        wn: [0.0; 2],
        zeta: [0.0; 2],
    };
    for axis in AXES {
        let (s, _) = solve_axis(segments, axis, latency_s, known.tau_s, period_s)?;
        let (a, b) = (-s.x[0], -s.x[1]);
        if !(a > 0.0 && b > 0.0) {
            return Ok(None);
        }
        // Body x is the roll axis (attitude index 0), body y the pitch axis.
        let wn = b.sqrt();
        m.wn[axis.0] = wn;
        m.zeta[axis.0] = a / (2.0 * wn);
    }
    Ok(Some(m))
}

/// Output error of both axes: the squared difference between the measured roll and pitch
/// and the loop's response to the delayed commands alone.
fn output_error(segments: &[Segment], m: &Loops, period_s: f64) -> f64 {
    let mut total = 0.0;
    for seg in segments {
        let sim = simulate(seg, m, period_s);
        total += sim
            .iter()
            .zip(&seg.attitude_rad)
            .map(|(m, y)| (m[0] - y[0]).powi(2) + (m[1] - y[1]).powi(2))
            .sum::<f64>();
    }
    total
}

/// The scan's criterion at a latency: the output error ([`output_error`]) of the loops
/// fitted at that latency.
fn ssr(
    segments: &[Segment],
    latency_s: f64,
    known: Known,
    period_s: f64,
) -> Result<f64, AttitudeProblem> {
    Ok(match loops_at(segments, latency_s, known, period_s)? {
        Some(m) => output_error(segments, &m, period_s),
        None => f64::INFINITY,
    })
}

/// Gauss-Newton iterations of the refinement, at most.
const REFINE_ITERATIONS: u64 = 12;

/// The residuals `model - measured` of roll and pitch, every sample of every segment.
fn residuals(segments: &[Segment], m: &Loops, period_s: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for seg in segments {
        let sim = simulate(seg, m, period_s);
        for (a, y) in sim.iter().zip(&seg.attitude_rad) {
            out.push(a[0] - y[0]);
            out.push(a[1] - y[1]);
        }
    }
    out
}

/// `[latency_s, wn_roll, zeta_roll, wn_pitch, zeta_pitch]`.
fn params(m: &Loops) -> [f64; 5] {
    [m.latency_s, m.wn[0], m.zeta[0], m.wn[1], m.zeta[1]]
}

fn with_params(m: &Loops, p: [f64; 5]) -> Option<Loops> {
    let ok = (0.0..=MAX_LATENCY_S).contains(&p[0]) && p[1..].iter().all(|v| *v > 0.0);
    ok.then(|| Loops {
        latency_s: p[0],
        known: m.known,
        wn: [p[1], p[3]],
        zeta: [p[2], p[4]],
    })
}

/// The joint refinement: the latency and both axes' loops by least output error on SO(3)
/// ([`simulate`]), Gauss-Newton (faer least squares on a finite-difference Jacobian, the
/// step halved until the error falls) from the scan's latency and the least-squares loops.
///
/// Why: on a slow, lightly damped loop (wn 4 rad/s, zeta 0.5) the response to the delayed
/// command is so sensitive to the loop's parameters that the least-squares fit's small error
/// (2-4 % in `wn` and `zeta` at the true latency) raises the output error ninefold (0.36 to
/// 3.2 rad^2 on the tested logs), more than a latency 1.6-2.4 steps off does with the fit
/// made there; the scan alone then lands late. Fitting the five together removes the trade.
/// Returns the loops, their output error and the iterations taken.
fn refine(segments: &[Segment], start: &Loops, period_s: f64) -> (Loops, f64, u64) {
    let sq = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut m = start.clone();
    let mut r = residuals(segments, &m, period_s);
    let mut e = sq(&r);
    let mut iterations = 0;
    for _ in 0..REFINE_ITERATIONS {
        iterations += 1;
        let p = params(&m);
        // Finite differences: a tenth of a control step, 0.5 % of the loop's values.
        let h = [
            0.1 * period_s,
            5e-3 * p[1],
            5e-3 * p[2],
            5e-3 * p[3],
            5e-3 * p[4],
        ];
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(5);
        for i in 0..5 {
            let mut q = p;
            // Backward for the latency at the scan's upper end.
            let hi = if p[0] + h[0] > MAX_LATENCY_S && i == 0 {
                -h[i]
            } else {
                h[i]
            };
            q[i] += hi;
            let Some(mq) = with_params(&m, q) else {
                return (m, e, iterations);
            };
            let rq = residuals(segments, &mq, period_s);
            cols.push(rq.iter().zip(&r).map(|(a, b)| (a - b) / hi).collect());
        }
        let rows: Vec<Vec<f64>> = (0..r.len())
            .map(|k| cols.iter().map(|c| c[k]).collect())
            .collect();
        let minus_r: Vec<f64> = r.iter().map(|v| -v).collect();
        let Ok(step) = lsq::solve(&rows, &minus_r) else {
            break;
        };
        let mut scale = 1.0;
        let mut improved = false;
        for _ in 0..6 {
            let q: [f64; 5] = std::array::from_fn(|i| p[i] + scale * step.x[i]);
            if let Some(mq) = with_params(&m, q) {
                let rq = residuals(segments, &mq, period_s);
                let eq = sq(&rq);
                if eq < e {
                    (m, r, improved) = (mq, rq, true);
                    let gain = (e - eq) / e;
                    e = eq;
                    if gain < 1e-6 {
                        return (m, e, iterations);
                    }
                    break;
                }
            }
            scale *= 0.5;
        }
        if !improved {
            break;
        }
    }
    (m, e, iterations)
}

/// The latencies the scan covers, s: whole control steps from 0 to [`MAX_LATENCY_S`] (the
/// last step may reach beyond it by less than one step).
pub fn scan_range_s(period_s: f64) -> [f64; 2] {
    [0.0, scan_steps(period_s) as f64 * period_s]
}

fn scan_steps(period_s: f64) -> usize {
    (MAX_LATENCY_S / period_s).ceil() as usize
}

/// One axis's least-squares fit: the solution, the commands, `wn` and `zeta`.
type AxisLs = (lsq::Solution, Vec<f64>, f64, f64);

/// Fits the latency and the attitude loop on segments with attitude, the rotor lag and the
/// rate limit given (the base vehicle's).
pub fn fit(
    segments: &[Segment],
    period_s: f64,
    known: Known,
) -> Result<AttitudeFit, AttitudeProblem> {
    let tau_s = known.tau_s;
    let max_steps = scan_steps(period_s);
    let segments: Vec<Segment> = segments
        .iter()
        .filter(|s| !s.attitude_rad.is_empty())
        .cloned()
        .collect();
    let mut scan = Vec::new();
    let mut best = (f64::INFINITY, 0.0);
    for d in 0..=max_steps {
        let l = d as f64 * period_s;
        let r = ssr(&segments, l, known, period_s)?;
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
        let r = ssr(&segments, l, known, period_s)?;
        scan.push([l, r]);
        if r < best.0 {
            best = (r, l);
        }
    }
    scan.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let scan_latency = best.1;
    let ls_axes = |latency: f64| -> Result<Vec<AxisLs>, AttitudeProblem> {
        let mut out = Vec::new();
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
            out.push((s, u, wn, a / (2.0 * wn)));
        }
        Ok(out)
    };
    let start_fits = ls_axes(scan_latency)?;
    // [roll, pitch] from AXES' [pitch, roll].
    let start = Loops {
        latency_s: scan_latency,
        known,
        wn: [start_fits[1].2, start_fits[0].2],
        zeta: [start_fits[1].3, start_fits[0].3],
    };
    let (m, output_error_rad2, iterations) = refine(&segments, &start, period_s);
    let latency = m.latency_s;
    let mut axes = Vec::new();
    for (axis, (s, u, wn, zeta)) in AXES.iter().zip(ls_axes(latency)?) {
        axes.push(AxisFit {
            axis: axis.2,
            natural_frequency_rad_s: m.wn[axis.0],
            damping_ratio: m.zeta[axis.0],
            least_squares: [wn, zeta],
            quality: s.quality,
            command_std_rad: lsq::std(&u),
        });
    }
    // The measured pitch against the model's, on the first segment.
    let seg = &segments[0];
    let sim = simulate(seg, &m, period_s);
    let n = seg.t_s.len().min(3000);
    let trace: Vec<[f64; 3]> = (0..n)
        .map(|k| [seg.t_s[k], seg.attitude_rad[k][1], sim[k][1]])
        .collect();
    let trace_mae = trace.iter().map(|r| (r[1] - r[2]).abs()).sum::<f64>() / n.max(1) as f64;
    Ok(AttitudeFit {
        latency_s: latency,
        scan_latency_s: scan_latency,
        output_error_rad2,
        refine_iterations: iterations,
        rotor_time_constant_s: tau_s,
        max_rate_rad_s: known.max_rate_rad_s,
        scan,
        axes,
        trace,
        trace_mae_rad: trace_mae,
    })
}

#[cfg(test)]
mod tests;
