//! The paper's nonlinear baseline: the Bayesian GPLVM (Titsias & Lawrence 2010) with the
//! discriminative prior of Urtasun & Darrell (2007), as GPy's `DPBayesianGPLVM` defines it.
//!
//! Observations are the functional data in Gram-orthonormal coordinates (what FPCA sees),
//! centred by their mean. [`bound`] evaluates the variational bound and its gradient in
//! closed form.

mod bound;
mod fit;
mod prior;

pub use bound::{BoundError, GplvmParameters, KMM_JITTER, Observations, bound};
pub use fit::{
    FittedGplvm, GplvmParams, GplvmReport, coordinates, fit_gplvm, initial_parameters,
    numpy_permutation, objective, optimize, prior_labels,
};
pub use prior::DiscriminativePrior;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_case(seed: u64) -> (Observations, GplvmParameters) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let (n, q, m, p) = (9, 2, 4, 5);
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
        (Observations::new(&y, n, p), params)
    }

    #[test]
    fn the_bound_gradient_matches_central_differences() {
        for seed in 0..3 {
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
