//! Choosing the number of basis functions K as the knee of joint-space RMSE vs K (paper 3.2:
//! "the cut-off point at which increasing the number of basis functions will not significantly
//! reduce the root mean squared error in Euclidean joint space").

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use glam::DVec3;
use rayon::prelude::*;

use super::fit::{FitError, SplineFitter};
use crate::motion::{LaneFrames, Skeleton, features};

/// The K chosen and the curve it was chosen from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KneeChoice {
    pub chosen: usize,
    /// (K, joint-space RMSE in file units) for every K tried.
    pub curve: Vec<(usize, f64)>,
}

/// Clips per block of the batched fits in [`choose_basis_size`]: large enough for efficient
/// matrix products, small enough that a block's matrices stay a few megabytes.
const CLIPS_PER_BLOCK: usize = 64;

/// Tries K = 4 ..= min(T, `max_basis`) on all clips (`samples`: the clips one after another,
/// each T × D row-major) and returns the knee of the curve e(K) (joint-space RMSE) by the
/// "Kneedle" rule: with both axes scaled to [0, 1], the K whose point lies farthest below the
/// chord from (4, e(4)) to (K_max, e(K_max)). Past that point each added basis function buys
/// less than the average one did.
///
/// The clips go in blocks of [`CLIPS_PER_BLOCK`]: a block's samples are one (clips · D) × T
/// matrix, so its fit `C = Y Pᵀ` is a matrix product per K (P the fitter's K × T projection),
/// its evaluation `Ŷ = C Bᵀ` four columns per frame (B, the T × K design, has four nonzeros a
/// row), and its joint positions four frames at a time ([`LaneFrames`]). The block sums are
/// added in block order, so the curve does not depend on the thread count.
pub fn choose_basis_size(
    skeleton: &Skeleton,
    samples: &[f64],
    frames: usize,
    max_basis: usize,
) -> Result<KneeChoice, FitError> {
    let dims = features::dims(skeleton);
    let k_max = frames.min(max_basis);
    if k_max < 4 {
        return Err(FitError::TooFewFrames { basis: 4, frames });
    }
    let fitters: Vec<SplineFitter> = (4..=k_max)
        .map(|k| SplineFitter::new(k, frames))
        .collect::<Result<_, FitError>>()?;
    let clip_len = (frames * dims).max(1);
    let block_sums: Vec<Vec<f64>> = samples
        .par_chunks(CLIPS_PER_BLOCK * clip_len)
        .map(|block| block_errors(skeleton, block, frames, &fitters))
        .collect();
    let count = ((samples.len() / clip_len) * frames * skeleton.num_joints()).max(1) as f64;
    let curve: Vec<(usize, f64)> = fitters
        .iter()
        .enumerate()
        .map(|(i, fitter)| {
            let sum: f64 = block_sums.iter().map(|sums| sums[i]).sum();
            (fitter.basis.size(), (sum / count).sqrt())
        })
        .collect();
    Ok(KneeChoice {
        chosen: kneedle(&curve),
        curve,
    })
}

/// For each fitter, the squared joint distances of a block of clips' fits to the clips, summed.
fn block_errors(
    skeleton: &Skeleton,
    block: &[f64],
    frames: usize,
    fitters: &[SplineFitter],
) -> Vec<f64> {
    let dims = features::dims(skeleton);
    let clips = block.len() / (frames * dims);
    // Yᵀ, (clips · D) × T: row i·D + d, column t is clip i's feature d at frame t.
    let y = Mat::<f64>::from_fn(clips * dims, frames, |r, t| {
        block[(r / dims * frames + t) * dims + r % dims]
    });
    let targets: Vec<Vec<DVec3>> = block
        .chunks_exact(frames * dims)
        .map(|clip| features::clip_positions(skeleton, clip, frames))
        .collect();
    let mut clip_frames = vec![0.0; frames * dims];
    fitters
        .iter()
        .map(|fitter| {
            let k = fitter.basis.size();
            let mut c = Mat::<f64>::zeros(clips * dims, k);
            matmul(
                c.as_mut(),
                Accum::Replace,
                &y,
                fitter.projection().transpose(),
                1.0,
                Par::Seq,
            );
            let back = fitter.evaluate_rows(&c);
            let mut sum = 0.0;
            for (i, target) in targets.iter().enumerate() {
                for (t, row) in clip_frames.chunks_exact_mut(dims).enumerate() {
                    row.copy_from_slice(&back.col_as_slice(t)[i * dims..(i + 1) * dims]);
                }
                sum += pulp::Arch::new().dispatch(LaneFrames {
                    skeleton,
                    frames: &clip_frames,
                    targets: target,
                    grad: None,
                });
            }
            sum
        })
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::database::{DatabaseConfig, NoProgress, build_database};

    /// The curve clip by clip, as it was computed before the batched form: each clip fitted and
    /// evaluated on its own, its joint positions by [`features::frame_positions`].
    fn curve_clip_by_clip(skeleton: &Skeleton, samples: &[f64], frames: usize) -> Vec<f64> {
        let dims = features::dims(skeleton);
        let nj = skeleton.num_joints();
        let clips: Vec<&[f64]> = samples.chunks_exact(frames * dims).collect();
        (4..=frames.min(40))
            .map(|k| {
                let fitter = SplineFitter::new(k, frames).unwrap();
                let mut sum = 0.0;
                let mut pos = vec![DVec3::ZERO; nj];
                for clip in &clips {
                    let target = features::clip_positions(skeleton, clip, frames);
                    let back = fitter.evaluate(&fitter.fit(clip, dims), dims);
                    for t in 0..frames {
                        features::frame_positions(skeleton, &back[t * dims..][..dims], &mut pos);
                        for (a, b) in pos.iter().zip(&target[t * nj..(t + 1) * nj]) {
                            sum += a.distance_squared(*b);
                        }
                    }
                }
                (sum / (clips.len() * frames * nj) as f64).sqrt()
            })
            .collect()
    }

    /// The blocked matrix-product form gives the clip-by-clip curve to 1e-12 of e(4), or of 1 cm²
    /// where the clips hardly move (at K = T both are rounding noise) and the same K, on every demo primitive with its clips repeated
    /// past two blocks (the third one partial).
    #[test]
    fn the_blocked_curve_equals_the_clip_by_clip_curve() {
        let dir = tempfile::tempdir().unwrap();
        let toml = crate::demo::write_demo_database(dir.path()).unwrap();
        let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
        for p in &db.primitives {
            let clip_len = p.frames * p.dims;
            let clips = p.features.len() / clip_len;
            let wanted = 2 * CLIPS_PER_BLOCK + 7;
            let samples: Vec<f64> = (0..wanted)
                .flat_map(|i| {
                    p.features[(i % clips) * clip_len..][..clip_len]
                        .iter()
                        .copied()
                })
                .collect();
            let choice = choose_basis_size(&p.skeleton, &samples, p.frames, 40).unwrap();
            let reference = curve_clip_by_clip(&p.skeleton, &samples, p.frames);
            assert_eq!(choice.curve.len(), reference.len(), "{}", p.name);
            for (&(k, e), r) in choice.curve.iter().zip(&reference) {
                assert!(
                    (e - r).abs() <= 1e-12 * reference[0].max(1.0),
                    "{}: K = {k}: {e} vs {r}",
                    p.name
                );
            }
            let reference_curve: Vec<(usize, f64)> = (4..).zip(reference.iter().copied()).collect();
            assert_eq!(choice.chosen, kneedle(&reference_curve), "{}", p.name);
        }
    }
}
