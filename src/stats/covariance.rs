//! A mixture component's covariance and its Cholesky factor, in one value: the factor is
//! computed (by faer's `llt`) when the covariance is made, and neither can change alone, so
//! the densities, draws and gradients that use the factor always describe the covariance that
//! is stored and written to model files.

use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{MatMut, MatRef, Par, Side};

/// A symmetric positive-definite `d × d` covariance `Σ = L Lᵀ` with its lower factor `L`.
#[derive(Clone, Debug, PartialEq)]
pub struct Covariance {
    dims: usize,
    /// Row-major `d × d`.
    matrix: Vec<f64>,
    /// Row-major lower-triangular `L`, zeros above the diagonal.
    factor: Vec<f64>,
}

impl Covariance {
    /// Factors `matrix` (row-major `d × d`, symmetric); `None` when it has another size, is not
    /// positive definite or its factor is not finite.
    pub fn new(matrix: Vec<f64>, dims: usize) -> Option<Covariance> {
        if dims == 0 || matrix.len() != dims * dims || matrix.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let llt = MatRef::from_row_major_slice(&matrix, dims, dims)
            .llt(Side::Lower)
            .ok()?;
        let l = llt.L();
        let mut factor = vec![0.0; dims * dims];
        for i in 0..dims {
            for j in 0..=i {
                factor[i * dims + j] = l[(i, j)];
            }
        }
        // A pivot that rounds to zero or overflows leaves a factor that cannot be solved with.
        if (0..dims).any(|i| {
            let p = factor[i * dims + i];
            !(p.is_finite() && p > 0.0)
        }) || factor.iter().any(|v| !v.is_finite())
        {
            return None;
        }
        Some(Covariance {
            dims,
            matrix,
            factor,
        })
    }

    pub fn dims(&self) -> usize {
        self.dims
    }

    /// The covariance, row-major `d × d`.
    pub fn matrix(&self) -> &[f64] {
        &self.matrix
    }

    /// The lower Cholesky factor `L`, row-major `d × d`.
    pub fn factor(&self) -> &[f64] {
        &self.factor
    }

    /// `L` as a faer view.
    pub fn factor_ref(&self) -> MatRef<'_, f64> {
        MatRef::from_row_major_slice(&self.factor, self.dims, self.dims)
    }

    /// `½ log |Σ| = Σ_i log L_ii`.
    pub fn half_log_det(&self) -> f64 {
        (0..self.dims)
            .map(|i| self.factor[i * self.dims + i].ln())
            .sum()
    }

    /// `L⁻¹ b` in place (the whitened vector: its squared norm is the Mahalanobis distance).
    pub fn whiten(&self, b: &mut [f64]) {
        solve_lower_triangular_in_place(self.factor_ref(), column(b), Par::Seq);
    }

    /// `Σ⁻¹ b = L⁻ᵀ L⁻¹ b` in place.
    pub fn solve(&self, b: &mut [f64]) {
        let l = self.factor_ref();
        solve_lower_triangular_in_place(l, column(b), Par::Seq);
        solve_upper_triangular_in_place(l.transpose(), column(b), Par::Seq);
    }

    /// `y = L z` (a standard normal `z` becomes a draw of covariance `Σ`).
    pub fn color(&self, z: &[f64], y: &mut [f64]) {
        let d = self.dims;
        for (i, yi) in y.iter_mut().enumerate().take(d) {
            *yi = (0..=i).map(|k| self.factor[i * d + k] * z[k]).sum();
        }
    }
}

fn column(b: &mut [f64]) -> MatMut<'_, f64> {
    let n = b.len();
    MatMut::from_column_major_slice_mut(b, n, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_solves_and_colors() {
        let a = vec![4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let c = Covariance::new(a.clone(), 3).unwrap();
        // L Lᵀ = Σ.
        let l = c.factor();
        for i in 0..3 {
            for j in 0..3 {
                let llt: f64 = (0..3).map(|k| l[i * 3 + k] * l[j * 3 + k]).sum();
                assert!((llt - a[i * 3 + j]).abs() < 1e-12);
            }
            for j in i + 1..3 {
                assert_eq!(l[i * 3 + j], 0.0);
            }
        }
        let mut b = [1.0, -2.0, 0.5];
        let orig = b;
        c.solve(&mut b);
        for i in 0..3 {
            let ax: f64 = (0..3).map(|j| a[i * 3 + j] * b[j]).sum();
            assert!((ax - orig[i]).abs() < 1e-12);
        }
        // ‖L⁻¹ b‖² = bᵀ Σ⁻¹ b, and L (L⁻¹ b) = b.
        let mut w = orig;
        c.whiten(&mut w);
        let q: f64 = w.iter().map(|v| v * v).sum();
        let direct: f64 = orig.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((q - direct).abs() < 1e-12);
        let mut back = [0.0; 3];
        c.color(&w, &mut back);
        for (x, y) in back.iter().zip(orig) {
            assert!((x - y).abs() < 1e-12);
        }
        let det = 4.0 * (5.0 * 3.0 - 1.0) - 2.0 * (2.0 * 3.0 - 0.4) + 0.4 * (2.0 - 5.0 * 0.4);
        assert!((c.half_log_det() - 0.5 * f64::ln(det)).abs() < 1e-12);
    }

    #[test]
    fn what_is_not_positive_definite_is_refused() {
        assert!(Covariance::new(vec![1.0, 2.0, 2.0, 1.0], 2).is_none());
        assert!(Covariance::new(vec![1.0, 0.0, 0.0], 2).is_none());
        assert!(Covariance::new(vec![f64::NAN, 0.0, 0.0, 1.0], 2).is_none());
        assert!(Covariance::new(vec![0.0], 1).is_none());
    }
}
