//! SFPCA settings: [`SfpcaParams`], with how many weights it optimizes, where the weight fit
//! starts ([`SfpcaStart`]) and which weights it keeps.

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

/// Where the eq. 7 weight fit starts, and how much search it buys (`--sfpca-start`). Eq. 7
/// has several basins, and L-BFGS-B stops in the one its start lies in: more starts cost more
/// runs and land in a poorer basin less often. Each is a plan of
/// [`super::SfpcaStudy`] ([`SfpcaStart::study`]).
///
/// ```
/// use motion_atlas::reduce::SfpcaStart;
/// assert_eq!(SfpcaStart::from_name("oracle"), Some(SfpcaStart::Oracle));
/// assert_eq!(SfpcaStart::default().name(), "default");
/// ```
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum SfpcaStart {
    /// Robust at every size for about twice the single start's time: up to
    /// [`super::CONTINUATION_CLIPS`] clips, [`super::SfpcaStudy::small_fit`] (several starts
    /// screened on the fit's clips, the best few run to convergence); above it, the
    /// continuation from fewer clips ([`super::SfpcaStudy::continuation`]).
    #[default]
    Default,
    /// One run from the better of all-ones and normalization, as the paper's code: the
    /// cheapest, and often stops in a poorer basin.
    Single,
    /// Full runs from all-ones and from normalization, the lower optimum kept: twice the
    /// single start's time.
    Both,
    /// Full runs from both starts and 4 seeded random ones, the lowest kept: about six times
    /// the single start's time; the reference the others are measured against.
    Oracle,
}

impl SfpcaStart {
    pub const ALL: [SfpcaStart; 4] = [
        SfpcaStart::Default,
        SfpcaStart::Single,
        SfpcaStart::Both,
        SfpcaStart::Oracle,
    ];

    /// `default`, `single`, `both` or `oracle`.
    pub fn name(self) -> &'static str {
        match self {
            SfpcaStart::Default => "default",
            SfpcaStart::Single => "single",
            SfpcaStart::Both => "both",
            SfpcaStart::Oracle => "oracle",
        }
    }

    pub fn from_name(s: &str) -> Option<SfpcaStart> {
        SfpcaStart::ALL.into_iter().find(|m| m.name() == s)
    }

    /// What it costs, in words (the GUI's hover text and the CLI's help).
    pub fn cost(self) -> &'static str {
        match self {
            SfpcaStart::Default => {
                "several starts screened, the best run to convergence: about 2× the single start's time"
            }
            SfpcaStart::Single => {
                "one run from the better of all-ones and normalization: the cheapest"
            }
            SfpcaStart::Both => {
                "full runs from all-ones and normalization: about 2× the single start's time"
            }
            SfpcaStart::Oracle => {
                "full runs from 6 starts (both and 4 random): about 6× the single start's time"
            }
        }
    }
}

/// SFPCA settings (the number of dims is [`super::super::ReductionParams::dims`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SfpcaParams {
    pub sharing: WeightSharing,
    /// Maximum L-BFGS-B iterations of one run to convergence.
    pub max_iterations: usize,
    /// Relative reduction of the objective below which it stops (L-BFGS-B `factr` × ε).
    pub factr: f64,
    /// Projected-gradient tolerance.
    pub pgtol: f64,
    /// Lower bound of every weight (the authors use 1e-4).
    pub lower_bound: f64,
    /// The eq. 7 optimum (default) or the best-of selection.
    pub selection: SfpcaSelection,
    /// Where the weight fit starts.
    pub start: SfpcaStart,
}

impl SfpcaParams {
    /// These settings with another start.
    ///
    /// ```
    /// use motion_atlas::reduce::{SfpcaParams, SfpcaStart};
    /// let single = SfpcaParams::default().with_start(SfpcaStart::Single);
    /// assert_eq!(single.start.name(), "single");
    /// ```
    pub fn with_start(self, start: SfpcaStart) -> SfpcaParams {
        SfpcaParams { start, ..self }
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
            start: SfpcaStart::Default,
        }
    }
}
