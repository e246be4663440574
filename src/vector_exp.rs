//! The exponential of many values at once, vectorized: the inner loops of the psi statistics
//! (`reduce::gplvm`) and of the EM E step (`stats::em`) take one exponential per point and
//! component, where glibc's scalar `exp` is a visible share of a profile (`perf`); this one is
//! several times cheaper per value.
//!
//! The loop is branch-free (Cody–Waite range reduction, a degree-13 Taylor polynomial, the
//! power of two built from its bits), so the compiler vectorizes it; `pulp` runs it with AVX2
//! and FMA where the CPU has them (detected at run time) and as plain scalar code elsewhere
//! (there `mul_add` is a library call: correct, but slower than `f64::exp`). The result
//! is within 2 ulp of the correctly rounded exponential for finite arguments whose result is a
//! normal number (tested against `f64::exp`), +∞ above 709.78, 0 (or a subnormal) below −708,
//! and NaN for NaN.
//!
//! ```
//! let mut v = [0.0, 1.0, -2.5, -800.0];
//! motion_atlas::vector_exp::exp_in_place(&mut v);
//! assert_eq!(v[0], 1.0);
//! assert!((v[1] - std::f64::consts::E).abs() < 1e-15);
//! assert!((v[2] - (-2.5f64).exp()).abs() < 1e-16);
//! assert_eq!(v[3], 0.0);
//! ```

/// 1.5 · 2⁵²: adding it rounds a value below 2⁵¹ in magnitude to the nearest integer, which
/// then sits in the low bits of the sum.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// ln 2 split (fdlibm's constants) so that `n · LN2_HIGH` is exact for |n| < 2¹¹:
/// 0.693147180369123816490 and 1.90821492927058770002e-10.
const LN2_HIGH: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LOW: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// `values[i] ← exp(values[i])` for every i.
pub fn exp_in_place(values: &mut [f64]) {
    pulp::Arch::new().dispatch(|| {
        for v in values.iter_mut() {
            *v = exp(*v);
        }
    });
}

/// `out[i] ← exp(values[i])` for every i (the slices have equal lengths).
pub fn exp_into(values: &[f64], out: &mut [f64]) {
    assert_eq!(
        values.len(),
        out.len(),
        "exp_into: slices of different lengths"
    );
    pulp::Arch::new().dispatch(|| {
        for (o, v) in out.iter_mut().zip(values) {
            *o = exp(*v);
        }
    });
}

/// One exponential, written so that a loop of them vectorizes (no branches, no calls).
#[inline(always)]
fn exp(argument: f64) -> f64 {
    // Beyond these, the result is +∞ or 0 anyway; the clamp keeps n in range. (`max` and
    // `min` vectorize where `clamp` did not; they turn NaN into a number, restored below.)
    #[allow(clippy::manual_clamp)] // `clamp` did not vectorize
    let x = argument.max(-746.0).min(710.0);
    let t = x * std::f64::consts::LOG2_E + ROUND;
    let n = t - ROUND; // round(x / ln 2)
    let r = (-n).mul_add(LN2_LOW, (-n).mul_add(LN2_HIGH, x)); // |r| ≤ ln 2 / 2
    // e^r by Taylor's series to r¹³ (remainder below 2⁻⁵⁵ relative on |r| ≤ ln 2 / 2), Horner.
    let mut p: f64 = 1.0 / 6_227_020_800.0;
    p = p.mul_add(r, 1.0 / 479_001_600.0);
    p = p.mul_add(r, 1.0 / 39_916_800.0);
    p = p.mul_add(r, 1.0 / 3_628_800.0);
    p = p.mul_add(r, 1.0 / 362_880.0);
    p = p.mul_add(r, 1.0 / 40_320.0);
    p = p.mul_add(r, 1.0 / 5_040.0);
    p = p.mul_add(r, 1.0 / 720.0);
    p = p.mul_add(r, 1.0 / 120.0);
    p = p.mul_add(r, 1.0 / 24.0);
    p = p.mul_add(r, 1.0 / 6.0);
    p = p.mul_add(r, 0.5);
    p = p.mul_add(r, 1.0);
    p = p.mul_add(r, 1.0);
    // 2ⁿ as 2^h · 2^(n − h) with h = round(n / 2), so that both factors are normal numbers
    // for every n the clamp allows (−1076 ≤ n ≤ 1024).
    let h = (n * 0.5 + ROUND) - ROUND;
    let y = p * power_of_two(h) * power_of_two(n - h);
    if argument.is_nan() { argument } else { y }
}

/// 2^k for an integer-valued k in −1022..=1023, from its bits.
#[inline(always)]
fn power_of_two(k: f64) -> f64 {
    let bits = (k + ROUND).to_bits().wrapping_sub(ROUND.to_bits());
    f64::from_bits(bits.wrapping_add(1023) << 52)
}

/// `log(Σ exp(v))`, stable: the largest term factored out, so no exponential overflows.
pub fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.iter().map(|x| exp_or_zero(x - m)).sum::<f64>().ln()
}

/// `exp(x)` for `x ≤ 0`, or 0 below [`NEGLIGIBLE_EXPONENT`]: there `exp(x) < 2⁻⁵³`, less
/// than half an ulp of the largest term `exp(0) = 1` it is summed with, so a sum that holds
/// that term is unchanged (and glibc's `exp` takes its slow special-case path below −512).
/// The EM E step does the same on a block at once ([`NEGLIGIBLE_TERM`], vectorized).
pub fn exp_or_zero(x: f64) -> f64 {
    if x < NEGLIGIBLE_EXPONENT {
        0.0
    } else {
        x.exp()
    }
}

/// `ln 2⁻⁵³`: below it `exp(x)` is under half an ulp of 1.
pub const NEGLIGIBLE_EXPONENT: f64 = -36.736_800_569_677_1;

/// 2⁻⁵³ = `exp(NEGLIGIBLE_EXPONENT)`: a term below it, summed with 1, is lost.
pub const NEGLIGIBLE_TERM: f64 = f64::EPSILON / 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (b.abs() * f64::EPSILON)
    }

    #[test]
    fn the_vector_exponential_is_within_two_ulp_of_the_scalar_one() {
        // A dense grid over the normal range plus the points where the reduction switches n.
        let mut x: Vec<f64> = (0..200_001)
            .map(|i| -708.0 + i as f64 * (1417.0 / 200_000.0))
            .collect();
        x.extend((-1021..=1022).flat_map(|n| {
            let c = n as f64 * std::f64::consts::LN_2 * 0.5;
            [c, c.next_up(), c.next_down()]
        }));
        x.extend([0.0, -0.0, 1e-300, -1e-300, 1e-9, -36.7, 709.78]);
        let mut y = x.clone();
        exp_in_place(&mut y);
        let mut worst = (0.0, 0.0);
        for (a, b) in x.iter().zip(&y) {
            let e = ulps(*b, a.exp());
            if e > worst.0 {
                worst = (e, *a);
            }
        }
        assert!(worst.0 <= 2.0, "{} ulp at x = {}", worst.0, worst.1);
        let mut z = vec![0.0; x.len()];
        exp_into(&x, &mut z);
        assert_eq!(y, z);
    }

    #[test]
    fn the_vector_exponential_saturates_like_the_scalar_one() {
        let mut v = [
            710.0,
            1e308,
            f64::INFINITY,
            -746.0,
            -1e308,
            f64::NEG_INFINITY,
            f64::NAN,
            -720.0,
        ];
        exp_in_place(&mut v);
        assert_eq!(&v[..3], &[f64::INFINITY; 3]);
        assert_eq!(&v[3..6], &[0.0; 3]);
        assert!(v[6].is_nan());
        // Subnormal results: not to 2 ulp, but close in absolute terms and never negative.
        assert!((v[7] - (-720.0f64).exp()).abs() < 1e-320 && v[7] > 0.0);
    }
}
