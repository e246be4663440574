//! The statistical motion model (paper section 5): a Gaussian mixture over each primitive's
//! latent space (spatial scores of a reduction plus temporal scores of its warps), sampling,
//! constrained synthesis (eq. 8) and model files.
//!
//! ```no_run
//! use motion_atlas::stats::{MotionModel, ModelParams, load_model};
//! use motion_atlas::reduce::Method;
//! use rand::SeedableRng;
//! let model = load_model("models/walk_leftStance.mamodel".as_ref()).unwrap();
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
//! let clip = model.sample(&mut rng, None);
//! let bvh = model.to_take(&clip).to_bvh(motion_atlas::motion::RotationOrder::ZXY);
//! # let _ = (bvh, ModelParams::new(Method::Sfpca, 20));
//! ```

mod affine;
mod covariance;
mod em;
mod file;
mod gmm;
mod mahalanobis;
mod model;
mod scene;
mod schedule;
mod select;
mod synthesis;
mod temporal;
mod walk;

pub use covariance::Covariance;
pub use file::{
    MODEL_EXTENSION, MODEL_FORMAT_VERSION, ModelFileError, decode_model, encode_model,
    export_model_json, load_model, save_model,
};
pub use gmm::{Gmm, GmmParams};
pub use model::{
    InvalidModel, ModelParams, MotionModel, SampledClip, SourceSummary, build_models,
    normalize_quaternions, take_bvh_bytes, write_take,
};
pub use scene::{
    Action, ActionReport, ReachAt, Scene, SceneContext, SceneError, SceneFileError, SceneModels,
    SceneParams, SceneSolution, Shot, synthesize_scene,
};
pub use schedule::{expected_build_seconds, map_largest_first};
pub use select::{
    BicSearch, CandidateScore, Selection, default_component_range, select_by_bic,
    select_by_bic_with,
};
pub use synthesis::{
    Constraint, ConstraintError, FrameRef, Synthesis, SynthesisParams, synthesize,
};
pub use temporal::{TemporalError, TemporalModel, TemporalParams, output_times};
pub use walk::{
    Walk, WalkContext, WalkEnds, WalkError, WalkInputs, WalkModels, WalkParams, WalkStep,
    WalkedPath, ground_point, synthesize_walk,
};

/// Why a statistical model cannot be fitted or used.
#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    #[error("{components} mixture components cannot be fitted to {points} points")]
    Components { components: usize, points: usize },
    #[error("{0}")]
    BadData(String),
    #[error("component {0}'s covariance is not positive definite (raise the regularizer)")]
    Singular(usize),
    #[error(transparent)]
    KMeans(#[from] crate::cluster::KMeansError),
    #[error(transparent)]
    Reduce(#[from] crate::reduce::ReduceError),
    #[error("the optimizer failed: {0}")]
    Optimizer(String),
    #[error("cancelled")]
    Cancelled,
}
