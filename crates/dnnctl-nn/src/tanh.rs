//! A branch-free, vectorizable `tanh` accurate to a few ulp.
//!
//! The batch gradient calls `tanh` once per hidden neuron and sample (12 calls per sample
//! for the paper's 6-6 net), and the standard library's `tanh` is a scalar libm call of about
//! 20 ns that the compiler cannot vectorize: at 100,000 samples it alone would take longer
//! than the rest of the gradient. This one is straight-line code (no branches, no table
//! look-ups), so the batch kernel's loops over a block of samples compile to SIMD.
//!
//! Method: `tanh|x| = m / (2 - m)` with `m = -expm1(-2|x|)`, which has no cancellation
//! anywhere (unlike `1 - 2 / (exp(2x) + 1)` near 0). `expm1(y)` for `y <= 0`: `y = n ln2 + r`
//! with `|r| <= ln2 / 2` (Cody-Waite, two-part `ln2`), `expm1(r)` by its Taylor series to
//! `r^13` (truncation below 1e-17 relative on that interval), then
//! `expm1(y) = 2^n expm1(r) + (2^n - 1)`, exact for `n = 0` and cancellation-free otherwise.
//! `2^n` is built from its bits with integer adds and shifts (vectorizable), via the
//! `1.5 * 2^52` rounding trick (no float-to-int conversion instruction needed).
//! Inputs with `|x| > 20` give `+-1` exactly (as libm does); NaN gives NaN. (A
//! single-precision reciprocal refined by Newton steps in place of the division was
//! measured slower here: the conversions cost more than the division's throughput.)
//!
//! Measured against `f64::tanh` (a test below): at most 3 ulp over `[-25, 25]`, with and
//! without FMA.

/// `ln 2` split in two: the high part has trailing zero bits, so `n * LN2_HI` is exact.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// `1.5 * 2^52`: adding it rounds to an integer held in the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

// 1/k! for k = 2..=13: the Taylor coefficients of expm1 after the linear term.
const C2: f64 = 1.0 / 2.0;
const C3: f64 = 1.0 / 6.0;
const C4: f64 = 1.0 / 24.0;
const C5: f64 = 1.0 / 120.0;
const C6: f64 = 1.0 / 720.0;
const C7: f64 = 1.0 / 5040.0;
const C8: f64 = 1.0 / 40320.0;
const C9: f64 = 1.0 / 362_880.0;
const C10: f64 = 1.0 / 3_628_800.0;
const C11: f64 = 1.0 / 39_916_800.0;
const C12: f64 = 1.0 / 479_001_600.0;
const C13: f64 = 1.0 / 6_227_020_800.0;

/// `a * b + c`, fused when `FMA` (the caller compiled with the `fma` target feature),
/// plain otherwise (`f64::mul_add` without hardware FMA is a slow library call).
#[inline(always)]
pub(crate) fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `expm1(y)` for `y <= 0` (clamped below at -40, where it is -1 to rounding).
#[inline(always)]
fn expm1_nonpositive<const FMA: bool>(y: f64) -> f64 {
    // `if y < -40 { -40 } else { y }` keeps NaN (the comparison is false).
    let y = if y < -40.0 { -40.0 } else { y };
    let k = madd::<FMA>(y, INV_LN2, ROUND_MAGIC);
    let n = k - ROUND_MAGIC;
    let r = madd::<FMA>(-n, LN2_HI, y);
    let r = madd::<FMA>(-n, LN2_LO, r);
    // 2^n from the integer in k's low bits: (n + 1023) << 52. The mantissa of k holds
    // 2^51 + n (two's complement in the low bits), so adding 1023 - 2^51 and shifting by 52
    // leaves the biased exponent; the higher bits shift out.
    let bits = k.to_bits().wrapping_add(1023u64.wrapping_sub(1u64 << 51)) << 52;
    let two_n = f64::from_bits(bits);
    let mut p = C13;
    p = madd::<FMA>(p, r, C12);
    p = madd::<FMA>(p, r, C11);
    p = madd::<FMA>(p, r, C10);
    p = madd::<FMA>(p, r, C9);
    p = madd::<FMA>(p, r, C8);
    p = madd::<FMA>(p, r, C7);
    p = madd::<FMA>(p, r, C6);
    p = madd::<FMA>(p, r, C5);
    p = madd::<FMA>(p, r, C4);
    p = madd::<FMA>(p, r, C3);
    p = madd::<FMA>(p, r, C2);
    let em1_r = madd::<FMA>(p * r, r, r);
    madd::<FMA>(two_n, em1_r, two_n - 1.0)
}

/// `tanh(x)`, generic over whether fused multiply-add is available (see [`madd`]).
#[inline(always)]
pub(crate) fn tanh_generic<const FMA: bool>(x: f64) -> f64 {
    let m = -expm1_nonpositive::<FMA>(-2.0 * x.abs());
    (m / (2.0 - m)).copysign(x)
}

/// `tanh(x)` to a few ulp, branch-free (see the module docs). The scalar entry point; the
/// batch kernel inlines the same code into its SIMD loops.
#[inline]
pub fn tanh(x: f64) -> f64 {
    tanh_generic::<false>(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let (ia, ib) = (a.to_bits() as i64, b.to_bits() as i64);
        if (ia < 0) != (ib < 0) {
            return u64::MAX;
        }
        (ia - ib).unsigned_abs()
    }

    #[test]
    fn close_to_libm_everywhere() {
        let mut worst = 0u64;
        let n = 2_000_000;
        for i in 0..=n {
            let x = -25.0 + 50.0 * i as f64 / n as f64;
            for fma in [false, true] {
                let t = if fma {
                    tanh_generic::<true>(x)
                } else {
                    tanh_generic::<false>(x)
                };
                worst = worst.max(ulps(t, x.tanh()));
            }
        }
        assert!(worst <= 3, "worst error {worst} ulp");
    }

    #[test]
    fn tiny_and_special_values() {
        for x in [
            0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e-8, -1e-8, 1e-3, 0.3466, 0.3467,
        ] {
            assert!(ulps(tanh(x), x.tanh()) <= 2, "x = {x}");
        }
        assert_eq!(tanh(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(tanh(30.0), 1.0);
        assert_eq!(tanh(-1e300), -1.0);
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert!(tanh(f64::NAN).is_nan());
    }
}
