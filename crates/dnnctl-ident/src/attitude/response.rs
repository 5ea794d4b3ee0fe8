//! The attitude loop's simulated response, the model every latency and loop of
//! [`super::fit`] is scored by: the loops of both tilt axes on SO(3), behind the known rotor
//! lag and body-rate limit, answering the delayed commands. Apart from the fit's stages
//! (the scan, the least squares, the refinement) because it is the one piece all of them
//! share and the one that must follow the vehicle's loop (`dnnctl_sim::inner`).

use dnnctl_sim::math::{exp_so3, mat_mat, rotation_from_euler, Vec3};

use super::{attitude_error, SUBSTEPS};
use crate::align::Segment;

/// What the fit takes from the base vehicle, not from the logs: the rotors' first-order lag
/// and the largest body rate the attitude loop asks for (`max_rate_rad_s`; infinite: none).
#[derive(Debug, Clone, Copy)]
pub struct Known {
    pub tau_s: f64,
    pub max_rate_rad_s: f64,
}

/// A fitted loop of both tilt axes: latency, the known rotor lag and rate limit, and the
/// second-order loops, `[roll (body x), pitch (body y)]`.
#[derive(Debug, Clone)]
pub(super) struct Loops {
    pub(super) latency_s: f64,
    pub(super) known: Known,
    pub(super) wn: [f64; 2],
    pub(super) zeta: [f64; 2],
}

/// The loops' response to the delayed commands, `[roll, pitch]` at the measurement times.
///
/// The attitude is simulated on SO(3), not per Euler angle: the loop drives the attitude
/// error `e_R = 1/2 vee(Rd^T R - R^T Rd)` (the rotation between the commanded and the
/// current attitude, in the body frame) and the body rates, as a geometric attitude
/// controller (Lee, Leok & McClamroch, CDC 2010) and PX4's quaternion controller do:
/// commanded angular acceleration `-wn^2 e_R - 2 zeta wn Omega` per body axis, behind the
/// rotor lag. Per Euler angle the two tilt axes are independent only for small angles; at
/// the 20-25 degrees a slow, lightly damped vehicle reaches (wn 4 rad/s, zeta 0.5) the
/// per-axis model's output error at the true parameters is larger than at a latency 2.4
/// steps off. The commanded yaw is the measured one (the logs carry no yaw command); the
/// yaw axis takes the mean of the two tilt axes' gains.
pub(super) fn simulate(s: &Segment, m: &Loops, period_s: f64) -> Vec<[f64; 2]> {
    let n = s.t_s.len();
    let dt = period_s / SUBSTEPS as f64;
    let k = if m.known.tau_s > 0.0 {
        1.0 - (-dt / m.known.tau_s).exp()
    } else {
        1.0
    };
    let a0 = s.attitude_rad[0];
    let mut r = rotation_from_euler(a0[0], a0[1], a0[2]);
    let (mut w, mut acc): (Vec3, Vec3) = ([0.0; 3], [0.0; 3]);
    let wn = [m.wn[0], m.wn[1], 0.5 * (m.wn[0] + m.wn[1])];
    let zeta = [m.zeta[0], m.zeta[1], 0.5 * (m.zeta[0] + m.zeta[1])];
    let mut out = Vec::with_capacity(n);
    let mut rd_for: Option<(usize, i64, Option<usize>)> = None;
    let mut rd = r;
    for i in 0..n {
        out.push([r[2][1].atan2(r[2][2]), (-r[2][0]).clamp(-1.0, 1.0).asin()]);
        for sub in 0..SUBSTEPS {
            let t = s.t_s[0] + (i as f64 + sub as f64 / SUBSTEPS as f64) * period_s;
            // The command held over the substep, blended over the substep in which it
            // changes (so that the error is continuous in the latency).
            let x = (t + dt - m.latency_s - s.t_s[0]) / period_s;
            let j = x.floor() as i64;
            let f = ((x - x.floor()) * SUBSTEPS as f64).min(1.0);
            let cmd = |j: i64| {
                if j < 0 {
                    [a0[1], a0[0]]
                } else {
                    let c = s.command[(j as usize).min(n - 1)];
                    [c[0], c[1]]
                }
            };
            let key = (i, j, (f < 1.0).then_some(sub));
            if rd_for != Some(key) {
                let (now, before) = (cmd(j), cmd(j - 1));
                let [pitch, roll] = if f < 1.0 {
                    [
                        before[0] + f * (now[0] - before[0]),
                        before[1] + f * (now[1] - before[1]),
                    ]
                } else {
                    now
                };
                rd = rotation_from_euler(roll, pitch, s.attitude_rad[i][2]);
                rd_for = Some(key);
            }
            let e_r = rate_limited(attitude_error(&rd, &r), m, wn[2], zeta[2]);
            for x in 0..3 {
                let want = -wn[x] * wn[x] * e_r[x] - 2.0 * zeta[x] * wn[x] * w[x];
                acc[x] += k * (want - acc[x]);
                w[x] += acc[x] * dt;
            }
            r = mat_mat(&r, &exp_so3([w[0] * dt, w[1] * dt, w[2] * dt]));
        }
    }
    out
}

/// The attitude error scaled, as the vehicle's loop does (`dnnctl_sim::inner`), so that the
/// body rate its attitude term asks for, about `wn / (2 zeta) |e_R|`, stays within the known
/// maximum rate. Without it a step in the command (the end of a hover: 0.39 rad at once on
/// the Crazyflie file, whose wn 20 rad/s asks for 5 rad/s against its 3.5) is answered
/// faster by the model than by the vehicle, and the fit takes wn 20 % low to match it.
fn rate_limited(e_r: Vec3, m: &Loops, wn: f64, zeta: f64) -> Vec3 {
    let norm = (e_r[0] * e_r[0] + e_r[1] * e_r[1] + e_r[2] * e_r[2]).sqrt();
    let asked = wn / (2.0 * zeta) * norm;
    if asked > m.known.max_rate_rad_s {
        let f = m.known.max_rate_rad_s / asked;
        [e_r[0] * f, e_r[1] * f, e_r[2] * f]
    } else {
        e_r
    }
}
