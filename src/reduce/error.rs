//! [`ReduceError`]: why a reduction cannot be fitted; [`InvalidReduction`]: why a decoded one
//! is not used.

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
    #[error("SFPCA study: {0}")]
    Study(#[from] super::sfpca::StudyError),
}

/// Why a reduction read from a file is inconsistent ([`super::FittedReduction::validate`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InvalidReduction {
    #[error("reduction of K = {basis_size}, D = {feature_dims} for a model of K = {k}, D = {d}")]
    Sizes {
        basis_size: usize,
        feature_dims: usize,
        k: usize,
        d: usize,
    },
    #[error("feature weights must be D finite positive numbers")]
    Weights,
    #[error("the Gram factor must be a K × K lower factor with a positive diagonal")]
    GramFactor,
    #[error("the reduction's mean must have K · D finite numbers")]
    Mean,
    #[error("principal directions must be K · D finite numbers each")]
    Components,
    #[error("component variances must be finite, one per direction")]
    Variances,
    #[error("GPLVM: inconsistent sizes")]
    GplvmSizes,
    #[error("GPLVM: a value is not finite or not positive")]
    GplvmValues,
}
