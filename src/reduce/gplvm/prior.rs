//! The discriminative prior on the latent means (Urtasun & Darrell 2007) as GPy's
//! `DGPLVM_Lamda` defines it: with x' = X diag(λ), class means Mᵢ, overall mean M₀,
//!
//! S_b = Σᵢ (Nᵢ/N) (Mᵢ − M₀)(Mᵢ − M₀)ᵀ,  S_w = (1/N) Σᵢ Σ_{k∈i} (x'_k − Mᵢ)(x'_k − Mᵢ)ᵀ,
//! A = S_b + 0.9 I (GPy's constant),  ln p(X) = −tr(A⁻¹ S_w) / σ².
//!
//! The gradient with respect to X and λ is the exact derivative of that value.

use faer::Mat;
use faer::linalg::solvers::Solve as _;

/// The constant GPy's `DGPLVM_Lamda.lnpdf` adds to the diagonal of S_b before inverting it.
pub const SB_REGULARIZATION: f64 = 0.9;

/// The prior's settings: class labels of the clips and σ² (GPy: 100).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DiscriminativePrior {
    pub labels: Vec<usize>,
    pub sigma2: f64,
}

impl DiscriminativePrior {
    /// ln p(X) for means `x` (N × Q) and weights `lamda` (Q); with `grad`, adds ∂/∂x to
    /// `grad.0` (N × Q) and ∂/∂λ to `grad.1` (Q). `None` when S_b + regularization is singular
    /// (it cannot be with the regularization, unless values are not finite).
    pub fn log_density(
        &self,
        x: &[f64],
        lamda: &[f64],
        grad: Option<(&mut [f64], &mut [f64])>,
    ) -> Option<f64> {
        let q = lamda.len();
        let n = self.labels.len();
        if n == 0 || x.len() != n * q {
            return None;
        }
        let classes = self.labels.iter().max().map_or(0, |m| m + 1);
        let nf = n as f64;
        let xp: Vec<f64> = (0..n * q).map(|i| x[i] * lamda[i % q]).collect();
        let mut counts = vec![0usize; classes];
        let mut means = vec![0.0; classes * q];
        let mut m0 = vec![0.0; q];
        for (k, &c) in self.labels.iter().enumerate() {
            counts[c] += 1;
            for j in 0..q {
                means[c * q + j] += xp[k * q + j];
                m0[j] += xp[k * q + j] / nf;
            }
        }
        for c in 0..classes {
            if counts[c] > 0 {
                for j in 0..q {
                    means[c * q + j] /= counts[c] as f64;
                }
            }
        }
        let mut sb = Mat::<f64>::zeros(q, q);
        for c in (0..classes).filter(|&c| counts[c] > 0) {
            let w = counts[c] as f64 / nf;
            for a in 0..q {
                for b in 0..q {
                    sb[(a, b)] += w * (means[c * q + a] - m0[a]) * (means[c * q + b] - m0[b]);
                }
            }
        }
        let mut sw = Mat::<f64>::zeros(q, q);
        for (k, &c) in self.labels.iter().enumerate() {
            for a in 0..q {
                for b in 0..q {
                    sw[(a, b)] += (xp[k * q + a] - means[c * q + a])
                        * (xp[k * q + b] - means[c * q + b])
                        / nf;
                }
            }
        }
        let mut a = sb.clone();
        for j in 0..q {
            a[(j, j)] += SB_REGULARIZATION;
        }
        let lu = a.partial_piv_lu();
        let p = lu.solve(Mat::<f64>::identity(q, q));
        if p.col_iter()
            .flat_map(|c| c.iter().copied().collect::<Vec<_>>())
            .any(|v| !v.is_finite())
        {
            return None;
        }
        let psw = &p * &sw;
        let trace: f64 = (0..q).map(|j| psw[(j, j)]).sum();
        let value = -trace / self.sigma2;
        if !value.is_finite() {
            return None;
        }
        if let Some((gx, gl)) = grad {
            let r = &psw * &p; // A⁻¹ S_w A⁻¹ (S_w and A symmetric)
            let scale = -1.0 / self.sigma2 * 2.0 / nf;
            for (k, &c) in self.labels.iter().enumerate() {
                for a in 0..q {
                    let mut g = 0.0;
                    for b in 0..q {
                        g += p[(a, b)] * (xp[k * q + b] - means[c * q + b])
                            - r[(a, b)] * (means[c * q + b] - m0[b]);
                    }
                    let g = scale * g; // ∂ ln p / ∂x'_ka
                    gx[k * q + a] += g * lamda[a];
                    gl[a] += g * x[k * q + a];
                }
            }
        }
        Some(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_prior_gradient_matches_central_differences() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let (n, q) = (14, 3);
        let prior = DiscriminativePrior {
            labels: (0..n).map(|i| i % 3).collect(),
            sigma2: 100.0,
        };
        let x: Vec<f64> = (0..n * q).map(|_| rng.gen_range(-2.0..2.0)).collect();
        let lamda = vec![1.0, 0.7, 1.4];
        let (mut gx, mut gl) = (vec![0.0; n * q], vec![0.0; q]);
        let f = prior
            .log_density(&x, &lamda, Some((&mut gx, &mut gl)))
            .unwrap();
        assert!(f < 0.0);
        let h = 1e-6;
        for i in 0..n * q {
            let mut a = x.clone();
            let mut b = x.clone();
            a[i] += h;
            b[i] -= h;
            let num = (prior.log_density(&a, &lamda, None).unwrap()
                - prior.log_density(&b, &lamda, None).unwrap())
                / (2.0 * h);
            assert!(
                (num - gx[i]).abs() < 1e-5 * num.abs().max(1e-3),
                "x {i}: {num} vs {}",
                gx[i]
            );
        }
        for j in 0..q {
            let mut a = lamda.clone();
            let mut b = lamda.clone();
            a[j] += h;
            b[j] -= h;
            let num = (prior.log_density(&x, &a, None).unwrap()
                - prior.log_density(&x, &b, None).unwrap())
                / (2.0 * h);
            assert!(
                (num - gl[j]).abs() < 1e-5 * num.abs().max(1e-3),
                "λ {j}: {num} vs {}",
                gl[j]
            );
        }
    }
}
