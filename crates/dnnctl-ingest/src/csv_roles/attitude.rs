//! The attitude columns of a CSV flight as dnnctl uses them: the measured orientation as a
//! quaternion `[x, y, z, w]` (from quaternion columns, scalar first or last, or from Euler
//! columns in their unit and convention), and the x, y commands from a quaternion setpoint
//! (its ZYX pitch and roll: dnnctl's pitch and roll commands, positive pitch towards +x,
//! positive roll towards -y, in the ENU world; in a NED/FRD world the pitch changes sign).

use dnnctl_frames::rotation::{euler_of, quaternion_from_euler};

use crate::mapping::{CsvMapping, EulerConvention, WorldFrame};

/// Most a quaternion's norm may differ from 1 for it to be read as a rotation (loggers
/// write float32 and normalize loosely; a norm of 0 is an unset attitude).
pub const UNIT_NORM_TOLERANCE: f64 = 0.1;

/// Whether four values are a rotation quaternion (norm within [`UNIT_NORM_TOLERANCE`] of 1).
pub fn is_rotation(q: &[f64]) -> bool {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    (n - 1.0).abs() <= UNIT_NORM_TOLERANCE
}

/// The quaternion's norm, for messages.
pub fn norm(q: &[f64]) -> f64 {
    q.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn normalized(q: [f64; 4]) -> [f64; 4] {
    let n = norm(&q);
    q.map(|x| x / n)
}

/// Hamilton product `a b` of `[x, y, z, w]` quaternions.
fn mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// The rotation of Euler angles (rad) in a convention, as `[x, y, z, w]`.
pub fn from_euler(convention: EulerConvention, [roll, pitch, yaw]: [f64; 3]) -> [f64; 4] {
    match convention {
        EulerConvention::ZyxIntrinsic => quaternion_from_euler(roll, pitch, yaw),
        EulerConvention::XyzIntrinsic => {
            let axis = |k: usize, a: f64| {
                let mut q = [0.0, 0.0, 0.0, (a / 2.0).cos()];
                q[k] = (a / 2.0).sin();
                q
            };
            mul(mul(axis(0, roll), axis(1, pitch)), axis(2, yaw))
        }
    }
}

/// The measured orientation `[x, y, z, w]` (a quaternion as logged, not normalized) from a pose row's attitude values (the columns
/// after position and velocity: quaternion or Euler), None with a yaw column or none.
pub fn measured(map: &CsvMapping, v: &[f64]) -> Option<[f64; 4]> {
    if map.quaternion.is_some() {
        return Some(map.quaternion_scalar.xyzw(v));
    }
    let convention = map.euler_convention.filter(|_| map.euler.is_some())?;
    let f = map.euler_unit.map_or(1.0, |u| u.factor());
    Some(from_euler(convention, [v[0] * f, v[1] * f, v[2] * f]))
}

/// The x (pitch) and y (roll) commands of a quaternion setpoint (four values in the
/// mapping's order), in dnnctl's signs.
pub fn commanded_tilt(map: &CsvMapping, v: &[f64]) -> [f64; 2] {
    let q = normalized(map.command_quaternion_scalar.xyzw(v));
    let [roll, pitch, _] = euler_of(&q);
    match map.frame {
        WorldFrame::Enu => [pitch, roll],
        WorldFrame::Ned => [-pitch, roll],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dnnctl_frames::rotation::rotation_matrix;

    #[test]
    fn xyz_intrinsic_is_rx_ry_rz() {
        let (r, p, y) = (0.3_f64, -0.2_f64, 1.1_f64);
        let m = rotation_matrix(&from_euler(EulerConvention::XyzIntrinsic, [r, p, y]));
        // R = Rx(r) Ry(p) Rz(y): its first row is (cp cy, -cp sy, sp).
        let want = [p.cos() * y.cos(), -p.cos() * y.sin(), p.sin()];
        for k in 0..3 {
            assert!((m[0][k] - want[k]).abs() < 1e-12, "{m:?}");
        }
        let zyx = from_euler(EulerConvention::ZyxIntrinsic, [r, p, y]);
        let back = euler_of(&zyx);
        assert!((back[0] - r).abs() < 1e-12 && (back[1] - p).abs() < 1e-12);
    }

    #[test]
    fn norms_far_from_one_are_not_rotations() {
        assert!(is_rotation(&[0.0, 0.0, 0.0, 1.0]));
        assert!(is_rotation(&[0.0, 0.0, 0.0, 1.05]));
        assert!(!is_rotation(&[0.0; 4]));
        assert!(!is_rotation(&[0.0, 0.0, 0.0, 2.0]));
    }
}
