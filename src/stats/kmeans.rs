//! k-means++ clustering (linfa-clustering), used for clip labels and to start EM.

use linfa::prelude::*;
use linfa_clustering::KMeans;
use ndarray::Array2;
use rand::SeedableRng as _;

use super::StatsError;

/// k-means++ settings.
#[derive(Clone, Debug, PartialEq)]
pub struct KMeansParams {
    pub clusters: usize,
    pub seed: u64,
    /// Independent k-means++ starts; the lowest inertia wins.
    pub runs: usize,
    pub max_iterations: u64,
}

impl KMeansParams {
    pub fn new(clusters: usize, seed: u64) -> KMeansParams {
        KMeansParams {
            clusters,
            seed,
            runs: 10,
            max_iterations: 300,
        }
    }
}

/// Labels `0..clusters` of the `n` rows of `data` (n × d, row-major).
///
/// ```
/// use motion_atlas::stats::{KMeansParams, kmeans_labels};
/// let data = [0.0, 0.1, 0.2, 10.0, 10.1, 10.2];
/// let labels = kmeans_labels(&data, 6, 1, &KMeansParams::new(2, 0)).unwrap();
/// assert_eq!(labels[0], labels[2]);
/// assert_ne!(labels[0], labels[3]);
/// ```
pub fn kmeans_labels(
    data: &[f64],
    n: usize,
    d: usize,
    params: &KMeansParams,
) -> Result<Vec<usize>, StatsError> {
    if params.clusters == 0 || params.clusters > n {
        return Err(StatsError::Components {
            components: params.clusters,
            points: n,
        });
    }
    if data.len() != n * d || data.iter().any(|v| !v.is_finite()) {
        return Err(StatsError::BadData(
            "k-means needs n × d finite values".into(),
        ));
    }
    if params.clusters == 1 {
        return Ok(vec![0; n]);
    }
    let x = Array2::from_shape_vec((n, d), data.to_vec())
        .map_err(|e| StatsError::BadData(e.to_string()))?;
    let dataset = DatasetBase::from(x.clone());
    let rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(params.seed);
    let model = KMeans::params_with_rng(params.clusters, rng)
        .n_runs(params.runs.max(1))
        .max_n_iterations(params.max_iterations)
        .tolerance(1e-8)
        .fit(&dataset)
        .map_err(|e| StatsError::BadData(format!("k-means: {e}")))?;
    Ok(model.predict(&x).to_vec())
}
