//! The input of every reduction: spline coefficients of N clips on one skeleton.

use faer::Mat;

use crate::functional::SplineFitter;
use crate::motion::Skeleton;

/// N clips as K × D spline coefficients, with the skeleton for FK and the fitter that
/// evaluates them at the T canonical frames.
#[derive(Clone, Debug)]
pub struct FunctionalSet {
    pub skeleton: Skeleton,
    pub fitter: SplineFitter,
    pub dims: usize,
    /// N × K × D row-major.
    pub coefficients: Vec<f64>,
    /// Names of the clips (for reports).
    pub names: Vec<String>,
}

impl FunctionalSet {
    /// Fits splines with K basis functions to aligned frames (N × T × D row-major).
    pub fn from_frames(
        skeleton: Skeleton,
        frames: &[f64],
        clips: usize,
        canonical_frames: usize,
        basis: usize,
        names: Vec<String>,
    ) -> Result<FunctionalSet, crate::functional::FitError> {
        let dims = crate::motion::features::dims(&skeleton);
        let fitter = SplineFitter::new(basis, canonical_frames)?;
        let coefficients = frames
            .chunks_exact(canonical_frames * dims)
            .take(clips)
            .flat_map(|c| fitter.fit(c, dims))
            .collect();
        Ok(FunctionalSet {
            skeleton,
            fitter,
            dims,
            coefficients,
            names,
        })
    }

    /// The clips of a prepared primitive (all, or the given indices).
    pub fn from_primitive(
        p: &crate::database::Primitive,
        indices: Option<&[usize]>,
    ) -> FunctionalSet {
        let all: Vec<usize> = (0..p.num_clips()).collect();
        let idx = indices.unwrap_or(&all);
        let fitter = SplineFitter::new(p.basis_size, p.frames).expect("prepared primitives fit");
        FunctionalSet {
            skeleton: p.skeleton.clone(),
            fitter,
            dims: p.dims,
            coefficients: idx
                .iter()
                .flat_map(|&i| p.clip_coefficients(i).to_vec())
                .collect(),
            names: idx.iter().map(|&i| p.clips[i].name.clone()).collect(),
        }
    }

    /// Joint positions (FK of the fitted curves) of clip `n` at canonical frame `frame`.
    pub fn joint_positions(&self, n: usize, frame: usize) -> Vec<glam::DVec3> {
        let d = self.dims;
        let curves = self.curves(n);
        let mut p = vec![glam::DVec3::ZERO; self.skeleton.num_joints()];
        crate::motion::features::frame_positions(
            &self.skeleton,
            &curves[frame * d..(frame + 1) * d],
            &mut p,
        );
        p
    }

    /// Root-normalized joint-position curves of every clip (N × T·J·3, FK of the fitted
    /// curves at the canonical frames): the space clip labels are computed in.
    pub fn joint_position_curves(&self) -> Vec<f64> {
        let (t, nj, d) = (self.frames(), self.skeleton.num_joints(), self.dims);
        let mut out = Vec::with_capacity(self.len() * t * nj * 3);
        let mut p = vec![glam::DVec3::ZERO; nj];
        for i in 0..self.len() {
            let curves = self.curves(i);
            for f in 0..t {
                crate::motion::features::frame_positions(
                    &self.skeleton,
                    &curves[f * d..(f + 1) * d],
                    &mut p,
                );
                out.extend(p.iter().flat_map(|v| v.to_array()));
            }
        }
        out
    }

    /// A subset of the clips.
    pub fn subset(&self, indices: &[usize]) -> FunctionalSet {
        let s = self.basis_size() * self.dims;
        FunctionalSet {
            coefficients: indices
                .iter()
                .flat_map(|&i| self.coefficients[i * s..(i + 1) * s].to_vec())
                .collect(),
            names: indices.iter().map(|&i| self.names[i].clone()).collect(),
            ..self.clone()
        }
    }

    pub fn len(&self) -> usize {
        self.coefficients.len() / (self.basis_size() * self.dims).max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn basis_size(&self) -> usize {
        self.fitter.basis.size()
    }

    pub fn frames(&self) -> usize {
        self.fitter.frames
    }

    /// Coefficients of clip n (K × D).
    pub fn clip(&self, n: usize) -> &[f64] {
        let s = self.basis_size() * self.dims;
        &self.coefficients[n * s..(n + 1) * s]
    }

    /// The curves of clip n at the canonical frames (T × D): the functional data itself.
    pub fn curves(&self, n: usize) -> Vec<f64> {
        self.fitter.evaluate(self.clip(n), self.dims)
    }

    /// Lower Cholesky factor of the Gram matrix (`G = L Lᵀ`).
    pub fn gram_factor(&self) -> Mat<f64> {
        let g = self.fitter.basis.gram();
        let llt = g
            .llt(faer::Side::Lower)
            .expect("the B-spline Gram matrix is positive definite");
        llt.L().to_owned()
    }

    /// Per-dimension standard deviation of the coefficients, pooled over clips and basis
    /// functions (the normalized-FPCA scaling is its reciprocal).
    pub fn pooled_std(&self) -> Vec<f64> {
        let (n, k, d) = (self.len(), self.basis_size(), self.dims);
        let count = (n * k) as f64;
        (0..d)
            .map(|dim| {
                let vals = (0..n * k).map(|r| self.coefficients[r * d + dim]);
                let mean = vals.clone().sum::<f64>() / count;
                (vals.map(|v| (v - mean) * (v - mean)).sum::<f64>() / count).sqrt()
            })
            .collect()
    }
}
