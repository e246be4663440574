//! Fitting the DP-Bayesian GPLVM with L-BFGS-B and back-projection by the GP predictive mean
//! (projection of new clips is `infer.rs`).

use faer::Mat;

use super::bound::{Observations, posterior, rbf_cross};
use super::numpy_rng::numpy_permutation;
use super::optimize::optimize;
use super::params::GplvmParameters;
use super::prior::DiscriminativePrior;
use crate::progress::Progress;
use crate::reduce::{FunctionalSet, InvalidReduction, ReduceError};

/// Settings of a DP-Bayesian GPLVM fit (defaults: the peer's, except the evaluation budget).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GplvmParams {
    /// Inducing inputs M (at most the clips).
    pub inducing: usize,
    /// k-means++ classes of the discriminative prior.
    pub clusters: usize,
    /// σ² of the prior (GPy's constant).
    pub sigma2: f64,
    /// `false`: the plain Bayesian GPLVM.
    pub prior: bool,
    /// L-BFGS-B iterations (and objective evaluations) at most. The default is 1,500, half
    /// as many again as GPy's 1,000: at 1,000 some fits ended above GPy's objective, at 1,500
    /// none did (the `bench gplvm --peer` figures are in docs/method.md).
    pub max_iterations: usize,
    /// Seed of the inducing-input permutation and of k-means++.
    pub seed: u64,
    /// Where the latent means and lengthscales start.
    pub init: GplvmInit,
}

/// Where a GPLVM fit starts: both from the FPCA scores (the paper's start), as GPy's own
/// `BayesianGPLVM` prepares them or raw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GplvmInit {
    /// GPy's `BayesianGPLVM` start (`initialize_latent('PCA')`, the peer's default): the scores
    /// standardized per dimension and ARD lengthscale `k` = the largest variance fraction /
    /// dimension `k`'s, i.e. `(s₀ / s_k)²` for singular values `s`. Every clip is then within
    /// a few lengthscales of the others, so the RBF kernel sees them all.
    #[default]
    Standardized,
    /// The raw scores and lengthscales 1 (the earlier start, the peer's `--init raw`). On data in
    /// centimetres the scores lie tens of units apart, the kernel is about 0 between any two
    /// clips, and the fit can slide to the noise-only solution: every clip the mean.
    Raw,
}

impl GplvmInit {
    /// The name used by `--gplvm-init` and the peer's `--init`.
    pub fn name(self) -> &'static str {
        match self {
            GplvmInit::Standardized => "standardized",
            GplvmInit::Raw => "raw",
        }
    }

    pub fn from_name(s: &str) -> Option<GplvmInit> {
        [GplvmInit::Standardized, GplvmInit::Raw]
            .into_iter()
            .find(|i| i.name() == s)
    }
}

impl Default for GplvmParams {
    fn default() -> GplvmParams {
        GplvmParams {
            inducing: 20,
            clusters: 3,
            sigma2: 100.0,
            prior: true,
            max_iterations: 1500,
            seed: 0,
            init: GplvmInit::Standardized,
        }
    }
}

/// What the optimizer did (the `gplvm` entries of `evaluate-npz --json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GplvmReport {
    pub objective_initial: f64,
    pub objective: f64,
    pub iterations: usize,
    pub evaluations: usize,
}

/// A fitted DP-Bayesian GPLVM.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FittedGplvm {
    pub params: GplvmParameters,
    /// The prior's per-dimension weights λ (empty without the prior).
    pub lamda: Vec<f64>,
    pub labels: Vec<usize>,
    /// Mean of the observations (P), added back on prediction.
    pub y_mean: Vec<f64>,
    /// β Σ⁻¹ Ψ1ᵀ Y (M × P row-major).
    pub woodbury: Vec<f64>,
    /// Lower Cholesky factor of the basis Gram matrix (K × K row-major).
    pub gram_factor: Vec<f64>,
    pub basis_size: usize,
    pub feature_dims: usize,
    /// Variance of the latent means along each latent dimension.
    pub variances: Vec<f64>,
    /// The training clips' coordinates (N × P, uncentred): a training clip projects to its
    /// own variational mean, as the peer's training errors use.
    pub training: Vec<f64>,
    pub objective_initial: f64,
    pub objective: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub seconds: f64,
    /// What projecting new clips needs, computed on first use (not saved).
    #[serde(skip)]
    pub(super) new_point_terms: super::new_point::NewPointCache,
}

/// Gram-orthonormal coordinates of every clip (N × K·D, row-major per clip: Lᵀ C).
pub fn coordinates(set: &FunctionalSet) -> (Vec<f64>, Mat<f64>) {
    let l = set.gram_factor();
    let (k, d) = (set.basis_size(), set.dims);
    let mut out = Vec::with_capacity(set.len() * k * d);
    for n in 0..set.len() {
        let c = set.clip(n);
        for a in 0..k {
            for j in 0..d {
                out.push((0..k).map(|b| l[(b, a)] * c[b * d + j]).sum::<f64>());
            }
        }
    }
    (out, l)
}

/// Class labels by the peer's rule: k-means++ (10 starts) on the root-relative joint positions
/// of the spline-fitted curves, flattened per clip.
pub fn prior_labels(
    set: &FunctionalSet,
    clusters: usize,
    seed: u64,
) -> Result<Vec<usize>, ReduceError> {
    let mut data = set.joint_position_curves();
    let joints = set.skeleton.num_joints();
    for frame in data.chunks_exact_mut(joints * 3) {
        let root = [frame[0], frame[1], frame[2]];
        for (i, v) in frame.iter_mut().enumerate() {
            *v -= root[i % 3];
        }
    }
    let mut params = crate::cluster::KMeansParams::new(clusters, seed);
    params.runs = 10;
    let width = data.len() / set.len().max(1);
    crate::cluster::kmeans_labels(&data, set.len(), width, &params)
        .map_err(|e| ReduceError::Optimizer(format!("prior labels: {e}")))
}

/// The peer's start: the centred observations' scores on their leading q principal directions
/// (prepared as `init` says), variances 0.1, inducing inputs = the means of M clips of a seeded
/// permutation, kernel variance, white noise and noise 1.
pub fn initial_parameters(
    y: &[f64],
    (n, p): (usize, usize),
    q: usize,
    m: usize,
    seed: u64,
    init: GplvmInit,
) -> Result<GplvmParameters, ReduceError> {
    let ym = Mat::from_fn(n, p, |i, j| y[i * p + j]);
    let svd = ym
        .thin_svd()
        .map_err(|e| ReduceError::Optimizer(format!("SVD: {e:?}")))?;
    let (u, s) = (svd.U(), svd.S());
    let mut mean = vec![0.0; n * q];
    for i in 0..n {
        for k in 0..q {
            mean[i * q + k] = u[(i, k)] * s[k];
        }
    }
    let mut lengthscale = vec![1.0; q];
    if init == GplvmInit::Standardized {
        standardize_columns(&mut mean, q);
        let largest = s[0] * s[0];
        for (k, l) in lengthscale.iter_mut().enumerate() {
            let own = s[k] * s[k];
            if own > 0.0 {
                *l = largest / own;
            }
        }
    }
    let order = numpy_permutation(n, seed as u32);
    let inducing = order[..m]
        .iter()
        .flat_map(|&i| mean[i * q..(i + 1) * q].to_vec())
        .collect();
    Ok(GplvmParameters {
        dims: q,
        mean,
        variance: vec![0.1; n * q],
        inducing,
        rbf_variance: 1.0,
        lengthscale,
        white_variance: 1.0,
        noise_variance: 1.0,
    })
}

/// Centres every column of the row-major `n × q` matrix and divides it by its standard
/// deviation (population, as numpy's `std`); a constant column is only centred.
fn standardize_columns(x: &mut [f64], q: usize) {
    let n = (x.len() / q.max(1)) as f64;
    for k in 0..q {
        let mean = x.iter().skip(k).step_by(q).sum::<f64>() / n;
        let var = x
            .iter()
            .skip(k)
            .step_by(q)
            .map(|v| (v - mean).powi(2))
            .sum::<f64>()
            / n;
        let sd = var.sqrt();
        for v in x.iter_mut().skip(k).step_by(q) {
            *v -= mean;
            if sd > 0.0 {
                *v /= sd;
            }
        }
    }
}

/// Fits the model on the clips of `set` at `dims` latent dimensions.
pub fn fit_gplvm(
    set: &FunctionalSet,
    dims: usize,
    settings: &GplvmParams,
    progress: &dyn Progress,
) -> Result<FittedGplvm, ReduceError> {
    let started = std::time::Instant::now();
    let n = set.len();
    if dims == 0 || dims >= n {
        return Err(ReduceError::Optimizer(format!(
            "GPLVM: {dims} latent dims for {n} clips; it needs 1 ≤ dims < clips"
        )));
    }
    let (raw, l) = coordinates(set);
    let p = raw.len() / n;
    let mut y_mean = vec![0.0; p];
    for row in raw.chunks_exact(p) {
        for (m, v) in y_mean.iter_mut().zip(row) {
            *m += v / n as f64;
        }
    }
    let y: Vec<f64> = raw
        .chunks_exact(p)
        .flat_map(|row| {
            row.iter()
                .zip(&y_mean)
                .map(|(v, m)| v - m)
                .collect::<Vec<_>>()
        })
        .collect();
    if y.iter().all(|v| v.abs() < 1e-12) {
        return Err(ReduceError::Optimizer(
            "GPLVM: the clips are identical (constant data)".into(),
        ));
    }
    let obs = Observations::new(&y, n, p);
    let m = settings.inducing.min(n).max(1);
    let start = initial_parameters(&y, (n, p), dims, m, settings.seed, settings.init)?;
    let labels = if settings.prior {
        prior_labels(set, settings.clusters, settings.seed)?
    } else {
        Vec::new()
    };
    let prior = DiscriminativePrior {
        labels: labels.clone(),
        sigma2: settings.sigma2,
    };
    let (fitted, lamda, f0, f, iterations, evaluations) = optimize(
        &obs,
        start,
        settings.prior.then_some(&prior),
        settings.max_iterations,
        progress,
    )?;
    let mut model = FittedGplvm::at_parameters(
        raw,
        y_mean,
        fitted,
        (lamda, labels),
        (l, set.basis_size(), set.dims),
    )?;
    model.objective_initial = f0;
    model.objective = f;
    model.iterations = iterations;
    model.evaluations = evaluations;
    model.seconds = started.elapsed().as_secs_f64();
    Ok(model)
}

impl FittedGplvm {
    /// The model at given parameters: `training` (N × P, uncentred) and its mean `y_mean`,
    /// the prior's weights and labels, and the basis (its Gram factor L, K basis functions,
    /// D feature dims, with P = K·D). Computes the predictive weights; the optimizer's
    /// figures are left at zero. A fit ends here; so do the cross-checks at GPy's saved
    /// parameters.
    pub fn at_parameters(
        training: Vec<f64>,
        y_mean: Vec<f64>,
        params: GplvmParameters,
        (lamda, labels): (Vec<f64>, Vec<usize>),
        (gram, basis_size, feature_dims): (Mat<f64>, usize, usize),
    ) -> Result<FittedGplvm, ReduceError> {
        let (n, q, p) = (params.num_points(), params.dims, y_mean.len());
        if training.len() != n * p || basis_size * feature_dims != p || gram.nrows() != basis_size {
            return Err(ReduceError::Optimizer(format!(
                "GPLVM: {} training values for {n} points of {p} dims and a basis of {basis_size} × {feature_dims}",
                training.len()
            )));
        }
        let centred: Vec<f64> = training
            .chunks_exact(p)
            .flat_map(|row| row.iter().zip(&y_mean).map(|(v, m)| v - m))
            .collect();
        let w = posterior(&Observations::new(&centred, n, p), &params)
            .map_err(|e| ReduceError::Optimizer(e.to_string()))?
            .woodbury_vector;
        let variances = (0..q)
            .map(|j| {
                let m = (0..n).map(|i| params.mean[i * q + j]).sum::<f64>() / n as f64;
                (0..n)
                    .map(|i| (params.mean[i * q + j] - m).powi(2))
                    .sum::<f64>()
                    / (n as f64 - 1.0).max(1.0)
            })
            .collect();
        let k = basis_size;
        Ok(FittedGplvm {
            variances,
            training,
            woodbury: (0..w.nrows())
                .flat_map(|i| (0..w.ncols()).map(move |j| (i, j)))
                .map(|(i, j)| w[(i, j)])
                .collect(),
            gram_factor: (0..k)
                .flat_map(|i| (0..k).map(move |j| (i, j)))
                .map(|(i, j)| gram[(i, j)])
                .collect(),
            params,
            lamda,
            labels,
            y_mean,
            basis_size: k,
            feature_dims,
            objective_initial: 0.0,
            objective: 0.0,
            iterations: 0,
            evaluations: 0,
            seconds: 0.0,
            new_point_terms: Default::default(),
        })
    }
}

impl FittedGplvm {
    pub fn dims(&self) -> usize {
        self.params.dims
    }

    pub fn report(&self) -> GplvmReport {
        GplvmReport {
            objective_initial: self.objective_initial,
            objective: self.objective,
            iterations: self.iterations,
            evaluations: self.evaluations,
        }
    }

    /// Checks sizes against `k` basis functions and `d` feature dims, and that every number
    /// is finite and every variance positive (model files).
    pub fn validate(&self, k: usize, d: usize) -> Result<(), InvalidReduction> {
        let p = &self.params;
        let (q, m, n) = (p.dims, p.num_inducing(), p.num_points());
        let obs = k * d;
        let ok = q > 0
            && self.basis_size == k
            && self.feature_dims == d
            && p.mean.len() == n * q
            && p.variance.len() == n * q
            && p.inducing.len() == m * q
            && p.lengthscale.len() == q
            && self.y_mean.len() == obs
            && self.woodbury.len() == m * obs
            && self.gram_factor.len() == k * k
            && self.variances.len() == q
            && self.training.len() == n * obs;
        if !ok {
            return Err(InvalidReduction::GplvmSizes);
        }
        let finite = p
            .to_vector()
            .iter()
            .chain(&self.y_mean)
            .chain(&self.woodbury)
            .chain(&self.gram_factor)
            .chain(&self.variances)
            .chain(&self.training)
            .all(|v| v.is_finite());
        let positive = p.lengthscale.iter().all(|l| *l > 0.0)
            && p.rbf_variance > 0.0
            && p.noise_variance > 0.0
            && (0..k).all(|i| self.gram_factor[i * k + i] > 0.0);
        if !finite || !positive {
            return Err(InvalidReduction::GplvmValues);
        }
        Ok(())
    }

    /// The GP predictive mean at latent points (rows × Q) in observation coordinates
    /// (rows × P), the mean added back.
    pub fn predict(&self, x: &[f64]) -> Vec<f64> {
        let kx = rbf_cross(&self.params, x);
        let p = self.y_mean.len();
        let m = self.params.num_inducing();
        let mut out = Vec::with_capacity(kx.nrows() * p);
        for i in 0..kx.nrows() {
            for j in 0..p {
                let v: f64 = (0..m).map(|b| kx[(i, b)] * self.woodbury[b * p + j]).sum();
                out.push(v + self.y_mean[j]);
            }
        }
        out
    }

    /// Spline coefficients (K × D) of the predictive mean at one latent point.
    pub fn back_project(&self, x: &[f64]) -> Vec<f64> {
        let y = self.predict(&x[..self.dims()]);
        let (k, d) = (self.basis_size, self.feature_dims);
        // Y = Lᵀ C: solve the upper-triangular system Lᵀ C = Y per feature column.
        let mut c = vec![0.0; k * d];
        for j in 0..d {
            for a in (0..k).rev() {
                let mut s = y[a * d + j];
                for b in a + 1..k {
                    s -= self.gram_factor[b * k + a] * c[b * d + j];
                }
                c[a * d + j] = s / self.gram_factor[a * k + a];
            }
        }
        c
    }
}
