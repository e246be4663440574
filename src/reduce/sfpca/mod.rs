//! Scaled FPCA (paper eq. 6–7): the objective and its gradient ([`objective`]), the settings
//! a user chooses ([`SfpcaParams`], [`SfpcaStart`]), the plans behind them ([`SfpcaStudy`]),
//! and the fit that runs a plan ([`fit_sfpca_on`], [`fit_sfpca_study`]).
//!
//! ```
//! use motion_atlas::reduce::{SfpcaParams, SfpcaStart, SfpcaStudy};
//! let params = SfpcaParams::default().with_start(SfpcaStart::Both);
//! // The plan a start runs on a fit of 120 clips:
//! let plan = SfpcaStudy::for_start(params.start, 120).check().unwrap();
//! assert_eq!(plan.starts(), 2);
//! ```

#[cfg(test)]
mod dense;
mod fit;
mod objective;
mod params;
mod report;
mod run;
mod search;
mod steps;
mod study;

pub(crate) use fit::fit_sfpca;
pub use fit::{WEIGHT_FIT_CLIPS, fit_sfpca_on, fit_sfpca_study};
pub use objective::{SfpcaObjective, sfpca_objective};
pub use params::{SfpcaParams, SfpcaSelection, SfpcaStart, WeightSharing};
pub use report::SfpcaReport;
pub use study::{
    CONTINUATION_BOTH_ENDS_WITHIN, CONTINUATION_CLIPS, CheckedStudy, LOG_STEP_BOX, Screening,
    ScreeningSubsets, SfpcaStudy, StudyError, WeightSteps,
};
