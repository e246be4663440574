//! The parts of a new point's bound that do not depend on the point, computed once per model.

use std::sync::{Arc, OnceLock};

use faer::Mat;

/// The parts of F* that do not depend on the new point.
#[derive(Debug)]
pub(super) struct NewPointTerms {
    pub(super) beta: f64,
    /// ∂F*/∂Ψ2 = ½β (D (Kmm⁻¹ − Σ⁻¹) − W Wᵀ), M × M.
    pub(super) g_psi2: Mat<f64>,
}

/// A lazily computed [`NewPointTerms`]: not saved with the model, equal for any two models
/// (it is a function of the rest).
#[derive(Clone, Debug, Default)]
pub(crate) struct NewPointCache(pub(super) OnceLock<Option<Arc<NewPointTerms>>>);

impl PartialEq for NewPointCache {
    fn eq(&self, _: &NewPointCache) -> bool {
        true
    }
}
