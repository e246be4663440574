//! k-means++ clustering, used for clip labels and to start EM.
//!
//! The algorithm is linfa-clustering's `KMeans` (0.8) step for step: k-means++ starts drawn
//! from the same random numbers, Lloyd iterations with the m_k-means centroid update (the old
//! centroid counts as one more point of its cluster), a stop when the Frobenius norm of the
//! centroid change falls below the tolerance or at the iteration cap, and the lowest inertia
//! of the starts kept. Every distance is the same sum in the same order, so the labels are
//! linfa's (a test compares them). What differs is the arithmetic's layout: the distances
//! of a point to all centroids are computed a vector of centroids at a time from a transposed
//! copy, instead of one `ndarray` zip per pair, and a k-means++ round updates the nearest
//! distances with its new centroid only (linfa's distance loops dominated the mixture
//! search; `bench mixture` prints the k-means time). And a Lloyd pass skips the points
//! whose label cannot change, by Hamerly's distance bounds ([`Centroids::assign_bounded`]),
//! with the skipped points' distances computed in the same order: the same labels and
//! inertia to the last bit.

use rand::SeedableRng as _;
use rand::distributions::{Distribution as _, WeightedIndex};
use rayon::prelude::*;

use super::KMeansError;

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

/// Lloyd iterations stop once the centroids move by less than this (Frobenius norm).
const TOLERANCE: f64 = 1e-8;

/// Points per parallel block of the nearest-centroid pass.
const BLOCK: usize = 512;

/// Labels `0..clusters` of the `n` rows of `data` (n × d, row-major).
///
/// ```
/// use motion_atlas::cluster::{KMeansParams, kmeans_labels};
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
) -> Result<Vec<usize>, KMeansError> {
    if params.clusters == 0 || params.clusters > n {
        return Err(KMeansError::Clusters {
            clusters: params.clusters,
            points: n,
        });
    }
    if d == 0 || data.len() != n * d || data.iter().any(|v| !v.is_finite()) {
        return Err(KMeansError::BadData);
    }
    if params.clusters == 1 {
        return Ok(vec![0; n]);
    }
    let k = params.clusters;
    let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(params.seed);
    let mut labels = vec![0; n];
    let mut nearest = vec![0.0; n];
    let mut best: Option<(f64, Centroids)> = None;
    let mut lower_bounds = vec![0.0; n];
    for _ in 0..params.runs.max(1) {
        let mut centroids = plus_plus_start(data, d, k, &mut rng);
        let mut iterations = 0;
        let mut moved: Option<Vec<f64>> = None;
        let inertia = loop {
            centroids.assign_bounded(
                data,
                &mut labels,
                &mut nearest,
                &mut lower_bounds,
                moved.as_deref(),
            );
            let next = centroids.updated(data, &labels);
            let shift = squared_distance(&centroids.rows, &next.rows).sqrt();
            moved = Some(centroids.moves_to(&next));
            centroids = next;
            iterations += 1;
            if shift < TOLERANCE || iterations == params.max_iterations.max(1) {
                break eightfold_sum(&nearest);
            }
        };
        if best.as_ref().is_none_or(|(b, _)| inertia < *b) {
            best = Some((inertia, centroids));
        }
    }
    let Some((_, centroids)) = best else {
        return Err(KMeansError::NoFiniteInertia);
    };
    centroids.assign(data, &mut labels, &mut nearest);
    Ok(labels)
}

/// The sum of `xs` as `ndarray`'s `sum` (linfa's inertia) adds it: eight running sums over
/// the chunks of eight, combined pairwise, then the rest in order.
fn eightfold_sum(xs: &[f64]) -> f64 {
    let mut p = [0.0; 8];
    let mut chunks = xs.chunks_exact(8);
    for chunk in &mut chunks {
        for (p, x) in p.iter_mut().zip(chunk) {
            *p += x;
        }
    }
    let mut sum = 0.0;
    for i in 0..4 {
        sum += p[i] + p[i + 4];
    }
    for x in chunks.remainder() {
        sum += x;
    }
    sum
}

/// `Σ (a_i − b_i)²` in index order (linfa's `sq_l2_dist`).
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    let mut sum = 0.0;
    for (x, y) in a.iter().zip(b) {
        let diff = x - y;
        sum += diff * diff;
    }
    sum
}

/// k × d centroids, row-major, and their transpose (d × k) for the distance passes.
struct Centroids {
    k: usize,
    d: usize,
    rows: Vec<f64>,
    columns: Vec<f64>,
}

impl Centroids {
    fn new(rows: Vec<f64>, k: usize, d: usize) -> Centroids {
        let mut columns = vec![0.0; k * d];
        for c in 0..k {
            for j in 0..d {
                columns[j * k + c] = rows[c * d + j];
            }
        }
        Centroids {
            k,
            d,
            rows,
            columns,
        }
    }

    /// Every point's nearest centroid (the first on ties) and its squared distance.
    fn assign(&self, data: &[f64], labels: &mut [usize], nearest: &mut [f64]) {
        let (k, d) = (self.k, self.d);
        data.par_chunks(BLOCK * d)
            .zip(labels.par_chunks_mut(BLOCK))
            .zip(nearest.par_chunks_mut(BLOCK))
            .for_each(|((points, labels), nearest)| {
                let mut distances = vec![0.0; k];
                for ((x, label), near) in points.chunks_exact(d).zip(labels).zip(nearest) {
                    squared_distances(x, &self.columns, &mut distances);
                    let (mut at, mut min) = (0, distances[0]);
                    for (c, &v) in distances.iter().enumerate() {
                        if v < min {
                            (at, min) = (c, v);
                        }
                    }
                    *label = at;
                    *near = min;
                }
            });
    }

    /// [`Centroids::assign`]'s labels and squared distances, skipping the points whose label
    /// cannot change (Hamerly 2010). `lower_bounds` holds, per point, a lower bound of the
    /// distance to every centroid but its own, from the last pass, which `moved` (how far each
    /// centroid moved since; `None`: a first pass, every point in full) lowers. The distance
    /// to the point's own centroid is computed, in the same order as the full pass; while it
    /// stays below the lower bound by a margin far above the rounding ([`separated`]), the
    /// label is the strict nearest and stays, and `nearest` (and the inertia) is the full
    /// pass's to the last bit. The other points get the full pass. Returns how many points
    /// were skipped.
    fn assign_bounded(
        &self,
        data: &[f64],
        labels: &mut [usize],
        nearest: &mut [f64],
        lower_bounds: &mut [f64],
        moved: Option<&[f64]>,
    ) -> usize {
        let (k, d) = (self.k, self.d);
        // The largest move, and the largest but one (for a point of that centroid).
        let (mut top, mut second, mut top_at) = (0.0f64, 0.0f64, usize::MAX);
        for (c, &m) in moved.unwrap_or(&[]).iter().enumerate() {
            if m > top {
                (second, top, top_at) = (top, m, c);
            } else if m > second {
                second = m;
            }
        }
        data.par_chunks(BLOCK * d)
            .zip(labels.par_chunks_mut(BLOCK))
            .zip(nearest.par_chunks_mut(BLOCK))
            .zip(lower_bounds.par_chunks_mut(BLOCK))
            .map(|(((points, labels), nearest), lower_bounds)| {
                let mut distances = vec![0.0; k];
                let mut skipped = 0;
                for (((x, label), near), lower) in points
                    .chunks_exact(d)
                    .zip(labels)
                    .zip(nearest)
                    .zip(lower_bounds)
                {
                    if moved.is_some() {
                        // The lower bound moved by the centroids' moves, against the
                        // distance to the point's own centroid, which a skipped point needs
                        // anyway.
                        let a = *label;
                        *lower -= if a == top_at { second } else { top };
                        let own = squared_distance(&self.rows[a * d..(a + 1) * d], x);
                        if separated(own.sqrt(), *lower) {
                            *near = own;
                            skipped += 1;
                            continue;
                        }
                    }
                    squared_distances(x, &self.columns, &mut distances);
                    let (mut at, mut min) = (0, distances[0]);
                    for (c, &v) in distances.iter().enumerate() {
                        if v < min {
                            (at, min) = (c, v);
                        }
                    }
                    let runner_up = distances
                        .iter()
                        .enumerate()
                        .filter(|&(c, _)| c != at)
                        .fold(f64::INFINITY, |m, (_, &v)| m.min(v));
                    *label = at;
                    *near = min;
                    *lower = runner_up.sqrt();
                }
                skipped
            })
            .sum()
    }

    /// How far each centroid moves to its place in `next` (not squared).
    fn moves_to(&self, next: &Centroids) -> Vec<f64> {
        self.rows
            .chunks_exact(self.d)
            .zip(next.rows.chunks_exact(self.d))
            .map(|(a, b)| squared_distance(a, b).sqrt())
            .collect()
    }

    /// The m_k-means update: each centroid the mean of its points and its old position.
    fn updated(&self, data: &[f64], labels: &[usize]) -> Centroids {
        let d = self.d;
        let mut sums = vec![0.0; self.k * d];
        let mut counts = vec![1usize; self.k];
        for (x, &l) in data.chunks_exact(d).zip(labels) {
            for (s, v) in sums[l * d..(l + 1) * d].iter_mut().zip(x) {
                *s += v;
            }
            counts[l] += 1;
        }
        for (s, old) in sums.iter_mut().zip(&self.rows) {
            *s += old;
        }
        for (row, &count) in sums.chunks_exact_mut(d).zip(&counts) {
            row.iter_mut().for_each(|v| *v /= count as f64);
        }
        Centroids::new(sums, self.k, d)
    }
}

/// Whether a point's centroid, at distance `own`, is certainly its strict nearest when every
/// other centroid is at least `lower` away (both not squared): apart by far more than their
/// rounding (relative 1e-9, and an absolute 1e-300 for zero distances), which also covers
/// `own` being a rounded square root.
fn separated(own: f64, lower: f64) -> bool {
    own * (1.0 + 1e-9) + 1e-300 < lower
}

/// The squared distances of `x` to every centroid of `columns` (d × k): each distance summed
/// over the dimensions in order, as [`squared_distance`] does, but all centroids at once.
fn squared_distances(x: &[f64], columns: &[f64], out: &mut [f64]) {
    struct Pass<'a> {
        x: &'a [f64],
        columns: &'a [f64],
        out: &'a mut [f64],
    }
    impl pulp::WithSimd for Pass<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) {
            let k = self.out.len();
            self.out.fill(0.0);
            for (j, &xj) in self.x.iter().enumerate() {
                for (o, c) in self.out.iter_mut().zip(&self.columns[j * k..(j + 1) * k]) {
                    let diff = c - xj;
                    *o += diff * diff;
                }
            }
        }
    }
    pulp::Arch::new().dispatch(Pass { x, columns, out });
}

/// A k-means++ start (linfa's `k_means_plusplus`, the same draws): the first centroid uniform,
/// each next one a point drawn with probability proportional to its squared distance to the
/// nearest centroid so far (the first point when all are 0).
fn plus_plus_start(
    data: &[f64],
    d: usize,
    k: usize,
    rng: &mut rand_xoshiro::Xoshiro256Plus,
) -> Centroids {
    let n = data.len() / d;
    let mut rows = vec![0.0; k * d];
    let ones = vec![1.0; n];
    let first = WeightedIndex::new(&ones)
        .map(|w| w.sample(rng))
        .unwrap_or(0);
    rows[..d].copy_from_slice(&data[first * d..(first + 1) * d]);
    let mut nearest = vec![f64::INFINITY; n];
    for c in 1..k {
        let latest = &rows[(c - 1) * d..c * d];
        nearest
            .par_chunks_mut(BLOCK)
            .zip(data.par_chunks(BLOCK * d))
            .for_each(|(nearest, points)| {
                for (near, x) in nearest.iter_mut().zip(points.chunks_exact(d)) {
                    *near = near.min(squared_distance(latest, x));
                }
            });
        let next = WeightedIndex::new(&nearest)
            .map(|w| w.sample(rng))
            .unwrap_or(0);
        rows[c * d..(c + 1) * d].copy_from_slice(&data[next * d..(next + 1) * d]);
    }
    Centroids::new(rows, k, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use linfa::prelude::*;
    use rand::Rng as _;
    use rand_distr::StandardNormal;

    /// linfa-clustering's labels, the reference this implementation follows.
    fn linfa_labels(data: &[f64], n: usize, d: usize, params: &KMeansParams) -> Vec<usize> {
        let x = ndarray::Array2::from_shape_vec((n, d), data.to_vec()).unwrap();
        let dataset = DatasetBase::from(x.clone());
        let rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(params.seed);
        let model = linfa_clustering::KMeans::params_with_rng(params.clusters, rng)
            .n_runs(params.runs)
            .max_n_iterations(params.max_iterations)
            .tolerance(TOLERANCE)
            .fit(&dataset)
            .unwrap();
        model.predict(&x).to_vec()
    }

    #[test]
    fn the_labels_are_linfa_clusterings() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        // Overlapping groups, so that the starts and the iterations matter; more points than
        // one block, and a cap that some runs reach.
        for (n, d, k, seed, max_iterations) in [
            (1500, 6, 7, 3, 300),
            (700, 20, 20, 11, 300),
            (900, 3, 4, 0, 2),
        ] {
            let data: Vec<f64> = (0..n * d)
                .map(|i| ((i / d) % 5) as f64 * 0.8 + rng.sample::<f64, _>(StandardNormal))
                .collect();
            let params = KMeansParams {
                max_iterations,
                ..KMeansParams::new(k, seed)
            };
            let ours = kmeans_labels(&data, n, d, &params).unwrap();
            assert_eq!(
                ours,
                linfa_labels(&data, n, d, &params),
                "n {n} d {d} k {k}"
            );
            let single = KMeansParams { runs: 1, ..params };
            let ours = kmeans_labels(&data, n, d, &single).unwrap();
            assert_eq!(ours, linfa_labels(&data, n, d, &single), "one start, k {k}");
        }
    }

    #[test]
    fn the_bounded_pass_equals_the_full_pass_at_every_iteration() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(8);
        let (n, d, k) = (2000, 5, 9);
        let data: Vec<f64> = (0..n * d)
            .map(|i| ((i / d) % 6) as f64 * 0.7 + rng.sample::<f64, _>(StandardNormal))
            .collect();
        let mut draws = rand_xoshiro::Xoshiro256Plus::seed_from_u64(2);
        let mut centroids = plus_plus_start(&data, d, k, &mut draws);
        let (mut labels, mut nearest) = (vec![0; n], vec![0.0; n]);
        let (mut full_labels, mut full_nearest) = (vec![0; n], vec![0.0; n]);
        let mut lower_bounds = vec![0.0; n];
        let mut moved: Option<Vec<f64>> = None;
        let mut skipped = 0;
        for _ in 0..30 {
            skipped += centroids.assign_bounded(
                &data,
                &mut labels,
                &mut nearest,
                &mut lower_bounds,
                moved.as_deref(),
            );
            centroids.assign(&data, &mut full_labels, &mut full_nearest);
            assert_eq!(labels, full_labels);
            assert_eq!(nearest, full_nearest);
            let next = centroids.updated(&data, &labels);
            moved = Some(centroids.moves_to(&next));
            centroids = next;
        }
        // 30 passes over 2,000 points; the first is full.
        // 38,950 with the loose upper bound, 41,692 with the exact one.
        assert!(skipped > 40_000, "the bounds skipped only {skipped} points");
    }

    #[test]
    fn the_inertia_is_summed_as_ndarray_sums() {
        let xs: Vec<f64> = (0..37).map(|i| 1.0 / (i as f64 + 0.3)).collect();
        for len in [0, 5, 8, 16, 37] {
            let reference = ndarray::ArrayView1::from(&xs[..len]).sum();
            assert_eq!(eightfold_sum(&xs[..len]).to_bits(), reference.to_bits());
        }
    }

    #[test]
    fn duplicate_points_and_bad_input() {
        // Every point the same: all squared distances 0, the draws fall back to the first point.
        let same = vec![1.5; 40];
        let labels = kmeans_labels(&same, 20, 2, &KMeansParams::new(3, 1)).unwrap();
        assert_eq!(labels, linfa_labels(&same, 20, 2, &KMeansParams::new(3, 1)));
        assert!(kmeans_labels(&same, 20, 2, &KMeansParams::new(21, 1)).is_err());
        assert!(kmeans_labels(&same, 20, 2, &KMeansParams::new(0, 1)).is_err());
        let mut nan = same.clone();
        nan[7] = f64::NAN;
        assert!(kmeans_labels(&nan, 20, 2, &KMeansParams::new(2, 1)).is_err());
        assert!(kmeans_labels(&same[..39], 20, 2, &KMeansParams::new(2, 1)).is_err());
    }
}
