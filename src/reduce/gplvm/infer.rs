//! Projection of new clips: GPy's `infer_newX`. With the model fixed, a new observation y*
//! gets its own q(x*) = N(μ*, diag S*), the maximizer of its part of the bound,
//!
//! F* = β y*ᵀ Wᵀ ψ1(x*) + tr(½β (D (Kmm⁻¹ − Σ⁻¹) − W Wᵀ) Ψ2(x*)) − ½βD ψ0 − KL(q(x*) ‖ N(0, I)),
//!
//! with W = β Σ⁻¹ Ψ1ᵀ Y the woodbury vector (M × P) of the training fit, by L-BFGS-B from the
//! variational posterior of the nearest training clip (GPy's `init = "L2"`).

use std::sync::Arc;

use faer::Mat;

use super::bound::{Observations, posterior};
use super::fit::FittedGplvm;
use super::logexp::{logexp, logexp_inverse, logexp_slope};
use super::new_point::NewPointTerms;
use super::params::GplvmParameters;
use super::psi::{PsiGradient, psi_gradient, psi1, psi2};

/// The latent distribution inferred for one new observation.
#[derive(Clone, Debug, PartialEq)]
pub struct InferredPoint {
    pub mean: Vec<f64>,
    pub variance: Vec<f64>,
    /// F* at the optimum (larger is better).
    pub bound: f64,
}

impl FittedGplvm {
    fn new_point_terms(&self) -> Option<Arc<NewPointTerms>> {
        self.new_point_terms
            .0
            .get_or_init(|| {
                let p = self.y_mean.len();
                let n = self.params.num_points();
                let centred: Vec<f64> = self
                    .training
                    .chunks_exact(p)
                    .flat_map(|row| row.iter().zip(&self.y_mean).map(|(v, m)| v - m))
                    .collect();
                let post = posterior(&Observations::new(&centred, n, p), &self.params).ok()?;
                // GPy's InferenceX floors the noise variance at 1e-6 (the bound at 1e-8).
                let beta = 1.0 / self.params.noise_variance.max(1e-6);
                let w = &post.woodbury_vector;
                let wwt = w * w.transpose();
                let d = p as f64;
                let m = w.nrows();
                let g_psi2 = Mat::from_fn(m, m, |a, b| {
                    0.5 * beta * (d * post.woodbury_inv[(a, b)] - wwt[(a, b)])
                });
                Some(Arc::new(NewPointTerms { beta, g_psi2 }))
            })
            .clone()
    }

    /// F* and its gradient with respect to (μ*, S*) for a centred observation `y`.
    fn new_point_bound(
        &self,
        terms: &NewPointTerms,
        g_psi1: &Mat<f64>,
        mean: &[f64],
        variance: &[f64],
        gradient: Option<&mut [f64]>,
    ) -> f64 {
        let q = self.dims();
        let point = GplvmParameters {
            mean: mean.to_vec(),
            variance: variance.to_vec(),
            ..self.params.clone()
        };
        let psi1 = psi1(&point);
        let (psi2, per_point) = psi2(&point);
        let m = psi1.ncols();
        let d = self.y_mean.len() as f64;
        let psi0 = point.rbf_variance + point.white_variance;
        let mut f = -0.5 * terms.beta * d * psi0;
        for b in 0..m {
            f += g_psi1[(0, b)] * psi1[(0, b)];
            for a in 0..m {
                f += terms.g_psi2[(a, b)] * psi2[(a, b)];
            }
        }
        let mut kl = 0.0;
        for k in 0..q {
            kl += 0.5 * (mean[k] * mean[k] + variance[k] - variance[k].ln() - 1.0);
        }
        f -= kl;
        if let Some(g) = gradient {
            let mut all = vec![0.0; point.len()];
            let mut g_l2 = vec![0.0; q];
            psi_gradient(
                &point,
                PsiGradient {
                    psi1: &psi1,
                    g_psi1,
                    psi2_per_point: per_point,
                    g_psi2: &terms.g_psi2,
                },
                &mut all,
                &mut g_l2,
            );
            for k in 0..q {
                g[k] = all[k] - mean[k];
                g[q + k] = all[q + k] - 0.5 * (1.0 - 1.0 / variance[k]);
            }
        }
        f
    }

    /// The new point's bound F* at a given q(x*) = N(`mean`, diag `variance`) for an
    /// observation `y` in the model's coordinates (uncentred): what [`FittedGplvm::infer`]
    /// maximizes, for comparing its optimum with another implementation's.
    pub fn new_point_bound_at(&self, y: &[f64], mean: &[f64], variance: &[f64]) -> Option<f64> {
        let q = self.dims();
        if y.len() != self.y_mean.len() || mean.len() != q || variance.len() != q {
            return None;
        }
        let terms = self.new_point_terms()?;
        let g_psi1 = self.new_point_psi1_weights(&terms, y);
        Some(self.new_point_bound(&terms, &g_psi1, mean, variance, None))
    }

    /// ∂F*/∂ψ1 = β (y* − ȳ)ᵀ Wᵀ (1 × M).
    fn new_point_psi1_weights(&self, terms: &NewPointTerms, y: &[f64]) -> Mat<f64> {
        let p = self.y_mean.len();
        let centred: Vec<f64> = y.iter().zip(&self.y_mean).map(|(v, m)| v - m).collect();
        let w = &self.woodbury;
        Mat::from_fn(1, self.params.num_inducing(), |_, b| {
            terms.beta * (0..p).map(|j| centred[j] * w[b * p + j]).sum::<f64>()
        })
    }

    /// GPy's `infer_newX` for one observation in the model's coordinates (uncentred, as
    /// [`FittedGplvm::predict`] returns them). `None` when the model cannot be evaluated.
    pub fn infer(&self, y: &[f64]) -> Option<InferredPoint> {
        let (p, q) = (self.y_mean.len(), self.dims());
        let terms = self.new_point_terms()?;
        let g_psi1 = self.new_point_psi1_weights(&terms, y);
        // Start: the nearest training clip's q(x).
        let nearest = self
            .training
            .chunks_exact(p)
            .map(|row| {
                row.iter()
                    .zip(y)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
            })
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)?;
        let mean0 = &self.params.mean[nearest * q..(nearest + 1) * q];
        let var0 = &self.params.variance[nearest * q..(nearest + 1) * q];
        let theta0: Vec<f64> = mean0
            .iter()
            .copied()
            .chain(var0.iter().map(|v| logexp_inverse(*v)))
            .collect();
        let split = |t: &[f64]| -> (Vec<f64>, Vec<f64>) {
            let var = t[q..]
                .iter()
                .map(|v| logexp(*v).max(f64::MIN_POSITIVE))
                .collect();
            (t[..q].to_vec(), var)
        };
        let value = |t: &[f64]| {
            let (mean, var) = split(t);
            let f = -self.new_point_bound(&terms, &g_psi1, &mean, &var, None);
            if f.is_finite() { f } else { f64::MAX }
        };
        let grad = |t: &[f64]| {
            let (mean, var) = split(t);
            let mut g = vec![0.0; 2 * q];
            self.new_point_bound(&terms, &g_psi1, &mean, &var, Some(&mut g));
            for k in 0..q {
                g[q + k] *= logexp_slope(t[q + k]);
            }
            g.into_iter()
                .map(|v| if v.is_finite() { -v } else { 0.0 })
                .collect()
        };
        let start = InferredPoint {
            mean: mean0.to_vec(),
            variance: var0.to_vec(),
            bound: -value(&theta0),
        };
        let bounds = rcompat_lbfgsb::Bounds::unbounded(2 * q);
        let mut control = rcompat_lbfgsb::OptimControl::default_for_dimension(2 * q);
        // GPy's `Model.optimize()`: scipy's L-BFGS-B, 1000 iterations at most.
        control.maxit = 1000;
        control.pgtol = 1e-5;
        let best = match rcompat_lbfgsb::optim_lbfgsb_with_gradient(
            theta0, bounds, value, grad, control,
        ) {
            Ok(r) if r.par.iter().all(|v| v.is_finite()) && -r.value >= start.bound => {
                let (mean, variance) = split(&r.par);
                InferredPoint {
                    mean,
                    variance,
                    bound: -r.value,
                }
            }
            _ => start,
        };
        Some(best)
    }

    /// The latent point of new coefficients (K × D): a training clip's own variational mean,
    /// any other clip's inferred mean μ* ([`FittedGplvm::infer`]).
    pub fn project(&self, coefficients: &[f64]) -> Vec<f64> {
        let (k, d, q) = (self.basis_size, self.feature_dims, self.dims());
        let mut y = vec![0.0; k * d]; // uncentred, as `predict` returns
        for a in 0..k {
            for j in 0..d {
                y[a * d + j] = (0..k)
                    .map(|b| self.gram_factor[b * k + a] * coefficients[b * d + j])
                    .sum();
            }
        }
        let p = y.len();
        if let Some(i) = self
            .training
            .chunks_exact(p)
            .position(|row| row == y.as_slice())
        {
            return self.params.mean[i * q..(i + 1) * q].to_vec();
        }
        match self.infer(&y) {
            Some(point) => point.mean,
            None => vec![0.0; q],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model on the unit tests' random data (9 clips, P = 5 as K = 5 × D = 1, identity
    /// Gram factor).
    fn small_model() -> FittedGplvm {
        let (training, n, p, params) = crate::reduce::gplvm::random_data(0);
        let mut y_mean = vec![0.0; p];
        for row in training.chunks_exact(p) {
            for (a, v) in y_mean.iter_mut().zip(row) {
                *a += v / n as f64;
            }
        }
        FittedGplvm::at_parameters(
            training,
            y_mean,
            params,
            (Vec::new(), Vec::new()),
            (Mat::identity(p, p), p, 1),
        )
        .unwrap()
    }

    #[test]
    fn the_new_point_gradient_matches_central_differences() {
        let model = small_model();
        let terms = model.new_point_terms().unwrap();
        let y = [0.3, -0.2, 0.5, 0.1, -0.4];
        let centred: Vec<f64> = y.iter().zip(&model.y_mean).map(|(v, m)| v - m).collect();
        let m = model.params.num_inducing();
        let g_psi1 = Mat::from_fn(1, m, |_, b| {
            terms.beta
                * (0..5)
                    .map(|j| centred[j] * model.woodbury[b * 5 + j])
                    .sum::<f64>()
        });
        let (mean, var) = (vec![0.4, -0.7], vec![0.3, 0.15]);
        let mut g = vec![0.0; 4];
        model.new_point_bound(&terms, &g_psi1, &mean, &var, Some(&mut g));
        for i in 0..4 {
            let at = |h: f64| {
                let (mut mu, mut s) = (mean.clone(), var.clone());
                if i < 2 {
                    mu[i] += h
                } else {
                    s[i - 2] += h
                }
                model.new_point_bound(&terms, &g_psi1, &mu, &s, None)
            };
            let numeric = (at(1e-6) - at(-1e-6)) / 2e-6;
            assert!(
                (numeric - g[i]).abs() < 1e-6 * numeric.abs().max(1.0),
                "entry {i}: analytic {} numeric {numeric}",
                g[i]
            );
        }
    }

    #[test]
    fn inference_improves_the_new_points_bound_and_recovers_a_training_clip() {
        let model = small_model();
        // A training clip slightly moved: the inferred bound is at least the start's.
        let mut y = model.training[10..15].to_vec();
        y[0] += 0.01;
        let got = model.infer(&y).unwrap();
        assert!(got.mean.iter().chain(&got.variance).all(|v| v.is_finite()));
        assert!(got.variance.iter().all(|v| *v > 0.0));
        let terms = model.new_point_terms().unwrap();
        let centred: Vec<f64> = y.iter().zip(&model.y_mean).map(|(v, m)| v - m).collect();
        let g_psi1 = Mat::from_fn(1, model.params.num_inducing(), |_, b| {
            terms.beta
                * (0..5)
                    .map(|j| centred[j] * model.woodbury[b * 5 + j])
                    .sum::<f64>()
        });
        // The start is clip 2's q(x), its nearest training clip.
        let (mean0, var0) = (&model.params.mean[4..6], &model.params.variance[4..6]);
        let start = model.new_point_bound(&terms, &g_psi1, mean0, var0, None);
        assert!(got.bound >= start, "{} < {start}", got.bound);
        // A training clip itself projects to its own mean.
        let own = model.project(&model.training[10..15]);
        assert_eq!(own, model.params.mean[4..6]);
    }
}
