//! Least-squares fits of many curves sampled at the same canonical frames.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

use super::basis::BSplineBasis;

/// Why a fit cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{basis} basis functions need at least {basis} frames, the clips have {frames}")]
    TooFewFrames { basis: usize, frames: usize },
    #[error("a cubic B-spline needs at least 4 basis functions, got {0}")]
    BasisTooSmall(usize),
    #[error("the normal equations are singular")]
    Singular,
}

/// Fits curves sampled at T canonical frames with K basis functions: `C = (BᵀB)⁻¹ Bᵀ Y`.
/// The K × T projection is computed once and reused for every clip and dimension.
#[derive(Clone, Debug)]
pub struct SplineFitter {
    pub basis: BSplineBasis,
    pub frames: usize,
    /// T × K design matrix.
    pub design: Mat<f64>,
    /// K × T least-squares projection.
    projection: Mat<f64>,
}

impl SplineFitter {
    pub fn new(basis_size: usize, frames: usize) -> Result<SplineFitter, FitError> {
        let basis = BSplineBasis::new(basis_size).ok_or(FitError::BasisTooSmall(basis_size))?;
        if frames < basis_size {
            return Err(FitError::TooFewFrames {
                basis: basis_size,
                frames,
            });
        }
        let design = basis.design_matrix(frames);
        let normal = design.transpose() * &design;
        let llt = normal.llt(Side::Lower).map_err(|_| FitError::Singular)?;
        let projection = llt.solve(design.transpose().to_owned());
        Ok(SplineFitter {
            basis,
            frames,
            design,
            projection,
        })
    }

    /// The K × T least-squares projection `(BᵀB)⁻¹ Bᵀ`.
    pub fn projection(&self) -> faer::MatRef<'_, f64> {
        self.projection.as_ref()
    }

    /// Coefficients (K × D, row-major) of one clip given as T × D row-major samples.
    pub fn fit(&self, samples: &[f64], dims: usize) -> Vec<f64> {
        let k = self.basis.size();
        let mut out = vec![0.0; k * dims];
        for r in 0..k {
            let row = &mut out[r * dims..(r + 1) * dims];
            for t in 0..self.frames {
                let p = self.projection[(r, t)];
                if p == 0.0 {
                    continue;
                }
                for (o, s) in row.iter_mut().zip(&samples[t * dims..(t + 1) * dims]) {
                    *o += p * s;
                }
            }
        }
        out
    }

    /// Evaluates many curves at once: `coefficients` is R × K (one curve per row), the result
    /// R × T. Each value is summed over the basis functions in the order of [`Self::evaluate`],
    /// skipping the zeros of the design as it does, so both give the same bits.
    pub fn evaluate_rows(&self, coefficients: &Mat<f64>) -> Mat<f64> {
        let rows = coefficients.nrows();
        let mut out = Mat::<f64>::zeros(rows, self.frames);
        for t in 0..self.frames {
            let column = out.col_as_slice_mut(t);
            for r in 0..self.basis.size() {
                let b = self.design[(t, r)];
                if b == 0.0 {
                    continue;
                }
                for (o, c) in column.iter_mut().zip(coefficients.col_as_slice(r)) {
                    *o += b * c;
                }
            }
        }
        out
    }

    /// Evaluates coefficients (K × D) at the T canonical frames (T × D).
    #[inline(always)]
    pub fn evaluate(&self, coefficients: &[f64], dims: usize) -> Vec<f64> {
        let k = self.basis.size();
        let mut out = vec![0.0; self.frames * dims];
        for t in 0..self.frames {
            let row = &mut out[t * dims..(t + 1) * dims];
            for r in 0..k {
                let b = self.design[(t, r)];
                if b == 0.0 {
                    continue;
                }
                for (o, c) in row.iter_mut().zip(&coefficients[r * dims..(r + 1) * dims]) {
                    *o += b * c;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_polynomial_is_fitted_exactly() {
        let frames = 40;
        let fitter = SplineFitter::new(8, frames).unwrap();
        let poly = |t: f64| 2.0 - 3.0 * t + 0.5 * t * t + 4.0 * t * t * t;
        let samples: Vec<f64> = (0..frames)
            .flat_map(|i| {
                let t = i as f64 / (frames - 1) as f64;
                [poly(t), -poly(t)]
            })
            .collect();
        let coefficients = fitter.fit(&samples, 2);
        // Exact at the samples and everywhere in between.
        let back = fitter.evaluate(&coefficients, 2);
        for (a, b) in samples.iter().zip(&back) {
            assert!((a - b).abs() < 1e-10, "{a} vs {b}");
        }
        for i in 0..=97 {
            let t = i as f64 / 97.0;
            let v: f64 = (0..8)
                .map(|k| fitter.basis.value(k, t) * coefficients[k * 2])
                .sum();
            assert!((v - poly(t)).abs() < 1e-10, "t={t}: {v} vs {}", poly(t));
        }
    }

    #[test]
    fn too_few_frames_is_an_error() {
        assert_eq!(
            SplineFitter::new(10, 6).unwrap_err(),
            FitError::TooFewFrames {
                basis: 10,
                frames: 6
            }
        );
    }
}
