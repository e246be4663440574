//! The error definitions used everywhere (CLI, GUI, tests):
//!
//! - *euclidean_error*: mean over clips, canonical frames and joints (ROOT and JOINT nodes) of
//!   the distance between FK positions of the reconstruction and of the functional data itself,
//!   in file units;
//! - *feature_error*: mean over clips and canonical frames of the Euclidean norm of the
//!   D-dimensional feature difference.
//!
//! Both are 0 at full rank.

use glam::DVec3;
use rayon::prelude::*;

use crate::motion::features;
use crate::reduce::gplvm::FittedGplvm;
use crate::reduce::{FittedReduction, FunctionalSet};

/// Mean reconstruction errors of a set of clips through a fitted reduction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReconstructionErrors {
    pub feature_error: f64,
    pub euclidean_error: f64,
}

/// One clip reconstructed through a model: its feature frames and the error of every joint.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipReconstruction {
    /// The reconstruction's feature frames (T × D).
    pub features: Vec<f64>,
    /// Per frame and joint (T × J), the distance between the joint in the clip's spline fit
    /// and in its reconstruction (file units).
    pub joint_errors: Vec<f64>,
    /// Per frame, the Euclidean norm of the feature error.
    pub feature_errors: Vec<f64>,
}

impl ClipReconstruction {
    /// The mean joint error over the clip (file units).
    pub fn mean_joint_error(&self) -> f64 {
        self.joint_errors.iter().sum::<f64>() / self.joint_errors.len().max(1) as f64
    }
}

/// Clip `i` of `set` reconstructed through `model`, measured against the clip's spline fit
/// (the curves the model was built on).
pub fn clip_reconstruction(
    set: &FunctionalSet,
    i: usize,
    model: &FittedReduction,
) -> ClipReconstruction {
    clip_against(set, i, &model.reconstruct(set.clip(i)))
}

/// Clip `i` of `set` against the reconstructed B-spline coefficients `coefficients` (K × D).
fn clip_against(set: &FunctionalSet, i: usize, coefficients: &[f64]) -> ClipReconstruction {
    let (d, t, nj) = (set.dims, set.frames(), set.skeleton.num_joints());
    let y = set.curves(i);
    let y_hat = set.fitter.evaluate(coefficients, d);
    let mut joint_errors = Vec::with_capacity(t * nj);
    let mut feature_errors = Vec::with_capacity(t);
    let mut p = vec![DVec3::ZERO; nj];
    let mut p_hat = vec![DVec3::ZERO; nj];
    for f in 0..t {
        let (a, b) = (&y[f * d..(f + 1) * d], &y_hat[f * d..(f + 1) * d]);
        feature_errors.push(
            a.iter()
                .zip(b)
                .map(|(x, z)| (x - z) * (x - z))
                .sum::<f64>()
                .sqrt(),
        );
        features::frame_positions(&set.skeleton, a, &mut p);
        features::frame_positions(&set.skeleton, b, &mut p_hat);
        joint_errors.extend(p.iter().zip(&p_hat).map(|(x, z)| x.distance(*z)));
    }
    ClipReconstruction {
        features: y_hat,
        joint_errors,
        feature_errors,
    }
}

/// Reconstructs every clip of `set` through `model` and measures both errors.
pub fn reconstruction_errors(set: &FunctionalSet, model: &FittedReduction) -> ReconstructionErrors {
    errors_by(set, |i| model.reconstruct(set.clip(i)))
}

/// The errors of a GPLVM's training clips reconstructed from their own latent means (the
/// clips of `set` must be the ones it was fitted on, in order): what the fit itself achieved,
/// without projecting the clips again.
pub fn gplvm_training_errors(set: &FunctionalSet, model: &FittedGplvm) -> ReconstructionErrors {
    let q = model.dims();
    errors_by(set, |i| {
        model.back_project(&model.params.mean[i * q..(i + 1) * q])
    })
}

/// The errors of reconstructing every clip of `set` as their mean clip: what a model that
/// has collapsed to the mean gives.
pub fn mean_clip_errors(set: &FunctionalSet) -> ReconstructionErrors {
    let mut mean = vec![0.0; set.clip(0).len()];
    for i in 0..set.len() {
        for (m, c) in mean.iter_mut().zip(set.clip(i)) {
            *m += c / set.len() as f64;
        }
    }
    errors_by(set, |_| mean.clone())
}

/// Both errors with clip `i` reconstructed as `coefficients(i)`.
fn errors_by(
    set: &FunctionalSet,
    coefficients: impl Fn(usize) -> Vec<f64> + Sync,
) -> ReconstructionErrors {
    let (t, nj) = (set.frames(), set.skeleton.num_joints());
    let sums: Vec<(f64, f64)> = (0..set.len())
        .into_par_iter()
        .map(|i| {
            let r = clip_against(set, i, &coefficients(i));
            // Sums in the order of the frames, each frame's joints summed first.
            let feature = r.feature_errors.iter().fold(0.0, |acc, e| acc + e);
            let joint = r
                .joint_errors
                .chunks_exact(nj.max(1))
                .fold(0.0, |acc, frame| acc + frame.iter().sum::<f64>());
            (feature, joint)
        })
        .collect();
    let n = set.len().max(1) as f64;
    ReconstructionErrors {
        feature_error: sums.iter().map(|s| s.0).sum::<f64>() / (n * t as f64),
        euclidean_error: sums.iter().map(|s| s.1).sum::<f64>() / (n * (t * nj) as f64),
    }
}
