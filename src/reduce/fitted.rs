//! The fitted type of every reduction.

use super::pca::Reduction;
use super::sfpca::SfpcaReport;
use super::{Method, WeightSource};

/// A fitted reduction: what [`super::ReductionParams::fit`] returns. Every method today is
/// linear; a nonlinear one (the GPLVM) adds a variant with the same interface.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FittedReduction {
    /// Weighted FPCA in Gram-orthonormal coordinates (FPCA, NFPCA, SFPCA, plain PCA).
    Linear(Reduction),
}

impl FittedReduction {
    pub fn method(&self) -> Method {
        match self {
            FittedReduction::Linear(r) => r.method(),
        }
    }

    /// The name of its rows: the method's, or `sfpca-best` for best-of SFPCA.
    pub fn name(&self) -> &'static str {
        match self.sfpca_report() {
            Some(r) => r.selection.method_name(),
            None => self.method().name(),
        }
    }

    /// The label of figures and the GUI (`SFPCA best-of` for best-of SFPCA).
    pub fn label(&self) -> &'static str {
        match self.sfpca_report() {
            Some(r) => r.selection.method_label(),
            None => self.method().label(),
        }
    }

    /// The linear reduction, if this is one.
    pub fn linear(&self) -> Option<&Reduction> {
        match self {
            FittedReduction::Linear(r) => Some(r),
        }
    }

    /// Feature weights (linear reductions).
    pub fn weights(&self) -> Option<&[f64]> {
        self.linear().map(Reduction::weights)
    }

    /// Where the weights came from.
    pub fn weight_source(&self) -> WeightSource {
        match self {
            FittedReduction::Linear(r) => r.weight_source(),
        }
    }

    /// What the SFPCA optimizer did (SFPCA only).
    pub fn sfpca_report(&self) -> Option<&SfpcaReport> {
        self.linear().and_then(Reduction::sfpca_report)
    }

    /// Checks that every field is consistent with `k` basis functions and `d` feature
    /// dimensions, and finite.
    pub fn validate(&self, k: usize, d: usize) -> Result<(), String> {
        match self {
            FittedReduction::Linear(r) => r.validate(k, d),
        }
    }

    /// Latent dimensions p.
    pub fn dims(&self) -> usize {
        match self {
            FittedReduction::Linear(r) => r.dims(),
        }
    }

    /// Feature dimensions D.
    pub fn feature_dims(&self) -> usize {
        match self {
            FittedReduction::Linear(r) => r.feature_dims(),
        }
    }

    /// Variance of the training scores along each latent dimension.
    pub fn variances(&self) -> &[f64] {
        match self {
            FittedReduction::Linear(r) => r.variances(),
        }
    }

    /// Fraction of the total variance each latent dimension explains.
    pub fn explained_variance_ratio(&self) -> Vec<f64> {
        match self {
            FittedReduction::Linear(r) => r.explained_variance_ratio(),
        }
    }

    /// Latent scores of a clip's coefficients (K × D).
    pub fn project(&self, coefficients: &[f64]) -> Vec<f64> {
        match self {
            FittedReduction::Linear(r) => r.project(coefficients),
        }
    }

    /// Coefficients (K × D) from latent scores.
    pub fn back_project(&self, scores: &[f64]) -> Vec<f64> {
        match self {
            FittedReduction::Linear(r) => r.back_project(scores),
        }
    }

    /// The reconstruction of a clip through the latent space.
    pub fn reconstruct(&self, coefficients: &[f64]) -> Vec<f64> {
        self.back_project(&self.project(coefficients))
    }
}
