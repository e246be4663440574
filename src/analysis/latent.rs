//! Latent-space analysis (paper section 6.3, Fig. 4): clips labelled by k-means++ on their
//! joint-position curves, each method's latent scores embedded in 2-D by t-SNE, and two
//! numbers for "keeps local structure": the k-nearest-neighbour label agreement in the latent
//! space and the trustworthiness of the embedding.

use std::time::Instant;

use crate::cluster::{KMeansParams, kmeans_labels};
use crate::progress::Progress;
use crate::reduce::{FunctionalSet, Method, MethodParams, ReduceError, ReductionParams};
use crate::stats::StatsError;

/// Settings of a latent analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct LatentParams {
    /// The methods with their settings.
    pub methods: Vec<MethodParams>,
    /// Latent dimensions of each reduction (capped at clips − 1).
    pub dims: usize,
    /// k-means++ clusters for the labels.
    pub clusters: usize,
    /// Labels given by the caller (e.g. the source take's style) instead of k-means++.
    pub labels: Option<Vec<usize>>,
    /// t-SNE perplexity (capped at (N − 1) / 3).
    pub perplexity: f64,
    pub tsne_iterations: usize,
    pub seed: u64,
    /// Neighbours for the agreement and trustworthiness scores.
    pub neighbours: usize,
    /// Where embeddings are cached, keyed by the exact latent scores they came from (so a
    /// rebuilt model with other scores never reuses a stale map). `None`: no cache.
    pub cache_dir: Option<std::path::PathBuf>,
}

impl LatentParams {
    pub fn new(dims: usize, clusters: usize) -> LatentParams {
        LatentParams {
            methods: [Method::Fpca, Method::Nfpca, Method::Sfpca]
                .map(MethodParams::new)
                .to_vec(),
            dims,
            clusters,
            labels: None,
            perplexity: 30.0,
            tsne_iterations: 1000,
            seed: 0,
            neighbours: 5,
            cache_dir: None,
        }
    }
}

/// One method's latent map.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LatentMap {
    pub method: Method,
    pub dims: usize,
    /// N × dims latent scores.
    pub scores: Vec<f64>,
    /// N 2-D t-SNE positions.
    pub embedding: Vec<[f64; 2]>,
    /// Mean fraction of each clip's k nearest latent neighbours that share its label.
    pub knn_agreement: f64,
    /// Trustworthiness of the embedding with respect to the latent space, in [0, 1].
    pub trustworthiness: f64,
    pub seconds: f64,
}

/// Labels and one map per method.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LatentReport {
    pub clips: Vec<String>,
    pub labels: Vec<usize>,
    pub maps: Vec<LatentMap>,
    pub perplexity: f64,
    pub neighbours: usize,
}

/// Why a latent analysis failed.
#[derive(Debug, thiserror::Error)]
pub enum LatentError {
    #[error(transparent)]
    Reduce(#[from] ReduceError),
    #[error(transparent)]
    Stats(#[from] StatsError),
    #[error("t-SNE: {0}")]
    Tsne(String),
    #[error("at least {needed} clips are needed, got {got}")]
    TooFewClips { needed: usize, got: usize },
    #[error("cancelled")]
    Cancelled,
}

/// k-means++ labels of the clips' joint-position curves.
pub fn clip_labels(
    set: &FunctionalSet,
    clusters: usize,
    seed: u64,
) -> Result<Vec<usize>, StatsError> {
    let curves = set.joint_position_curves();
    let width = curves.len() / set.len().max(1);
    Ok(kmeans_labels(
        &curves,
        set.len(),
        width,
        &KMeansParams::new(clusters, seed),
    )?)
}

/// Squared Euclidean distances from row `i` of `x` (n × d) to every row.
fn distances_from(x: &[f64], d: usize, i: usize, out: &mut [f64]) {
    let xi = &x[i * d..(i + 1) * d];
    for (o, xj) in out.iter_mut().zip(x.chunks_exact(d)) {
        *o = xi.iter().zip(xj).map(|(a, b)| (a - b).powi(2)).sum();
    }
}

/// The `k` nearest other points of `i` (nearest first; ties by index), from its distances.
fn nearest(dist: &[f64], i: usize, k: usize) -> Vec<usize> {
    let by = |a: &usize, b: &usize| dist[*a].total_cmp(&dist[*b]).then(a.cmp(b));
    let mut others: Vec<usize> = (0..dist.len()).filter(|&j| j != i).collect();
    if k < others.len() {
        others.select_nth_unstable_by(k, by);
        others.truncate(k);
    }
    others.sort_by(by);
    others
}

/// Mean fraction of each point's `k` nearest neighbours (in `x`, n × d) with the same label.
/// One row of distances per point at a time (O(n) memory per thread, O(n² d) time).
///
/// ```
/// use motion_atlas::analysis::knn_agreement;
/// let x = [0.0, 0.1, 0.2, 10.0, 10.1, 10.2];
/// assert_eq!(knn_agreement(&x, 6, 1, &[0, 0, 0, 1, 1, 1], 2), 1.0);
/// ```
pub fn knn_agreement(x: &[f64], n: usize, d: usize, labels: &[usize], k: usize) -> f64 {
    use rayon::prelude::*;
    let k = k.min(n.saturating_sub(1));
    if k == 0 {
        return 0.0;
    }
    let total: usize = (0..n)
        .into_par_iter()
        .map_init(
            || vec![0.0; n],
            |dist, i| {
                distances_from(x, d, i, dist);
                nearest(dist, i, k)
                    .iter()
                    .filter(|&&j| labels[j] == labels[i])
                    .count()
            },
        )
        .sum();
    total as f64 / (n * k) as f64
}

/// Trustworthiness of a low-dimensional embedding `low` (n × dl) of `high` (n × dh) with `k`
/// neighbours (Venna & Kaski): 1 − 2/(n k (2n − 3k − 1)) Σ_i Σ_{j ∈ U_k(i)} (r(i, j) − k), where
/// U_k(i) are the embedding's k nearest neighbours of i that are not among its k nearest in
/// `high`, and r(i, j) is j's rank among i's neighbours in `high` (ties by index). One row of
/// distances per point at a time: O(n) memory per thread, O(n² (dh + dl + k)) time.
pub fn trustworthiness(high: &[f64], dh: usize, low: &[f64], dl: usize, n: usize, k: usize) -> f64 {
    use rayon::prelude::*;
    let k = k.min(n.saturating_sub(1));
    if k == 0 || 2 * n < 3 * k + 2 {
        return 1.0;
    }
    let penalty: f64 = (0..n)
        .into_par_iter()
        .map_init(
            || (vec![0.0; n], vec![0.0; n]),
            |(dist_high, dist_low), i| {
                distances_from(high, dh, i, dist_high);
                distances_from(low, dl, i, dist_low);
                let mut sum = 0.0;
                for j in nearest(dist_low, i, k) {
                    // j's rank among i's neighbours in `high`: 1 + the points before it.
                    let key = (dist_high[j], j);
                    let before = (0..n)
                        .filter(|&l| l != i && l != j)
                        .filter(|&l| dist_high[l].total_cmp(&key.0).then(l.cmp(&key.1)).is_lt())
                        .count();
                    let rank = before + 1;
                    if rank > k {
                        sum += (rank - k) as f64;
                    }
                }
                sum
            },
        )
        .sum();
    1.0 - 2.0 / (n * k * (2 * n - 3 * k - 1)) as f64 * penalty
}

/// A 2-D t-SNE embedding of `x` (n × d): Barnes–Hut, parallel, deterministic for `seed`
/// whatever the number of threads (`tsne.rs`).
pub fn tsne(
    x: &[f64],
    n: usize,
    d: usize,
    perplexity: f64,
    iterations: usize,
    seed: u64,
) -> Result<Vec<[f64; 2]>, LatentError> {
    if n < 4 {
        return Err(LatentError::TooFewClips { needed: 4, got: n });
    }
    let perplexity = perplexity.min((n - 1) as f64 / 3.0).max(1.0);
    if x.len() != n * d || x.iter().any(|v| !v.is_finite()) {
        return Err(LatentError::Tsne("t-SNE needs n × d finite values".into()));
    }
    Ok(super::tsne::barnes_hut_tsne(
        x, n, d, perplexity, iterations, seed,
    ))
}

/// [`tsne`] through a cache folder: the file name hashes the input and the settings.
pub fn tsne_cached(
    x: &[f64],
    n: usize,
    d: usize,
    perplexity: f64,
    iterations: usize,
    seed: u64,
    cache_dir: Option<&std::path::Path>,
) -> Result<Vec<[f64; 2]>, LatentError> {
    let Some(dir) = cache_dir else {
        return tsne(x, n, d, perplexity, iterations, seed);
    };
    // The key: XXH3-64 (a fixed specification, so the same scores find the same file in every
    // run and version) of the exact scores and settings; every field has a fixed length.
    let mut hash = xxhash_rust::xxh3::Xxh3::new();
    let mut eat = |bytes: &[u8]| hash.update(bytes);
    eat(b"tsne-v2");
    for v in x {
        eat(&v.to_le_bytes());
    }
    for v in [
        n as u64,
        d as u64,
        perplexity.to_bits(),
        iterations as u64,
        seed,
    ] {
        eat(&v.to_le_bytes());
    }
    let h = hash.digest();
    let file = dir.join(format!("tsne-{h:016x}.bin"));
    if let Ok(bytes) = std::fs::read(&file)
        && let Ok(e) = postcard::from_bytes::<Vec<[f64; 2]>>(&bytes)
        && e.len() == n
    {
        return Ok(e);
    }
    let e = tsne(x, n, d, perplexity, iterations, seed)?;
    // A cache that cannot be written only costs time next run.
    if let Ok(bytes) = postcard::to_stdvec(&e) {
        let _ = std::fs::create_dir_all(dir);
        let _ = crate::fsio::write_atomic(&file, &bytes);
    }
    Ok(e)
}

/// Labels, then per method: fit, latent scores, t-SNE and both scores. `progress` gets one
/// unit per method (stage `"latent"`) and is polled between methods.
pub fn latent_maps(
    set: &FunctionalSet,
    params: &LatentParams,
    progress: &dyn Progress,
) -> Result<LatentReport, LatentError> {
    let n = set.len();
    if n < 4 {
        return Err(LatentError::TooFewClips { needed: 4, got: n });
    }
    let labels = match &params.labels {
        Some(l) if l.len() == n => l.clone(),
        Some(l) => {
            return Err(LatentError::Stats(StatsError::BadData(format!(
                "{} labels for {n} clips",
                l.len()
            ))));
        }
        None => clip_labels(set, params.clusters, params.seed)?,
    };
    let dims = params.dims.min(n - 1).max(1);
    let perplexity = params.perplexity.min((n - 1) as f64 / 3.0).max(1.0);
    // Fits one after the other (SFPCA is parallel inside), then the t-SNE maps in parallel
    // (each Barnes-Hut run is single-threaded).
    let mut fitted = Vec::new();
    for (m, method) in params.methods.iter().enumerate() {
        if progress.is_cancelled() {
            return Err(LatentError::Cancelled);
        }
        progress.report("latent", m, params.methods.len());
        let started = Instant::now();
        let reduction = ReductionParams {
            method: method.clone(),
            dims,
        };
        let model = reduction.fit(set, progress)?;
        let scores: Vec<f64> = (0..n).flat_map(|i| model.project(set.clip(i))).collect();
        fitted.push((
            model.method(),
            model.dims(),
            scores,
            started.elapsed().as_secs_f64(),
        ));
    }
    if progress.is_cancelled() {
        return Err(LatentError::Cancelled);
    }
    use rayon::prelude::*;
    let maps = fitted
        .into_par_iter()
        .map(|(method, d, scores, fit_seconds)| {
            let started = Instant::now();
            let embedding = tsne_cached(
                &scores,
                n,
                d,
                perplexity,
                params.tsne_iterations,
                params.seed,
                params.cache_dir.as_deref(),
            )?;
            let flat: Vec<f64> = embedding.iter().flatten().copied().collect();
            Ok(LatentMap {
                method,
                dims: d,
                knn_agreement: knn_agreement(&scores, n, d, &labels, params.neighbours),
                trustworthiness: trustworthiness(&scores, d, &flat, 2, n, params.neighbours),
                scores,
                embedding,
                seconds: fit_seconds + started.elapsed().as_secs_f64(),
            })
        })
        .collect::<Result<Vec<_>, LatentError>>()?;
    progress.report("latent", params.methods.len(), params.methods.len());
    Ok(LatentReport {
        clips: set.names.clone(),
        labels,
        maps,
        perplexity,
        neighbours: params.neighbours,
    })
}

#[cfg(test)]
mod tests {
    use super::{knn_agreement, trustworthiness};
    use rand::{Rng, SeedableRng};

    /// The all-pairs form (n × n distances, a full sort per point): the oracle.
    fn orders(x: &[f64], n: usize, d: usize) -> Vec<Vec<usize>> {
        let dist = |i: usize, j: usize| -> f64 {
            (0..d).map(|c| (x[i * d + c] - x[j * d + c]).powi(2)).sum()
        };
        (0..n)
            .map(|i| {
                let mut o: Vec<usize> = (0..n).filter(|&j| j != i).collect();
                o.sort_by(|&a, &b| dist(i, a).total_cmp(&dist(i, b)).then(a.cmp(&b)));
                o
            })
            .collect()
    }

    #[test]
    fn row_at_a_time_scores_equal_the_all_pairs_ones() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let (n, dh, dl) = (60, 6, 2);
        // Rounded values: many ties, which both forms break by index.
        let mut high: Vec<f64> = (0..n * dh).map(|_| rng.gen_range(0..4) as f64).collect();
        let first = high[..dh].to_vec();
        high[dh..2 * dh].copy_from_slice(&first);
        let low: Vec<f64> = (0..n * dl).map(|_| rng.gen_range(0..5) as f64).collect();
        let labels: Vec<usize> = (0..n).map(|_| rng.gen_range(0..3)).collect();
        let (ho, lo) = (orders(&high, n, dh), orders(&low, n, dl));
        for k in [1, 5, 12] {
            let agree = (0..n)
                .map(|i| {
                    ho[i][..k]
                        .iter()
                        .filter(|&&j| labels[j] == labels[i])
                        .count()
                })
                .sum::<usize>() as f64
                / (n * k) as f64;
            assert_eq!(knn_agreement(&high, n, dh, &labels, k), agree, "k = {k}");
            let mut penalty = 0.0;
            for i in 0..n {
                for &j in &lo[i][..k] {
                    let r = ho[i].iter().position(|&l| l == j).unwrap() + 1;
                    if r > k {
                        penalty += (r - k) as f64;
                    }
                }
            }
            let t = 1.0 - 2.0 / (n * k * (2 * n - 3 * k - 1)) as f64 * penalty;
            assert_eq!(trustworthiness(&high, dh, &low, dl, n, k), t, "k = {k}");
        }
    }
}
