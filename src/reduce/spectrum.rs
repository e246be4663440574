//! The thin SVD of (weighted, centred) coordinates Z = U Σ Vᵀ, from the eigendecomposition of
//! the smaller of its two Gram matrices, and the products with U and V that FPCA and the
//! SFPCA gradient need.
//!
//! SFPCA asks for Uᵀ A and U F on blocks of p columns only. Its eigenvectors can therefore
//! stay in the form the symmetric eigensolver finds them, G = Q T Qᵀ with the eigenvectors S
//! of the tridiagonal T ([`EigenvectorForm::Tridiagonal`]): V = Q S is never formed, and the
//! back-transformation by Q (about 2 n³ flops, a third of the eigendecomposition) is applied
//! to p columns at a time instead.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors, SelfAdjointEvdParams};
use faer::linalg::householder;
use faer::{Conj, Mat, Side, Spec};

use super::error::ReduceError;

/// The lower triangle (diagonal included) of `A Aᵀ`, the rest zero: what
/// `self_adjoint_eigen(Side::Lower)` reads, for half the products of the full Gram matrix.
pub(super) fn gram_lower(a: faer::MatRef<'_, f64>) -> Mat<f64> {
    use faer::linalg::matmul::triangular::{BlockStructure, matmul};
    let mut h = Mat::<f64>::zeros(a.nrows(), a.nrows());
    matmul(
        h.as_mut(),
        BlockStructure::TriangularLower,
        faer::Accum::Replace,
        a,
        BlockStructure::Rectangular,
        a.transpose(),
        BlockStructure::Rectangular,
        1.0,
        faer::get_global_parallelism(),
    );
    h
}

/// Eigenvectors (N × N, columns) and eigenvalues of `Z Zᵀ`, largest first (the dense SFPCA
/// gradient's test oracle).
#[cfg(test)]
pub(super) fn top_eigen(z: &Mat<f64>) -> Result<(Mat<f64>, Vec<f64>), ReduceError> {
    let h = gram_lower(z.as_ref());
    let eig = h
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| ReduceError::Eigen)?;
    let n = h.nrows();
    let s = eig.S().column_vector();
    let u = eig.U();
    let lambda: Vec<f64> = (0..n).rev().map(|i| s[i].max(0.0)).collect();
    let q = Mat::<f64>::from_fn(n, n, |i, j| u[(i, n - 1 - j)]);
    Ok((q, lambda))
}

/// Number of eigenvalues above 1e-12 of the largest (the dimensions the clips really span).
pub fn numerical_rank(lambda: &[f64]) -> usize {
    let top = lambda.first().copied().unwrap_or(0.0).max(1e-300);
    lambda.iter().filter(|&&v| v > 1e-12 * top).count()
}

/// How a symmetric eigendecomposition keeps its eigenvectors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigenvectorForm {
    /// Formed, n × n (what FPCA's fitted directions are read from).
    Dense,
    /// As Q and the tridiagonal's eigenvectors S ([`TridiagonalEigen`]).
    Tridiagonal,
}

/// The eigenvectors of a symmetric n × n matrix, columns in decreasing order of eigenvalue.
pub enum Eigenvectors {
    Dense(Mat<f64>),
    Tridiagonal(TridiagonalEigen),
}

/// Eigenvectors kept as Q S, with G = Q T Qᵀ the tridiagonalization (Q a sequence of blocked
/// Householder reflections) and S the eigenvectors of the tridiagonal T.
pub struct TridiagonalEigen {
    /// The tridiagonalized matrix: below its subdiagonal, the Householder vectors of Q.
    reflectors: Mat<f64>,
    /// The Householder block factors of Q.
    factors: Mat<f64>,
    /// Eigenvectors of T, columns in decreasing order of eigenvalue.
    s: Mat<f64>,
}

impl TridiagonalEigen {
    /// `x ← Q x` (`transpose`: `x ← Qᵀ x`) for x with n rows.
    fn apply(&self, x: &mut Mat<f64>, transpose: bool) {
        let n = self.s.nrows();
        if n < 2 {
            return;
        }
        let par = faer::get_global_parallelism();
        let bs = self.factors.nrows();
        let basis = self.reflectors.submatrix(1, 0, n - 1, n - 1);
        let cols = x.ncols();
        let rows = x.as_mut().subrows_mut(1, n - 1);
        // Q and Qᵀ take the same arguments and the same scratch.
        let apply = if transpose {
            householder::apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj::<
                f64,
            >
        } else {
            householder::apply_block_householder_sequence_on_the_left_in_place_with_conj::<f64>
        };
        let mut buf = MemBuffer::new(
            householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
                n - 1,
                bs,
                cols,
            )
            .or(
                householder::apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<
                    f64,
                >(n - 1, bs, cols),
            ),
        );
        apply(
            basis,
            self.factors.as_ref(),
            Conj::No,
            rows,
            par,
            MemStack::new(&mut buf),
        );
    }
}

impl Eigenvectors {
    /// The leading `p` eigenvectors (n × p).
    pub fn leading(&self, p: usize) -> Mat<f64> {
        match self {
            Eigenvectors::Dense(v) => v.subcols(0, p).to_owned(),
            Eigenvectors::Tridiagonal(t) => {
                let mut x = t.s.subcols(0, p).to_owned();
                t.apply(&mut x, false);
                x
            }
        }
    }

    /// Vᵀ y for y with n rows.
    pub fn transpose_times(&self, y: &Mat<f64>) -> Mat<f64> {
        match self {
            Eigenvectors::Dense(v) => v.transpose() * y,
            Eigenvectors::Tridiagonal(t) => {
                let mut x = y.clone();
                t.apply(&mut x, true);
                t.s.transpose() * x
            }
        }
    }

    /// V x for x with n rows.
    pub fn times(&self, x: &Mat<f64>) -> Mat<f64> {
        match self {
            Eigenvectors::Dense(v) => v * x,
            Eigenvectors::Tridiagonal(t) => {
                let mut y = &t.s * x;
                t.apply(&mut y, false);
                y
            }
        }
    }
}

/// Eigenvalues (decreasing, clamped at zero) and eigenvectors of the symmetric matrix whose
/// lower triangle is `g`.
fn symmetric_eigen(
    g: &Mat<f64>,
    form: EigenvectorForm,
) -> Result<(Vec<f64>, Eigenvectors), ReduceError> {
    let n = g.nrows();
    if form == EigenvectorForm::Dense || n < 2 {
        let eig = g
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| ReduceError::Eigen)?;
        let s = eig.S().column_vector();
        let vecs = eig.U();
        let lambda = (0..n).rev().map(|i| s[i].max(0.0)).collect();
        let v = Mat::<f64>::from_fn(n, n, |i, j| vecs[(i, n - 1 - j)]);
        return Ok((lambda, Eigenvectors::Dense(v)));
    }
    // What `self_adjoint_eigen` does, without its last step (applying Q to S).
    let par = faer::get_global_parallelism();
    let params: Spec<SelfAdjointEvdParams, f64> = Default::default();
    let mut buf = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        par,
        params,
    ));
    let stack = MemStack::new(&mut buf);
    let mut reflectors = g.clone();
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n, n);
    let mut factors = Mat::<f64>::zeros(bs, n - 1);
    evd::tridiag::tridiag_in_place(
        reflectors.as_mut(),
        factors.as_mut(),
        par,
        stack,
        params.config.tridiag.into(),
    );
    let diag = faer::Col::<f64>::from_fn(n, |i| reflectors[(i, i)]);
    let subdiag = faer::Col::<f64>::from_fn(n, |i| {
        if i + 1 < n {
            reflectors[(i + 1, i)]
        } else {
            0.0
        }
    });
    let mut values = faer::Col::<f64>::zeros(n);
    let mut s = Mat::<f64>::zeros(n, n);
    evd::tridiagonal_self_adjoint_evd(
        diag.as_diagonal(),
        subdiag.as_diagonal(),
        values.as_diagonal_mut(),
        Some(s.as_mut()),
        par,
        stack,
        params,
    )
    .map_err(|_| ReduceError::Eigen)?;
    let lambda = (0..n).rev().map(|i| values[i].max(0.0)).collect();
    let s = Mat::<f64>::from_fn(n, n, |i, j| s[(i, n - 1 - j)]);
    Ok((
        lambda,
        Eigenvectors::Tridiagonal(TridiagonalEigen {
            reflectors,
            factors,
            s,
        }),
    ))
}

/// The thin SVD Z = U Σ Vᵀ (N × M, r = min(N, M)): U (N × r, through [`LeftBasis`]), Σ in
/// decreasing order and the leading rows of Σ Vᵀ = Uᵀ Z (q × M, q the rows asked for).
/// Columns of U whose singular value is below the numerical rank ([`numerical_rank`]) are
/// zero when N > M: those directions then count as the null space of Z Zᵀ.
pub struct Spectrum {
    pub basis: LeftBasis,
    pub sigma: Vec<f64>,
    pub sv: Mat<f64>,
}

/// The left singular vectors U of a [`Spectrum`].
pub enum LeftBasis {
    /// U: the eigenvectors of Z Zᵀ, when N ≤ M.
    Explicit(Eigenvectors),
    /// U = Z V Σ⁺ when N > M, never formed: V (M × M) are the eigenvectors of Zᵀ Z and
    /// `inv_sigma` holds 1 / σ_j, zero below the numerical rank. Products with U go through
    /// Z and V, O(N M q) for q columns, instead of the O(N M²) of forming U.
    Factored {
        v: Eigenvectors,
        inv_sigma: Vec<f64>,
    },
}

impl LeftBasis {
    /// The leading `p` columns U_p (N × p) of `z`'s left singular vectors.
    pub fn leading(&self, z: &Mat<f64>, p: usize) -> Mat<f64> {
        match self {
            LeftBasis::Explicit(u) => u.leading(p),
            LeftBasis::Factored { v, inv_sigma } => {
                let mut up = z * v.leading(p);
                for (j, f) in inv_sigma.iter().take(p).enumerate() {
                    up.col_mut(j).iter_mut().for_each(|x| *x *= f);
                }
                up
            }
        }
    }

    /// Uᵀ a (r × q) for `a` (N × q).
    pub fn transpose_times(&self, z: &Mat<f64>, a: &Mat<f64>) -> Mat<f64> {
        match self {
            LeftBasis::Explicit(u) => u.transpose_times(a),
            LeftBasis::Factored { v, inv_sigma } => {
                let mut c = v.transpose_times(&(z.transpose() * a));
                for (i, f) in inv_sigma.iter().enumerate() {
                    c.row_mut(i).iter_mut().for_each(|x| *x *= f);
                }
                c
            }
        }
    }

    /// U f (N × q) for `f` (r × q).
    pub fn times(&self, z: &Mat<f64>, f: &Mat<f64>) -> Mat<f64> {
        match self {
            LeftBasis::Explicit(u) => u.times(f),
            LeftBasis::Factored { v, inv_sigma } => {
                let scaled =
                    Mat::<f64>::from_fn(f.nrows(), f.ncols(), |i, j| f[(i, j)] * inv_sigma[i]);
                z * v.times(&scaled)
            }
        }
    }
}

/// [`Spectrum`] from the eigendecomposition of the smaller Gram matrix: Z Zᵀ (N × N) when
/// N ≤ M, else Zᵀ Z (M × M) with U = Z V Σ⁻¹ left unformed ([`LeftBasis::Factored`]). The
/// cost is O(min(N, M)² max(N, M)): linear in the clips once they outnumber the coordinates.
/// Only the first `rows` rows of Σ Vᵀ are formed: `Uᵀ Z` in full would cost as much again as
/// the Gram matrix when N ≤ M.
pub fn thin_spectrum(
    z: &Mat<f64>,
    rows: usize,
    form: EigenvectorForm,
) -> Result<Spectrum, ReduceError> {
    let (n, m) = (z.nrows(), z.ncols());
    if n > m {
        return spectrum_from_column_gram(z, &gram_lower(z.transpose()), rows, form);
    }
    let (lambda, u) = symmetric_eigen(&gram_lower(z.as_ref()), form)?;
    let rows = rows.min(n);
    // The dense form reads its columns in place, as before this type existed: FPCA's
    // directions keep their bits.
    let sv = match &u {
        Eigenvectors::Dense(u) => u.subcols(0, rows).transpose() * z,
        Eigenvectors::Tridiagonal(_) => u.leading(rows).transpose() * z,
    };
    Ok(Spectrum {
        basis: LeftBasis::Explicit(u),
        sigma: lambda.iter().map(|l| l.sqrt()).collect(),
        sv,
    })
}

/// [`thin_spectrum`] of `z` (N × M, N > M) from the lower triangle of its column Gram matrix
/// Zᵀ Z (M × M), given: SFPCA scales one fixed Gram matrix instead of forming it again.
pub(super) fn spectrum_from_column_gram(
    z: &Mat<f64>,
    g: &Mat<f64>,
    rows: usize,
    form: EigenvectorForm,
) -> Result<Spectrum, ReduceError> {
    let m = z.ncols();
    let (lambda, v) = symmetric_eigen(g, form)?;
    let rank = numerical_rank(&lambda);
    let sigma: Vec<f64> = lambda.iter().map(|l| l.sqrt()).collect();
    let inv_sigma = sigma
        .iter()
        .enumerate()
        .map(|(j, sj)| if j < rank { 1.0 / sj } else { 0.0 })
        .collect();
    let rows = rows.min(m);
    let leading = v.leading(rows);
    let sv = Mat::<f64>::from_fn(rows, m, |i, j| sigma[i] * leading[(j, i)]);
    Ok(Spectrum {
        basis: LeftBasis::Factored { v, inv_sigma },
        sigma,
        sv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible N × M matrix of uniform entries in [−0.5, 0.5).
    fn matrix(n: usize, m: usize, seed: u64) -> Mat<f64> {
        let mut s = seed;
        Mat::<f64>::from_fn(n, m, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
    }

    fn max_abs_difference(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
        let mut worst = 0.0f64;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                worst = worst.max((a[(i, j)] - b[(i, j)]).abs());
            }
        }
        worst
    }

    /// Eigenvectors kept as Q S give the dense form's products: the leading columns, Vᵀ y and
    /// V x, up to each eigenvector's sign, and the same eigenvalues; and the thin spectra
    /// agree in both shapes (N ≤ M: U explicit, N > M: U = Z V Σ⁺).
    #[test]
    fn the_tridiagonal_form_gives_the_dense_products() {
        for (n, m) in [(40, 90), (90, 40), (2, 5), (130, 7)] {
            let z = matrix(n, m, (n * 1000 + m) as u64);
            let p = 3.min(n.min(m));
            let dense = thin_spectrum(&z, p, EigenvectorForm::Dense).unwrap();
            let tri = thin_spectrum(&z, p, EigenvectorForm::Tridiagonal).unwrap();
            let top = dense.sigma[0];
            for (a, b) in dense.sigma.iter().zip(&tri.sigma) {
                assert!((a - b).abs() <= 1e-12 * top, "{n} × {m}: σ {a} vs {b}");
            }
            // Signs: those of the leading columns of U, applied to every product below.
            let (u_dense, u_tri) = (dense.basis.leading(&z, p), tri.basis.leading(&z, p));
            let sign: Vec<f64> = (0..p)
                .map(|j| {
                    let dot: f64 = (0..n).map(|i| u_dense[(i, j)] * u_tri[(i, j)]).sum();
                    assert!(dot.abs() > 1.0 - 1e-9, "{n} × {m}: column {j}: {dot}");
                    dot.signum()
                })
                .collect();
            let signed = |x: &Mat<f64>| {
                Mat::<f64>::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)] * sign[j])
            };
            assert!(max_abs_difference(&u_dense, &signed(&u_tri)) < 1e-10);
            let sv_tri = Mat::<f64>::from_fn(p, m, |i, j| tri.sv[(i, j)] * sign[i]);
            assert!(max_abs_difference(&dense.sv, &sv_tri) < 1e-10 * top);
            // U (Uᵀ a), the projection of a onto the range of U, depends on every column of
            // U (the trailing ones are defined only up to rotations within clusters of
            // eigenvalues, so they are not compared one by one).
            let a = matrix(n, 2, 7);
            let project = |s: &Spectrum| s.basis.times(&z, &s.basis.transpose_times(&z, &a));
            assert!(
                max_abs_difference(&project(&dense), &project(&tri)) < 1e-10,
                "{n} × {m}: projections differ"
            );
            let c_dense = dense.basis.transpose_times(&z, &a);
            let c_tri = tri.basis.transpose_times(&z, &a);
            for i in 0..p {
                for j in 0..2 {
                    assert!((c_dense[(i, j)] - sign[i] * c_tri[(i, j)]).abs() < 1e-10);
                }
            }
        }
    }
}
