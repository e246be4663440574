//! [`SfpcaReport`]: what an SFPCA fit did.

use super::params::SfpcaSelection;
use crate::reduce::WeightSource;

/// What an SFPCA fit did.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SfpcaReport {
    pub dims: usize,
    /// Eq. 7 objective at the start point of the kept run (the start of the lowest optimum of
    /// the fit's plan, [`super::SfpcaStudy`]), on the fit's clips.
    pub objective_initial: f64,
    /// Eq. 7 objective at the kept weights.
    pub objective: f64,
    /// Gradient evaluations (≈ iterations).
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    pub seconds: f64,
    /// The start point of the kept run: [`WeightSource::Ones`], [`WeightSource::Normalization`],
    /// or one of a plan's other starts ([`WeightSource::Segment`], [`WeightSource::Random`]).
    pub start: WeightSource,
    /// The kept weights: [`WeightSource::Optimum`], or with [`SfpcaSelection::BestOf`] possibly
    /// a start point.
    pub kept: WeightSource,
    pub selection: SfpcaSelection,
    /// The optimizer's stopping message.
    pub message: String,
}
