//! [`GplvmParameters`]: every parameter of the model, and its flat vector for the optimizer.

/// Every parameter of the model, in natural (untransformed) units.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GplvmParameters {
    /// Latent dims Q.
    pub dims: usize,
    /// Variational means μ, N × Q row-major.
    pub mean: Vec<f64>,
    /// Variational variances S, N × Q (diagonal covariances), all > 0.
    pub variance: Vec<f64>,
    /// Inducing inputs Z, M × Q.
    pub inducing: Vec<f64>,
    /// RBF variance σ_f².
    pub rbf_variance: f64,
    /// RBF lengthscales ℓ_q (ARD), Q.
    pub lengthscale: Vec<f64>,
    /// White-noise kernel variance σ_w².
    pub white_variance: f64,
    /// Gaussian likelihood variance σ² = 1/β.
    pub noise_variance: f64,
}

impl GplvmParameters {
    pub fn num_points(&self) -> usize {
        self.mean.len() / self.dims.max(1)
    }

    pub fn num_inducing(&self) -> usize {
        self.inducing.len() / self.dims.max(1)
    }

    /// The parameters as one vector: μ, S, Z, σ_f², ℓ, σ_w², σ² (GPy's order).
    pub fn to_vector(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.len());
        v.extend(&self.mean);
        v.extend(&self.variance);
        v.extend(&self.inducing);
        v.push(self.rbf_variance);
        v.extend(&self.lengthscale);
        v.push(self.white_variance);
        v.push(self.noise_variance);
        v
    }

    /// The length of [`GplvmParameters::to_vector`].
    pub fn len(&self) -> usize {
        self.mean.len() + self.variance.len() + self.inducing.len() + self.lengthscale.len() + 3
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Reads a vector in the order of [`GplvmParameters::to_vector`] (same shapes as `self`).
    pub fn from_vector(&self, v: &[f64]) -> GplvmParameters {
        let (nq, mq, q) = (self.mean.len(), self.inducing.len(), self.dims);
        let mut at = 0;
        let mut take = |n: usize| {
            let s = v[at..at + n].to_vec();
            at += n;
            s
        };
        let mean = take(nq);
        let variance = take(nq);
        let inducing = take(mq);
        let rbf_variance = take(1)[0];
        let lengthscale = take(q);
        let white_variance = take(1)[0];
        let noise_variance = take(1)[0];
        GplvmParameters {
            dims: q,
            mean,
            variance,
            inducing,
            rbf_variance,
            lengthscale,
            white_variance,
            noise_variance,
        }
    }

    /// Which entries of the vector must stay positive (all but μ and Z).
    pub fn positive_mask(&self) -> Vec<bool> {
        let mut m = Vec::with_capacity(self.len());
        m.extend(std::iter::repeat_n(false, self.mean.len()));
        m.extend(std::iter::repeat_n(true, self.variance.len()));
        m.extend(std::iter::repeat_n(false, self.inducing.len()));
        m.extend(std::iter::repeat_n(true, self.lengthscale.len() + 3));
        m
    }
}
