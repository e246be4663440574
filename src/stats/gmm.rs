//! Gaussian mixture with full covariances, fitted by EM from a k-means++ start (paper section
//! 5: the prior `P(x)` over a primitive's latent space, used for sampling and in eq. 8).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use super::StatsError;
use super::covariance::Covariance;
use crate::vector_exp::log_sum_exp;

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
///
/// Model files hold it as [`GmmFields`]: the covariances beside their factors and the log
/// normalizers, as before the covariances were one type, so older files read unchanged; the
/// factors are recomputed on reading, never trusted.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "GmmFields", try_from = "GmmFields")]
pub struct Gmm {
    pub dims: usize,
    pub weights: Vec<f64>,
    pub means: Vec<Vec<f64>>,
    /// The covariances with their Cholesky factors.
    covariances: Vec<Covariance>,
    /// `log π_k − ½ d log 2π − log |L_k|`.
    pub(super) log_norm: Vec<f64>,
    /// EM iterations of the kept run.
    pub iterations: usize,
}

/// A [`Gmm`] as model files store it (field order and types are the file format).
#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct GmmFields {
    dims: usize,
    weights: Vec<f64>,
    means: Vec<Vec<f64>>,
    /// Row-major d × d covariances.
    covariances: Vec<Vec<f64>>,
    /// Lower Cholesky factors of the covariances (written for the format; recomputed on
    /// reading).
    cholesky: Vec<Vec<f64>>,
    log_norm: Vec<f64>,
    iterations: usize,
}

impl From<Gmm> for GmmFields {
    fn from(g: Gmm) -> GmmFields {
        GmmFields {
            dims: g.dims,
            weights: g.weights,
            means: g.means,
            cholesky: g.covariances.iter().map(|c| c.factor().to_vec()).collect(),
            covariances: g
                .covariances
                .into_iter()
                .map(|c| c.matrix().to_vec())
                .collect(),
            log_norm: g.log_norm,
            iterations: g.iterations,
        }
    }
}

impl TryFrom<GmmFields> for Gmm {
    type Error = StatsError;

    /// The mixture rebuilt from the stored weights, means and covariances (checked as
    /// [`Gmm::revalidated`] does).
    fn try_from(f: GmmFields) -> Result<Gmm, StatsError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&f.weights)
            || !f.means.iter().all(|m| finite(m))
            || !f.covariances.iter().all(|c| finite(c))
        {
            return Err(StatsError::BadData(
                "mixture parameters are not finite".into(),
            ));
        }
        let mut g = Gmm::new(f.weights, f.means, f.covariances)?;
        if g.dims != f.dims {
            return Err(StatsError::BadData(format!(
                "mixture of {} dims with {}-dim means",
                f.dims, g.dims
            )));
        }
        g.iterations = f.iterations;
        Ok(g)
    }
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
        let mut factored = Vec::with_capacity(k);
        let mut log_norm = Vec::with_capacity(k);
        for (c, (w, cov)) in weights.iter().zip(covariances).enumerate() {
            if means[c].len() != d || cov.len() != d * d {
                return Err(StatsError::BadData(
                    "mixture parameters of mismatched sizes".into(),
                ));
            }
            let cov = Covariance::new(cov, d).ok_or(StatsError::Singular(c))?;
            log_norm.push((w / total).ln() - 0.5 * d as f64 * LN_2PI - cov.half_log_det());
            factored.push(cov);
        }
        Ok(Gmm {
            dims: d,
            weights: weights.iter().map(|w| w / total).collect(),
            means,
            covariances: factored,
            log_norm,
            iterations: 0,
        })
    }

    /// Component `c`'s covariance and its factor.
    pub fn covariance(&self, c: usize) -> &Covariance {
        &self.covariances[c]
    }

    /// Every component's covariance, in component order.
    pub fn covariances(&self) -> &[Covariance] {
        &self.covariances
    }

    /// The same mixture rebuilt from its weights, means and covariances, with every number
    /// checked finite (a decoded file's Cholesky factors are never trusted).
    pub fn revalidated(&self) -> Result<Gmm, StatsError> {
        Gmm::try_from(GmmFields::from(self.clone()))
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
            self.covariances[c].whiten(y);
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
            self.covariances[c].solve(&mut y);
            for i in 0..d {
                grad[i] += gamma * y[i];
            }
        }
        lp
    }

    /// Free parameters: `k − 1 + k d + k d (d + 1) / 2`.
    pub fn num_parameters(&self) -> usize {
        let (k, d) = (self.components(), self.dims);
        k - 1 + k * d + k * d * (d + 1) / 2
    }

    /// Bayesian information criterion on `data`: `−2 log L + p log n`.
    pub fn bic(&self, data: &[f64]) -> f64 {
        self.bic_at(self.mean_log_likelihood(data), data.len() / self.dims)
    }

    /// [`Gmm::bic`] from a mean log-likelihood already computed on `n` points.
    pub fn bic_at(&self, mean_log_likelihood: f64, n: usize) -> f64 {
        let n = n as f64;
        -2.0 * mean_log_likelihood * n + self.num_parameters() as f64 * n.ln()
    }

    /// Akaike information criterion on `data`: `−2 log L + 2 p`.
    pub fn aic(&self, data: &[f64]) -> f64 {
        self.aic_at(self.mean_log_likelihood(data), data.len() / self.dims)
    }

    /// [`Gmm::aic`] from a mean log-likelihood already computed on `n` points.
    pub fn aic_at(&self, mean_log_likelihood: f64, n: usize) -> f64 {
        -2.0 * mean_log_likelihood * n as f64 + 2.0 * self.num_parameters() as f64
    }

    /// One draw from component `c`, written to `out`.
    pub fn sample_component(&self, c: usize, rng: &mut impl Rng, out: &mut [f64]) {
        let d = self.dims;
        let z: Vec<f64> = (0..d).map(|_| StandardNormal.sample(rng)).collect();
        self.covariances[c].color(&z, out);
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
}
