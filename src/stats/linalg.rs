//! Small dense helpers for the latent-space statistics (dimensions are tens, not thousands).

/// Lower Cholesky factor of a symmetric positive-definite `d × d` matrix (row-major), or `None`
/// when it is not positive definite.
pub fn cholesky(a: &[f64], d: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            if i == j {
                if s.is_nan() || s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
    }
    Some(l)
}

/// Solves `L y = b` in place (forward substitution).
pub fn solve_lower(l: &[f64], d: usize, b: &mut [f64]) {
    for i in 0..d {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * d + k] * b[k];
        }
        b[i] = s / l[i * d + i];
    }
}

/// Solves `Lᵀ x = b` in place (back substitution).
pub fn solve_upper_t(l: &[f64], d: usize, b: &mut [f64]) {
    for i in (0..d).rev() {
        let mut s = b[i];
        for k in i + 1..d {
            s -= l[k * d + i] * b[k];
        }
        b[i] = s / l[i * d + i];
    }
}

/// `y = L z` for a lower-triangular `L`.
pub fn lower_mul(l: &[f64], d: usize, z: &[f64], y: &mut [f64]) {
    for i in 0..d {
        y[i] = (0..=i).map(|k| l[i * d + k] * z[k]).sum();
    }
}

/// `log(Σ exp(v))`, stable.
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

    #[test]
    fn cholesky_solves() {
        let a = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let l = cholesky(&a, 3).unwrap();
        let mut b = [1.0, -2.0, 0.5];
        let orig = b;
        solve_lower(&l, 3, &mut b);
        solve_upper_t(&l, 3, &mut b);
        for i in 0..3 {
            let ax: f64 = (0..3).map(|j| a[i * 3 + j] * b[j]).sum();
            assert!((ax - orig[i]).abs() < 1e-12);
        }
        assert!(cholesky(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }
}
