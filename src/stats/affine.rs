//! A linear model's decoded curves as an affine map of its spatial scores (paper eq. 6 with
//! the basis evaluated at a canonical time): `row(τ) = f0(τ) + J(τ) s`. Constraints at
//! canonical times (a step's ends, a reach's apex, a clip's first pose) then have analytic
//! gradients through the FK adjoint.

use crate::functional::BSplineBasis;
use crate::stats::model::MotionModel;

/// Raw (unnormalized) features at one canonical time: `f0 + J s`, J is D × p row-major by
/// feature.
pub(crate) type Affine = (Vec<f64>, Vec<f64>);

/// A model's spline coefficients as an affine map of its spatial scores: `c0 + W s`, stored
/// per basis function (K blocks of D, and of D × p).
pub(crate) struct AffineCurves<'a> {
    model: &'a MotionModel,
    basis: BSplineBasis,
    c0: Vec<f64>,
    w: Vec<f64>,
    d: usize,
    p: usize,
}

impl<'a> AffineCurves<'a> {
    /// `None` for a reduction that is not linear in its scores (the GPLVM).
    pub(crate) fn new(model: &'a MotionModel) -> Option<AffineCurves<'a>> {
        let linear = model.reduction.linear()?;
        let basis = BSplineBasis::new(model.basis_size)?;
        let p = linear.dims();
        let d = linear.feature_dims();
        let k = model.basis_size;
        let c0 = linear.back_project(&vec![0.0; p]);
        let mut w = vec![0.0; k * d * p];
        for i in 0..p {
            let mut e = vec![0.0; p];
            e[i] = 1.0;
            let c = linear.back_project(&e);
            for (r, (a, b)) in c.iter().zip(&c0).enumerate() {
                w[r * p + i] = a - b;
            }
        }
        Some(AffineCurves {
            model,
            basis,
            c0,
            w,
            d,
            p,
        })
    }

    pub(crate) fn model(&self) -> &'a MotionModel {
        self.model
    }

    /// Spatial dims p and feature dims D.
    pub(crate) fn dims(&self) -> (usize, usize) {
        (self.p, self.d)
    }

    /// The raw row at `tau` as `f0 + J s` ([`Affine`]).
    pub(crate) fn affine_at(&self, tau: f64) -> Affine {
        let (first, values) = self.weights(tau);
        let (d, p) = (self.d, self.p);
        let mut f0 = vec![0.0; d];
        let mut jac = vec![0.0; d * p];
        for (r, b) in values.iter().enumerate() {
            let block = first + r;
            for f in 0..d {
                let row = block * d + f;
                f0[f] += b * self.c0[row];
                for (j, w) in jac[f * p..(f + 1) * p]
                    .iter_mut()
                    .zip(&self.w[row * p..(row + 1) * p])
                {
                    *j += b * w;
                }
            }
        }
        (f0, jac)
    }

    /// The basis span and values at canonical time `tau` (canonical frames).
    fn weights(&self, tau: f64) -> (usize, Vec<f64>) {
        let denom = (self.model.frames.max(2) - 1) as f64;
        let (span, values) = self.basis.nonzero((tau / denom).clamp(0.0, 1.0));
        (span - 3, values.to_vec())
    }

    /// The raw (unnormalized) feature row at `tau` for spatial scores `s`.
    pub(crate) fn row_at(&self, tau: f64, s: &[f64], out: &mut [f64]) {
        let (first, values) = self.weights(tau);
        let (d, p) = (self.d, self.p);
        out.iter_mut().for_each(|v| *v = 0.0);
        for (r, b) in values.iter().enumerate() {
            let block = first + r;
            for (f, o) in out.iter_mut().enumerate() {
                let row = block * d + f;
                let lin: f64 = self.w[row * p..(row + 1) * p]
                    .iter()
                    .zip(s)
                    .map(|(a, v)| a * v)
                    .sum();
                *o += b * (self.c0[row] + lin);
            }
        }
    }

    /// Adds `(∂row(tau)/∂s)ᵀ g_row` into `out` (length p).
    pub(crate) fn pullback(&self, tau: f64, g_row: &[f64], out: &mut [f64]) {
        let (first, values) = self.weights(tau);
        let (d, p) = (self.d, self.p);
        for (r, b) in values.iter().enumerate() {
            let block = first + r;
            for (f, g) in g_row.iter().enumerate() {
                if *g == 0.0 {
                    continue;
                }
                let row = block * d + f;
                for (o, a) in out.iter_mut().zip(&self.w[row * p..(row + 1) * p]) {
                    *o += b * g * a;
                }
            }
        }
    }
}
