//! FPCA, normalized FPCA and SFPCA on real primitives: the analytic SFPCA gradient against
//! central differences, the paper's orderings of the errors, and degenerate input.
//!
//! The tests are grouped by part: the SFPCA fit (`sfpca`), reconstruction errors (`errors`),
//! the commands (`cli`).

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod errors;
mod sfpca;

use std::path::PathBuf;

use motion_atlas::analysis::{
    CurveParams, CurveSummary, Split, error_curves, kfold_splits, make_folds, max_dims,
    reconstruction_errors, summarize,
};
use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
use motion_atlas::progress::Progress;
use motion_atlas::reduce::{
    CONTINUATION_CLIPS, CheckedStudy, FittedReduction, FunctionalSet, Method, ReduceError,
    ReductionParams, Screening, ScreeningSubsets, SfpcaParams, SfpcaSelection, SfpcaStart,
    SfpcaStudy, WEIGHT_FIT_CLIPS, WeightSource, fit_sfpca_on, fit_sfpca_study, sfpca_objective,
};

fn primitive_set(toml: &str, name: &str) -> FunctionalSet {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(toml);
    let config = DatabaseConfig::from_path(&path).unwrap();
    let db = build_database(&config, &NoProgress).unwrap();
    FunctionalSet::from_primitive(db.primitive(name).unwrap(), None)
}

/// Mean squared joint distance (the eq. 7 objective) of a fitted model on its training set.
fn squared_joint_error(set: &FunctionalSet, model: &FittedReduction) -> f64 {
    sfpca_objective(set, model.dims())
        .evaluate(model.weights().unwrap(), false)
        .unwrap()
        .0
}

fn fit(set: &FunctionalSet, method: Method, dims: usize) -> FittedReduction {
    ReductionParams::new(method, dims)
        .fit(set, &NoProgress)
        .unwrap()
}
