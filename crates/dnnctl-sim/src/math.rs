//! The few 3-vector and 3x3-matrix operations the simulator needs, on plain arrays, and the
//! SO(3) maps of its attitude loop. Quaternions, the heading frame and yaw are
//! [`dnnctl_frames::rotation`]'s.

/// Re-exported for the CLI, which builds poses and heading-frame vectors from the sim's.
pub use dnnctl_frames::rotation::{quaternion_from_euler, world_to_heading};

pub type Vec3 = [f64; 3];
/// Row-major 3x3 matrix.
pub type Mat3 = [[f64; 3]; 3];

pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn scale(a: Vec3, k: f64) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}
pub fn mat_vec(m: &Mat3, v: Vec3) -> Vec3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}
/// `m^T v`.
pub fn mat_t_vec(m: &Mat3, v: Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}
/// `a^T b`.
pub fn mat_t_mat(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[0][i] * b[0][j] + a[1][i] * b[1][j] + a[2][i] * b[2][j];
        }
    }
    out
}
/// The inverse of the hat map: the vector of a skew-symmetric matrix.
pub fn vee(m: &Mat3) -> Vec3 {
    [m[2][1], m[0][2], m[1][0]]
}
pub fn transpose(m: &Mat3) -> Mat3 {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}

/// `a b`.
pub fn mat_mat(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// `exp(hat(w))` (Rodrigues).
pub fn exp_so3(w: Vec3) -> Mat3 {
    let th = norm(w);
    let k = hat(w);
    let k2 = mat_mat(&k, &k);
    let (a, b) = if th < 1e-6 {
        (1.0 - th * th / 6.0, 0.5 - th * th / 24.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / (th * th))
    };
    std::array::from_fn(|i| {
        std::array::from_fn(|j| f64::from(u8::from(i == j)) + a * k[i][j] + b * k2[i][j])
    })
}

/// The skew-symmetric matrix of `w`: `hat(w) v = w x v`.
pub fn hat(w: Vec3) -> Mat3 {
    [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]
}

/// The sines and cosines of ZYX Euler angles `[phi, theta, psi]`, computed once and shared:
/// a physics step needs them of the same state for the inner loop's rotation, its tilt and
/// the first stage of RK4 (issue 23: sin/cos was 15 % of `fly`'s cycles). The same calls on
/// the same angles, so every result is bit for bit what computing them again gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerTrig {
    pub sin_phi: f64,
    pub cos_phi: f64,
    pub sin_theta: f64,
    pub cos_theta: f64,
    pub sin_psi: f64,
    pub cos_psi: f64,
}

impl EulerTrig {
    pub fn of(euler_rad: &Vec3) -> EulerTrig {
        let (sin_phi, cos_phi) = euler_rad[0].sin_cos();
        let (sin_theta, cos_theta) = euler_rad[1].sin_cos();
        let (sin_psi, cos_psi) = euler_rad[2].sin_cos();
        EulerTrig {
            sin_phi,
            cos_phi,
            sin_theta,
            cos_theta,
            sin_psi,
            cos_psi,
        }
    }

    /// Body-to-world rotation for ZYX Euler angles (yaw `psi`, then pitch `theta`, then
    /// roll `phi`), the convention of the paper's model (eq. 2): its third column is the
    /// thrust direction `[c_phi c_psi s_theta + s_phi s_psi, c_phi s_psi s_theta - c_psi s_phi, c_phi c_theta]`.
    pub fn rotation(&self) -> Mat3 {
        let (sf, cf) = (self.sin_phi, self.cos_phi);
        let (st, ct) = (self.sin_theta, self.cos_theta);
        let (sp, cp) = (self.sin_psi, self.cos_psi);
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    }
}

/// A function's value at the last argument it was asked for: the simulator's step length
/// is the same every step, and `exp` of it need not be computed 1000 times a second. Keyed
/// by the argument's bits, so the value is bit for bit the function's.
#[derive(Debug, Clone, Copy)]
pub struct Memo {
    arg: f64,
    value: f64,
}

impl Default for Memo {
    fn default() -> Self {
        Memo {
            arg: f64::NAN,
            value: f64::NAN,
        }
    }
}

impl Memo {
    /// `f(arg)`, computed only when `arg` differs from the last call's.
    pub fn get(&mut self, arg: f64, f: impl FnOnce(f64) -> f64) -> f64 {
        if arg.to_bits() != self.arg.to_bits() {
            self.value = f(arg);
            self.arg = arg;
        }
        self.value
    }
}

/// [`EulerTrig::rotation`] of the angles.
pub fn rotation_from_euler(phi_rad: f64, theta_rad: f64, psi_rad: f64) -> Mat3 {
    EulerTrig::of(&[phi_rad, theta_rad, psi_rad]).rotation()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal_and_matches_quaternion() {
        let r = rotation_from_euler(0.3, -0.2, 1.1);
        let rtr = mat_t_mat(&r, &r);
        for (i, row) in rtr.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-14);
            }
        }
        let [x, y, z, w] = quaternion_from_euler(0.3, -0.2, 1.1);
        // Rotation matrix of the quaternion, element (0, 2) and (2, 1).
        assert!((r[0][2] - 2.0 * (x * z + w * y)).abs() < 1e-14);
        assert!((r[2][1] - 2.0 * (y * z + w * x)).abs() < 1e-14);
        assert!((r[1][0] - 2.0 * (x * y + w * z)).abs() < 1e-14);
    }
}
