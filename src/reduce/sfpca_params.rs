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
    /// Also run L-BFGS-B on the fit's clips from the other start point (all-ones or
    /// normalization) and keep the lower optimum; with `screening` `None`, full runs from both
    /// start points (`--sfpca-both-starts`).
    #[serde(default)]
    pub both_starts: bool,
    /// How the start point is found: by default [`SfpcaScreening::continuation`] (both starts
    /// run to convergence on 250 clips, then a short run on the fit's clips); `None`: one run
    /// from the better of all-ones and normalization, as the paper's code (the default until
    /// 2026-12-22, and what a model saved without this field was fitted with).
    #[serde(default)]
    pub screening: Option<SfpcaScreening>,
}

/// The variables in which L-BFGS-B minimizes eq. 7.
///
/// Eq. 7's objective does not change when every weight is scaled by one factor, and a weight's
/// effect on it is relative (doubling a weight of 0.01 matters as much as doubling one of 10),
/// so steps in ln w do not depend on the start point's units (all-ones against one over each
/// feature's standard deviation) where steps in w do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WeightSteps {
    /// The weights themselves, each at least [`SfpcaParams::lower_bound`] (the paper's code;
    /// every unscreened run, and what a screening saved without this field was fitted with).
    #[default]
    Linear,
    /// θ = ln w, the gradient `g_w ⊙ w`; each run keeps every weight within a factor
    /// [`LOG_STEP_BOX`] of the run's start point (and at least [`SfpcaParams::lower_bound`]).
    Log,
}

/// How far (a factor either way) one run in [`WeightSteps::Log`] may move a weight from its
/// start point. Without a box a line search's trial step can raise one weight by orders of
/// magnitude in one step, and the weighted clips then fall below the numerical rank (a fit
/// error, measured on every pilot fit before the box).
pub const LOG_STEP_BOX: f64 = 100.0;

/// The continuation's [`SfpcaScreening::both_ends_within`]: where the two starts' subset end
/// points are within 5 % of each other on the fit's clips, both go on there. Which of two
/// close ends lies in the better basin is as much luck as which is lower at the handoff (the
/// README's 27-fit runs; 11 of those 27 fits were this close). 5 % is the smallest of 2, 5,
/// 10 and 20 % that includes the one fit the one-end handoff missed (its ends 2.4 % apart).
pub const CONTINUATION_BOTH_ENDS_WITHIN: f64 = 0.05;

/// A screened SFPCA fit: all-ones, normalization and `random_starts` seeded log-normal
/// perturbations of the better of them (σ = 0.5 in log weight) each run for `iterations`
/// L-BFGS-B iterations on a seeded subset of `clips` of the fit's clips; the full run then
/// goes on from the end point of the lowest one, for at most `full_iterations` iterations
/// (`None`: [`SfpcaParams::max_iterations`]; `Some(0)`: none, the weights are the screening's).
///
/// `iterations` at the full budget (200) makes it a continuation from fewer clips: every start
/// runs to convergence on the subset.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SfpcaScreening {
    pub random_starts: usize,
    pub clips: usize,
    pub iterations: usize,
    pub seed: u64,
    #[serde(default)]
    pub full_iterations: Option<usize>,
    /// The variables of every L-BFGS-B run of the screened fit, on the subset and on the fit's
    /// clips.
    #[serde(default)]
    pub steps: WeightSteps,
    /// Which seeded subsets of the fit's clips the runs on fewer clips use.
    #[serde(default)]
    pub subsets: ScreeningSubsets,
    /// With subsets other than [`ScreeningSubsets::Shared`]: when the runner-up end point's
    /// objective on the fit's clips is within this fraction of the lowest's
    /// (`f_other ≤ (1 + δ) f_lowest`), both go on for `full_iterations` there and the lower
    /// optimum is kept; `None`: only the lowest goes on. The continuation's is 0.05.
    #[serde(default)]
    pub both_ends_within: Option<f64>,
}

/// The subsets of [`SfpcaScreening`]'s runs on fewer clips.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ScreeningSubsets {
    /// One subset (seed 0) for every start; the end point lowest on it is handed on (the
    /// continuation's until 2026-12-23, and `--sfpca-screen`'s).
    #[default]
    Shared,
    /// Start j on its own subset (seed j: the better start on seed 0's); the end point
    /// lowest on the fit's clips is handed on. The continuation's: a basin of one subset's
    /// objective that is poor on the fit's clips then catches one start only (the README's
    /// 27-fit run).
    PerStart,
    /// Every start on two subsets (seeds 0 and 1); the end point lowest on the fit's clips is
    /// handed on.
    Two,
}

impl SfpcaScreening {
    /// Whether this screening is skipped on a fit of `clips` clips: when its subset is every
    /// clip and its runs are full ones, it would be a multi-start fit, not a cheaper stage, and
    /// the fit is the single run from the better start instead.
    pub fn redundant(&self, clips: usize, dims: usize, params: &SfpcaParams) -> bool {
        clips <= subset_clips(self.clips, dims) && self.iterations >= params.max_iterations
    }

    /// A continuation from fewer clips (the default; `--sfpca-continue`): all-ones and
    /// normalization each run to convergence on its own seeded 250-clip subset of the fit's
    /// clips (about a seventh of the cost per evaluation at 1,000 clips;
    /// [`ScreeningSubsets::PerStart`]), then at most 30 iterations on the fit's clips from the
    /// end point lower there (from both, the lower optimum kept, where they are within
    /// [`CONTINUATION_BOTH_ENDS_WITHIN`] of each other there), every run in log steps
    /// ([`WeightSteps::Log`]). Where the fit has no more than 250 clips there is no cheaper
    /// stage, and the fit is the single run from the better start, in the weights
    /// ([`Self::redundant`]).
    ///
    /// ```
    /// use motion_atlas::reduce::{SfpcaParams, SfpcaScreening};
    /// assert_eq!(SfpcaParams::default().screening, Some(SfpcaScreening::continuation()));
    /// // The paper code's single run from the better start:
    /// let single = SfpcaParams::default().with_single_start();
    /// assert_eq!((single.screening, single.both_starts), (None, false));
    /// ```
    pub fn continuation() -> SfpcaScreening {
        SfpcaScreening {
            random_starts: 0,
            clips: 250,
            iterations: 200,
            seed: 0,
            full_iterations: Some(30),
            steps: WeightSteps::Log,
            subsets: ScreeningSubsets::PerStart,
            both_ends_within: Some(CONTINUATION_BOTH_ENDS_WITHIN),
        }
    }
}

impl Default for SfpcaScreening {
    fn default() -> SfpcaScreening {
        SfpcaScreening {
            random_starts: 4,
            clips: 250,
            iterations: 25,
            seed: 0,
            full_iterations: None,
            steps: WeightSteps::Linear,
            subsets: ScreeningSubsets::Shared,
            both_ends_within: None,
        }
    }
}

impl SfpcaParams {
    /// These settings with one run on the fit's clips from the better of all-ones and
    /// normalization (`--sfpca-single-start`; the default until 2026-12-22).
    pub fn with_single_start(self) -> SfpcaParams {
        SfpcaParams {
            screening: None,
            both_starts: false,
            ..self
        }
    }

    /// These settings with full runs on the fit's clips from both start points, the lower
    /// optimum kept (`--sfpca-both-starts`).
    pub fn with_both_starts(self) -> SfpcaParams {
        SfpcaParams {
            screening: None,
            both_starts: true,
            ..self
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
            screening: Some(SfpcaScreening::continuation()),
        }
    }
}

/// The clips of a bounded subset of a fit's clips (the weight fit's and a screening's):
/// `clips`, but at least `dims + 2`.
pub(super) fn subset_clips(clips: usize, dims: usize) -> usize {
    clips.max(dims + 2)
}
