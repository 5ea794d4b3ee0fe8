//! Expert knowledge as a fuzzy rule base (the paper's Table of rules) and its closed form, the
//! fuzzy mapping (the paper's eq. 9).
//!
//! Inputs are the normalized error `s1 = clip(e / E, -1, 1)` and error rate
//! `s2 = clip(edot / Ed, -1, 1)`. Each has three triangular sets N, Z, P peaking at -1, 0, +1
//! (a partition of unity on [-1, 1]); the nine rules' consequents (rows e = N, Z, P; columns
//! edot = N, Z, P) are the five output sets big decrease (-1), small decrease (-1/2), no
//! change (0), small increase (+1/2), big increase (+1):
//!
//! ```text
//!            edot: N     Z     P
//!   e = N        -1   -1/2    0
//!   e = Z        -1     0     1
//!   e = P         0   +1/2    1
//! ```
//!
//! With the product t-norm and weighted-average defuzzification the output is exactly
//! `phi(s1, s2) = s1/2 + s2 - |s1| s2 / 2` ([`mapping`]); [`mamdani`] computes it the long way
//! and the tests show they agree to rounding over the whole input square.

/// Output-set centres of the nine rules, `[e set][edot set]`, sets ordered N, Z, P.
pub const CONSEQUENTS: [[f64; 3]; 3] = [[-1.0, -0.5, 0.0], [-1.0, 0.0, 1.0], [0.0, 0.5, 1.0]];

/// Membership of `s` (clipped to [-1, 1]) in N, Z, P.
pub fn memberships(s: f64) -> [f64; 3] {
    let s = s.clamp(-1.0, 1.0);
    [(-s).max(0.0), 1.0 - s.abs(), s.max(0.0)]
}

/// The full Mamdani system: fire all nine rules with the product t-norm, defuzzify by the
/// weighted average of the consequents' centres.
pub fn mamdani(s1: f64, s2: f64) -> f64 {
    let (m1, m2) = (memberships(s1), memberships(s2));
    let mut num = 0.0;
    let mut den = 0.0;
    for (i, row) in CONSEQUENTS.iter().enumerate() {
        for (j, c) in row.iter().enumerate() {
            let w = m1[i] * m2[j];
            num += w * c;
            den += w;
        }
    }
    num / den
}

/// The closed form (the paper's eq. 9, for one axis): `s1/2 + s2 - |s1| s2 / 2`, inputs clipped to [-1, 1].
#[inline]
pub fn mapping(s1: f64, s2: f64) -> f64 {
    let (s1, s2) = (s1.clamp(-1.0, 1.0), s2.clamp(-1.0, 1.0));
    s1 / 2.0 + s2 - s1.abs() * s2 / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_equals_the_rule_base_over_the_whole_square() {
        let n = 400;
        let mut worst: f64 = 0.0;
        for i in 0..=n {
            for j in 0..=n {
                let s1 = -1.2 + 2.4 * i as f64 / n as f64;
                let s2 = -1.2 + 2.4 * j as f64 / n as f64;
                worst = worst.max((mamdani(s1, s2) - mapping(s1, s2)).abs());
            }
        }
        assert!(worst < 1e-15, "largest difference {worst:e}");
    }

    #[test]
    fn the_rule_table_corners() {
        assert_eq!(mapping(1.0, 1.0), 1.0); // big increase
        assert_eq!(mapping(-1.0, -1.0), -1.0); // big decrease
        assert_eq!(mapping(1.0, 0.0), 0.5); // small increase
        assert_eq!(mapping(1.0, -1.0), 0.0); // no change: error shrinking by itself
        assert_eq!(mapping(0.0, 0.0), 0.0);
    }
}
