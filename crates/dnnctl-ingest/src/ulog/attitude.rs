//! The body's orientation from PX4's `vehicle_attitude` (the estimator's attitude; `q`,
//! Hamilton `w, x, y, z`, rotating FRD body vectors into the NED world), converted to
//! dnnctl's convention (FLU body in the ENU world, REP 103) and brought onto the pose's
//! times. Only `dnnctl identify` uses it (roll and pitch for the attitude loop); ingest's
//! dataset does not carry the orientation.
//!
//! Conversion: `R_enu_flu = P R_ned_frd D`, with `P` the NED-to-ENU axis swap
//! (`[y, x, -z]`, a rotation by pi about `(1, 1, 0)/sqrt 2`: quaternion
//! `(0, 1/sqrt 2, 1/sqrt 2, 0)`) and `D = diag(1, -1, -1)` the FLU-to-FRD flip (a rotation by
//! pi about x: `(0, 1, 0, 0)`). As quaternions `q_enu_flu = q_P q_ned_frd q_D`, which works
//! out to `(w + z, x + y, x - y, w - z) / sqrt 2` (`w, x, y, z` order; the same as mavros's
//! `ned_to_enu(aircraft_to_baselink(q))`). In ZYX Euler angles: yaw `= pi/2 - yaw_ned`,
//! pitch `= -pitch_frd` (nose down positive, as dnnctl's pitch command), roll `= roll_frd`.
//!
//! Times: each pose sample gets the attitude interpolated (slerp, the shorter arc) between
//! the two `vehicle_attitude` samples around its `timestamp`; a pose sample with no attitude
//! sample at or before it, none after it, or the two further apart than the mapping's
//! `gap_periods` median attitude periods has no orientation (NaN, which identify treats as a
//! gap).

use super::{Columns, Reader};
use crate::IngestError;

/// The attitude samples of a log, in PX4's convention.
pub(super) struct Attitudes {
    t_s: Vec<f64>,
    /// `w, x, y, z`, FRD body in NED, normalized.
    q_wxyz: Vec<[f64; 4]>,
    /// Largest spacing of two samples interpolated between, s.
    max_gap_s: f64,
}

pub use dnnctl_frames::rotation::ned_frd_to_enu_flu;

fn slerp(a: [f64; 4], b: [f64; 4], f: f64) -> [f64; 4] {
    let mut dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let b = if dot < 0.0 {
        dot = -dot;
        b.map(|v| -v)
    } else {
        b
    };
    let (wa, wb) = if dot > 0.9995 {
        (1.0 - f, f)
    } else {
        let th = dot.min(1.0).acos();
        let s = th.sin();
        (((1.0 - f) * th).sin() / s, (f * th).sin() / s)
    };
    let q: [f64; 4] = std::array::from_fn(|i| wa * a[i] + wb * b[i]);
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}

impl Attitudes {
    /// `vehicle_attitude` (instance 0) when the log has it with its `q`; samples with a
    /// non-finite or zero quaternion are left out.
    pub(super) fn read(r: &Reader, gap_periods: f64) -> Result<Option<Attitudes>, IngestError> {
        let Some(topic) = r
            .log
            .topics
            .iter()
            .find(|t| t.label() == "vehicle_attitude")
        else {
            return Ok(None);
        };
        let c = Columns {
            topic,
            bytes: r.bytes,
        };
        let qf = ["q[0]", "q[1]", "q[2]", "q[3]"].map(|n| c.find(&[n]));
        if c.find(&["timestamp"]).is_none() || qf.iter().any(Option::is_none) {
            return Ok(None);
        }
        let times = r.times(&c)?;
        let mut a = Attitudes {
            t_s: Vec::with_capacity(times.len()),
            q_wxyz: Vec::with_capacity(times.len()),
            max_gap_s: 0.0,
        };
        for (i, &t) in times.iter().enumerate() {
            let q = qf.map(|f| c.get(i, f.expect("checked above")));
            // Normalized: q is stored as float, its norm is 1 only to ~1e-7.
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(n.is_finite() && n > 0.5) {
                continue;
            }
            a.t_s.push(t);
            a.q_wxyz.push(q.map(|v| v / n));
        }
        let period = dnnctl_frames::clock::median_period(&a.t_s).unwrap_or(0.0);
        a.max_gap_s = gap_periods * period;
        Ok((!a.t_s.is_empty()).then_some(a))
    }

    /// The attitude at `t` (`[x, y, z, w]`, FLU in ENU), moving `j` forward (times
    /// non-decreasing); `None` outside the samples or across a gap.
    pub(super) fn at(&self, t: f64, j: &mut usize) -> Option<[f64; 4]> {
        let ts = &self.t_s;
        while *j + 1 < ts.len() && ts[*j + 1] <= t {
            *j += 1;
        }
        let k = *j;
        if ts[k] > t {
            return None;
        }
        if ts[k] == t {
            return Some(ned_frd_to_enu_flu(self.q_wxyz[k]));
        }
        if k + 1 >= ts.len() || ts[k + 1] - ts[k] > self.max_gap_s {
            return None;
        }
        let f = (t - ts[k]) / (ts[k + 1] - ts[k]);
        Some(ned_frd_to_enu_flu(slerp(
            self.q_wxyz[k],
            self.q_wxyz[k + 1],
            f,
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dnnctl_frames::rotation::yaw_of;

    /// PX4's `matrix::Quatf(Eulerf(roll, pitch, yaw))` (`w, x, y, z`).
    fn px4_quat(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
        let (sr, cr) = (roll / 2.0).sin_cos();
        let (sp, cp) = (pitch / 2.0).sin_cos();
        let (sy, cy) = (yaw / 2.0).sin_cos();
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    }

    #[test]
    fn north_level_is_yaw_a_quarter_turn_and_euler_angles_map_as_documented() {
        let q = ned_frd_to_enu_flu([1.0, 0.0, 0.0, 0.0]);
        assert!((yaw_of(&q) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        for (roll, pitch, yaw) in [(0.2, -0.3, 1.1), (-0.4, 0.25, -2.5), (0.0, 0.5, 3.0)] {
            let [x, y, z, w] = ned_frd_to_enu_flu(px4_quat(roll, pitch, yaw));
            let r = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
            let p = (2.0 * (w * y - z * x)).asin();
            let dy = (yaw_of(&[x, y, z, w]) - (std::f64::consts::FRAC_PI_2 - yaw)).sin();
            assert!((r - roll).abs() < 1e-12 && (p + pitch).abs() < 1e-12 && dy.abs() < 1e-12);
        }
    }

    #[test]
    fn slerp_takes_the_shorter_arc() {
        let a = px4_quat(0.0, 0.0, 0.1);
        let b = px4_quat(0.0, 0.0, 0.3).map(|v| -v);
        let m = slerp(a, b, 0.5);
        let want = px4_quat(0.0, 0.0, 0.2);
        assert!(m.iter().zip(&want).all(|(x, y)| (x - y).abs() < 1e-12));
    }
}
