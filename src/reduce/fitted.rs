//! The fitted type of every reduction.

use super::error::InvalidReduction;
use super::gplvm::FittedGplvm;
use super::pca::Reduction;
use super::sfpca::SfpcaReport;
use super::{Method, WeightSource};

/// A fitted reduction: what [`super::ReductionParams::fit`] returns, linear (the FPCA family)
/// or not (the GPLVM), with one interface: project, back-project, dims, variances.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[allow(clippy::large_enum_variant)] // the common, linear case stays unboxed
pub enum FittedReduction {
    /// Weighted FPCA in Gram-orthonormal coordinates (FPCA, NFPCA, SFPCA, plain PCA).
    Linear(Reduction),
    /// The discriminative-prior Bayesian GPLVM on the same coordinates.
    Gplvm(Box<FittedGplvm>),
}

impl FittedReduction {
    pub fn method(&self) -> Method {
        match self {
            FittedReduction::Linear(r) => r.method(),
            FittedReduction::Gplvm(_) => Method::Gplvm,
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

    /// The GPLVM, if this is one.
    pub fn gplvm(&self) -> Option<&FittedGplvm> {
        match self {
            FittedReduction::Gplvm(g) => Some(g),
            FittedReduction::Linear(_) => None,
        }
    }

    /// The linear reduction, if this is one.
    pub fn linear(&self) -> Option<&Reduction> {
        match self {
            FittedReduction::Linear(r) => Some(r),
            FittedReduction::Gplvm(_) => None,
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
            FittedReduction::Gplvm(_) => WeightSource::None,
        }
    }

    /// What the SFPCA optimizer did (SFPCA only).
    pub fn sfpca_report(&self) -> Option<&SfpcaReport> {
        self.linear().and_then(Reduction::sfpca_report)
    }

    /// Checks that every field is consistent with `k` basis functions and `d` feature
    /// dimensions, and finite.
    pub fn validate(&self, k: usize, d: usize) -> Result<(), InvalidReduction> {
        match self {
            FittedReduction::Linear(r) => r.validate(k, d),
            FittedReduction::Gplvm(g) => g.validate(k, d),
        }
    }

    /// Latent dimensions p.
    pub fn dims(&self) -> usize {
        match self {
            FittedReduction::Linear(r) => r.dims(),
            FittedReduction::Gplvm(g) => g.dims(),
        }
    }

    /// Feature dimensions D.
    pub fn feature_dims(&self) -> usize {
        match self {
            FittedReduction::Linear(r) => r.feature_dims(),
            FittedReduction::Gplvm(g) => g.feature_dims,
        }
    }

    /// Variance of the training scores along each latent dimension.
    pub fn variances(&self) -> &[f64] {
        match self {
            FittedReduction::Linear(r) => r.variances(),
            FittedReduction::Gplvm(g) => &g.variances,
        }
    }

    /// Fraction of the total variance each latent dimension explains.
    pub fn explained_variance_ratio(&self) -> Vec<f64> {
        match self {
            FittedReduction::Linear(r) => r.explained_variance_ratio(),
            FittedReduction::Gplvm(g) => {
                let total: f64 = g.variances.iter().sum();
                g.variances.iter().map(|v| v / total.max(1e-300)).collect()
            }
        }
    }

    /// Latent scores of a clip's coefficients (K × D).
    pub fn project(&self, coefficients: &[f64]) -> Vec<f64> {
        match self {
            FittedReduction::Linear(r) => r.project(coefficients),
            FittedReduction::Gplvm(g) => g.project(coefficients),
        }
    }

    /// Coefficients (K × D) from latent scores.
    pub fn back_project(&self, scores: &[f64]) -> Vec<f64> {
        match self {
            FittedReduction::Linear(r) => r.back_project(scores),
            FittedReduction::Gplvm(g) => g.back_project(scores),
        }
    }

    /// The reconstruction of a clip through the latent space.
    pub fn reconstruct(&self, coefficients: &[f64]) -> Vec<f64> {
        self.back_project(&self.project(coefficients))
    }
}
