//! `exp(x)` for the blob terms' arguments (`x ∈ [−708, 0]`), many at a time: written so that the
//! compiler turns the loop into vector instructions, with the same result bits at every vector
//! width (each lane does the same scalar operations: no fused multiply-add, no table).
//!
//! ```text
//! n = round(x / ln 2),   r = (x − n·ln2_hi) − n·ln2_lo,   |r| ≤ ln 2 / 2
//! exp(x) = 2ⁿ · Σ_{k=0}^{13} r^k / k!           (Horner)
//! ```
//!
//! `n` is rounded by adding and subtracting 1.5·2⁵² (round to nearest even), and `2ⁿ` is built
//! from the bits of that sum, so every step is a lane operation. The Cody–Waite split of ln 2
//! (`ln2_hi` with 32 trailing zero bits) keeps `n·ln2_hi` exact; the truncated series' error is
//! below `r¹⁴/14! < 4.3e-18`, so the result is within 2 ulp of exp (tested against `f64::exp`
//! over the range). Arguments below −708 (where 2ⁿ would be subnormal) are not supported.

/// 1.5 · 2⁵²: adding it rounds a value of magnitude < 2⁵¹ to an integer held in the low bits.
const ROUND: f64 = 6_755_399_441_055_744.0;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// ln 2, high part (its last 32 bits zero) and the rest.
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
/// 1/k!, k = 13 down to 0 (Horner's order).
const INV_FACT: [f64; 14] = [
    1.0 / 6_227_020_800.0,
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    0.5,
    1.0,
    1.0,
];

/// `exp(x)` of one argument, the lane operation of [`exp_in_place`].
#[inline(always)]
pub(super) fn exp1(x: f64) -> f64 {
    let t = x * LOG2_E + ROUND;
    let n = t - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let mut p = INV_FACT[0];
    for c in &INV_FACT[1..] {
        p = p * r + c;
    }
    // the low bits of t hold n (two's complement): 2ⁿ has the exponent field n + 1023
    let e = t.to_bits().wrapping_sub(ROUND.to_bits()).wrapping_add(1023) << 52;
    p * f64::from_bits(e)
}

/// Replaces every `x` in `v` by `exp(x)` (module docs).
#[inline(always)]
pub(super) fn exp_in_place(v: &mut [f64]) {
    for x in v {
        *x = exp1(*x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_two_ulp_of_exp_over_the_range() {
        let mut worst: f64 = 0.0;
        let mut v: Vec<f64> = (0..=200_000)
            .map(|i| -708.0 * f64::from(i) / 200_000.0)
            .collect();
        v.extend((0..=100_000).map(|i| -40.0 * f64::from(i) / 100_000.0));
        v.extend([0.0, -0.0, -1e-300, -0.5 * std::f64::consts::LN_2, -708.0]);
        let want: Vec<f64> = v.iter().map(|x| x.exp()).collect();
        exp_in_place(&mut v);
        for (got, want) in v.iter().zip(&want) {
            let ulp = (want.to_bits() as i64 - got.to_bits() as i64).unsigned_abs();
            worst = worst.max(ulp as f64);
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
        assert_eq!(exp1(0.0), 1.0);
    }
}
