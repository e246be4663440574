//! Fitting the eq. 7 weights: the plan of [`SfpcaParams::start`] (or any checked
//! [`SfpcaStudy`]) on a bounded subset of the clips, then the best-of choice and the PCA at
//! the kept weights on every clip.

use std::time::Instant;

use super::objective::sfpca_objective;
use super::params::{SfpcaParams, SfpcaSelection};
use super::report::SfpcaReport;
use super::search::{better_first, bounded_seeded, search, start_points, subset_clips};
use super::study::{CheckedStudy, SfpcaStudy};
use crate::progress::Progress;
use crate::reduce::data::FunctionalSet;
use crate::reduce::error::ReduceError;
use crate::reduce::pca::{Reduction, method_weights};
use crate::reduce::{Method, WeightSource};

/// At most this many clips fit the eq. 7 weights: above it, the weights are optimized on a
/// seeded random subset of this size (the objective, its start point and the best-of choice
/// are all measured there), and the PCA at those weights then uses every clip. One objective
/// evaluation costs O(N M²) for N clips, and a fit runs up to a few hundred: the bound keeps a
/// fit at about a minute however large the primitive. Every primitive of the paper's database
/// (749 clips at most) is below it.
pub const WEIGHT_FIT_CLIPS: usize = 1000;

/// Fits SFPCA at `dims` (eq. 7) by the plan of `params.start`, on at most
/// [`WEIGHT_FIT_CLIPS`] clips. `progress` gets the objective after every gradient evaluation
/// and is polled for cancellation.
pub(crate) fn fit_sfpca(
    set: &FunctionalSet,
    dims: usize,
    params: &SfpcaParams,
    progress: &dyn Progress,
) -> Result<Reduction, ReduceError> {
    fit_sfpca_on(set, dims, params, progress, WEIGHT_FIT_CLIPS)
}

/// [`fit_sfpca`] with the weights fitted on at most `weight_clips` clips (`usize::MAX`: on
/// all of them, what the benchmarks compare against).
pub fn fit_sfpca_on(
    set: &FunctionalSet,
    dims: usize,
    params: &SfpcaParams,
    progress: &dyn Progress,
    weight_clips: usize,
) -> Result<Reduction, ReduceError> {
    let fit_clips = set.len().min(subset_clips(weight_clips, dims));
    let study = SfpcaStudy::for_start(params.start, fit_clips).check()?;
    fit_sfpca_study(set, dims, params, &study, progress, weight_clips)
}

/// SFPCA at `dims` with the weights fitted by `study` on at most `weight_clips` clips
/// (`params.start` is not used): what `bench sfpca-robustness` and the tests compare.
pub fn fit_sfpca_study(
    set: &FunctionalSet,
    dims: usize,
    params: &SfpcaParams,
    study: &CheckedStudy,
    progress: &dyn Progress,
    weight_clips: usize,
) -> Result<Reduction, ReduceError> {
    let started = Instant::now();
    let subset = bounded_seeded(set, weight_clips, dims, 0);
    let fit_set = subset.as_ref().unwrap_or(set);
    let objective = sfpca_objective(fit_set, dims);
    let ones = vec![1.0; set.dims];
    let norm = method_weights(set, Method::Nfpca);
    let two = better_first(&objective, ones.clone(), norm.clone())?;
    let mut starts = start_points(&two, study, params);
    let found = search(
        fit_set,
        &objective,
        dims,
        &mut starts,
        params,
        study,
        progress,
    )?;
    let run = found.run;
    let (w_kept, kept) = match params.selection {
        SfpcaSelection::Optimum => (run.w_best, WeightSource::Optimum),
        SfpcaSelection::BestOf => {
            // Eq. 7 minimizes the squared distance; the reported error is the plain mean
            // distance. Keep the candidate with the lowest mean distance on the training clips.
            let mut scored = Vec::new();
            for (w, source) in [
                (run.w_best, WeightSource::Optimum),
                (ones, WeightSource::Ones),
                (norm, WeightSource::Normalization),
            ] {
                scored.push((objective.mean_distance(&w)?, w, source));
            }
            scored.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (_, w, source) = scored.swap_remove(0);
            (w, source)
        }
    };
    let f_kept = if kept == WeightSource::Optimum {
        run.f_best
    } else {
        objective.evaluate(&w_kept, false)?.0
    };
    let report = SfpcaReport {
        dims,
        objective_initial: found.f_start,
        objective: f_kept,
        iterations: run.counts.gradients,
        evaluations: run.counts.evaluations,
        seconds: started.elapsed().as_secs_f64(),
        start: found.source,
        kept,
        selection: params.selection,
        message: run.message,
    };
    Ok(Reduction::fit_weighted(set, Method::Sfpca, w_kept, kept, dims)?.with_report(report))
}
