//! [`ReduceError`]: why a reduction cannot be fitted.

/// Why a reduction cannot be fitted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReduceError {
    #[error(
        "{dims} dimensions requested, but {clips} clips span at most {rank} (dims must be ≤ clips − 1)"
    )]
    TooManyDims {
        dims: usize,
        clips: usize,
        rank: usize,
    },
    #[error("at least 2 clips are needed, got {0}")]
    TooFewClips(usize),
    #[error("dims must be at least 1")]
    ZeroDims,
    #[error("{0} weights given for {1} feature dimensions")]
    WeightCount(usize, usize),
    #[error("weights must be finite and positive")]
    BadWeights,
    #[error("the eigen-decomposition failed")]
    Eigen,
    #[error("cancelled")]
    Cancelled,
    #[error("the optimizer failed: {0}")]
    Optimizer(String),
}
