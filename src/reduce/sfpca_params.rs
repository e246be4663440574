//! SFPCA settings: [`SfpcaParams`], with how many weights it optimizes and which it keeps.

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
    /// Screen several start points cheaply before the one full run (an option; `None`: from the
    /// better of all-ones and normalization, as the paper's code).
    #[serde(default)]
    pub screening: Option<SfpcaScreening>,
}

/// A screened SFPCA fit: all-ones, normalization and `random_starts` seeded log-normal
/// perturbations of the better of them (σ = 0.5 in log weight) each run for `iterations`
/// L-BFGS-B iterations on a seeded subset of `clips` of the fit's clips; the full run then
/// goes on from the end point of the lowest one.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SfpcaScreening {
    pub random_starts: usize,
    pub clips: usize,
    pub iterations: usize,
    pub seed: u64,
}

impl Default for SfpcaScreening {
    fn default() -> SfpcaScreening {
        SfpcaScreening {
            random_starts: 4,
            clips: 250,
            iterations: 25,
            seed: 0,
        }
    }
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
            screening: None,
        }
    }
}
