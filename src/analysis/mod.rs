//! Evaluation of the reductions (paper section 6): reconstruction errors in feature space and
//! in joint space, and their curves against the number of dimensions (Fig. 3).

mod curves;
mod errors;

pub use curves::{
    CurveParams, CurveRow, Split, curves_csv, error_curves, fit_method, max_dims, train_test_split,
};
pub use errors::{ReconstructionErrors, reconstruction_errors};
