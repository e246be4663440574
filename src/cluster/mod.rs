//! Clustering of plain rows of numbers (k-means++), below every pipeline stage that labels or
//! groups points: `reduce` (the GPLVM's prior labels), `stats` (the start of EM) and `analysis`
//! (clip labels of the latent maps). It knows nothing of motion, so it depends on no other
//! module of the crate; that is what lets `reduce` use it while `stats` builds on `reduce`.

mod kmeans;

pub use kmeans::{KMeansParams, kmeans_labels};

/// Why k-means cannot label the points.
#[derive(Debug, thiserror::Error)]
pub enum KMeansError {
    // The wording is the mixture's (k-means starts EM, and this is what a user reads there).
    #[error("{clusters} mixture components cannot be fitted to {points} points")]
    Clusters { clusters: usize, points: usize },
    #[error("k-means needs n × d finite values")]
    BadData,
    #[error("k-means: no finite inertia")]
    NoFiniteInertia,
}
