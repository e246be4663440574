//! The typed entry point of every reduction: method, its settings and the number of dims.

use super::Method;
use super::data::FunctionalSet;
use super::fitted::FittedReduction;
use super::gplvm::{GplvmParams, fit_gplvm};
use super::pca::{ReduceError, Reduction};
use super::sfpca_fit::fit_sfpca;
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

/// How many weights SFPCA optimizes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WeightSharing {
    /// One weight per feature dimension (3 + 4 J, the paper's choice).
    #[default]
    PerDimension,
    /// One weight for the root translation and one per joint, shared by its 4 quaternion
    /// components (1 + J, the authors' code).
    PerJoint,
}

/// Which weights an SFPCA fit keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SfpcaSelection {
    /// The eq. 7 optimum found by L-BFGS-B (the paper's method).
    #[default]
    Optimum,
    /// Best-of: whichever of the optimum and its two start points (all-ones, normalization)
    /// has the lowest mean joint distance on the training clips. Eq. 7 minimizes the *squared*
    /// distance, so a start point can have a lower *mean* distance; rows fitted this way are
    /// named `sfpca-best`.
    BestOf,
}

impl SfpcaSelection {
    /// The name used by `--sfpca-select`: `optimum` or `best`.
    pub fn name(self) -> &'static str {
        match self {
            SfpcaSelection::Optimum => "optimum",
            SfpcaSelection::BestOf => "best",
        }
    }

    pub fn from_name(s: &str) -> Option<SfpcaSelection> {
        [SfpcaSelection::Optimum, SfpcaSelection::BestOf]
            .into_iter()
            .find(|m| m.name() == s)
    }

    /// The method name of rows fitted this way: `sfpca` or `sfpca-best`.
    pub fn method_name(self) -> &'static str {
        match self {
            SfpcaSelection::Optimum => "sfpca",
            SfpcaSelection::BestOf => "sfpca-best",
        }
    }

    /// The label of figures and the GUI: `SFPCA` or `SFPCA best-of`.
    pub fn method_label(self) -> &'static str {
        match self {
            SfpcaSelection::Optimum => "SFPCA",
            SfpcaSelection::BestOf => "SFPCA best-of",
        }
    }
}

/// SFPCA settings (the number of dims is [`super::ReductionParams::dims`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SfpcaParams {
    pub sharing: WeightSharing,
    /// Maximum L-BFGS-B iterations.
    pub max_iterations: usize,
    /// Relative reduction of the objective below which it stops (L-BFGS-B `factr` × ε).
    pub factr: f64,
    /// Projected-gradient tolerance.
    pub pgtol: f64,
    /// Lower bound of every weight (the authors use 1e-4).
    pub lower_bound: f64,
    /// The eq. 7 optimum (default) or the best-of selection.
    pub selection: SfpcaSelection,
    /// Run L-BFGS-B from both start points (all-ones and normalization) and keep the lower
    /// optimum, instead of from the better start point only.
    #[serde(default)]
    pub both_starts: bool,
}

impl Default for SfpcaParams {
    fn default() -> SfpcaParams {
        SfpcaParams {
            sharing: WeightSharing::PerDimension,
            max_iterations: 200,
            factr: 1e7,
            pgtol: 1e-10,
            lower_bound: 1e-4,
            selection: SfpcaSelection::Optimum,
            both_starts: false,
        }
    }
}
