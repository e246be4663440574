//! Choosing the number of basis functions K as the knee of joint-space RMSE vs K (paper 3.2:
//! "the cut-off point at which increasing the number of basis functions will not significantly
//! reduce the root mean squared error in Euclidean joint space").

use glam::DVec3;
use rayon::prelude::*;

use super::fit::{FitError, SplineFitter};
use crate::motion::{Skeleton, features};

/// The K chosen and the curve it was chosen from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KneeChoice {
    pub chosen: usize,
    /// (K, joint-space RMSE in file units) for every K tried.
    pub curve: Vec<(usize, f64)>,
}

/// Tries K = 4 ..= min(T, `max_basis`) on all clips (each T × D row-major) and returns the
/// knee of the curve e(K) (joint-space RMSE) by the "Kneedle" rule: with both axes scaled to
/// [0, 1], the K whose point lies farthest below the chord from (4, e(4)) to (K_max, e(K_max)).
/// Past that point each added basis function buys less than the average one did.
pub fn choose_basis_size(
    skeleton: &Skeleton,
    clips: &[Vec<f64>],
    frames: usize,
    max_basis: usize,
) -> Result<KneeChoice, FitError> {
    let dims = features::dims(skeleton);
    let k_max = frames.min(max_basis);
    if k_max < 4 {
        return Err(FitError::TooFewFrames { basis: 4, frames });
    }
    let nj = skeleton.num_joints();
    let reference: Vec<Vec<DVec3>> = clips
        .par_iter()
        .map(|clip| features::clip_positions(skeleton, clip, frames))
        .collect();
    let curve: Vec<(usize, f64)> = (4..=k_max)
        .into_par_iter()
        .map(|k| {
            let fitter = SplineFitter::new(k, frames)?;
            let mut sum = 0.0;
            let mut pos = vec![DVec3::ZERO; nj];
            for (clip, ref_pos) in clips.iter().zip(&reference) {
                let back = fitter.evaluate(&fitter.fit(clip, dims), dims);
                for t in 0..frames {
                    features::frame_positions(skeleton, &back[t * dims..(t + 1) * dims], &mut pos);
                    for (a, b) in pos.iter().zip(&ref_pos[t * nj..(t + 1) * nj]) {
                        sum += a.distance_squared(*b);
                    }
                }
            }
            let count = (clips.len() * frames * nj).max(1) as f64;
            Ok((k, (sum / count).sqrt()))
        })
        .collect::<Result<_, FitError>>()?;
    Ok(KneeChoice {
        chosen: kneedle(&curve),
        curve,
    })
}

/// The knee of a decreasing curve (see [`choose_basis_size`]).
pub fn kneedle(curve: &[(usize, f64)]) -> usize {
    let (k0, e0) = curve[0];
    let (k1, e1) = curve[curve.len() - 1];
    if curve.len() < 3 || e0 <= e1 {
        return k0;
    }
    let mut best = (f64::NEG_INFINITY, k0);
    for &(k, e) in curve {
        let x = (k - k0) as f64 / (k1 - k0) as f64;
        let y = (e - e1) / (e0 - e1);
        // Distance below the chord y = 1 − x.
        let gap = (1.0 - x) - y;
        if gap > best.0 {
            best = (gap, k);
        }
    }
    best.1
}
