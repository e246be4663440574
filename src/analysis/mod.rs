//! Evaluation of the reductions (paper section 6): reconstruction errors in feature space and
//! in joint space.

mod errors;

pub use errors::{ReconstructionErrors, reconstruction_errors};
