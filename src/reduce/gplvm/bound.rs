//! The variational lower bound of the Bayesian GPLVM (Titsias & Lawrence 2010) for a Gaussian
//! likelihood, an RBF-ARD plus white-noise kernel and M inducing inputs, with its gradient
//! with respect to every parameter in closed form (the psi statistics of the RBF kernel).
//!
//! With β the noise precision, Kmm = K_rbf(Z, Z) + (σ_w² + jitter) I, Σ = Kmm + β Ψ2,
//! B = Ψ1ᵀ Y and C = Σ⁻¹ B, the bound is
//!
//! F = −ND/2 log 2π + ND/2 log β + D/2 log|Kmm| − D/2 log|Σ| − β/2 tr(YᵀY)
//!     + β²/2 tr(Bᵀ C) − βD/2 ψ0 + βD/2 tr(Kmm⁻¹ Ψ2) − KL(q(X) ‖ N(0, I)),
//!
//! the same quantity GPy's `VarDTC` computes (as `log_likelihood`) less the KL term GPy adds.
//!
//! It is evaluated as GPy does, in the coordinates whitened by Kmm = Lm Lmᵀ (A = β Lm⁻¹ Ψ2
//! Lm⁻ᵀ, B = I + A, triangular solves for everything else): on the way to an optimum the noise
//! variance falls to 10⁻⁶ and below, and the terms of order β K⁻¹, β Σ⁻¹ and β³ Σ⁻¹ H Σ⁻¹
//! that cancel in ∂F/∂Ψ2 and ∂F/∂Kmm must cancel before the back-substitution, not after.
//! Where Kmm is badly conditioned the value itself is determined only to about
//! cond(Kmm) · ε relative in double precision, for GPy as for us.

#![allow(clippy::needless_range_loop)] // index arithmetic mirrors the formulas

use faer::linalg::triangular_solve;
use faer::{Mat, Par, Side};

use super::params::GplvmParameters;
use super::psi::{PsiGradient, mul, psi_gradient, psi1, psi2};

/// GPy's `VarDTC.const_jitter`, added to the diagonal of Kmm.
pub const KMM_JITTER: f64 = 1e-8;

/// Centred observations Y (N × P) with their squared norm and, when N < P, a factor F
/// (N × N, lower triangular) with F Fᵀ = Y Yᵀ, from a thin QR of Yᵀ (so no squared
/// condition number): the bound and its gradient need Y only through Ψ1ᵀ Y Yᵀ Ψ1, which F
/// gives at O(N² M) per evaluation instead of O(N P M).
#[derive(Clone, Debug)]
pub struct Observations {
    pub y: Mat<f64>,
    factor: Option<Mat<f64>>,
    pub trace_yty: f64,
}

impl Observations {
    pub fn new(rows: &[f64], n: usize, p: usize) -> Observations {
        let y = Mat::from_fn(n, p, |i, j| rows[i * p + j]);
        let factor = (n < p).then(|| y.transpose().qr().thin_R().transpose().to_owned());
        let trace_yty = rows.iter().map(|v| v * v).sum();
        Observations {
            y,
            factor,
            trace_yty,
        }
    }

    /// Y or its N × N factor: any F with F Fᵀ = Y Yᵀ.
    fn gram_factor(&self) -> &Mat<f64> {
        self.factor.as_ref().unwrap_or(&self.y)
    }

    pub fn num_points(&self) -> usize {
        self.y.nrows()
    }

    pub fn dims(&self) -> usize {
        self.y.ncols()
    }
}

/// Why the bound cannot be evaluated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BoundError {
    #[error("Kmm is not positive definite (inducing inputs too close for the lengthscales)")]
    KmmNotPositiveDefinite,
    #[error("Kmm + βΨ2 is not positive definite")]
    SigmaNotPositiveDefinite,
    #[error("a parameter is not finite or not positive where it must be")]
    BadParameter,
}

/// The RBF part of Kmm, M × M.
pub(super) fn rbf_kmm(p: &GplvmParameters) -> Mat<f64> {
    let (m, q) = (p.num_inducing(), p.dims);
    let z = &p.inducing;
    Mat::from_fn(m, m, |a, b| {
        let r2: f64 = (0..q)
            .map(|k| {
                let d = z[a * q + k] - z[b * q + k];
                d * d / (p.lengthscale[k] * p.lengthscale[k])
            })
            .sum();
        p.rbf_variance * (-0.5 * r2).exp()
    })
}

/// The RBF cross covariance K(X, Z) at deterministic inputs, rows × M.
pub(super) fn rbf_cross(p: &GplvmParameters, x: &[f64]) -> Mat<f64> {
    let (m, q) = (p.num_inducing(), p.dims);
    let rows = x.len() / q;
    Mat::from_fn(rows, m, |i, b| {
        let r2: f64 = (0..q)
            .map(|k| {
                let d = x[i * q + k] - p.inducing[b * q + k];
                d * d / (p.lengthscale[k] * p.lengthscale[k])
            })
            .sum();
        p.rbf_variance * (-0.5 * r2).exp()
    })
}

/// GPy's `jitchol`: when the Cholesky factorization fails, adds mean(diag)·1e-6 to the
/// diagonal, ten times more on each retry, at most five times. Returns the jitter added.
fn jittered(a: &mut Mat<f64>) -> Option<f64> {
    if a.llt(Side::Lower).is_ok() {
        return Some(0.0);
    }
    let n = a.nrows();
    let mean = (0..n).map(|i| a[(i, i)]).sum::<f64>() / n.max(1) as f64;
    let mut jitter = mean.abs() * 1e-6;
    let mut added = 0.0;
    for _ in 0..5 {
        for i in 0..n {
            a[(i, i)] += jitter - added;
        }
        added = jitter;
        if a.llt(Side::Lower).is_ok() {
            return Some(added);
        }
        jitter *= 10.0;
    }
    None
}

/// (A + Aᵀ)/2 in place: products like W Ψ2 Wᵀ are symmetric only up to rounding.
fn symmetrize(a: &mut Mat<f64>) {
    for i in 0..a.nrows() {
        for j in 0..i {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

/// X ← L⁻¹ X for lower-triangular L.
fn solve_lower(l: &Mat<f64>, x: &mut Mat<f64>) {
    triangular_solve::solve_lower_triangular_in_place(l.as_ref(), x.as_mut(), Par::Seq);
}

/// X ← L⁻ᵀ X for lower-triangular L.
fn solve_lower_transposed(l: &Mat<f64>, x: &mut Mat<f64>) {
    triangular_solve::solve_upper_triangular_in_place(l.transpose(), x.as_mut(), Par::Seq);
}

/// L⁻ᵀ X L⁻¹ for symmetric X (GPy's `backsub_both_sides`), symmetrized.
fn backsub_both_sides(l: &Mat<f64>, x: &Mat<f64>) -> Mat<f64> {
    let mut left = x.clone();
    solve_lower_transposed(l, &mut left); // L⁻ᵀ X
    let mut out = left.transpose().to_owned(); // X L⁻¹ = (L⁻ᵀ X)ᵀ for symmetric X, so
    solve_lower_transposed(l, &mut out); // L⁻ᵀ (X L⁻¹)ᵀ... is L⁻ᵀ X L⁻¹ again by symmetry
    symmetrize(&mut out);
    out
}

/// The inverse of a lower-triangular matrix.
fn lower_inverse(l: &Mat<f64>) -> Mat<f64> {
    let n = l.nrows();
    let mut inv = Mat::<f64>::zeros(n, n);
    for j in 0..n {
        inv[(j, j)] = 1.0 / l[(j, j)];
        for i in j + 1..n {
            let s: f64 = (j..i).map(|k| l[(i, k)] * inv[(k, j)]).sum();
            inv[(i, j)] = -s / l[(i, i)];
        }
    }
    inv
}

/// The pieces of the bound that prediction reuses.
pub(super) struct Posterior {
    /// β Σ⁻¹ Ψ1ᵀ Y (M × P): the predictive mean at x* is K_rbf(x*, Z) times this.
    pub woodbury_vector: Mat<f64>,
    /// Kmm⁻¹ − Σ⁻¹ (M × M), GPy's `woodbury_inv`: what a new point's bound needs.
    pub woodbury_inv: Mat<f64>,
}

/// The bound F and, when `gradient` is given, ∂F/∂θ in the order of
/// [`GplvmParameters::to_vector`] (natural units).
pub fn bound(
    obs: &Observations,
    p: &GplvmParameters,
    gradient: Option<&mut [f64]>,
) -> Result<f64, BoundError> {
    evaluate(obs, p, gradient, false).map(|(f, _)| f)
}

/// The posterior's predictive weights at the parameters.
pub(super) fn posterior(obs: &Observations, p: &GplvmParameters) -> Result<Posterior, BoundError> {
    evaluate(obs, p, None, true).map(|(_, post)| post.expect("asked for"))
}

fn evaluate(
    obs: &Observations,
    p: &GplvmParameters,
    gradient: Option<&mut [f64]>,
    want_posterior: bool,
) -> Result<(f64, Option<Posterior>), BoundError> {
    let finite = p.to_vector().iter().all(|v| v.is_finite());
    let positive = p.variance.iter().chain(&p.lengthscale).all(|v| *v > 0.0)
        && p.rbf_variance > 0.0
        && p.white_variance >= 0.0
        && p.noise_variance > 0.0;
    if !finite || !positive {
        return Err(BoundError::BadParameter);
    }
    let factors = Factors::new(obs, p)?;
    let f = factors.bound(obs, p);
    if !f.is_finite() {
        return Err(BoundError::BadParameter);
    }
    let posterior = want_posterior.then(|| factors.posterior(obs));
    if let Some(grad) = gradient {
        factors.gradient(obs, p, grad);
    }
    Ok((f, posterior))
}

/// The bound's shared quantities: the Ψ statistics, the Cholesky factors and the whitened
/// matrices from which the bound, the posterior and the gradient are read.
struct Factors {
    beta: f64,
    psi0: f64,
    psi1: Mat<f64>,
    /// Per-point Ψ2 terms, reweighted in place by the gradient.
    psi2_per_point: Mat<f64>,
    /// The RBF part of Kmm (without white noise and jitter).
    rbf: Mat<f64>,
    lm_l: Mat<f64>,
    lb_l: Mat<f64>,
    /// A = β W Ψ2 Wᵀ (W = Lm⁻¹) and its trace.
    a_mat: Mat<f64>,
    tr_a: f64,
    /// LB⁻¹ Lm⁻¹ Ψ1ᵀ (M × N).
    lbi_lmi_psi1: Mat<f64>,
    /// G = β LB⁻¹ Lm⁻¹ Ψ1ᵀ F (F the observations' factor, Y Yᵀ = F Fᵀ), G Gᵀ and the data
    /// fit ‖G‖².
    g_mat: Mat<f64>,
    fit: Mat<f64>,
    data_fit: f64,
    logdet_b: f64,
}

impl Factors {
    fn new(obs: &Observations, p: &GplvmParameters) -> Result<Factors, BoundError> {
        let (n, m) = (obs.num_points(), p.num_inducing());
        // GPy floors the noise variance at 1e-8.
        let beta = 1.0 / p.noise_variance.max(1e-8);
        let psi0 = n as f64 * (p.rbf_variance + p.white_variance);
        let psi1 = psi1(p);
        let (psi2, psi2_per_point) = psi2(p);
        let rbf = rbf_kmm(p);
        let mut kmm = rbf.clone();
        for i in 0..m {
            kmm[(i, i)] += p.white_variance + KMM_JITTER;
        }
        jittered(&mut kmm).ok_or(BoundError::KmmNotPositiveDefinite)?;
        // As GPy's VarDTC: Kmm = Lm Lmᵀ, B = I + β Lm⁻¹ Ψ2 Lm⁻ᵀ = LB LBᵀ, so that
        // Σ = Kmm + βΨ2 = Lm B Lmᵀ, log|Σ| − log|Kmm| = log|B| and Σ⁻¹ = Lm⁻ᵀ B⁻¹ Lm⁻¹ stay
        // accurate when β is large.
        let lm = kmm
            .llt(Side::Lower)
            .map_err(|_| BoundError::KmmNotPositiveDefinite)?;
        let lm_l = lm.L().to_owned();
        // Everything below is computed in the whitened coordinates of Lm, as GPy's VarDTC
        // does: with W = Lm⁻¹, A = β W Ψ2 Wᵀ and B = I + A, the terms that cancel when β is
        // large (β K⁻¹ against β Σ⁻¹ against β³ Σ⁻¹ H Σ⁻¹) are subtracted while they are
        // O(1), before the back-substitution, instead of after it.
        let w = lower_inverse(&lm_l);
        let mut a_mat = mul(
            mul(w.as_ref(), psi2.as_ref(), beta).as_ref(),
            w.transpose(),
            1.0,
        );
        symmetrize(&mut a_mat);
        let tr_a: f64 = (0..m).map(|i| a_mat[(i, i)]).sum();
        let mut bmat = a_mat.clone();
        for i in 0..m {
            bmat[(i, i)] += 1.0;
        }
        jittered(&mut bmat).ok_or(BoundError::SigmaNotPositiveDefinite)?;
        let lb = bmat
            .llt(Side::Lower)
            .map_err(|_| BoundError::SigmaNotPositiveDefinite)?;
        let lb_l = lb.L().to_owned();
        let logdet_b = 2.0 * (0..m).map(|i| lb_l[(i, i)].ln()).sum::<f64>();
        // GPy's back-substitutions: G = LB⁻¹ Lm⁻¹ Ψ1ᵀ (β F), the data fit is ‖G‖², and
        // Σ⁻¹ Ψ1ᵀ β F = Lm⁻ᵀ LB⁻ᵀ G, all by triangular solves (the error grows with √cond(B)).
        let mut lbi_lmi_psi1 = psi1.transpose().to_owned(); // M × N
        solve_lower(&lm_l, &mut lbi_lmi_psi1);
        solve_lower(&lb_l, &mut lbi_lmi_psi1);
        let vf = obs.gram_factor();
        let g_mat = mul(lbi_lmi_psi1.as_ref(), vf.as_ref(), beta); // M × r
        let fit = mul(g_mat.as_ref(), g_mat.transpose(), 1.0); // M × M
        let data_fit: f64 = (0..m).map(|i| fit[(i, i)]).sum();
        Ok(Factors {
            beta,
            psi0,
            psi1,
            psi2_per_point,
            rbf,
            lm_l,
            lb_l,
            a_mat,
            tr_a,
            lbi_lmi_psi1,
            g_mat,
            fit,
            data_fit,
            logdet_b,
        })
    }

    /// The bound F (GPy's VarDTC log marginal likelihood minus the KL of q(X)).
    fn bound(&self, obs: &Observations, p: &GplvmParameters) -> f64 {
        let (nf, df) = (obs.num_points() as f64, obs.dims() as f64);
        let beta = self.beta;
        let kl: f64 = p
            .mean
            .iter()
            .zip(&p.variance)
            .map(|(mu, s)| 0.5 * (mu * mu + s - s.ln() - 1.0))
            .sum();
        -0.5 * nf * df * (2.0 * std::f64::consts::PI).ln() + 0.5 * nf * df * beta.ln()
            - 0.5 * df * self.logdet_b
            - 0.5 * beta * obs.trace_yty
            + 0.5 * self.data_fit
            - 0.5 * df * (beta * self.psi0 - self.tr_a)
            - kl
    }

    /// The posterior over the inducing outputs, as GPy's Woodbury vector and inverse.
    fn posterior(&self, obs: &Observations) -> Posterior {
        let m = self.lm_l.nrows();
        let mut v = mul(self.lbi_lmi_psi1.as_ref(), obs.y.as_ref(), self.beta);
        solve_lower_transposed(&self.lb_l, &mut v);
        solve_lower_transposed(&self.lm_l, &mut v);
        // Kmm⁻¹ − Σ⁻¹ = Lm⁻ᵀ (I − B⁻¹) Lm⁻¹.
        let lb_inv = lower_inverse(&self.lb_l);
        let mut i_minus_bi = lb_inv.transpose() * &lb_inv * faer::Scale(-1.0);
        for i in 0..m {
            i_minus_bi[(i, i)] += 1.0;
        }
        Posterior {
            woodbury_vector: v,
            woodbury_inv: backsub_both_sides(&self.lm_l, &i_minus_bi),
        }
    }

    /// ∂F with respect to every parameter, in [`GplvmParameters::to_vector`]'s order, into
    /// `grad`.
    fn gradient(self, obs: &Observations, p: &GplvmParameters, grad: &mut [f64]) {
        let (n, q, m) = (obs.num_points(), p.dims, p.num_inducing());
        let (nf, df) = (n as f64, obs.dims() as f64);
        let (beta, a_mat) = (self.beta, &self.a_mat);
        // ∂F with respect to the statistics (GPy's `_compute_dL_dpsi`, `dL_dKmm`, `dL_dR`),
        // with P = LB⁻ᵀ (D I + G Gᵀ) LB⁻¹ = D B⁻¹ + β² B⁻¹ W H Wᵀ B⁻¹ (whitened,
        // H = Ψ1ᵀ Y Yᵀ Ψ1):
        //   ∂F/∂Ψ1 = β² Y Yᵀ Ψ1 Σ⁻¹,  ∂F/∂Ψ2 = ½β Wᵀ (D I − P) W,
        //   ∂F/∂Kmm = Wᵀ (D I − ½P − ½D B) W,
        //   ∂F/∂σ² = −½NDβ + ½β² tr(YᵀY) + ½D(β² ψ0 − β tr A) + β(½ Σ A∘P − data fit).
        let mut dbp = self.fit.clone();
        for i in 0..m {
            dbp[(i, i)] += df;
        }
        let dbp = backsub_both_sides(&self.lb_l, &dbp);
        let mut cpsi1vf = self.g_mat.clone();
        solve_lower_transposed(&self.lb_l, &mut cpsi1vf);
        solve_lower_transposed(&self.lm_l, &mut cpsi1vf);
        let g_psi1 = mul(obs.gram_factor().as_ref(), cpsi1vf.transpose(), beta); // N × M
        let inner_psi2 = Mat::from_fn(m, m, |i, j| {
            let eye = if i == j { df } else { 0.0 };
            0.5 * beta * (eye - dbp[(i, j)])
        });
        let g_psi2 = backsub_both_sides(&self.lm_l, &inner_psi2);
        let inner_kmm = Mat::from_fn(m, m, |i, j| {
            let b = if i == j {
                1.0 + a_mat[(i, i)]
            } else {
                a_mat[(i, j)]
            };
            let eye = if i == j { df } else { 0.0 };
            eye - 0.5 * dbp[(i, j)] - 0.5 * df * b
        });
        let g_kmm = backsub_both_sides(&self.lm_l, &inner_kmm);
        let a_dot_p: f64 = (0..m)
            .map(|i| (0..m).map(|j| a_mat[(i, j)] * dbp[(i, j)]).sum::<f64>())
            .sum();
        let g_noise = -0.5 * nf * df * beta
            + 0.5 * beta * beta * obs.trace_yty
            + 0.5 * df * (beta * beta * self.psi0 - beta * self.tr_a)
            + beta * (0.5 * a_dot_p - self.data_fit);
        let g_psi0 = -0.5 * beta * df;

        grad.iter_mut().for_each(|g| *g = 0.0);
        let (o_var, o_z) = (n * q, 2 * n * q);
        let o_rbf = o_z + m * q;
        let o_len = o_rbf + 1;
        let o_white = o_len + q;
        let o_noise = o_white + 1;
        let l2: Vec<f64> = p.lengthscale.iter().map(|l| l * l).collect();
        let mut g_l2 = vec![0.0; q];
        let mut g_rbf = g_psi0 * nf;
        // KL.
        for i in 0..n * q {
            grad[i] -= p.mean[i];
            grad[o_var + i] -= 0.5 * (1.0 - 1.0 / p.variance[i]);
        }
        g_rbf += psi_gradient(
            p,
            PsiGradient {
                psi1: &self.psi1,
                g_psi1: &g_psi1,
                psi2_per_point: self.psi2_per_point,
                g_psi2: &g_psi2,
            },
            grad,
            &mut g_l2,
        );
        // Kmm.
        let mut g_white = g_psi0 * nf;
        for a in 0..m {
            g_white += g_kmm[(a, a)];
            for b in 0..m {
                let w = g_kmm[(a, b)] * self.rbf[(a, b)];
                g_rbf += w / p.rbf_variance;
                for k in 0..q {
                    let d = p.inducing[a * q + k] - p.inducing[b * q + k];
                    // ∂K_ab/∂z_a = −K d/ℓ², ∂K_ab/∂z_b = +K d/ℓ².
                    grad[o_z + a * q + k] -= w * d / l2[k];
                    grad[o_z + b * q + k] += w * d / l2[k];
                    g_l2[k] += w * 0.5 * d * d / (l2[k] * l2[k]);
                }
            }
        }
        grad[o_rbf] = g_rbf;
        for k in 0..q {
            grad[o_len + k] = g_l2[k] * 2.0 * p.lengthscale[k];
        }
        grad[o_white] = g_white;
        grad[o_noise] = if p.noise_variance > 1e-8 {
            g_noise
        } else {
            0.0
        };
    }
}
