//! The EM algorithm of [`Gmm::fit`]: k-means++ starts, batched E and M steps over blocks of
//! points, and one run's bookkeeping.

use rayon::prelude::*;

use super::StatsError;
use super::gmm::{Gmm, GmmParams};
use super::mahalanobis::{POINTS, PaddedInverse, TriangularNorms};
use crate::cluster::{KMeansParams, kmeans_labels};
use crate::vector_exp::NEGLIGIBLE_TERM;
use crate::vector_exp::exp_in_place;

/// The covariance regularizer: `reg_covar` plus `reg_covar_relative` times the data's mean
/// per-dimension variance.
fn regularizer(data: &[f64], d: usize, params: &GmmParams) -> f64 {
    let n = data.len() / d;
    let mean: Vec<f64> = (0..d)
        .map(|j| (0..n).map(|i| data[i * d + j]).sum::<f64>() / n as f64)
        .collect();
    let mean_var = (0..n)
        .map(|i| {
            (0..d)
                .map(|j| (data[i * d + j] - mean[j]).powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        / (n * d) as f64;
    params.reg_covar + params.reg_covar_relative * mean_var
}

/// One EM run of [`Gmm::fit`] and the mean log-likelihood it reached on its data.
pub(super) struct FittedRun {
    pub gmm: Gmm,
    pub mean_log_likelihood: f64,
    /// Where its EM loop stopped, so that [`continue_run`] can go on to a tighter tolerance.
    pub state: EmState,
}

/// Where an EM loop stands: the iterations done, the last E step's mean log-likelihood and
/// its change from the one before.
#[derive(Clone, Copy, Debug)]
pub(super) struct EmState {
    iterations: usize,
    last: f64,
    last_change: f64,
}

impl EmState {
    /// Before the first iteration.
    const START: EmState = EmState {
        iterations: 0,
        last: f64::NEG_INFINITY,
        last_change: f64::INFINITY,
    };

    /// Whether a loop with `params` and this tolerance would stop here.
    fn stopped(&self, params: &GmmParams, tolerance: f64) -> bool {
        self.iterations >= params.max_iterations || self.last_change < tolerance
    }
}

/// Checks that `data` is n × d finite values and returns its covariance regularizer: what
/// every EM entry point ([`Gmm::fit`], [`Gmm::refine`], the BIC search) checks once.
pub(super) fn checked_regularizer(
    data: &[f64],
    d: usize,
    params: &GmmParams,
) -> Result<f64, StatsError> {
    if d == 0 || !data.len().is_multiple_of(d) {
        return Err(StatsError::BadData("data is not n × d".into()));
    }
    if data.iter().any(|v| !v.is_finite()) {
        return Err(StatsError::BadData(
            "data has NaN or infinite values".into(),
        ));
    }
    Ok(regularizer(data, d, params))
}

/// The k-means++ starts of [`Gmm::fit`]'s first run: the lowest inertia of 10 clusterings
/// (linfa's default) starts it.
pub(super) const FIRST_RUN_KMEANS_STARTS: usize = 10;

/// Run `run` (0-based) of [`Gmm::fit`] on data already checked by [`checked_regularizer`], with
/// `1 ≤ components ≤ n`: seed
/// `params.seed + run`. The first run starts from the best of `first_kmeans_starts` k-means++
/// clusterings ([`FIRST_RUN_KMEANS_STARTS`] in [`Gmm::fit`]), later runs from a single
/// k-means++ start each, so that they explore other optima.
pub(super) fn fit_run(
    data: &[f64],
    d: usize,
    params: &GmmParams,
    reg: f64,
    run: usize,
    first_kmeans_starts: usize,
) -> Result<FittedRun, StatsError> {
    let (n, k) = (data.len() / d, params.components);
    let mut km = KMeansParams::new(k, params.seed.wrapping_add(run as u64));
    km.runs = if run == 0 {
        first_kmeans_starts.max(1)
    } else {
        1
    };
    let labels = kmeans_labels(data, n, d, &km)?;
    let mut resp = vec![0.0; n * k];
    for (i, l) in labels.iter().enumerate() {
        resp[i * k + l] = 1.0;
    }
    let start = m_step(data, d, &resp, k, reg)?;
    let (gmm, state) = em_until(
        data,
        d,
        start,
        params,
        reg,
        params.tolerance,
        EmState::START,
    )?;
    Ok(FittedRun {
        mean_log_likelihood: gmm.mean_log_likelihood(data),
        gmm,
        state,
    })
}

/// `run` (fitted with a looser tolerance) taken on to `params.tolerance`. EM is deterministic
/// from where it stopped, so the result is the run that [`fit_run`] with `params` gives: same
/// iterates, same stopping point (up to the rounding of parallel sums).
pub(super) fn continue_run(
    data: &[f64],
    d: usize,
    params: &GmmParams,
    reg: f64,
    run: FittedRun,
) -> Result<FittedRun, StatsError> {
    if run.state.stopped(params, params.tolerance) {
        return Ok(run);
    }
    let (gmm, state) = em_until(data, d, run.gmm, params, reg, params.tolerance, run.state)?;
    Ok(FittedRun {
        mean_log_likelihood: gmm.mean_log_likelihood(data),
        gmm,
        state,
    })
}

/// E and M steps from `model` until the mean log-likelihood improves by less than the
/// tolerance (or the iteration cap).
pub(super) fn em(
    data: &[f64],
    d: usize,
    model: Gmm,
    params: &GmmParams,
    reg: f64,
) -> Result<Gmm, StatsError> {
    Ok(em_until(
        data,
        d,
        model,
        params,
        reg,
        params.tolerance,
        EmState::START,
    )?
    .0)
}

/// The EM loop of [`em`] from `state`, stopping at `tolerance` or at `params.max_iterations`
/// iterations in all.
fn em_until(
    data: &[f64],
    d: usize,
    mut model: Gmm,
    params: &GmmParams,
    reg: f64,
    tolerance: f64,
    mut state: EmState,
) -> Result<(Gmm, EmState), StatsError> {
    let k = model.components();
    let mut resp = vec![0.0; data.len() / d * k];
    while !state.stopped(params, tolerance) {
        let ll = e_step(&model, data, &mut resp);
        model = m_step(data, d, &resp, k, reg)?;
        state = EmState {
            iterations: state.iterations + 1,
            last: ll,
            last_change: (ll - state.last).abs(),
        };
    }
    model.iterations = state.iterations;
    Ok((model, state))
}

/// Responsibilities (n × k) in place; returns the mean log-likelihood. A block of points at a
/// time: its log densities ([`block_log_densities`]), then normalized while still in cache.
fn e_step(model: &Gmm, data: &[f64], resp: &mut [f64]) -> f64 {
    let (d, k) = (model.dims, model.components());
    let inverses = cholesky_inverses(model);
    let total: f64 = data
        .par_chunks(BLOCK * d)
        .zip(resp.par_chunks_mut(BLOCK * k))
        .map(|(points, rows)| {
            block_log_densities(model, &inverses, points, rows);
            normalize_block(rows, k)
        })
        .sum();
    total / (data.len() / d) as f64
}

/// Mean `log P(x)` over the rows of `data` (n × d) by the blocked densities of the E step,
/// without keeping the n × k responsibilities ([`Gmm::mean_log_likelihood`]).
pub(super) fn mean_log_likelihood(model: &Gmm, data: &[f64]) -> f64 {
    let (d, k) = (model.dims, model.components());
    let n = data.len() / d;
    let inverses = cholesky_inverses(model);
    let total: f64 = data
        .par_chunks(BLOCK * d)
        .map(|points| {
            let mut rows = vec![0.0; points.len() / d * k];
            block_log_densities(model, &inverses, points, &mut rows);
            normalize_block(&mut rows, k)
        })
        .sum();
    total / n.max(1) as f64
}

/// Turns a block's log densities (rows of k) into responsibilities; returns the sum of the
/// rows' `log P(x)`. One exponential per point and component: with m the largest log
/// density, r_c = e^(v_c − m) / Σ e^(v − m) and log P(x) = m + log Σ e^(v − m). The
/// exponentials of a block at once (vectorized); terms below 2⁻⁵³ of the largest are set to
/// 0, as `exp_or_zero` does: they cannot change the sum.
fn normalize_block(rows: &mut [f64], k: usize) -> f64 {
    let maxima: Vec<f64> = rows
        .chunks_exact_mut(k)
        .map(|r| {
            let m = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            r.iter_mut().for_each(|v| *v -= m);
            m
        })
        .collect();
    exp_in_place(rows);
    rows.chunks_exact_mut(k)
        .zip(maxima)
        .map(|(r, m)| {
            let mut sum = 0.0;
            for v in r.iter_mut() {
                if *v < NEGLIGIBLE_TERM {
                    *v = 0.0;
                }
                sum += *v;
            }
            r.iter_mut().for_each(|v| *v /= sum);
            m + sum.ln()
        })
        .sum::<f64>()
}

/// Points per block of the batched E and M steps: a block's d × 256 slab stays in cache.
const BLOCK: usize = 256;

/// The explicit inverses `L⁻¹` of the components' Cholesky factors (faer's triangular
/// inverse), padded for [`TriangularNorms`].
fn cholesky_inverses(model: &Gmm) -> Vec<PaddedInverse> {
    let d = model.dims;
    model
        .covariances()
        .iter()
        .map(|c| {
            let mut inverse = faer::Mat::<f64>::zeros(d, d);
            faer::linalg::triangular_inverse::invert_lower_triangular(
                inverse.as_mut(),
                c.factor_ref(),
                faer::Par::Seq,
            );
            PaddedInverse::new(d, |i, l| inverse[(i, l)])
        })
        .collect()
}

/// The log densities of a block of points (rows of k into `rows`). The block is transposed
/// once (coordinate-major, padded to a multiple of [`POINTS`]); per component the points are
/// centred and `‖L⁻¹ (x − μ)‖²`, the Mahalanobis distance, computed by [`TriangularNorms`].
fn block_log_densities(model: &Gmm, inverses: &[PaddedInverse], points: &[f64], rows: &mut [f64]) {
    let (d, k) = (model.dims, model.components());
    let m = points.len() / d;
    let padded = m.div_ceil(POINTS) * POINTS;
    let mut transposed = vec![0.0; d * padded];
    for (j, x) in points.chunks_exact(d).enumerate() {
        for (l, v) in x.iter().enumerate() {
            transposed[l * padded + j] = *v;
        }
    }
    let mut centred = vec![0.0; d * padded];
    let mut q = vec![0.0; padded];
    let arch = pulp::Arch::new();
    for c in 0..k {
        for ((out, x), mu) in centred
            .chunks_exact_mut(padded)
            .zip(transposed.chunks_exact(padded))
            .zip(&model.means[c])
        {
            for (o, v) in out.iter_mut().zip(x) {
                *o = v - mu;
            }
        }
        arch.dispatch(TriangularNorms {
            inverse: &inverses[c],
            centred: &centred,
            out: &mut q,
        });
        for (row, q) in rows.chunks_exact_mut(k).zip(&q) {
            row[c] = model.log_norm[c] - 0.5 * q;
        }
    }
}

/// Weights, means and covariances from responsibilities. The means of all components are one
/// product `Rᵀ X`; per component the covariance is `Z Zᵀ / n_k` with the columns of `Z`
/// `√r_i (x_i − μ)` for the points of positive responsibility, accumulated over slabs of 256
/// of them (a point of zero responsibility adds exact zeros).
fn m_step(data: &[f64], d: usize, resp: &[f64], k: usize, reg: f64) -> Result<Gmm, StatsError> {
    use faer::{Accum, Mat, MatRef, Par};
    let n = data.len() / d;
    let xt = MatRef::from_column_major_slice(data, d, n);
    let rt = MatRef::from_column_major_slice(resp, k, n);
    let mut sums = Mat::<f64>::zeros(d, k);
    faer::linalg::matmul::matmul(
        sums.as_mut(),
        Accum::Replace,
        xt,
        rt.transpose(),
        1.0,
        Par::Seq,
    );
    let mut counts = vec![10.0 * f64::EPSILON; k];
    for row in resp.chunks_exact(k) {
        for (nk, r) in counts.iter_mut().zip(row) {
            *nk += r;
        }
    }
    let parts: Vec<(f64, Vec<f64>, Vec<f64>)> = (0..k)
        .into_par_iter()
        .map(|c| {
            let nk = counts[c];
            let mu: Vec<f64> = (0..d).map(|j| sums[(j, c)] / nk).collect();
            // Z Zᵀ accumulated over slabs of up to 256 columns of Z. Only points of positive
            // responsibility make columns: the others would add exact zeros, and in a mixture
            // of many components they are most of the points (87 % of the pairs on 10,000
            // paper-scale walk steps with 20 components).
            let mut z = Mat::<f64>::zeros(d, BLOCK.min(n));
            let mut cov = Mat::<f64>::zeros(d, d);
            let mut filled = 0;
            let mut accum = Accum::Replace;
            let mut flush = |z: &Mat<f64>, filled: usize, accum: &mut Accum| {
                let zb = z.subcols(0, filled);
                faer::linalg::matmul::matmul(
                    cov.as_mut(),
                    *accum,
                    zb,
                    zb.transpose(),
                    1.0 / nk,
                    Par::Seq,
                );
                *accum = Accum::Add;
            };
            for (x, row) in data.chunks_exact(d).zip(resp.chunks_exact(k)) {
                if row[c] == 0.0 {
                    continue;
                }
                let s = row[c].sqrt();
                for ((zj, xj), mj) in z.col_as_slice_mut(filled).iter_mut().zip(x).zip(&mu) {
                    *zj = s * (xj - mj);
                }
                filled += 1;
                if filled == z.ncols() {
                    flush(&z, filled, &mut accum);
                    filled = 0;
                }
            }
            if filled > 0 {
                flush(&z, filled, &mut accum);
            }
            let mut flat = vec![0.0; d * d];
            for a in 0..d {
                for b in 0..=a {
                    let v = 0.5 * (cov[(a, b)] + cov[(b, a)]);
                    flat[a * d + b] = v;
                    flat[b * d + a] = v;
                }
                flat[a * d + a] += reg;
            }
            (nk / n as f64, mu, flat)
        })
        .collect();
    let mut weights = Vec::with_capacity(k);
    let mut means = Vec::with_capacity(k);
    let mut covs = Vec::with_capacity(k);
    for (w, mu, cov) in parts {
        weights.push(w);
        means.push(mu);
        covs.push(cov);
    }
    Gmm::new(weights, means, covs)
}

impl Gmm {
    /// Mean `log P(x)` over the rows of `data` (n × d), by blocks of points (the E step's
    /// batched densities; equal to the mean of [`Gmm::log_density`] up to rounding).
    pub fn mean_log_likelihood(&self, data: &[f64]) -> f64 {
        mean_log_likelihood(self, data)
    }

    /// Fits by EM: k-means++ labels start each run, then E and M steps until the mean
    /// log-likelihood stops improving. Covariances get `reg` on the diagonal. Of the
    /// `params.runs` runs the one with the highest likelihood is kept.
    pub fn fit(data: &[f64], d: usize, params: &GmmParams) -> Result<Gmm, StatsError> {
        let reg = checked_regularizer(data, d, params)?;
        let (n, k) = (data.len() / d, params.components);
        if k == 0 || k > n {
            return Err(StatsError::Components {
                components: k,
                points: n,
            });
        }
        let mut best: Option<FittedRun> = None;
        for run in 0..params.runs.max(1) {
            let fitted = fit_run(data, d, params, reg, run, FIRST_RUN_KMEANS_STARTS)?;
            if best
                .as_ref()
                .is_none_or(|b| fitted.mean_log_likelihood > b.mean_log_likelihood)
            {
                best = Some(fitted);
            }
        }
        Ok(best.expect("at least one run").gmm)
    }

    /// EM on `data` (n × d) started from this mixture instead of from k-means++: one run,
    /// with the tolerance, iteration cap and regularizer of `params`. What
    /// [`super::select_by_bic_with`] does on all points after choosing the number of components
    /// on a subset ([`super::BicSearch::max_points`]).
    pub fn refine(&self, data: &[f64], params: &GmmParams) -> Result<Gmm, StatsError> {
        let reg = checked_regularizer(data, self.dims, params)?;
        em(data, self.dims, self.clone(), params, reg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;
    use rand_distr::StandardNormal;

    #[test]
    fn the_batched_e_and_m_steps_equal_the_per_point_forms() {
        let (n, d, k) = (300, 5, 3);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(9);
        use rand::SeedableRng as _;
        let data: Vec<f64> = (0..n * d)
            .map(|i| (i % 3) as f64 * 4.0 + rng.sample::<f64, _>(StandardNormal))
            .collect();
        let resp: Vec<f64> = (0..n * k)
            .map(|i| {
                let row = i / k;
                let w = [1.0, (row % 7) as f64, 0.5 + (row % 3) as f64];
                w[i % k] / w.iter().sum::<f64>()
            })
            .collect();
        let model = m_step(&data, d, &resp, k, 1e-6).unwrap();
        // The M step against the per-point sums.
        for c in 0..k {
            let nk: f64 = (0..n).map(|i| resp[i * k + c]).sum::<f64>() + 10.0 * f64::EPSILON;
            let mu = &model.means[c];
            for a in 0..d {
                for b in 0..d {
                    let direct: f64 = (0..n)
                        .map(|i| {
                            resp[i * k + c] * (data[i * d + a] - mu[a]) * (data[i * d + b] - mu[b])
                        })
                        .sum::<f64>()
                        / nk
                        + if a == b { 1e-6 } else { 0.0 };
                    let got = model.covariance(c).matrix()[a * d + b];
                    assert!((got - direct).abs() < 1e-10 * (1.0 + direct.abs()));
                }
            }
        }
        // The E step against the per-point densities.
        let mut batched = vec![0.0; n * k];
        let inverses = cholesky_inverses(&model);
        for (points, rows) in data.chunks(BLOCK * d).zip(batched.chunks_mut(BLOCK * k)) {
            block_log_densities(&model, &inverses, points, rows);
        }
        let mut one = vec![0.0; k];
        for i in 0..n {
            model.component_log_densities(&data[i * d..(i + 1) * d], &mut one);
            for c in 0..k {
                assert!((batched[i * k + c] - one[c]).abs() < 1e-9 * (1.0 + one[c].abs()));
            }
        }
        // The responsibilities: rows summing to one, each the component's posterior, and the
        // mean log-likelihood that of the per-point densities.
        let mut resp = vec![0.0; n * k];
        let ll = e_step(&model, &data, &mut resp);
        let per_point = (0..n)
            .map(|i| model.log_density(&data[i * d..(i + 1) * d]))
            .sum::<f64>()
            / n as f64;
        assert!((ll - per_point).abs() < 1e-10 * ll.abs());
        // The blocked mean log-likelihood, without responsibilities, is the same.
        assert!((mean_log_likelihood(&model, &data) - per_point).abs() < 1e-10 * ll.abs());
        for i in (0..n).step_by(37) {
            let x = &data[i * d..(i + 1) * d];
            model.component_log_densities(x, &mut one);
            let lp = model.log_density(x);
            let row = &resp[i * k..(i + 1) * k];
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            for c in 0..k {
                assert!((row[c] - (one[c] - lp).exp()).abs() < 1e-10, "{row:?}");
            }
        }
    }

    #[test]
    fn a_run_stopped_early_and_continued_is_the_run_at_the_tight_tolerance() {
        use rand::SeedableRng as _;
        let (n, d) = (400, 2);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        // Three overlapping groups: EM needs many iterations to settle.
        let data: Vec<f64> = (0..n * d)
            .map(|i| ((i / d) % 3) as f64 * 1.5 + rng.sample::<f64, _>(StandardNormal))
            .collect();
        let tight = GmmParams {
            components: 3,
            ..GmmParams::new(3)
        };
        let loose = GmmParams {
            tolerance: 1e-2,
            ..tight.clone()
        };
        let reg = checked_regularizer(&data, d, &tight).unwrap();
        for run in 0..2 {
            let direct = fit_run(&data, d, &tight, reg, run, FIRST_RUN_KMEANS_STARTS).unwrap();
            let early = fit_run(&data, d, &loose, reg, run, FIRST_RUN_KMEANS_STARTS).unwrap();
            assert!(
                early.gmm.iterations + 5 < direct.gmm.iterations,
                "the loose run stops earlier: {} against {}",
                early.gmm.iterations,
                direct.gmm.iterations
            );
            let continued = continue_run(&data, d, &tight, reg, early).unwrap();
            assert_eq!(continued.gmm.iterations, direct.gmm.iterations);
            assert!(
                (continued.mean_log_likelihood - direct.mean_log_likelihood).abs()
                    < 1e-12 * direct.mean_log_likelihood.abs()
            );
            for (a, b) in continued.gmm.means.iter().zip(&direct.gmm.means) {
                for (x, y) in a.iter().zip(b) {
                    assert!((x - y).abs() < 1e-9, "{a:?} {b:?}");
                }
            }
            // A run already at the tolerance is returned as it is.
            let again = continue_run(&data, d, &tight, reg, continued).unwrap();
            assert_eq!(again.gmm.iterations, direct.gmm.iterations);
        }
    }
}
