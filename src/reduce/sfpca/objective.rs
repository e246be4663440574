//! Scaled FPCA (paper eq. 7): positive weights W that minimize the mean squared joint-position
//! error of the rank-p reconstruction `W⁻¹ V′ V′ᵀ W Y`, found by L-BFGS-B with an analytic
//! gradient (the derivative of the rank-p projection through the eigenvectors of `Z Zᵀ`, and
//! the adjoint of forward kinematics), instead of d + 1 PCA solves per finite-difference gradient.

use faer::Mat;
use glam::DVec3;
use pulp::WithSimd;
use rayon::prelude::*;

use crate::motion::{LaneFrames, features};
use crate::reduce::data::FunctionalSet;
use crate::reduce::error::ReduceError;
use crate::reduce::pca::coordinates;
use crate::reduce::spectrum::{
    EigenvectorForm, Spectrum, gram_lower, numerical_rank, spectrum_from_column_gram, thin_spectrum,
};

/// The eq. 7 objective on a fixed training set, with its analytic gradient.
pub struct SfpcaObjective<'a> {
    pub(super) set: &'a FunctionalSet,
    pub(super) dims: usize,
    /// Centered, unweighted coordinates `Lᵀ C − mean`, N × M.
    pub(super) a_bar: Mat<f64>,
    /// Mean coefficients (K × D).
    c_mean: Vec<f64>,
    /// L⁻¹, K × K row-major.
    pub(super) l_inv: Vec<f64>,
    /// FK positions of the functional data itself, per clip T × J.
    pub(super) targets: Vec<Vec<DVec3>>,
    /// The lower triangle of Āᵀ Ā (M × M) when N > M: the Gram matrix of Z = Ā W is
    /// W (Āᵀ Ā) W, O(M²) per evaluation instead of O(N M²).
    column_gram: Option<Mat<f64>>,
}

/// Builds the objective of `set` at `dims` components.
pub fn sfpca_objective(set: &FunctionalSet, dims: usize) -> SfpcaObjective<'_> {
    let (n, k, d) = (set.len(), set.basis_size(), set.dims);
    let lmat = set.gram_factor();
    let l: Vec<f64> = (0..k * k).map(|i| lmat[(i / k, i % k)]).collect();
    let ones = vec![1.0; d];
    let xs: Vec<Vec<f64>> = (0..n)
        .map(|i| coordinates(&l, k, d, set.clip(i), &ones))
        .collect();
    let m = k * d;
    let mean: Vec<f64> = (0..m)
        .map(|j| xs.iter().map(|x| x[j]).sum::<f64>() / n as f64)
        .collect();
    let a_bar = Mat::<f64>::from_fn(n, m, |i, j| xs[i][j] - mean[j]);
    let mut c_mean = vec![0.0; k * d];
    for i in 0..n {
        for (a, b) in c_mean.iter_mut().zip(set.clip(i)) {
            *a += b / n as f64;
        }
    }
    // L⁻¹ by forward substitution on the identity.
    let mut l_inv = vec![0.0; k * k];
    for col in 0..k {
        for row in 0..k {
            let mut s = if row == col { 1.0 } else { 0.0 };
            for c in 0..row {
                s -= l[row * k + c] * l_inv[c * k + col];
            }
            l_inv[row * k + col] = s / l[row * k + row];
        }
    }
    let targets = (0..n)
        .into_par_iter()
        .map(|i| features::clip_positions(&set.skeleton, &set.curves(i), set.frames()))
        .collect();
    let column_gram = (n > m).then(|| gram_lower(a_bar.transpose()));
    SfpcaObjective {
        set,
        dims,
        column_gram,
        a_bar,
        c_mean,
        l_inv,
        targets,
    }
}

impl SfpcaObjective<'_> {
    /// The objective (mean squared joint distance) and, when asked, its gradient in `w`.
    ///
    /// With Z = U Σ Vᵀ the thin SVD of the weighted coordinates (N × M, r = min(N, M)) and
    /// S = U_p U_pᵀ Z the rank-p reconstruction, the derivative of the eigenprojector U_p U_pᵀ
    /// of Z Zᵀ is written in that basis: the directions u_j (p ≤ j < r) through
    /// uⱼᵀ E u_i / (λ_i − λ_j), the null space of Z Zᵀ (when N > M) through the residual of
    /// E u_i off the range of U, divided by λ_i. No N × N matrix is formed, nor U when N > M
    /// (its products go through Z and V, [`crate::reduce::spectrum::LeftBasis`]): the cost per
    /// evaluation is O(M³) for the eigendecomposition of W (Āᵀ Ā) W (O(N² M) for that of
    /// Z Zᵀ when N ≤ M) and O(N M p) for the rest, linear in the clips.
    pub fn evaluate(
        &self,
        w: &[f64],
        gradient: bool,
    ) -> Result<(f64, Option<Vec<f64>>), ReduceError> {
        let n = self.set.len();
        let p = self.dims;
        let (z, spec) = self.spectrum(w)?;
        let r = spec.sigma.len();
        let up = spec.basis.leading(&z, p);
        let up = up.as_ref();
        let sp = spec.sv.subrows(0, p); // Σ_p V_pᵀ
        // Sᵀ = (U_p Σ_p V_pᵀ)ᵀ, M × N: each clip's reconstruction one contiguous column.
        let st = sp.transpose() * up.transpose();
        let (loss, per_clip) = self.clip_losses(&st, w, gradient);
        if !gradient {
            return Ok((loss, None));
        }
        let (g_st, mut grad) = self.reconstruction_gradient(&st, w, &per_clip);
        let g_s = g_st.transpose();
        // A = (E + Eᵀ) U_p with E = G_S Zᵀ: G_S (V_p Σ_p) + Z (G_Sᵀ U_p), N × p.
        let a = g_s * sp.transpose() + &z * (g_st.as_ref() * up);
        let c = spec.basis.transpose_times(&z, &a); // r × p
        let lambda: Vec<f64> = spec.sigma.iter().map(|v| v * v).collect();
        let top = lambda.first().copied().unwrap_or(0.0);
        let f_tilde = Mat::<f64>::from_fn(r, p, |j, i| {
            let gap = lambda[i] - lambda[j];
            if j >= p && gap > 1e-14 * top {
                c[(j, i)] / gap
            } else {
                0.0
            }
        });
        // Φ Z = (U F̃ + A_⊥ Λ_p⁻¹) Σ_p V_pᵀ and Φᵀ Z = U_p F̃ᵀ Σ Vᵀ = U_p (U F̃)ᵀ Z (A_⊥ ⟂ Z;
        // Σ Vᵀ = Uᵀ Z, up to the directions below the rank, where F̃ is zero).
        let u_f = spec.basis.times(&z, &f_tilde); // N × p
        let mut left = u_f.clone();
        if r < n {
            let residual = &a - spec.basis.times(&z, &c);
            for i in 0..p {
                if lambda[i] > 1e-14 * top {
                    let inv = 1.0 / lambda[i];
                    for row in 0..n {
                        left[(row, i)] += residual[(row, i)] * inv;
                    }
                }
            }
        }
        let g_z = up * (up.transpose() * g_s + u_f.transpose() * &z) + &left * sp;
        self.add_coordinate_gradient(&g_z, &mut grad);
        Ok((loss, Some(grad)))
    }

    /// With R = S W⁻¹ and `st` = Sᵀ (M × N): (dL/dS)ᵀ (M × N) and the explicit part of dL/dw,
    /// from each clip's dL/dR.
    pub(super) fn reconstruction_gradient(
        &self,
        st: &Mat<f64>,
        w: &[f64],
        per_clip: &[Vec<f64>],
    ) -> (Mat<f64>, Vec<f64>) {
        let (n, d) = (self.set.len(), self.set.dims);
        let m = self.a_bar.ncols();
        let scale = 1.0 / (n * self.set.frames() * self.set.skeleton.num_joints()) as f64;
        let mut grad = vec![0.0; d];
        let mut g_st = Mat::<f64>::zeros(m, n);
        for (i, g_r) in per_clip.iter().enumerate() {
            let column = g_st.col_as_slice_mut(i);
            for (j, ((o, g), s)) in column
                .iter_mut()
                .zip(g_r)
                .zip(st.col_as_slice(i))
                .enumerate()
            {
                let dd = j % d;
                *o = g * scale / w[dd];
                grad[dd] -= g * scale * s / (w[dd] * w[dd]);
            }
        }
        (g_st, grad)
    }

    /// Adds dL/dw through Z = Ā W given dL/dZ (N × M).
    pub(super) fn add_coordinate_gradient(&self, g_z: &Mat<f64>, grad: &mut [f64]) {
        let d = self.set.dims;
        for i in 0..g_z.nrows() {
            for j in 0..g_z.ncols() {
                grad[j % d] += g_z[(i, j)] * self.a_bar[(i, j)];
            }
        }
    }

    /// The loss at reconstruction S (given as `st` = Sᵀ, M × N, weighted coordinates) and,
    /// when asked, each clip's dL/dR (unscaled, in unweighted Gram coordinates).
    pub(super) fn clip_losses(
        &self,
        st: &Mat<f64>,
        w: &[f64],
        gradient: bool,
    ) -> (f64, Vec<Vec<f64>>) {
        let set = self.set;
        let n = set.len();
        let (t, nj) = (set.frames(), set.skeleton.num_joints());
        let scale = 1.0 / (n * t * nj) as f64;
        // Per clip: reconstruction, FK, loss and dLoss/dR, compiled for the CPU's vector
        // instructions (the same operations in the same order: the same bits).
        let per_clip: Vec<(f64, Vec<f64>)> = (0..n)
            .into_par_iter()
            .map(|i| {
                pulp::Arch::new().dispatch(ClipLoss {
                    objective: self,
                    st,
                    w,
                    clip: i,
                    gradient,
                })
            })
            .collect();
        let loss = per_clip.iter().map(|(l, _)| l).sum::<f64>() * scale;
        (loss, per_clip.into_iter().map(|(_, g)| g).collect())
    }

    /// dL/dR (unscaled) of one clip from its dL/dŶ: dL/dĈ = Bᵀ dL/dŶ, then dL/dR = L⁻¹ dL/dĈ.
    #[inline(always)]
    fn coordinate_gradient(&self, g_y: &[f64]) -> Vec<f64> {
        let set = self.set;
        let (k, d) = (set.basis_size(), set.dims);
        let mut g_c = vec![0.0; k * d];
        for (f, g_frame) in g_y.chunks_exact(d).enumerate() {
            for (kk, g_row) in g_c.chunks_exact_mut(d).enumerate() {
                let b = set.fitter.design[(f, kk)];
                if b == 0.0 {
                    continue;
                }
                for (o, g) in g_row.iter_mut().zip(g_frame) {
                    *o += b * g;
                }
            }
        }
        let mut g_r = vec![0.0; k * d];
        for (ll, r_row) in g_r.chunks_exact_mut(d).enumerate() {
            for (kk, c_row) in g_c.chunks_exact(d).enumerate().take(ll + 1) {
                let f = self.l_inv[ll * k + kk];
                for (o, c) in r_row.iter_mut().zip(c_row) {
                    *o += f * c;
                }
            }
        }
        g_r
    }

    /// The mean joint distance (not squared) of the reconstruction at weights `w`: the
    /// *euclidean_error* of the training clips.
    pub fn mean_distance(&self, w: &[f64]) -> Result<f64, ReduceError> {
        let set = self.set;
        let (n, d) = (set.len(), set.dims);
        let (t, nj) = (set.frames(), set.skeleton.num_joints());
        let st = self.reconstruction(w)?;
        let total: f64 = (0..n)
            .into_par_iter()
            .map(|i| {
                let y_hat = self.reconstructed_curves(&st, i, w);
                let mut p = vec![DVec3::ZERO; nj];
                let mut sum = 0.0;
                for f in 0..t {
                    features::frame_positions(&set.skeleton, &y_hat[f * d..(f + 1) * d], &mut p);
                    let target = &self.targets[i][f * nj..(f + 1) * nj];
                    sum += p
                        .iter()
                        .zip(target)
                        .map(|(a, b)| a.distance(*b))
                        .sum::<f64>();
                }
                sum
            })
            .sum();
        Ok(total / (n * t * nj) as f64)
    }

    /// Weighted coordinates `Z` and their thin SVD, after checking the rank.
    pub(super) fn spectrum(&self, w: &[f64]) -> Result<(Mat<f64>, Spectrum), ReduceError> {
        let (n, k, d) = (self.set.len(), self.set.basis_size(), self.set.dims);
        let mut z = self.a_bar.clone();
        for j in 0..k * d {
            let f = w[j % d];
            z.col_as_slice_mut(j).iter_mut().for_each(|v| *v *= f);
        }
        let spec = match &self.column_gram {
            Some(g) => {
                let m = k * d;
                let scaled = Mat::<f64>::from_fn(m, m, |i, j| {
                    if i >= j {
                        g[(i, j)] * w[i % d] * w[j % d]
                    } else {
                        0.0
                    }
                });
                spectrum_from_column_gram(&z, &scaled, self.dims, EigenvectorForm::Tridiagonal)?
            }
            None => thin_spectrum(&z, self.dims, EigenvectorForm::Tridiagonal)?,
        };
        let lambda: Vec<f64> = spec.sigma.iter().map(|v| v * v).collect();
        let rank = numerical_rank(&lambda);
        if self.dims > rank {
            return Err(ReduceError::TooManyDims {
                dims: self.dims,
                clips: n,
                rank,
            });
        }
        Ok((z, spec))
    }

    /// The rank-p reconstruction `S = U_p Σ_p V_pᵀ` at weights `w`, transposed (M × N).
    fn reconstruction(&self, w: &[f64]) -> Result<Mat<f64>, ReduceError> {
        let (z, spec) = self.spectrum(w)?;
        let p = self.dims;
        Ok(spec.sv.subrows(0, p).transpose() * spec.basis.leading(&z, p).transpose())
    }

    /// Clip `i`'s reconstructed curves (T × D) from its projected coordinates (eq. 6), column
    /// `i` of `st` = Sᵀ.
    #[inline(always)]
    pub(super) fn reconstructed_curves(&self, st: &Mat<f64>, i: usize, w: &[f64]) -> Vec<f64> {
        let (k, d) = (self.set.basis_size(), self.set.dims);
        let s = st.col_as_slice(i);
        let mut c_hat = self.c_mean.clone();
        for (kk, c_row) in c_hat.chunks_exact_mut(d).enumerate() {
            for (ll, s_row) in s.chunks_exact(d).enumerate().skip(kk) {
                let f = self.l_inv[ll * k + kk];
                if f == 0.0 {
                    continue;
                }
                for ((o, sv), wv) in c_row.iter_mut().zip(s_row).zip(w) {
                    *o += f * sv / wv;
                }
            }
        }
        self.set.fitter.evaluate(&c_hat, d)
    }
}

/// One clip's loss and, when asked, its dL/dR ([`SfpcaObjective::clip_losses`]), as one `pulp`
/// operation so that the reconstruction and the gradient's loops use the wide vectors too.
struct ClipLoss<'a, 'b> {
    objective: &'a SfpcaObjective<'b>,
    st: &'a Mat<f64>,
    w: &'a [f64],
    clip: usize,
    gradient: bool,
}

impl WithSimd for ClipLoss<'_, '_> {
    type Output = (f64, Vec<f64>);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> (f64, Vec<f64>) {
        let o = self.objective;
        let set = o.set;
        let y_hat = o.reconstructed_curves(self.st, self.clip, self.w);
        let mut g_y = vec![0.0; set.frames() * set.dims];
        // Four frames at a time, bit-identical to frame_error.
        let loss = LaneFrames {
            skeleton: &set.skeleton,
            frames: &y_hat,
            targets: &o.targets[self.clip],
            grad: self.gradient.then_some(&mut g_y[..]),
        }
        .with_simd(simd);
        if !self.gradient {
            return (loss, Vec::new());
        }
        (loss, o.coordinate_gradient(&g_y))
    }
}
