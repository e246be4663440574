//! The squared Mahalanobis distances of the E step, `‖L⁻¹ (x − μ)‖²` for a block of points and
//! one component, with `L⁻¹` lower triangular: half the multiply-adds of a full matrix
//! product, eight points and four rows at a time (AVX2 and FMA where the CPU has them, through
//! `pulp`'s run-time dispatch).
//!
//! Each `yᵢ = Σ_{l ≤ i} L⁻¹ᵢₗ cₗ` is one fused multiply-add after another in the order of `l`,
//! which is how the matrix product's kernel sums a row (the zeros above the diagonal that it
//! also multiplies add exact zeros), and `Σᵢ yᵢ²` is summed in the order of `i` with a
//! rounded square per term, as the scalar loop did: the paper-scale mixtures are the same to
//! the last bit (a test checks the kernel against that scalar order).

/// Points per step of the kernel; a block's point count is padded to a multiple of it.
pub(super) const POINTS: usize = 8;

/// Rows of `L⁻¹` per step; its row count is padded (with zeros) to a multiple of it.
pub(super) const ROWS: usize = 4;

/// `L⁻¹`, column-major with its rows padded to a multiple of [`ROWS`] by zeros:
/// `(i, l)` at `l * rows + i`.
#[derive(Clone, Debug)]
pub(super) struct PaddedInverse {
    pub(super) values: Vec<f64>,
    pub(super) dims: usize,
    pub(super) rows: usize,
}

impl PaddedInverse {
    /// From a lower-triangular `d × d` matrix given by its entries `at(i, l)`.
    pub(super) fn new(dims: usize, at: impl Fn(usize, usize) -> f64) -> PaddedInverse {
        let rows = dims.div_ceil(ROWS) * ROWS;
        let mut values = vec![0.0; rows * dims];
        for l in 0..dims {
            for i in l..dims {
                values[l * rows + i] = at(i, l);
            }
        }
        PaddedInverse { values, dims, rows }
    }
}

/// `out[j] = ‖L⁻¹ cⱼ‖²` for the points `cⱼ` of `centred`, stored coordinate-major: `d` runs of
/// `out.len()` values, `out.len()` a multiple of [`POINTS`]. Run it as
/// `pulp::Arch::new().dispatch(TriangularNorms { … })`.
pub(super) struct TriangularNorms<'a> {
    pub(super) inverse: &'a PaddedInverse,
    pub(super) centred: &'a [f64],
    pub(super) out: &'a mut [f64],
}

impl pulp::WithSimd for TriangularNorms<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let (d, rows) = (self.inverse.dims, self.inverse.rows);
        let m = self.out.len();
        let inverse = &self.inverse.values;
        for j in (0..m).step_by(POINTS) {
            let mut q = [0.0f64; POINTS];
            for i0 in (0..rows).step_by(ROWS) {
                let mut y = [[0.0f64; POINTS]; ROWS];
                // Columns past the group's last row are zeros in all of its rows.
                for l in 0..(i0 + ROWS).min(d) {
                    let c: &[f64; POINTS] = self.centred[l * m + j..][..POINTS]
                        .try_into()
                        .expect("POINTS values");
                    let a: &[f64; ROWS] = inverse[l * rows + i0..][..ROWS]
                        .try_into()
                        .expect("ROWS values");
                    for r in 0..ROWS {
                        for p in 0..POINTS {
                            y[r][p] = a[r].mul_add(c[p], y[r][p]);
                        }
                    }
                }
                // The padding rows are zero and add +0 to a sum that is at least +0.
                for row in &y {
                    for p in 0..POINTS {
                        q[p] += row[p] * row[p];
                    }
                }
            }
            self.out[j..j + POINTS].copy_from_slice(&q);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng as _, SeedableRng as _};

    /// The scalar order: one fused multiply-add after another over `l`, then the rounded
    /// squares summed over `i`.
    fn scalar(inverse: &[f64], d: usize, point: &[f64]) -> f64 {
        let mut q = 0.0;
        for i in 0..d {
            let mut y = 0.0f64;
            for l in 0..d {
                y = inverse[i * d + l].mul_add(point[l], y);
            }
            q += y * y;
        }
        q
    }

    #[test]
    fn the_kernel_sums_in_the_scalar_order() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        for d in [1, 3, 4, 5, 8, 25, 26] {
            let m = 3 * POINTS;
            // Lower triangular, row-major for the reference.
            let inverse: Vec<f64> = (0..d * d)
                .map(|e| {
                    if e % d <= e / d {
                        rng.gen_range(-2.0..2.0)
                    } else {
                        0.0
                    }
                })
                .collect();
            let points: Vec<Vec<f64>> = (0..m)
                .map(|_| (0..d).map(|_| rng.gen_range(-5.0..5.0)).collect())
                .collect();
            let padded = PaddedInverse::new(d, |i, l| inverse[i * d + l]);
            let centred: Vec<f64> = (0..d * m).map(|e| points[e % m][e / m]).collect();
            let mut out = vec![f64::NAN; m];
            pulp::Arch::new().dispatch(TriangularNorms {
                inverse: &padded,
                centred: &centred,
                out: &mut out,
            });
            for (j, point) in points.iter().enumerate() {
                assert_eq!(out[j], scalar(&inverse, d, point), "d = {d}, point {j}");
            }
        }
    }
}
