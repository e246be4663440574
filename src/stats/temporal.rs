//! The temporal model: a PCA of the time warps kept by the alignment (docs/method.md, "Motion
//! databases"), in a representation that guarantees monotonic time.
//!
//! A warp `w` maps canonical frame `i` (0..T) to source time `w_i` (frames from the clip's
//! start). It is stored as `[w_0, log(w_1 − w_0), …, log(w_{T−1} − w_{T−2})]`, with each
//! difference floored at `epsilon` frames first; any vector of that form decodes to a strictly
//! increasing warp, so sampled clips never run backwards. The PCA is plain (unweighted).
//!
//! A Gaussian over the scores reaches paces no training clip has: a mixture of quick and slow
//! takes (the Bandai reaches, normal and elderly) samples raises quicker than the quickest.
//! A decoded warp's deviation from the mean is therefore shrunk, as a whole, until each log step
//! lies within the training warps' range at that canonical frame (`pace_low`, `pace_high`), as
//! the whole clip's length is kept within theirs.

use faer::{Mat, Side};

use super::StatsError;

/// A fitted temporal model.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TemporalModel {
    /// Canonical frames T.
    pub frames: usize,
    /// Floor of a warp step, in source frames.
    pub epsilon: f64,
    pub mean: Vec<f64>,
    /// Principal directions (unit length, T each).
    pub components: Vec<Vec<f64>>,
    pub variances: Vec<f64>,
    /// Shortest and longest training clip, in source frames.
    pub min_length: f64,
    pub max_length: f64,
    /// The smallest and largest log step of the training warps at each canonical step
    /// (`T − 1` each): a decoded warp's steps stay within them.
    pub pace_low: Vec<f64>,
    pub pace_high: Vec<f64>,
}

/// The longest clip a model may decode (source frames).
pub const MAX_CLIP_FRAMES: f64 = 100_000.0;

/// Why a temporal model is malformed ([`TemporalModel::validate`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TemporalError {
    #[error("the temporal model must have {0} finite mean values")]
    Mean(usize),
    #[error("temporal components must be T finite numbers each, with variances")]
    Components,
    #[error(
        "clip lengths must satisfy 1 ≤ shortest ≤ longest ≤ {} frames",
        MAX_CLIP_FRAMES
    )]
    Lengths,
    #[error("the temporal model must have {0} finite pace bounds, each low ≤ high")]
    Paces(usize),
}

/// Temporal model settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TemporalParams {
    /// Keep the fewest components explaining this fraction of the variance …
    pub variance_fraction: f64,
    /// … but at most this many.
    pub max_dims: usize,
    pub epsilon: f64,
}

impl Default for TemporalParams {
    fn default() -> TemporalParams {
        TemporalParams {
            variance_fraction: 0.95,
            max_dims: 5,
            epsilon: 0.05,
        }
    }
}

impl TemporalModel {
    /// Fits the model on the training warps (each of length T).
    pub fn fit(warps: &[Vec<f64>], params: &TemporalParams) -> Result<TemporalModel, StatsError> {
        let n = warps.len();
        let t = warps.first().map_or(0, Vec::len);
        if n < 2 || t < 2 || warps.iter().any(|w| w.len() != t) {
            return Err(StatsError::BadData(
                "the temporal model needs at least 2 warps of equal length ≥ 2".into(),
            ));
        }
        let eps = params.epsilon.max(1e-9);
        let rows: Vec<Vec<f64>> = warps.iter().map(|w| encode(w, eps)).collect();
        if rows.iter().flatten().any(|v| !v.is_finite()) {
            return Err(StatsError::BadData(
                "a warp has NaN or infinite values".into(),
            ));
        }
        let mean: Vec<f64> = (0..t)
            .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n as f64)
            .collect();
        let cov = Mat::<f64>::from_fn(t, t, |a, b| {
            rows.iter()
                .map(|r| (r[a] - mean[a]) * (r[b] - mean[b]))
                .sum::<f64>()
                / (n - 1) as f64
        });
        let eig = cov
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| StatsError::BadData("temporal eigen-decomposition failed".into()))?;
        let s = eig.S().column_vector();
        let u = eig.U();
        let order: Vec<usize> = (0..t).rev().collect();
        let total: f64 = (0..t).map(|i| s[i].max(0.0)).sum();
        let mut components = Vec::new();
        let mut variances = Vec::new();
        let mut explained = 0.0;
        for &i in &order {
            let v = s[i].max(0.0);
            if components.len() >= params.max_dims
                || v <= 1e-12 * total.max(1e-300)
                || (total > 0.0 && explained / total >= params.variance_fraction)
            {
                break;
            }
            explained += v;
            components.push((0..t).map(|r| u[(r, i)]).collect());
            variances.push(v);
        }
        let lengths: Vec<f64> = warps.iter().map(|w| w[t - 1] - w[0] + 1.0).collect();
        let pace = |pick: fn(f64, f64) -> f64, start: f64| -> Vec<f64> {
            (1..t)
                .map(|j| rows.iter().map(|r| r[j]).fold(start, pick))
                .collect()
        };
        Ok(TemporalModel {
            pace_low: pace(f64::min, f64::INFINITY),
            pace_high: pace(f64::max, f64::NEG_INFINITY),
            frames: t,
            epsilon: eps,
            mean,
            components,
            variances,
            min_length: lengths.iter().copied().fold(f64::INFINITY, f64::min),
            max_length: lengths.iter().copied().fold(0.0, f64::max),
        })
    }

    pub fn dims(&self) -> usize {
        self.components.len()
    }

    /// Scores of a warp.
    pub fn project(&self, warp: &[f64]) -> Vec<f64> {
        let r = encode(warp, self.epsilon);
        self.components
            .iter()
            .map(|c| {
                c.iter()
                    .zip(&r)
                    .zip(&self.mean)
                    .map(|((c, r), m)| c * (r - m))
                    .sum()
            })
            .collect()
    }

    /// Checks sizes and finiteness, and bounds the clip lengths (a decoded file is never
    /// trusted: a sample's frame count comes from these).
    pub fn validate(&self, frames: usize) -> Result<(), TemporalError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if self.frames != frames || self.mean.len() != frames || !finite(&self.mean) {
            return Err(TemporalError::Mean(frames));
        }
        if self
            .components
            .iter()
            .any(|c| c.len() != frames || !finite(c))
            || self.variances.len() != self.components.len()
            || self.variances.iter().any(|v| !v.is_finite() || *v < 0.0)
        {
            return Err(TemporalError::Components);
        }
        let lengths_ok = self.min_length.is_finite()
            && self.max_length.is_finite()
            && self.min_length >= 1.0
            && self.min_length <= self.max_length
            && self.max_length <= MAX_CLIP_FRAMES;
        if !(lengths_ok && self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(TemporalError::Lengths);
        }
        let paces_ok = self.pace_low.len() + 1 == frames
            && self.pace_high.len() + 1 == frames
            && finite(&self.pace_low)
            && finite(&self.pace_high)
            && self
                .pace_low
                .iter()
                .zip(&self.pace_high)
                .all(|(l, h)| l <= h);
        if !paces_ok {
            return Err(TemporalError::Paces(frames.saturating_sub(1)));
        }
        Ok(())
    }

    /// The strictly increasing warp of some scores (missing scores count as 0). The deviation
    /// from the mean is shrunk until each step is within the training warps' steps at its
    /// canonical frame, and the length kept within the training clips' range by scaling time
    /// about the first frame.
    pub fn warp(&self, scores: &[f64]) -> Vec<f64> {
        let mut r = self.mean.clone();
        for (c, s) in self.components.iter().zip(scores) {
            for (v, cv) in r.iter_mut().zip(c) {
                *v += s * cv;
            }
        }
        // The deviation from the mean shrunk as a whole until every step is within its bounds
        // (the mean is: it lies between the training steps), so the warp keeps its shape;
        // clamping each step alone would put corners in the pace.
        let mut shrink: f64 = 1.0;
        for ((v, m), (low, high)) in r[1..]
            .iter()
            .zip(&self.mean[1..])
            .zip(self.pace_low.iter().zip(&self.pace_high))
        {
            let dev = v - m;
            let room = if dev > 0.0 { high - m } else { m - low };
            if dev.abs() > room.max(0.0) {
                shrink = shrink.min(room.max(0.0) / dev.abs());
            }
        }
        for (v, m) in r[1..].iter_mut().zip(&self.mean[1..]) {
            *v = m + shrink * (*v - m);
        }
        let mut w = decode(&r);
        let (first, last) = (w[0], w[w.len() - 1]);
        let length = last - first + 1.0;
        let wanted = length.clamp(self.min_length, self.max_length.max(self.min_length));
        if length != wanted && length > 1.0 {
            let scale = (wanted - 1.0) / (length - 1.0);
            w.iter_mut().for_each(|v| *v = first + (*v - first) * scale);
        }
        w
    }
}

fn encode(w: &[f64], eps: f64) -> Vec<f64> {
    let mut r = Vec::with_capacity(w.len());
    r.push(w[0]);
    r.extend(w.windows(2).map(|p| (p[1] - p[0]).max(eps).ln()));
    r
}

fn decode(r: &[f64]) -> Vec<f64> {
    let mut w = Vec::with_capacity(r.len());
    let mut acc = r[0];
    w.push(acc);
    for v in &r[1..] {
        acc += v.clamp(-50.0, 50.0).exp();
        w.push(acc);
    }
    w
}

/// Canonical time (in canonical frames, 0..T−1) of each output frame `0..=round(w_last − w_0)`
/// of a warp: the inverse of the piecewise-linear warp.
pub fn output_times(warp: &[f64]) -> Vec<f64> {
    let t = warp.len();
    let start = warp[0];
    let length = (warp[t - 1] - start).round().max(0.0) as usize + 1;
    let mut out = Vec::with_capacity(length);
    let mut seg = 0;
    for f in 0..length {
        let s = start + f as f64;
        while seg + 2 < t && warp[seg + 1] < s {
            seg += 1;
        }
        let (a, b) = (warp[seg], warp[seg + 1]);
        let u = if b > a {
            ((s - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push((seg as f64 + u).min((t - 1) as f64));
    }
    // The last output frame is the last canonical frame (rounding the length moves it by less
    // than half a frame), so a constraint on the `last` frame means the same thing always.
    if let Some(l) = out.last_mut() {
        *l = (t - 1) as f64;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warps_round_trip_and_stay_monotonic() {
        let warps: Vec<Vec<f64>> = (0..12)
            .map(|i| {
                let speed = 1.0 + 0.05 * i as f64;
                (0..16)
                    .map(|f| speed * f as f64 + 0.01 * (f * i) as f64)
                    .collect()
            })
            .collect();
        let m = TemporalModel::fit(&warps, &TemporalParams::default()).unwrap();
        assert!(m.dims() >= 1);
        let w = m.warp(&m.project(&warps[3]));
        for (a, b) in w.iter().zip(&warps[3]) {
            assert!((a - b).abs() < 0.05, "{a} vs {b}");
        }
        // Extreme scores still give increasing time.
        let w = m.warp(&[-40.0 * m.variances[0].sqrt()]);
        assert!(w.windows(2).all(|p| p[1] > p[0]));
        // ... no quicker and no slower at any frame than the quickest and slowest training
        // warp there (before the length is scaled into the training range: at most ×1.07).
        for (j, p) in w.windows(2).enumerate() {
            let steps = warps.iter().map(|t| t[j + 1] - t[j]);
            let (low, high) = steps.fold((f64::INFINITY, 0.0f64), |(l, h), s| (l.min(s), h.max(s)));
            assert!(
                p[1] - p[0] >= low / 1.07 && p[1] - p[0] <= high * 1.07,
                "step {j}"
            );
        }
        assert!(m.validate(16).is_ok());
        let mut broken = m.clone();
        broken.pace_low.pop();
        assert_eq!(broken.validate(16), Err(TemporalError::Paces(15)));
        let times = output_times(&warps[0]);
        assert_eq!(times.len(), 16);
        assert!(times.windows(2).all(|p| p[1] >= p[0]));
        assert!((times[15] - 15.0).abs() < 1e-9);
    }
}
