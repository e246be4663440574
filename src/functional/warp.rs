//! Smooth, strictly increasing time warps from the staircase warps of dynamic time warping
//! (METHOD.md, "Time alignment": the warping functions are spline fitted).
//!
//! DTW matches whole frames, so its warp advances by 0, ½, 1 or 2 source frames per reference
//! frame. Resampling a clip along that staircase repeats and skips frames: the aligned clip
//! (and every clip sampled from a model of such warps) speeds up and stops from frame to frame,
//! which shows as accelerations that alternate frame to frame. The warp is a time
//! reparametrization, so it is fitted as one: a cubic B-spline with a knot every
//! [`WARP_FRAMES_PER_SPAN`] frames, least squares, then made increasing by its control points
//! (a B-spline with increasing control points is increasing).
//!
//! ```
//! use motion_atlas::functional::smooth_warp;
//! // A staircase: two source frames per reference frame, then none, then one.
//! let raw: Vec<f64> = (0..30).map(|i| (i / 2) as f64 * 2.0).collect();
//! let w = smooth_warp(&raw, 29.0);
//! assert!(w.windows(2).all(|p| p[1] > p[0]));
//! assert!(w.iter().zip(&raw).all(|(a, b)| (a - b).abs() < 1.5));
//! ```

use super::fit::SplineFitter;

/// Reference frames per knot span of a warp's B-spline. DTW's staircase has steps of one or
/// two frames, so five frames per span leave it out while keeping a change of pace within a
/// sixth of a second at 30 fps.
pub const WARP_FRAMES_PER_SPAN: f64 = 5.0;

/// The slowest a smoothed warp runs, as a fraction of the clip's mean pace: a sampled clip
/// never freezes.
pub const WARP_MIN_PACE: f64 = 0.1;

/// The number of basis functions of the spline fitted to a warp of `frames` reference frames
/// (at least 4, at most `frames`).
pub fn warp_basis_size(frames: usize) -> usize {
    let spans = ((frames.saturating_sub(1)) as f64 / WARP_FRAMES_PER_SPAN).round() as usize;
    (spans + 3).clamp(4, frames.max(4))
}

/// A smooth, strictly increasing warp close to `raw` (source time of each reference frame),
/// within `[0, last]` source frames. Warps of fewer than 4 frames are only made increasing.
pub fn smooth_warp(raw: &[f64], last: f64) -> Vec<f64> {
    let frames = raw.len();
    let k = warp_basis_size(frames);
    let fitter = match SplineFitter::new(k, frames) {
        Ok(fitter) if frames >= 4 => fitter,
        _ => return increasing(raw.to_vec(), 0.0, last),
    };
    let span = raw.last().copied().unwrap_or(0.0) - raw.first().copied().unwrap_or(0.0);
    // The smallest step between control points: their spacing in frames × the slowest pace.
    let min_step = WARP_MIN_PACE * span.max(0.0) / (k - 1) as f64;
    let coefficients = increasing(fitter.fit(raw, 1), min_step, last);
    let mut warp = fitter.evaluate(&coefficients, 1);
    warp.iter_mut().for_each(|w| *w = w.clamp(0.0, last));
    warp
}

/// The nearest (least squares) sequence to `values` whose steps are at least `min_step`
/// (pool adjacent violators on `values[i] − i · min_step`), clamped to `[low, high]`.
fn increasing(values: Vec<f64>, min_step: f64, high: f64) -> Vec<f64> {
    let shifted: Vec<f64> = values
        .iter()
        .enumerate()
        .map(|(i, v)| v - i as f64 * min_step)
        .collect();
    // Blocks of (mean, count).
    let mut blocks: Vec<(f64, usize)> = Vec::with_capacity(shifted.len());
    for v in shifted {
        blocks.push((v, 1));
        while blocks.len() > 1 {
            let (b, nb) = blocks[blocks.len() - 1];
            let (a, na) = blocks[blocks.len() - 2];
            if a <= b {
                break;
            }
            blocks.truncate(blocks.len() - 2);
            blocks.push(((a * na as f64 + b * nb as f64) / (na + nb) as f64, na + nb));
        }
    }
    blocks
        .into_iter()
        .flat_map(|(v, n)| std::iter::repeat_n(v, n))
        .enumerate()
        .map(|(i, v)| (v + i as f64 * min_step).clamp(0.0, high.max(0.0)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The second difference of a warp: how much its pace changes from frame to frame.
    fn largest_pace_change(w: &[f64]) -> f64 {
        w.windows(3)
            .map(|p| (p[2] - 2.0 * p[1] + p[0]).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_staircase_becomes_a_smooth_increasing_warp_near_it() {
        // The staircase DTW gives a clip 1.5 times the reference's pace.
        let raw: Vec<f64> = (0..40).map(|i| (i as f64 * 1.5).floor()).collect();
        assert!(largest_pace_change(&raw) >= 1.0);
        let w = smooth_warp(&raw, 58.0);
        assert!(w.windows(2).all(|p| p[1] > p[0]));
        assert!(largest_pace_change(&w) < 0.2, "{}", largest_pace_change(&w));
        let worst = w
            .iter()
            .zip(&raw)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1.0, "{worst}");
    }

    #[test]
    fn a_warp_that_stops_still_advances_and_stays_in_the_clip() {
        // The source holds its first frame for ten reference frames, then runs.
        let raw: Vec<f64> = (0..30).map(|i| (i as f64 - 10.0).max(0.0) * 2.0).collect();
        let last = 39.0;
        let w = smooth_warp(&raw, last);
        assert!(w.windows(2).all(|p| p[1] > p[0]), "{w:?}");
        assert!(w.iter().all(|&t| (0.0..=last).contains(&t)));
    }

    #[test]
    fn violators_are_pooled_to_their_mean() {
        assert_eq!(
            increasing(vec![0.0, 3.0, 1.0, 4.0], 0.0, 10.0),
            [0.0, 2.0, 2.0, 4.0]
        );
        let stepped = increasing(vec![1.0, 1.0, 1.0], 0.5, 10.0);
        assert!(
            stepped
                .windows(2)
                .all(|p| (p[1] - p[0] - 0.5).abs() < 1e-12)
        );
    }

    #[test]
    fn short_warps_are_only_made_increasing() {
        assert_eq!(smooth_warp(&[0.0, 2.0, 1.0], 5.0), [0.0, 1.5, 1.5]);
        assert_eq!(warp_basis_size(3), 4);
        assert_eq!(warp_basis_size(31), 9);
    }
}
