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
use crate::reduce::{FittedReduction, FunctionalSet};

/// Mean reconstruction errors of a set of clips through a fitted reduction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReconstructionErrors {
    pub feature_error: f64,
    pub euclidean_error: f64,
}

/// Reconstructs every clip of `set` through `model` and measures both errors.
pub fn reconstruction_errors(set: &FunctionalSet, model: &FittedReduction) -> ReconstructionErrors {
    let (d, t, nj) = (set.dims, set.frames(), set.skeleton.num_joints());
    let sums: Vec<(f64, f64)> = (0..set.len())
        .into_par_iter()
        .map(|i| {
            let y = set.curves(i);
            let y_hat = set.fitter.evaluate(&model.reconstruct(set.clip(i)), d);
            let mut feature = 0.0;
            let mut joint = 0.0;
            let mut p = vec![DVec3::ZERO; nj];
            let mut p_hat = vec![DVec3::ZERO; nj];
            for f in 0..t {
                let (a, b) = (&y[f * d..(f + 1) * d], &y_hat[f * d..(f + 1) * d]);
                feature += a
                    .iter()
                    .zip(b)
                    .map(|(x, z)| (x - z) * (x - z))
                    .sum::<f64>()
                    .sqrt();
                features::frame_positions(&set.skeleton, a, &mut p);
                features::frame_positions(&set.skeleton, b, &mut p_hat);
                joint += p
                    .iter()
                    .zip(&p_hat)
                    .map(|(x, z)| x.distance(*z))
                    .sum::<f64>();
            }
            (feature, joint)
        })
        .collect();
    let n = set.len().max(1) as f64;
    ReconstructionErrors {
        feature_error: sums.iter().map(|s| s.0).sum::<f64>() / (n * t as f64),
        euclidean_error: sums.iter().map(|s| s.1).sum::<f64>() / (n * (t * nj) as f64),
    }
}
