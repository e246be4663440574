//! Dimension reduction of functional motion data (paper section 4): FPCA with the functional
//! inner product, normalized FPCA, scaled FPCA (eq. 6–7), and the plain PCA of raw
//! coefficients for comparison.
//!
//! One way in, one type out: [`ReductionParams::fit`] returns a [`FittedReduction`]. FPCA,
//! normalized FPCA, SFPCA and PCA are linear ([`Reduction`]: a per-dimension weight vector plus
//! a PCA in weighted, Gram-orthonormalized coordinates); the DP-BGPLVM ([`gplvm`]), the paper's
//! nonlinear baseline, is a variant of its own.
//!
//! ```
//! use motion_atlas::progress::NoProgress;
//! use motion_atlas::reduce::{FunctionalSet, Method, ReductionParams};
//! # fn demo(set: &FunctionalSet) -> Result<(), motion_atlas::reduce::ReduceError> {
//! let fitted = ReductionParams::new(Method::Sfpca, 5).fit(set, &NoProgress)?;
//! println!("{} kept the {} weights", fitted.name(), fitted.weight_source().name());
//! let scores = fitted.project(set.clip(0));
//! let coefficients = fitted.back_project(&scores);
//! # let _ = coefficients; Ok(()) }
//! ```
//!
//! Coordinates of a clip: `X = Lᵀ C W` where `C` (K × D) are its spline coefficients, `G = L Lᵀ`
//! the basis Gram matrix (identity for plain PCA) and `W = diag(w)`. A reconstruction is
//! `Ĉ = L⁻ᵀ (μ + (X − μ) V Vᵀ) W⁻¹` (eq. 6).

mod data;
mod error;
mod fitted;
pub mod gplvm;
mod params;
mod pca;
pub mod sfpca;
mod spectrum;

pub use data::FunctionalSet;
pub use error::{InvalidReduction, ReduceError};
pub use fitted::FittedReduction;
pub use params::{MethodParams, ReductionParams};
pub use pca::{Reduction, normalization_weights};
pub use sfpca::{
    CONTINUATION_BOTH_ENDS_WITHIN, CONTINUATION_CLIPS, CheckedStudy, LOG_STEP_BOX, Screening,
    ScreeningSubsets, SfpcaObjective, SfpcaParams, SfpcaReport, SfpcaSelection, SfpcaStart,
    SfpcaStudy, StudyError, WEIGHT_FIT_CLIPS, WeightSharing, WeightSteps, fit_sfpca_on,
    fit_sfpca_study, sfpca_objective,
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
    /// The paper's nonlinear baseline: the Bayesian GPLVM with a discriminative prior.
    Gplvm,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Fpca => "fpca",
            Method::Pca => "pca",
            Method::Nfpca => "nfpca",
            Method::Sfpca => "sfpca",
            Method::Gplvm => "gplvm",
        }
    }

    /// The name shown in figures and the GUI.
    pub fn label(self) -> &'static str {
        match self {
            Method::Fpca => "FPCA",
            Method::Pca => "PCA",
            Method::Nfpca => "normalized FPCA",
            Method::Sfpca => "SFPCA",
            Method::Gplvm => "DP-BGPLVM",
        }
    }

    pub fn from_name(s: &str) -> Option<Method> {
        Method::ALL
            .into_iter()
            .chain([Method::Gplvm])
            .find(|m| m.name() == s)
    }

    /// The linear methods, in the order figures list them (the GPLVM, much costlier to fit, is
    /// asked for by name).
    pub const ALL: [Method; 4] = [Method::Fpca, Method::Nfpca, Method::Sfpca, Method::Pca];
}

/// Where a reduction's feature weights came from: the `weights` column of `evaluate`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WeightSource {
    /// Fixed by the method (FPCA and plain PCA: ones; NFPCA: normalization).
    Fixed,
    /// All ones (an SFPCA start point).
    Ones,
    /// Reciprocal pooled standard deviations (an SFPCA start point).
    Normalization,
    /// The eq. 7 optimum found by L-BFGS-B.
    Optimum,
    /// The method has no feature weights (the GPLVM).
    None,
    /// A seeded random SFPCA start point (screened fits and the oracle).
    Random,
    /// An SFPCA start point between all-ones and normalization ([`SfpcaStudy::segment_starts`]).
    Segment,
}

impl WeightSource {
    /// `fixed`, `ones`, `normalization` or `optimum`.
    pub fn name(self) -> &'static str {
        match self {
            WeightSource::Fixed => "fixed",
            WeightSource::Ones => "ones",
            WeightSource::Normalization => "normalization",
            WeightSource::Optimum => "optimum",
            WeightSource::None => "none",
            WeightSource::Random => "random",
            WeightSource::Segment => "segment",
        }
    }
}
