//! Dimension reduction of functional motion data (paper section 4): FPCA with the functional
//! inner product, normalized FPCA, scaled FPCA (eq. 6–7), and the plain PCA of raw
//! coefficients for comparison. All share one fitted type, [`Reduction`]: a per-dimension
//! weight vector plus a PCA in weighted, Gram-orthonormalized coordinates.
//!
//! Coordinates of a clip: `X = Lᵀ C W` where `C` (K × D) are its spline coefficients, `G = L Lᵀ`
//! the basis Gram matrix (identity for plain PCA) and `W = diag(w)`. A reconstruction is
//! `Ĉ = L⁻ᵀ (μ + (X − μ) V Vᵀ) W⁻¹` (eq. 6).

mod data;
mod fk_adjoint;
mod pca;
mod sfpca;

pub use data::FunctionalSet;
pub use pca::{ReduceError, Reduction};
pub use sfpca::{
    SfpcaObjective, SfpcaParams, SfpcaReport, WeightSharing, fit_sfpca, sfpca_objective,
};

/// The reduction methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// FPCA with the functional inner product (Gram matrix), all weights 1.
    Fpca,
    /// Plain PCA of the raw coefficients (no Gram matrix), as the authors' code does.
    Pca,
    /// Normalized FPCA: each feature dimension scaled to unit standard deviation of its
    /// coefficients, pooled over clips and basis functions.
    Nfpca,
    /// Scaled FPCA: weights optimized for joint-space reconstruction (eq. 7).
    Sfpca,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Fpca => "fpca",
            Method::Pca => "pca",
            Method::Nfpca => "nfpca",
            Method::Sfpca => "sfpca",
        }
    }

    /// The name shown in figures and the GUI.
    pub fn label(self) -> &'static str {
        match self {
            Method::Fpca => "FPCA",
            Method::Pca => "PCA",
            Method::Nfpca => "normalized FPCA",
            Method::Sfpca => "SFPCA",
        }
    }

    pub fn from_name(s: &str) -> Option<Method> {
        [Method::Fpca, Method::Pca, Method::Nfpca, Method::Sfpca]
            .into_iter()
            .find(|m| m.name() == s)
    }
}
