//! The psi statistics of the RBF kernel under q(X) = Π N(μ_n, diag S_n) (Titsias & Lawrence
//! 2010): Ψ1 = E[K(X, Z)] and Ψ2 = Σ_n E[k(Z, x_n) k(x_n, Z)], and the gradient of any F that
//! depends on them through ∂F/∂Ψ1 and ∂F/∂Ψ2 (the bound, and a new point's bound in
//! `infer`).

#![allow(clippy::needless_range_loop)] // index arithmetic mirrors the formulas

use faer::linalg::matmul;
use faer::{Accum, Mat, MatRef, Par};

use super::params::GplvmParameters;
use crate::vector_exp::{exp_in_place, exp_into};

/// Ψ1 (N × M) of the RBF kernel under q(X).
pub(super) fn psi1(p: &GplvmParameters) -> Mat<f64> {
    let (m, q) = (p.num_inducing(), p.dims);
    let n = p.num_points();
    let l2: Vec<f64> = p.lengthscale.iter().map(|l| l * l).collect();
    // Per point: 1/(ℓ² + S) and ln σ_f² + Σ_q ½ ln(ℓ²/(ℓ² + S)).
    let mut inv_a = vec![0.0; n * q];
    let mut base = vec![p.rbf_variance.ln(); n];
    for i in 0..n {
        for k in 0..q {
            let a = l2[k] + p.variance[i * q + k];
            inv_a[i * q + k] = 1.0 / a;
            base[i] += 0.5 * (l2[k] / a).ln();
        }
    }
    let mut out = Mat::<f64>::zeros(n, m);
    for b in 0..m {
        let column = out.col_as_slice_mut(b);
        for (i, log) in column.iter_mut().enumerate() {
            *log = base[i];
            for k in 0..q {
                let d = p.mean[i * q + k] - p.inducing[b * q + k];
                *log -= 0.5 * d * d * inv_a[i * q + k];
            }
        }
        exp_in_place(column);
    }
    out
}

/// Per point: 1/(ℓ² + 2S) per dimension (N × Q) and Σ_q ½ ln(ℓ²/(ℓ² + 2S)) (N), the parts of
/// Ψ2 that do not depend on Z.
fn psi2_point_terms(p: &GplvmParameters) -> (Vec<f64>, Vec<f64>) {
    let (n, q) = (p.num_points(), p.dims);
    let inv_b = psi2_inv_b(p);
    let mut half_log = vec![0.0; n];
    for i in 0..n {
        for k in 0..q {
            let l2 = p.lengthscale[k] * p.lengthscale[k];
            half_log[i] += 0.5 * (l2 * inv_b[i * q + k]).ln();
        }
    }
    (inv_b, half_log)
}

/// 1/(ℓ² + 2S) per point and dimension (N × Q).
fn psi2_inv_b(p: &GplvmParameters) -> Vec<f64> {
    let q = p.dims;
    p.variance
        .iter()
        .enumerate()
        .map(|(j, s)| {
            let l = p.lengthscale[j % q];
            1.0 / (l * l + 2.0 * s)
        })
        .collect()
}

/// z̄ = (z_a + z_b)/2.
fn pair_mean(p: &GplvmParameters, a: usize, b: usize, zbar: &mut [f64]) {
    let q = p.dims;
    for k in 0..q {
        zbar[k] = 0.5 * (p.inducing[a * q + k] + p.inducing[b * q + k]);
    }
}

/// The Z part of the (a, b) entry of Ψ2: ln σ_f⁴ − Σ_q (z_a − z_b)²/(4ℓ²) (with
/// `log_sf4` = ln σ_f⁴), and z̄ = (z_a + z_b)/2.
fn psi2_pair_terms(p: &GplvmParameters, log_sf4: f64, a: usize, b: usize, zbar: &mut [f64]) -> f64 {
    let q = p.dims;
    let mut zpart = log_sf4;
    for k in 0..q {
        let d = p.inducing[a * q + k] - p.inducing[b * q + k];
        zpart -= d * d / (4.0 * p.lengthscale[k] * p.lengthscale[k]);
    }
    pair_mean(p, a, b, zbar);
    zpart
}

/// Ψ2 = Σ_n E[k(Z, x_n) k(x_n, Z)] (M × M) of the RBF kernel, and its terms per point
/// (N × pairs, the pairs (a, b ≤ a) in row-major lower-triangle order), which the gradient
/// reuses.
pub(super) fn psi2(p: &GplvmParameters) -> (Mat<f64>, Mat<f64>) {
    let (m, q) = (p.num_inducing(), p.dims);
    let n = p.num_points();
    let (inv_b, half_log) = psi2_point_terms(p);
    let mut out = Mat::<f64>::zeros(m, m);
    let mut per_point = Mat::<f64>::zeros(n, m * (m + 1) / 2);
    // Dimension-major copies, so that the loops over points run over contiguous memory (the
    // same operations in the same order per point as the formula).
    let mean_t: Vec<f64> = (0..q)
        .flat_map(|k| (0..n).map(move |i| p.mean[i * q + k]))
        .collect();
    let inv_b_t: Vec<f64> = (0..q)
        .flat_map(|k| (0..n).map(|i| inv_b[i * q + k]).collect::<Vec<_>>())
        .collect();
    let mut log = vec![0.0; n];
    let log_sf4 = 2.0 * p.rbf_variance.ln();
    let mut pair = 0;
    let mut zbar = vec![0.0; q];
    for a in 0..m {
        for b in 0..=a {
            let zpart = psi2_pair_terms(p, log_sf4, a, b, &mut zbar);
            for (l, h) in log.iter_mut().zip(&half_log) {
                *l = zpart + h;
            }
            for k in 0..q {
                let (mk, ik) = (&mean_t[k * n..(k + 1) * n], &inv_b_t[k * n..(k + 1) * n]);
                let zk = zbar[k];
                for ((l, mu), ib) in log.iter_mut().zip(mk).zip(ik) {
                    let d = mu - zk;
                    *l -= d * d * ib;
                }
            }
            let column = per_point.col_as_slice_mut(pair);
            exp_into(&log, column);
            let s: f64 = column.iter().sum();
            pair += 1;
            out[(a, b)] = s;
            out[(b, a)] = s;
        }
    }
    (out, per_point)
}

/// α A B, single-threaded: the matrices of one evaluation are small (M × M, M × N), where
/// splitting work across threads costs more than it saves.
pub(super) fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul::matmul(out.as_mut(), Accum::Replace, a, b, alpha, Par::Seq);
    out
}

/// ∂F/∂Ψ1 (N × M) and ∂F/∂Ψ2 (M × M) with the statistics they multiply.
pub(super) struct PsiGradient<'a> {
    pub psi1: &'a Mat<f64>,
    pub g_psi1: &'a Mat<f64>,
    /// The second value of [`psi2`] (consumed: it is reweighted in place).
    pub psi2_per_point: Mat<f64>,
    pub g_psi2: &'a Mat<f64>,
}

/// Adds ∂F/∂μ, ∂F/∂S and ∂F/∂Z through Ψ1 and Ψ2 to `grad` (the layout of
/// [`GplvmParameters::to_vector`]) and ∂F/∂ℓ² to `g_l2`; returns ∂F/∂σ_f².
pub(super) fn psi_gradient(
    p: &GplvmParameters,
    stats: PsiGradient<'_>,
    grad: &mut [f64],
    g_l2: &mut [f64],
) -> f64 {
    let PsiGradient {
        psi1,
        g_psi1,
        psi2_per_point,
        g_psi2,
    } = stats;
    let (m, q, n) = (p.num_inducing(), p.dims, p.num_points());
    let (o_var, o_z) = (n * q, 2 * n * q);
    let l2: Vec<f64> = p.lengthscale.iter().map(|l| l * l).collect();
    let mut g_rbf = 0.0;
    // Ψ1.
    let mut sum_w = 0.0;
    for i in 0..n {
        let inv_a: Vec<f64> = (0..q)
            .map(|k| 1.0 / (l2[k] + p.variance[i * q + k]))
            .collect();
        for b in 0..m {
            let w = g_psi1[(i, b)] * psi1[(i, b)];
            if w == 0.0 {
                continue;
            }
            sum_w += w;
            for k in 0..q {
                let da = (p.mean[i * q + k] - p.inducing[b * q + k]) * inv_a[k];
                grad[i * q + k] -= w * da;
                grad[o_z + b * q + k] += w * da;
                let ds = w * 0.5 * (da * da - inv_a[k]);
                grad[o_var + i * q + k] += ds;
                g_l2[k] += ds;
            }
        }
    }
    g_rbf += sum_w / p.rbf_variance;
    for k in 0..q {
        g_l2[k] += sum_w * 0.5 / l2[k];
    }
    // Ψ2 (symmetric: the (a, b) and (b, a) entries count together). With w_ir the weighted
    // terms of point i and pair r = (a, b), d = μ_i − z̄_r and ib = 1/(ℓ² + 2S_i), every sum
    // the gradient needs is Σ_r w_ir (1, z̄_r, z̄_r²) per point or Σ_i w_ir (1, ib_i, μ_i ib_i)
    // per pair: four thin matrix products instead of a loop over points × pairs × dims.
    // (Only the gradient is expanded this way; the value keeps (μ − z̄)² as it is.)
    let inv_b = psi2_inv_b(p);
    let pairs = m * (m + 1) / 2;
    let mut pair_index = Vec::with_capacity(pairs);
    for a in 0..m {
        for b in 0..=a {
            pair_index.push((a, b));
        }
    }
    let mut weighted = psi2_per_point;
    for (r, &(a, b)) in pair_index.iter().enumerate() {
        let g = if a == b {
            g_psi2[(a, a)]
        } else {
            g_psi2[(a, b)] + g_psi2[(b, a)]
        };
        weighted.col_mut(r).iter_mut().for_each(|v| *v *= g);
    }
    let mut zbar = vec![0.0; q];
    let pair_cols = Mat::from_fn(pairs, 1 + 2 * q, |r, c| {
        let (a, b) = pair_index[r];
        let zb = |k: usize| 0.5 * (p.inducing[a * q + k] + p.inducing[b * q + k]);
        match c {
            0 => 1.0,
            c if c <= q => zb(c - 1),
            c => zb(c - 1 - q).powi(2),
        }
    });
    let point_cols = Mat::from_fn(n, 1 + 2 * q, |i, c| match c {
        0 => 1.0,
        c if c <= q => inv_b[i * q + c - 1],
        c => p.mean[i * q + c - 1 - q] * inv_b[i * q + c - 1 - q],
    });
    let per_point = mul(weighted.as_ref(), pair_cols.as_ref(), 1.0); // N × (1 + 2Q)
    let per_pair = mul(weighted.transpose(), point_cols.as_ref(), 1.0); // R × (1 + 2Q)
    for i in 0..n {
        let s = per_point[(i, 0)];
        for k in 0..q {
            let (ib, mu) = (inv_b[i * q + k], p.mean[i * q + k]);
            let (sz, sz2) = (per_point[(i, 1 + k)], per_point[(i, 1 + q + k)]);
            // Σ_r w d ib and Σ_r w (2 d² ib² − ib).
            grad[i * q + k] -= 2.0 * ib * (mu * s - sz);
            let sq = 2.0 * ib * ib * (mu * mu * s - 2.0 * mu * sz + sz2) - ib * s;
            grad[o_var + i * q + k] += sq;
            // ∂/∂ℓ² of −½ ln(ℓ² + 2S) − d²/(ℓ² + 2S) is ½ (2 d² ib² − ib).
            g_l2[k] += 0.5 * sq;
        }
    }
    for (r, &(a, b)) in pair_index.iter().enumerate() {
        let sum_w = per_pair[(r, 0)];
        g_rbf += 2.0 * sum_w / p.rbf_variance;
        pair_mean(p, a, b, &mut zbar);
        for k in 0..q {
            // Σ_i w d ib = Σ_i w μ ib − z̄ Σ_i w ib.
            let swd = per_pair[(r, 1 + q + k)] - zbar[k] * per_pair[(r, 1 + k)];
            let dz = p.inducing[a * q + k] - p.inducing[b * q + k];
            let half = dz / (2.0 * l2[k]);
            grad[o_z + a * q + k] += swd - sum_w * half;
            grad[o_z + b * q + k] += swd + sum_w * half;
            g_l2[k] += sum_w * (0.5 / l2[k] + half * half);
        }
    }
    g_rbf
}
