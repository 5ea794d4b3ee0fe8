//! The expert knowledge of the online learner: the paper's 9-rule Mamdani fuzzy system and
//! its closed form, the fuzzy mapping (eq:fm).
//!
//! Inputs are the normalized, clipped error and error rate, `s1 = clip(e / E, -1, 1)` and
//! `s2 = clip(edot / Ed, -1, 1)`. Each has three triangular sets N, Z, P peaking at -1, 0,
//! +1 (a partition of unity on `[-1, 1]`). The rule table (rows `e` = N, Z, P; columns
//! `edot` = N, Z, P) has the five output sets big decrease (-1), small decrease (-1/2),
//! no change (0), small increase (+1/2), big increase (+1):
//!
//! ```text
//!            edot N   edot Z   edot P
//!   e N       -1      -1/2      0
//!   e Z       -1       0        1
//!   e P        0      +1/2      1
//! ```
//!
//! With the product t-norm and weighted-average defuzzification over the output sets'
//! centres, the system's output is exactly (to rounding) the bilinear interpolation of the
//! table, `phi(s1, s2) = s1 / 2 + s2 - |s1| s2 / 2` ([`phi`]); a test checks the two agree
//! over the whole input square. The correction is
//! `du = alpha * sign_axis * u_limit * phi(s1, s2)`: `sign_axis` is the axis's control
//! direction (the roll axis is negative), so that "positive error growing" always asks for
//! the command that reduces it, and `alpha` is a fraction of the command limit. The paper's
//! leading minus sign is this convention.

/// Centres of the output sets: big decrease, small decrease, no change, small increase,
/// big increase.
pub const OUTPUT_SETS: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];

/// The rule base: `RULES[row e][column edot]` is an index into [`OUTPUT_SETS`]
/// (N, Z, P for each input).
pub const RULES: [[usize; 3]; 3] = [[0, 1, 2], [0, 2, 4], [2, 3, 4]];

/// Memberships of `s` (clipped to `[-1, 1]`) in the triangular sets N, Z, P.
#[inline]
pub fn memberships(s: f64) -> [f64; 3] {
    let s = s.clamp(-1.0, 1.0);
    [(-s).max(0.0), 1.0 - s.abs(), s.max(0.0)]
}

/// The full Mamdani system: fire all nine rules with the product t-norm, defuzzify by the
/// weighted average of the consequents' centres. Inputs are clipped to `[-1, 1]`.
pub fn mamdani(s1: f64, s2: f64) -> f64 {
    let (m1, m2) = (memberships(s1), memberships(s2));
    let (mut num, mut den) = (0.0, 0.0);
    for (i, a) in m1.iter().enumerate() {
        for (j, b) in m2.iter().enumerate() {
            let w = a * b;
            num += w * OUTPUT_SETS[RULES[i][j]];
            den += w;
        }
    }
    // The memberships sum to 1 on each input, so `den` is 1 up to rounding; divide anyway,
    // as the definition says.
    num / den
}

/// The closed-form fuzzy mapping `phi(s1, s2) = s1/2 + s2 - |s1| s2 / 2` (inputs clipped).
#[inline]
pub fn phi(s1: f64, s2: f64) -> f64 {
    let s1 = s1.clamp(-1.0, 1.0);
    let s2 = s2.clamp(-1.0, 1.0);
    0.5 * s1 + s2 - 0.5 * s1.abs() * s2
}

/// The per-axis fuzzy correction: normalization scales, control sign and size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyCorrection {
    /// Error scale `E` (m): `s1 = clip(e / E)`.
    pub e_scale: f64,
    /// Error-rate scale `Ed` (m/s): `s2 = clip(edot / Ed)`.
    pub edot_scale: f64,
    /// +1 or -1: the axis's control direction.
    pub sign: f64,
    /// The axis's command limit (rad or m/s).
    pub command_limit: f64,
    /// Size of the correction as a fraction of the command limit.
    pub alpha: f64,
}

impl FuzzyCorrection {
    /// `du = alpha * sign * command_limit * phi(e / E, edot / Ed)`. A NaN input gives 0 (no
    /// correction rather than a NaN in the learner); infinities clip like any large value.
    #[inline]
    pub fn du(&self, e: f64, edot: f64) -> f64 {
        let (s1, s2) = (e / self.e_scale, edot / self.edot_scale);
        if s1.is_nan() || s2.is_nan() {
            return 0.0;
        }
        self.alpha * self.sign * self.command_limit * phi(s1, s2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mamdani_equals_closed_form_over_the_whole_square() {
        let n = 400;
        let mut worst: f64 = 0.0;
        for i in 0..=n {
            for j in 0..=n {
                let s1 = -1.0 + 2.0 * i as f64 / n as f64;
                let s2 = -1.0 + 2.0 * j as f64 / n as f64;
                worst = worst.max((mamdani(s1, s2) - phi(s1, s2)).abs());
            }
        }
        assert!(worst < 1e-15, "worst difference {worst}");
        // Outside the square both clip.
        assert_eq!(phi(3.0, -7.0), phi(1.0, -1.0));
        assert!((mamdani(3.0, -7.0) - phi(3.0, -7.0)).abs() < 1e-15);
    }

    #[test]
    fn rule_table_corners_and_paper_cases() {
        assert_eq!(phi(1.0, 1.0), 1.0); // diverging: big increase (before the sign)
        assert_eq!(phi(-1.0, -1.0), -1.0);
        assert_eq!(phi(0.0, 0.0), 0.0); // optimal: no change
        assert_eq!(phi(-1.0, 0.0), -0.5); // steady negative error: small perturbation
        assert_eq!(phi(1.0, -1.0), 0.0); // converging: no change
        assert_eq!(phi(-1.0, 1.0), 0.0);
    }

    #[test]
    fn correction_carries_sign_limit_and_alpha() {
        let c = FuzzyCorrection {
            e_scale: 1.0,
            edot_scale: 0.2,
            sign: -1.0,
            command_limit: 0.4,
            alpha: 0.01,
        };
        assert!((c.du(1.0, 0.2) - (-0.004)).abs() < 1e-18);
        assert_eq!(c.du(0.0, 0.0), 0.0);
        assert_eq!(c.du(f64::NAN, 0.0), 0.0);
        assert!((c.du(10.0, 10.0) - (-0.004)).abs() < 1e-18);
    }
}
