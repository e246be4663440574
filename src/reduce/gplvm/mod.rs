//! The paper's nonlinear baseline: the Bayesian GPLVM (Titsias & Lawrence 2010) with the
//! discriminative prior of Urtasun & Darrell (2007), as GPy's `DPBayesianGPLVM` defines it.
//!
//! Observations are the functional data in Gram-orthonormal coordinates (what FPCA sees),
//! centred by their mean. [`bound`] evaluates the variational bound and its gradient in
//! closed form.

mod bound;
mod fit;
mod infer;
mod logexp;
mod new_point;
mod numpy_rng;
mod optimize;
mod params;
mod prior;
mod psi;

pub use bound::{BoundError, KMM_JITTER, Observations, bound};
pub use fit::{
    FittedGplvm, GplvmInit, GplvmParams, GplvmReport, coordinates, fit_gplvm, initial_parameters,
    prior_labels,
};
pub use infer::InferredPoint;
pub use numpy_rng::numpy_permutation;
pub use optimize::{Optimized, objective, optimize};
pub use params::GplvmParameters;
pub use prior::DiscriminativePrior;

/// Random observations (N × P, row-major, uncentred) and parameters for the unit tests.
/// Seeds 0–2: N = 9 > P = 5; seeds 3–5: N = 7 < P = 11.
#[cfg(test)]
pub(super) fn random_data(seed: u64) -> (Vec<f64>, usize, usize, GplvmParameters) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let (n, q, m, p) = if seed < 3 {
        (9, 2, 4, 5)
    } else {
        (7, 2, 4, 11)
    };
    let y: Vec<f64> = (0..n * p).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let params = GplvmParameters {
        dims: q,
        mean: (0..n * q).map(|_| rng.gen_range(-1.5..1.5)).collect(),
        variance: (0..n * q).map(|_| rng.gen_range(0.05..0.5)).collect(),
        inducing: (0..m * q).map(|_| rng.gen_range(-1.5..1.5)).collect(),
        rbf_variance: 1.3,
        lengthscale: vec![0.9, 1.7],
        white_variance: 0.05,
        noise_variance: 0.2,
    };
    (y, n, p, params)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Seeds 0–2: N > P (Y itself); seeds 3–5: N < P (the QR factor of Y Yᵀ).
    fn random_case(seed: u64) -> (Observations, GplvmParameters) {
        let (y, n, p, params) = random_data(seed);
        (Observations::new(&y, n, p), params)
    }

    #[test]
    fn the_bound_gradient_matches_central_differences() {
        for seed in 0..6 {
            let (obs, p) = random_case(seed);
            let mut grad = vec![0.0; p.len()];
            let f = bound(&obs, &p, Some(&mut grad)).unwrap();
            assert!(f.is_finite());
            let theta = p.to_vector();
            for i in 0..theta.len() {
                let h = 1e-6 * theta[i].abs().max(1.0);
                let at = |delta: f64| {
                    let mut t = theta.clone();
                    t[i] += delta;
                    bound(&obs, &p.from_vector(&t), None).unwrap()
                };
                let numeric = (at(h) - at(-h)) / (2.0 * h);
                let scale = numeric.abs().max(grad[i].abs()).max(1e-3);
                assert!(
                    (numeric - grad[i]).abs() / scale < 1e-5,
                    "seed {seed}, parameter {i}: analytic {} numeric {numeric}",
                    grad[i]
                );
            }
        }
    }

    /// Small noise (β = 10⁵) and nearly coincident inducing inputs: the regime the optimizer
    /// passes through on real data, where subtracting β K⁻¹, β Σ⁻¹ and β³ Σ⁻¹ H Σ⁻¹ after the
    /// back-substitution gave gradients 10¹⁰ times too large.
    #[test]
    fn the_gradient_stays_exact_when_the_noise_is_small() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let (n, q, m, p) = (30, 2, 6, 40);
        let x: Vec<f64> = (0..n * q).map(|_| rng.gen_range(-1.5..1.5)).collect();
        // Smooth data of the latent points, so that a small noise variance is plausible.
        let y: Vec<f64> = (0..n)
            .flat_map(|i| {
                let (a, b) = (x[i * q], x[i * q + 1]);
                (0..p)
                    .map(move |j| (a * (j as f64 * 0.3).sin() + b * (j as f64 * 0.7).cos()).tanh())
            })
            .collect();
        let mut inducing: Vec<f64> = (0..m * q).map(|_| rng.gen_range(-1.5..1.5)).collect();
        inducing[2] = inducing[0] + 1e-3;
        inducing[3] = inducing[1] - 1e-3;
        let params = GplvmParameters {
            dims: q,
            mean: x,
            variance: (0..n * q).map(|_| rng.gen_range(0.001..0.01)).collect(),
            inducing,
            rbf_variance: 2.0,
            lengthscale: vec![0.8, 1.1],
            white_variance: 1e-6,
            noise_variance: 1e-5,
        };
        let obs = Observations::new(&y, n, p);
        let mut grad = vec![0.0; params.len()];
        bound(&obs, &params, Some(&mut grad)).unwrap();
        let theta = params.to_vector();
        for trial in 0..4 {
            // A random direction, scaled per entry (relative for the positive parameters).
            let dir: Vec<f64> = theta
                .iter()
                .map(|t| rng.gen_range(-1.0..1.0) * t.abs().clamp(1e-3, 1.0))
                .collect();
            let h = 1e-6;
            let at = |s: f64| {
                let t: Vec<f64> = theta.iter().zip(&dir).map(|(t, d)| t + s * d).collect();
                bound(&obs, &params.from_vector(&t), None).unwrap()
            };
            let numeric = (at(h) - at(-h)) / (2.0 * h);
            let analytic: f64 = grad.iter().zip(&dir).map(|(g, d)| g * d).sum();
            assert!(
                (numeric - analytic).abs() <= 1e-4 * analytic.abs().max(1.0),
                "direction {trial}: analytic {analytic:e}, numeric {numeric:e}"
            );
        }
    }

    #[test]
    fn the_permutation_is_numpys() {
        // numpy: np.random.RandomState(0).permutation(10) and (20)[:5].
        assert_eq!(numpy_permutation(10, 0), [2, 8, 4, 9, 1, 6, 7, 3, 0, 5]);
        assert_eq!(numpy_permutation(20, 0)[..5], [18, 1, 19, 8, 10]);
    }

    #[test]
    fn bad_parameters_are_an_error_not_nan() {
        let (obs, mut p) = random_case(7);
        p.noise_variance = -1.0;
        assert_eq!(bound(&obs, &p, None), Err(BoundError::BadParameter));
        let (obs, mut p) = random_case(7);
        p.mean[0] = f64::NAN;
        assert_eq!(bound(&obs, &p, None), Err(BoundError::BadParameter));
    }
}
