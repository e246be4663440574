//! Evaluation of the reductions (paper section 6): reconstruction errors in feature space and
//! in joint space, their curves against the number of dimensions (Fig. 3), and latent-space
//! maps with structure scores (Fig. 4).

mod curves;
mod errors;
mod latent;
mod quality;
mod skate;
mod tsne;
pub use tsne::clustered_points;

pub use curves::{
    CsvColumns, CurveParams, CurveRow, CurveSummary, Fold, MeanSd, Split, curves_csv, error_curves,
    kfold_splits, make_folds, max_dims, summarize, train_test_split,
};
pub use errors::{
    ClipReconstruction, ReconstructionErrors, clip_reconstruction, gplvm_training_errors,
    mean_clip_errors, reconstruction_errors,
};
pub use latent::{
    LatentError, LatentMap, LatentParams, LatentReport, clip_labels, knn_agreement, latent_maps,
    trustworthiness, tsne, tsne_cached,
};
pub use quality::{
    CaptureFigures, DEFAULT_POP_ACCELERATION_CM, MIN_REST_SECONDS, MotionQuality, Peaks, Pop,
    QualityError, QualityParams, QualityRatios, REST_SPEED_CM, RestStretch, SkateFigures,
    TakeMotion, capture_figures, quantile,
};
pub use skate::{
    CapturedSteps, CapturedStepsError, FootSkate, SkateParams, captured_steps, foot_skate,
    joint_tracks, max_joint_displacements,
};
