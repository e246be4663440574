//! Weighted functional PCA: the common core of every method.

use faer::Mat;

use super::data::FunctionalSet;
use super::error::{InvalidReduction, ReduceError};
use super::sfpca::SfpcaReport;
use super::spectrum::{EigenvectorForm, numerical_rank, thin_spectrum};
use super::{Method, WeightSource};

/// A fitted linear reduction: weights, mean and principal components in weighted coordinates
/// (eq. 6). Built by [`super::ReductionParams::fit`]; read through its accessors.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reduction {
    method: Method,
    /// One positive weight per feature dimension (D).
    weights: Vec<f64>,
    /// Where the weights came from.
    weight_source: WeightSource,
    basis_size: usize,
    feature_dims: usize,
    /// Lower Cholesky factor of the Gram matrix, K × K row-major (identity for plain PCA).
    gram_factor: Vec<f64>,
    /// Mean of the coordinates (M = K · D).
    mean: Vec<f64>,
    /// Principal directions, p vectors of length M (orthonormal).
    components: Vec<Vec<f64>>,
    /// Variance of the scores along each kept component.
    variances: Vec<f64>,
    /// Total variance of the coordinates (for explained-variance ratios).
    total_variance: f64,
    /// What the SFPCA optimizer did (SFPCA only).
    sfpca: Option<SfpcaReport>,
}

/// Row-major K × K copy of a faer matrix.
fn to_rows(m: &Mat<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| m[(i, j)])
        .collect()
}

/// The weights a method starts from: ones, or the normalization weights.
pub fn method_weights(set: &FunctionalSet, method: Method) -> Vec<f64> {
    match method {
        Method::Nfpca => normalization_weights(set),
        _ => vec![1.0; set.dims],
    }
}

/// Normalized FPCA's weights: the reciprocal standard deviation of each feature dimension's
/// coefficients, pooled over clips and basis functions.
pub fn normalization_weights(set: &FunctionalSet) -> Vec<f64> {
    set.pooled_std().iter().map(|s| 1.0 / s.max(1e-8)).collect()
}

/// Coordinates `Lᵀ C W` of one clip (index l · D + d).
pub fn coordinates(
    l: &[f64],
    k: usize,
    d: usize,
    coefficients: &[f64],
    weights: &[f64],
) -> Vec<f64> {
    let mut x = vec![0.0; k * d];
    // (Lᵀ C)[l, :] = Σ_k L[k, l] C[k, :]
    for kk in 0..k {
        for ll in 0..=kk {
            let f = l[kk * k + ll];
            if f == 0.0 {
                continue;
            }
            for dd in 0..d {
                x[ll * d + dd] += f * coefficients[kk * d + dd];
            }
        }
    }
    for (i, v) in x.iter_mut().enumerate() {
        *v *= weights[i % d];
    }
    x
}

impl Reduction {
    /// Fits `dims` components with the given method's fixed weights (FPCA, plain PCA, NFPCA).
    pub(crate) fn fit_fixed(
        set: &FunctionalSet,
        method: Method,
        dims: usize,
    ) -> Result<Reduction, ReduceError> {
        let weights = method_weights(set, method);
        Self::fit_weighted(set, method, weights, WeightSource::Fixed, dims)
    }

    /// Fits with explicit weights.
    pub(crate) fn fit_weighted(
        set: &FunctionalSet,
        method: Method,
        weights: Vec<f64>,
        weight_source: WeightSource,
        dims: usize,
    ) -> Result<Reduction, ReduceError> {
        let (n, k, d) = (set.len(), set.basis_size(), set.dims);
        if n < 2 {
            return Err(ReduceError::TooFewClips(n));
        }
        if dims == 0 {
            return Err(ReduceError::ZeroDims);
        }
        if weights.len() != d {
            return Err(ReduceError::WeightCount(weights.len(), d));
        }
        if weights.iter().any(|w| !w.is_finite() || *w <= 0.0) {
            return Err(ReduceError::BadWeights);
        }
        let l = if method == Method::Pca {
            to_rows(&Mat::<f64>::identity(k, k))
        } else {
            to_rows(&set.gram_factor())
        };
        let m = k * d;
        let xs: Vec<Vec<f64>> = (0..n)
            .map(|i| coordinates(&l, k, d, set.clip(i), &weights))
            .collect();
        let mut mean = vec![0.0; m];
        for x in &xs {
            for (a, b) in mean.iter_mut().zip(x) {
                *a += b / n as f64;
            }
        }
        let z = Mat::<f64>::from_fn(n, m, |i, j| xs[i][j] - mean[j]);
        // The thin SVD Z = U Σ Vᵀ from the smaller Gram matrix (cost linear in the clips).
        let spec = thin_spectrum(&z, dims, EigenvectorForm::Dense)?;
        let lambda: Vec<f64> = spec.sigma.iter().map(|s| s * s).collect();
        let rank = numerical_rank(&lambda);
        if dims > rank {
            return Err(ReduceError::TooManyDims {
                dims,
                clips: n,
                rank,
            });
        }
        // V_p = (Σ Vᵀ)_p / σ_p
        let components = (0..dims)
            .map(|c| (0..m).map(|j| spec.sv[(c, j)] / spec.sigma[c]).collect())
            .collect();
        let denom = (n - 1) as f64;
        Ok(Reduction {
            method,
            weights,
            weight_source,
            basis_size: k,
            feature_dims: d,
            gram_factor: l,
            mean,
            components,
            variances: lambda[..dims].iter().map(|v| v / denom).collect(),
            total_variance: lambda.iter().sum::<f64>() / denom,
            sfpca: None,
        })
    }

    /// Checks that every field is consistent and finite (a decoded file is never trusted):
    /// `k` basis functions and `d` feature dimensions expected.
    pub fn validate(&self, k: usize, d: usize) -> Result<(), InvalidReduction> {
        let m = k * d;
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if self.basis_size != k || self.feature_dims != d {
            return Err(InvalidReduction::Sizes {
                basis_size: self.basis_size,
                feature_dims: self.feature_dims,
                k,
                d,
            });
        }
        if self.weights.len() != d || self.weights.iter().any(|w| !w.is_finite() || *w <= 0.0) {
            return Err(InvalidReduction::Weights);
        }
        if self.gram_factor.len() != k * k
            || !finite(&self.gram_factor)
            || (0..k).any(|i| self.gram_factor[i * k + i] <= 0.0)
        {
            return Err(InvalidReduction::GramFactor);
        }
        if self.mean.len() != m || !finite(&self.mean) {
            return Err(InvalidReduction::Mean);
        }
        if self.components.is_empty() || self.components.iter().any(|c| c.len() != m || !finite(c))
        {
            return Err(InvalidReduction::Components);
        }
        if self.variances.len() != self.components.len()
            || self.variances.iter().any(|v| !v.is_finite() || *v < 0.0)
            || !self.total_variance.is_finite()
        {
            return Err(InvalidReduction::Variances);
        }
        Ok(())
    }

    /// Attaches the optimizer's report (SFPCA).
    pub(crate) fn with_report(mut self, report: SfpcaReport) -> Reduction {
        self.sfpca = Some(report);
        self
    }

    pub fn method(&self) -> Method {
        self.method
    }

    /// The feature weights `w` (one per feature dimension; ones for FPCA and plain PCA).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Where the weights came from: `Fixed` for FPCA, NFPCA and PCA; for SFPCA the eq. 7
    /// optimum, or (best-of selection only) the start point it kept.
    pub fn weight_source(&self) -> WeightSource {
        self.weight_source
    }

    /// The SFPCA optimizer's report (SFPCA only).
    pub fn sfpca_report(&self) -> Option<&SfpcaReport> {
        self.sfpca.as_ref()
    }

    /// Latent dimensions p.
    pub fn dims(&self) -> usize {
        self.components.len()
    }

    /// Feature dimensions D (3 + 4 J).
    pub fn feature_dims(&self) -> usize {
        self.feature_dims
    }

    /// B-spline basis size K.
    pub fn basis_size(&self) -> usize {
        self.basis_size
    }

    /// Variance of the training scores along each kept component.
    pub fn variances(&self) -> &[f64] {
        &self.variances
    }

    /// Fraction of the total variance each component explains.
    pub fn explained_variance_ratio(&self) -> Vec<f64> {
        self.variances
            .iter()
            .map(|v| v / self.total_variance.max(1e-300))
            .collect()
    }

    /// Latent scores of a clip's coefficients (K × D).
    pub fn project(&self, coefficients: &[f64]) -> Vec<f64> {
        let x = coordinates(
            &self.gram_factor,
            self.basis_size,
            self.feature_dims,
            coefficients,
            &self.weights,
        );
        self.components
            .iter()
            .map(|v| {
                v.iter()
                    .zip(&x)
                    .zip(&self.mean)
                    .map(|((a, b), m)| a * (b - m))
                    .sum()
            })
            .collect()
    }

    /// Coefficients (K × D) from latent scores: `L⁻ᵀ (μ + V s) W⁻¹`.
    pub fn back_project(&self, scores: &[f64]) -> Vec<f64> {
        let (k, d) = (self.basis_size, self.feature_dims);
        let mut x = self.mean.clone();
        for (v, s) in self.components.iter().zip(scores) {
            for (a, b) in x.iter_mut().zip(v) {
                *a += s * b;
            }
        }
        for (i, v) in x.iter_mut().enumerate() {
            *v /= self.weights[i % d];
        }
        // Solve Lᵀ C = X (upper-triangular, back substitution).
        let l = &self.gram_factor;
        let mut c = vec![0.0; k * d];
        for row in (0..k).rev() {
            for dd in 0..d {
                let mut s = x[row * d + dd];
                for kk in row + 1..k {
                    s -= l[kk * k + row] * c[kk * d + dd];
                }
                c[row * d + dd] = s / l[row * k + row];
            }
        }
        c
    }

    /// The reconstruction of a clip through the latent space.
    pub fn reconstruct(&self, coefficients: &[f64]) -> Vec<f64> {
        self.back_project(&self.project(coefficients))
    }
}
