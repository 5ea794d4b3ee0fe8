//! Rotations. Conventions (REP 103): the world is ENU (x east, y north, z up), the body FLU
//! (x forward, y left, z up); a quaternion `[x, y, z, w]` (Hamilton, scalar last) rotates
//! body vectors into the world; Euler angles are ZYX (yaw about z, then pitch about y, then
//! roll about x), in rad.

use std::f64::consts::{FRAC_1_SQRT_2, PI, TAU};

/// Rotation matrix of a quaternion `[x, y, z, w]`, normalized first (a zero or non-finite
/// quaternion gives the identity).
pub fn rotation_matrix(q: &[f64; 4]) -> [[f64; 3]; 3] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (x, y, z, w) = if n > 0.0 && n.is_finite() {
        (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    } else {
        (0.0, 0.0, 0.0, 1.0)
    };
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Body-frame vector into the world frame: `R v`.
pub fn body_to_world(q: &[f64; 4], v: &[f64; 3]) -> [f64; 3] {
    let r = rotation_matrix(q);
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

/// World-frame vector into the body frame: `R^T v`.
pub fn world_to_body(q: &[f64; 4], v: &[f64; 3]) -> [f64; 3] {
    let r = rotation_matrix(q);
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}

/// Yaw (rad) of a unit quaternion `[x, y, z, w]`.
pub fn yaw_of(q: &[f64; 4]) -> f64 {
    let [x, y, z, w] = *q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// `[roll, pitch, yaw]` (rad) of a unit quaternion `[x, y, z, w]`.
pub fn euler_of(q: &[f64; 4]) -> [f64; 3] {
    let [x, y, z, w] = *q;
    [
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
        yaw_of(q),
    ]
}

/// Unit quaternion `[x, y, z, w]` of the ZYX Euler angles roll `phi_rad`, pitch
/// `theta_rad`, yaw `psi_rad`.
pub fn quaternion_from_euler(phi_rad: f64, theta_rad: f64, psi_rad: f64) -> [f64; 4] {
    let (sr, cr) = (phi_rad / 2.0).sin_cos();
    let (sp, cp) = (theta_rad / 2.0).sin_cos();
    let (sy, cy) = (psi_rad / 2.0).sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// A world-frame vector in the heading frame of yaw `psi_rad` (rotated by `-psi` about z;
/// x forward, y left, z up): the frame the nets' errors and commands are in.
pub fn world_to_heading(v: [f64; 3], psi_rad: f64) -> [f64; 3] {
    let (s, c) = psi_rad.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
}

/// An angle (rad) wrapped to [-pi, pi]; an angle already in that range is returned exactly.
pub fn wrap_rad(a: f64) -> f64 {
    let mut x = a % TAU;
    if x > PI {
        x -= TAU;
    } else if x < -PI {
        x += TAU;
    }
    x
}

/// A vector of PX4's NED world in dnnctl's ENU world: `(y, x, -z)`.
pub fn ned_to_enu(v: [f64; 3]) -> [f64; 3] {
    [v[1], v[0], -v[2]]
}

/// `q_enu_flu` as `[x, y, z, w]` from PX4's `q_ned_frd` as `[w, x, y, z]` (FRD body in the
/// NED world): `R_enu_flu = P R_ned_frd D`, with `P` the NED-to-ENU axis swap and `D` the
/// FLU-to-FRD flip (pi about x), as MAVROS's `ned_to_enu(aircraft_to_baselink(q))`.
pub fn ned_frd_to_enu_flu(q_wxyz: [f64; 4]) -> [f64; 4] {
    let [w, x, y, z] = q_wxyz;
    let s = FRAC_1_SQRT_2;
    [(x + y) * s, (x - y) * s, (w - z) * s, (w + z) * s]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn euler_round_trip() {
        let q = quaternion_from_euler(0.3, -0.2, 1.1);
        assert!(close(&euler_of(&q), &[0.3, -0.2, 1.1]));
    }

    #[test]
    fn body_and_world_are_inverse_and_yaw_turns_x_into_y() {
        let q = quaternion_from_euler(0.0, 0.0, FRAC_PI_2);
        assert!(close(
            &body_to_world(&q, &[1.0, 0.0, 0.0]),
            &[0.0, 1.0, 0.0]
        ));
        let v = [0.3, -1.2, 2.0];
        let q = quaternion_from_euler(0.4, 0.1, -2.0);
        assert!(close(&world_to_body(&q, &body_to_world(&q, &v)), &v));
        assert!(close(&rotation_matrix(&[0.0; 4])[0], &[1.0, 0.0, 0.0]));
    }

    #[test]
    fn heading_frame_and_wrap() {
        assert!(close(
            &world_to_heading([0.0, 1.0, 0.5], FRAC_PI_2),
            &[1.0, 0.0, 0.5]
        ));
        assert_eq!(wrap_rad(0.1), 0.1);
        assert!((wrap_rad(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_rad(-0.5 - TAU) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn px4_level_north_is_enu_yaw_half_pi() {
        assert!(close(&ned_to_enu([1.0, 2.0, 3.0]), &[2.0, 1.0, -3.0]));
        let q = ned_frd_to_enu_flu([1.0, 0.0, 0.0, 0.0]);
        assert!((yaw_of(&q) - FRAC_PI_2).abs() < 1e-12);
    }
}
