//! The typed entry point of every reduction: method, its settings and the number of dims.

use super::Method;
use super::data::FunctionalSet;
use super::error::ReduceError;
use super::fitted::FittedReduction;
use super::gplvm::{GplvmParams, fit_gplvm};
use super::pca::Reduction;
use super::sfpca::{SfpcaParams, fit_sfpca};
use crate::progress::Progress;

/// A method with its settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MethodParams {
    /// Plain PCA of the raw coefficients.
    Pca,
    /// FPCA with the functional inner product (eq. 5).
    Fpca,
    /// Normalized FPCA.
    Nfpca,
    /// Scaled FPCA (eq. 7).
    Sfpca(SfpcaParams),
    /// The discriminative-prior Bayesian GPLVM.
    Gplvm(GplvmParams),
}

impl MethodParams {
    /// The method with default settings.
    pub fn new(method: Method) -> MethodParams {
        match method {
            Method::Pca => MethodParams::Pca,
            Method::Fpca => MethodParams::Fpca,
            Method::Nfpca => MethodParams::Nfpca,
            Method::Sfpca => MethodParams::Sfpca(SfpcaParams::default()),
            Method::Gplvm => MethodParams::Gplvm(GplvmParams::default()),
        }
    }

    pub fn method(&self) -> Method {
        match self {
            MethodParams::Pca => Method::Pca,
            MethodParams::Fpca => Method::Fpca,
            MethodParams::Nfpca => Method::Nfpca,
            MethodParams::Sfpca(_) => Method::Sfpca,
            MethodParams::Gplvm(_) => Method::Gplvm,
        }
    }

    /// The name of the rows this fits: the method's, or `sfpca-best` for best-of SFPCA.
    pub fn name(&self) -> &'static str {
        match self {
            MethodParams::Sfpca(p) => p.selection.method_name(),
            other => other.method().name(),
        }
    }

    /// Applies `f` to the GPLVM settings, if this is the GPLVM.
    pub fn with_gplvm(mut self, f: impl FnOnce(&mut GplvmParams)) -> MethodParams {
        if let MethodParams::Gplvm(p) = &mut self {
            f(p);
        }
        self
    }

    /// Applies `f` to the SFPCA settings, if this is SFPCA.
    pub fn with_sfpca(mut self, f: impl FnOnce(&mut SfpcaParams)) -> MethodParams {
        if let MethodParams::Sfpca(p) = &mut self {
            f(p);
        }
        self
    }
}

/// How to fit a reduction, after linfa's `Params::fit`.
///
/// ```
/// use motion_atlas::reduce::{Method, MethodParams, ReductionParams, SfpcaSelection};
/// let best_of = ReductionParams::new(Method::Sfpca, 10)
///     .map_method(|m| m.with_sfpca(|s| s.selection = SfpcaSelection::BestOf));
/// assert_eq!(best_of.method.name(), "sfpca-best");
/// assert_eq!(ReductionParams::new(Method::Fpca, 3).method, MethodParams::Fpca);
/// ```
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReductionParams {
    pub method: MethodParams,
    /// Latent dimensions p (at most the clips' rank, clips − 1).
    pub dims: usize,
}

impl ReductionParams {
    /// `method` with default settings at `dims`.
    pub fn new(method: Method, dims: usize) -> ReductionParams {
        ReductionParams {
            method: MethodParams::new(method),
            dims,
        }
    }

    /// The same settings at another number of dims.
    pub fn with_dims(&self, dims: usize) -> ReductionParams {
        ReductionParams {
            method: self.method.clone(),
            dims,
        }
    }

    /// Replaces the method settings.
    pub fn map_method(mut self, f: impl FnOnce(MethodParams) -> MethodParams) -> ReductionParams {
        self.method = f(self.method);
        self
    }

    pub fn method(&self) -> Method {
        self.method.method()
    }

    /// Fits the reduction on `set`. SFPCA reports its objective to `progress` after every
    /// gradient evaluation and stops with [`ReduceError::Cancelled`] when it is cancelled.
    pub fn fit(
        &self,
        set: &FunctionalSet,
        progress: &dyn Progress,
    ) -> Result<FittedReduction, ReduceError> {
        if progress.is_cancelled() {
            return Err(ReduceError::Cancelled);
        }
        let linear = match &self.method {
            MethodParams::Gplvm(p) => {
                return Ok(FittedReduction::Gplvm(Box::new(fit_gplvm(
                    set, self.dims, p, progress,
                )?)));
            }
            MethodParams::Sfpca(p) => fit_sfpca(set, self.dims, p, progress)?,
            fixed => Reduction::fit_fixed(set, fixed.method(), self.dims)?,
        };
        Ok(FittedReduction::Linear(linear))
    }
}
