//! Gaussian mixture with full covariances, fitted by EM from a k-means++ start (paper section
//! 5: the prior `P(x)` over a primitive's latent space, used for sampling and in eq. 8).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

use super::StatsError;
use super::kmeans::{KMeansParams, kmeans_labels};
use super::linalg::{cholesky, log_sum_exp, lower_mul, solve_lower, solve_upper_t};

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// EM settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GmmParams {
    pub components: usize,
    pub max_iterations: usize,
    /// Stop when the mean log-likelihood per point improves by less than this.
    pub tolerance: f64,
    /// Added to every covariance diagonal (absolute, in squared latent units).
    pub reg_covar: f64,
    /// Also added to the diagonal: this fraction of the data's mean per-dimension variance,
    /// so the regularizer scales with the latent units.
    pub reg_covar_relative: f64,
    /// Independent EM runs (k-means++ seeds `seed`, `seed + 1`, …); the best likelihood wins.
    /// EM has local optima: on the walk latent space 10 runs can end 1 % below the best.
    pub runs: usize,
    pub seed: u64,
}

impl GmmParams {
    pub fn new(components: usize) -> GmmParams {
        GmmParams {
            components,
            max_iterations: 500,
            tolerance: 1e-7,
            reg_covar: 1e-6,
            reg_covar_relative: 1e-4,
            runs: 10,
            seed: 0,
        }
    }
}

/// A fitted mixture: `P(x) = Σ_k π_k N(x; μ_k, Σ_k)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gmm {
    pub dims: usize,
    pub weights: Vec<f64>,
    pub means: Vec<Vec<f64>>,
    /// Row-major d × d covariances.
    pub covariances: Vec<Vec<f64>>,
    /// Lower Cholesky factors of the covariances.
    cholesky: Vec<Vec<f64>>,
    /// `log π_k − ½ d log 2π − log |L_k|`.
    log_norm: Vec<f64>,
    /// EM iterations of the kept run.
    pub iterations: usize,
}

impl Gmm {
    /// Builds a mixture from its parameters (checks shapes and positive definiteness).
    pub fn new(
        weights: Vec<f64>,
        means: Vec<Vec<f64>>,
        covariances: Vec<Vec<f64>>,
    ) -> Result<Gmm, StatsError> {
        let k = weights.len();
        let d = means.first().map_or(0, Vec::len);
        if k == 0 || means.len() != k || covariances.len() != k || d == 0 {
            return Err(StatsError::BadData(
                "mixture parameters of mismatched sizes".into(),
            ));
        }
        let total: f64 = weights.iter().sum();
        if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
            || weights.iter().any(|w| w.is_nan() || *w < 0.0)
        {
            return Err(StatsError::BadData(
                "mixture weights must be non-negative".into(),
            ));
        }
        let mut chol = Vec::with_capacity(k);
        let mut log_norm = Vec::with_capacity(k);
        for (c, (w, cov)) in weights.iter().zip(&covariances).enumerate() {
            if means[c].len() != d || cov.len() != d * d {
                return Err(StatsError::BadData(
                    "mixture parameters of mismatched sizes".into(),
                ));
            }
            let l = cholesky(cov, d).ok_or(StatsError::Singular(c))?;
            let log_det_half: f64 = (0..d).map(|i| l[i * d + i].ln()).sum();
            log_norm.push((w / total).ln() - 0.5 * d as f64 * LN_2PI - log_det_half);
            chol.push(l);
        }
        Ok(Gmm {
            dims: d,
            weights: weights.iter().map(|w| w / total).collect(),
            means,
            covariances,
            cholesky: chol,
            log_norm,
            iterations: 0,
        })
    }

    /// The same mixture rebuilt from its weights, means and covariances, with every number
    /// checked finite (a decoded file's Cholesky factors are never trusted).
    pub fn revalidated(&self) -> Result<Gmm, StatsError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.weights)
            || !self.means.iter().all(|m| finite(m))
            || !self.covariances.iter().all(|c| finite(c))
        {
            return Err(StatsError::BadData(
                "mixture parameters are not finite".into(),
            ));
        }
        let mut g = Gmm::new(
            self.weights.clone(),
            self.means.clone(),
            self.covariances.clone(),
        )?;
        if g.dims != self.dims {
            return Err(StatsError::BadData(format!(
                "mixture of {} dims with {}-dim means",
                self.dims, g.dims
            )));
        }
        g.iterations = self.iterations;
        Ok(g)
    }

    pub fn components(&self) -> usize {
        self.weights.len()
    }

    /// `log π_k + log N(x; μ_k, Σ_k)` for every component.
    pub fn component_log_densities(&self, x: &[f64], out: &mut [f64]) {
        let d = self.dims;
        let mut y = [0.0; 64];
        let mut heap;
        let y: &mut [f64] = if d <= 64 {
            &mut y[..d]
        } else {
            heap = vec![0.0; d];
            &mut heap
        };
        for (c, o) in out.iter_mut().enumerate() {
            for i in 0..d {
                y[i] = x[i] - self.means[c][i];
            }
            solve_lower(&self.cholesky[c], d, y);
            *o = self.log_norm[c] - 0.5 * y.iter().map(|v| v * v).sum::<f64>();
        }
    }

    /// `log P(x)`.
    pub fn log_density(&self, x: &[f64]) -> f64 {
        let mut v = vec![0.0; self.components()];
        self.component_log_densities(x, &mut v);
        log_sum_exp(&v)
    }

    /// `log P(x)` and its gradient `Σ_k γ_k(x) Σ_k⁻¹ (μ_k − x)`.
    pub fn log_density_gradient(&self, x: &[f64], grad: &mut [f64]) -> f64 {
        let (d, k) = (self.dims, self.components());
        let mut v = vec![0.0; k];
        self.component_log_densities(x, &mut v);
        let lp = log_sum_exp(&v);
        grad.iter_mut().for_each(|g| *g = 0.0);
        let mut y = vec![0.0; d];
        for (c, vc) in v.iter().enumerate() {
            let gamma = (vc - lp).exp();
            if gamma < 1e-300 {
                continue;
            }
            for i in 0..d {
                y[i] = self.means[c][i] - x[i];
            }
            solve_lower(&self.cholesky[c], d, &mut y);
            solve_upper_t(&self.cholesky[c], d, &mut y);
            for i in 0..d {
                grad[i] += gamma * y[i];
            }
        }
        lp
    }

    /// Mean `log P(x)` over the rows of `data` (n × d).
    pub fn mean_log_likelihood(&self, data: &[f64]) -> f64 {
        let n = data.len() / self.dims;
        let total: f64 = data
            .par_chunks(self.dims)
            .map(|x| self.log_density(x))
            .sum();
        total / n.max(1) as f64
    }

    /// Free parameters: `k − 1 + k d + k d (d + 1) / 2`.
    pub fn num_parameters(&self) -> usize {
        let (k, d) = (self.components(), self.dims);
        k - 1 + k * d + k * d * (d + 1) / 2
    }

    /// Bayesian information criterion on `data`: `−2 log L + p log n`.
    pub fn bic(&self, data: &[f64]) -> f64 {
        let n = (data.len() / self.dims) as f64;
        -2.0 * self.mean_log_likelihood(data) * n + self.num_parameters() as f64 * n.ln()
    }

    /// Akaike information criterion on `data`: `−2 log L + 2 p`.
    pub fn aic(&self, data: &[f64]) -> f64 {
        let n = (data.len() / self.dims) as f64;
        -2.0 * self.mean_log_likelihood(data) * n + 2.0 * self.num_parameters() as f64
    }

    /// One draw from component `c`, written to `out`.
    pub fn sample_component(&self, c: usize, rng: &mut impl Rng, out: &mut [f64]) {
        let d = self.dims;
        let z: Vec<f64> = (0..d).map(|_| StandardNormal.sample(rng)).collect();
        lower_mul(&self.cholesky[c], d, &z, out);
        for (o, m) in out.iter_mut().zip(&self.means[c]) {
            *o += m;
        }
    }

    /// Picks a component by weight.
    pub fn pick_component(&self, rng: &mut impl Rng) -> usize {
        let u: f64 = rng.r#gen();
        let mut acc = 0.0;
        for (c, w) in self.weights.iter().enumerate() {
            acc += w;
            if u < acc {
                return c;
            }
        }
        self.components() - 1
    }

    /// One draw from the mixture; returns the component it came from.
    pub fn sample(&self, rng: &mut impl Rng, out: &mut [f64]) -> usize {
        let c = self.pick_component(rng);
        self.sample_component(c, rng, out);
        c
    }

    /// Fits by EM: k-means++ labels start each run, then E and M steps until the mean
    /// log-likelihood stops improving. Covariances get `reg` on the diagonal.
    pub fn fit(data: &[f64], d: usize, params: &GmmParams) -> Result<Gmm, StatsError> {
        if d == 0 || !data.len().is_multiple_of(d) {
            return Err(StatsError::BadData("data is not n × d".into()));
        }
        let n = data.len() / d;
        if data.iter().any(|v| !v.is_finite()) {
            return Err(StatsError::BadData(
                "data has NaN or infinite values".into(),
            ));
        }
        let k = params.components;
        if k == 0 || k > n {
            return Err(StatsError::Components {
                components: k,
                points: n,
            });
        }
        let reg = regularizer(data, d, params);
        let mut best: Option<(f64, Gmm)> = None;
        for run in 0..params.runs.max(1) {
            let seed = params.seed.wrapping_add(run as u64);
            // The first run starts from the best of several k-means++ clusterings; later runs
            // from a single k-means++ start each, so that they explore other optima.
            let mut km = KMeansParams::new(k, seed);
            if run > 0 {
                km.runs = 1;
            }
            let labels = kmeans_labels(data, n, d, &km)?;
            let mut resp = vec![0.0; n * k];
            for (i, l) in labels.iter().enumerate() {
                resp[i * k + l] = 1.0;
            }
            let model = em(data, d, m_step(data, d, &resp, k, reg)?, params, reg)?;
            let ll = model.mean_log_likelihood(data);
            if best.as_ref().is_none_or(|(b, _)| ll > *b) {
                best = Some((ll, model));
            }
        }
        Ok(best.expect("at least one run").1)
    }

    /// EM on `data` (n × d) started from this mixture instead of from k-means++: one run,
    /// with the tolerance, iteration cap and regularizer of `params`. What
    /// [`super::select_by_bic`] does on all points after choosing the number of components on
    /// a subset.
    pub fn refine(&self, data: &[f64], params: &GmmParams) -> Result<Gmm, StatsError> {
        let d = self.dims;
        if d == 0 || !data.len().is_multiple_of(d) || data.iter().any(|v| !v.is_finite()) {
            return Err(StatsError::BadData(
                "refining a mixture needs n × d finite values of its dims".into(),
            ));
        }
        let reg = regularizer(data, d, params);
        em(data, d, self.clone(), params, reg)
    }
}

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

/// E and M steps from `model` until the mean log-likelihood improves by less than the
/// tolerance (or the iteration cap).
fn em(
    data: &[f64],
    d: usize,
    mut model: Gmm,
    params: &GmmParams,
    reg: f64,
) -> Result<Gmm, StatsError> {
    let k = model.components();
    let mut resp = vec![0.0; data.len() / d * k];
    let mut previous = f64::NEG_INFINITY;
    let mut iterations = 0;
    for it in 0..params.max_iterations {
        iterations = it + 1;
        let ll = e_step(&model, data, &mut resp);
        model = m_step(data, d, &resp, k, reg)?;
        if (ll - previous).abs() < params.tolerance {
            break;
        }
        previous = ll;
    }
    model.iterations = iterations;
    Ok(model)
}

/// Responsibilities (n × k) in place; returns the mean log-likelihood.
fn e_step(model: &Gmm, data: &[f64], resp: &mut [f64]) -> f64 {
    let (d, k) = (model.dims, model.components());
    all_component_log_densities(model, data, resp);
    let total: f64 = resp
        .par_chunks_mut(k)
        .map(|r| {
            let lp = log_sum_exp(r);
            r.iter_mut().for_each(|v| *v = (*v - lp).exp());
            lp
        })
        .sum();
    total / (data.len() / d) as f64
}

/// Every point's log density under every component (n × k into `out`): per component one
/// triangular solve `L⁻¹ (X − μ)ᵀ` with all points as right-hand sides.
fn all_component_log_densities(model: &Gmm, data: &[f64], out: &mut [f64]) {
    use faer::{Mat, Par};
    let (d, k) = (model.dims, model.components());
    let n = data.len() / d;
    let columns: Vec<Vec<f64>> = (0..k)
        .into_par_iter()
        .map(|c| {
            let l = Mat::from_fn(d, d, |i, j| model.cholesky[c][i * d + j]);
            let mean = &model.means[c];
            let mut y = Mat::from_fn(d, n, |i, j| data[j * d + i] - mean[i]);
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                l.as_ref(),
                y.as_mut(),
                Par::Seq,
            );
            (0..n)
                .map(|j| {
                    let col = y.col(j);
                    model.log_norm[c] - 0.5 * col.iter().map(|v| v * v).sum::<f64>()
                })
                .collect()
        })
        .collect();
    for (c, column) in columns.iter().enumerate() {
        for (i, v) in column.iter().enumerate() {
            out[i * k + c] = *v;
        }
    }
}

/// Weights, means and covariances from responsibilities; per component the covariance is
/// `ZᵀZ / n_k` with `Z = √r ⊙ (X − μ)` (one matrix product).
fn m_step(data: &[f64], d: usize, resp: &[f64], k: usize, reg: f64) -> Result<Gmm, StatsError> {
    use faer::{Accum, Mat, Par};
    let n = data.len() / d;
    let parts: Vec<(f64, Vec<f64>, Vec<f64>)> = (0..k)
        .into_par_iter()
        .map(|c| {
            let nk: f64 = (0..n).map(|i| resp[i * k + c]).sum::<f64>() + 10.0 * f64::EPSILON;
            let mut mu = vec![0.0; d];
            for i in 0..n {
                let r = resp[i * k + c];
                for j in 0..d {
                    mu[j] += r * data[i * d + j];
                }
            }
            mu.iter_mut().for_each(|m| *m /= nk);
            let z = Mat::from_fn(n, d, |i, j| {
                resp[i * k + c].sqrt() * (data[i * d + j] - mu[j])
            });
            let mut cov = Mat::<f64>::zeros(d, d);
            faer::linalg::matmul::matmul(
                cov.as_mut(),
                Accum::Replace,
                z.transpose(),
                z.as_ref(),
                1.0 / nk,
                Par::Seq,
            );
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

#[cfg(test)]
mod tests {
    use super::*;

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
                    let got = model.covariances[c][a * d + b];
                    assert!((got - direct).abs() < 1e-10 * (1.0 + direct.abs()));
                }
            }
        }
        // The E step against the per-point densities.
        let mut batched = vec![0.0; n * k];
        all_component_log_densities(&model, &data, &mut batched);
        let mut one = vec![0.0; k];
        for i in 0..n {
            model.component_log_densities(&data[i * d..(i + 1) * d], &mut one);
            for c in 0..k {
                assert!((batched[i * k + c] - one[c]).abs() < 1e-9 * (1.0 + one[c].abs()));
            }
        }
    }
}
