//! [`SfpcaReport`]: what an SFPCA fit did.

use super::WeightSource;
use super::sfpca_params::SfpcaSelection;

/// What an SFPCA fit did.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SfpcaReport {
    pub dims: usize,
    /// Eq. 7 objective at the start point of the kept run (the better of ones and
    /// normalization weights, or with [`super::SfpcaParams::both_starts`] the start of the lower
    /// optimum, or with a screening the start of the screened run that won), on the fit's clips.
    pub objective_initial: f64,
    /// Eq. 7 objective at the kept weights.
    pub objective: f64,
    /// Gradient evaluations (≈ iterations).
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    pub seconds: f64,
    /// The start point: [`WeightSource::Ones`] or [`WeightSource::Normalization`] (or, with a
    /// screening's random starts, [`WeightSource::Random`]).
    pub start: WeightSource,
    /// The kept weights: [`WeightSource::Optimum`], or with [`SfpcaSelection::BestOf`] possibly
    /// a start point.
    pub kept: WeightSource,
    pub selection: SfpcaSelection,
    /// The optimizer's stopping message.
    pub message: String,
}
