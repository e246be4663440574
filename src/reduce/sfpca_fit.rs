//! Fitting the eq. 7 weights: L-BFGS-B on [`SfpcaObjective`] from the better of two start
//! points, on a bounded subset of the clips.

use std::time::Instant;

use rand::SeedableRng as _;

use super::data::FunctionalSet;
use super::error::ReduceError;
use super::pca::{Reduction, method_weights};
use super::sfpca::{SfpcaObjective, sfpca_objective};
use super::sfpca_params::{
    ScreeningSubsets, SfpcaParams, SfpcaScreening, SfpcaSelection, WeightSteps, subset_clips,
};
use super::sfpca_report::SfpcaReport;
use super::sfpca_steps::StepVariables;
use super::{Method, WeightSource};
use crate::progress::Progress;

/// At most this many clips fit the eq. 7 weights: above it, the weights are optimized on a
/// seeded random subset of this size (the objective, its start point and the best-of choice
/// are all measured there), and the PCA at those weights then uses every clip. One objective
/// evaluation costs O(N M²) for N clips, and a fit runs up to a few hundred: the bound keeps a
/// fit at about a minute however large the primitive. Every primitive of the paper's database
/// (749 clips at most) is below it.
pub const WEIGHT_FIT_CLIPS: usize = 1000;

/// Fits SFPCA at `dims` (eq. 7), started from the better of the all-ones and normalization
/// weights, on at most [`WEIGHT_FIT_CLIPS`] clips. `progress` gets the objective after every gradient evaluation and is polled for
/// cancellation.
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
    let started = Instant::now();
    let d = set.dims;
    let subset = bounded(set, weight_clips, dims);
    let fit_set = subset.as_ref().unwrap_or(set);
    let objective = sfpca_objective(fit_set, dims);
    let ones = vec![1.0; d];
    let norm = method_weights(set, Method::Nfpca);
    let starts = start_points(&objective, &ones, &norm)?;
    let (_, mut start, mut f0) = starts[0];
    let mut run = match params
        .screening
        .as_ref()
        .filter(|s| !s.redundant(fit_set.len(), dims, params))
    {
        Some(screening) => {
            let screened = screened_start(
                fit_set, &objective, dims, &starts, params, screening, progress,
            )?;
            // The report's initial objective is that of the named start, on the fit's clips.
            let initial = |s: &Screened| match starts.iter().find(|(_, w, _)| *w == s.source) {
                Some((_, _, f)) => Ok(*f),
                None => objective.evaluate(&s.start, false).map(|(f, _)| f),
            };
            (start, f0) = (screened.source, initial(&screened)?);
            let f_end = match screened.f_end {
                Some(f) => f,
                None => objective.evaluate(&screened.end, false)?.0,
            };
            let full = SfpcaParams {
                max_iterations: screening.full_iterations.unwrap_or(params.max_iterations),
                ..params.clone()
            };
            let done = screened.counts;
            let mut run = if full.max_iterations == 0 {
                WeightRun {
                    f_best: f_end,
                    w_best: screened.end,
                    counts: RunCounts::default(),
                    message: "the screening's weights (no run on the fit's clips)".into(),
                }
            } else {
                optimize_weights(
                    &objective,
                    (&screened.end, f_end),
                    &full,
                    screening.steps,
                    progress,
                    done.gradients,
                )?
            };
            run.counts.evaluations += done.evaluations;
            run.counts.gradients += done.gradients;
            if let Some((other_end, f_other)) = screened.runner_up.as_deref().and_then(|r| {
                let f = r.f_end?;
                let close = screening
                    .both_ends_within
                    .is_some_and(|delta| f <= (1.0 + delta) * f_end);
                (close && full.max_iterations > 0).then_some((r, f))
            }) {
                // Two close ends: which lies in the better basin is not known at the
                // handoff, so both go on and the lower optimum is kept.
                let other = optimize_weights(
                    &objective,
                    (&other_end.end, f_other),
                    &full,
                    screening.steps,
                    progress,
                    run.counts.gradients,
                )?;
                let other_lower;
                (run, other_lower) = run.lower_of(other);
                if other_lower {
                    (start, f0) = (other_end.source, initial(other_end)?);
                }
            }
            run
        }
        None => optimize_weights(
            &objective,
            (&starts[0].0, f0),
            params,
            WeightSteps::Linear,
            progress,
            0,
        )?,
    };
    if params.both_starts {
        // The other start point too; the lower optimum is kept, and the report names its start.
        let (w1, start1, f1) = &starts[1];
        let done = run.counts.gradients;
        let other = optimize_weights(
            &objective,
            (w1, *f1),
            params,
            WeightSteps::Linear,
            progress,
            done,
        )?;
        let other_lower;
        (run, other_lower) = run.lower_of(other);
        if other_lower {
            (start, f0) = (*start1, *f1);
        }
    }
    let (f_best, w_best) = (run.f_best, run.w_best);
    let (w_kept, kept) = match params.selection {
        SfpcaSelection::Optimum => (w_best, WeightSource::Optimum),
        SfpcaSelection::BestOf => {
            // Eq. 7 minimizes the squared distance; the reported error is the plain mean
            // distance. Keep the candidate with the lowest mean distance on the training clips.
            let mut scored = Vec::new();
            for (w, source) in [
                (w_best, WeightSource::Optimum),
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
        f_best
    } else {
        objective.evaluate(&w_kept, false)?.0
    };
    let report = SfpcaReport {
        dims,
        objective_initial: f0,
        objective: f_kept,
        iterations: run.counts.gradients,
        evaluations: run.counts.evaluations,
        seconds: started.elapsed().as_secs_f64(),
        start,
        kept,
        selection: params.selection,
        message: run.message,
    };
    Ok(Reduction::fit_weighted(set, Method::Sfpca, w_kept, kept, dims)?.with_report(report))
}

/// Start points of L-BFGS-B runs and where each comes from.
type StartPoints = Vec<(Vec<f64>, WeightSource)>;

/// What [`screened_start`] found: the end point of the lowest screened run, its start point
/// and that start's source, and the screening's evaluation counts.
struct Screened {
    end: Vec<f64>,
    /// The end point's objective on the fit's clips, where the screening compared ends there.
    f_end: Option<f64>,
    start: Vec<f64>,
    source: WeightSource,
    counts: RunCounts,
    /// The lowest of the other subsets' end points (`None` with one subset), its objective on
    /// the fit's clips in its `f_end`.
    runner_up: Option<Box<Screened>>,
}

/// The screening of [`SfpcaScreening`] on its subsets of `fit_set` (`objective` is the fit's
/// clips').
fn screened_start(
    fit_set: &FunctionalSet,
    objective: &SfpcaObjective,
    dims: usize,
    starts: &[(Vec<f64>, WeightSource, f64); 2],
    params: &SfpcaParams,
    screening: &SfpcaScreening,
    progress: &dyn Progress,
) -> Result<Screened, ReduceError> {
    let short = SfpcaParams {
        max_iterations: screening.iterations,
        ..params.clone()
    };
    let candidates = candidate_starts(starts, screening.random_starts, screening.seed, params);
    // The lowest run on the subset of `seed`, its objective not yet known on the fit's clips.
    let on_subset = |seed: u64, candidates: StartPoints, done: usize| {
        let small = bounded_seeded(fit_set, screening.clips, dims, seed);
        let objective = sfpca_objective(small.as_ref().unwrap_or(fit_set), dims);
        let lowest = lowest_run(
            &objective,
            candidates,
            &short,
            screening.steps,
            progress,
            done,
        )?;
        Ok::<_, ReduceError>(Screened {
            end: lowest.run.w_best,
            f_end: None,
            start: lowest.start,
            source: lowest.source,
            counts: lowest.counts,
            runner_up: None,
        })
    };
    let plan: Vec<(u64, StartPoints)> = match screening.subsets {
        ScreeningSubsets::Shared => return on_subset(0, candidates, 0),
        ScreeningSubsets::PerStart => candidates
            .into_iter()
            .enumerate()
            .map(|(j, c)| (j as u64, vec![c]))
            .collect(),
        ScreeningSubsets::Two => vec![(0, candidates.clone()), (1, candidates)],
    };
    // Ends on different subsets are compared on the fit's clips (one evaluation each).
    let on_fit_clips = |s: &Screened| s.f_end.unwrap_or(f64::INFINITY);
    let mut counts = RunCounts::default();
    let mut best: Option<Screened> = None;
    let mut others: Vec<Screened> = Vec::new();
    for (seed, candidates) in plan {
        let mut screened = on_subset(seed, candidates, counts.gradients)?;
        counts.evaluations += screened.counts.evaluations + 1;
        counts.gradients += screened.counts.gradients;
        let f = objective.evaluate(&screened.end, false)?.0;
        screened.f_end = Some(f);
        if best.as_ref().is_none_or(|b| f < on_fit_clips(b)) {
            others.extend(best.replace(screened));
        } else {
            others.push(screened);
        }
    }
    let mut screened = best.ok_or_else(|| ReduceError::Optimizer("no start point".into()))?;
    screened.counts = counts;
    screened.runner_up = others
        .into_iter()
        .min_by(|a, b| on_fit_clips(a).total_cmp(&on_fit_clips(b)))
        .map(Box::new);
    Ok(screened)
}

/// Both start points and `random` seeded log-normal perturbations of the better one (σ = 0.5 in
/// log weight, each weight at least `params.lower_bound`).
fn candidate_starts(
    starts: &[(Vec<f64>, WeightSource, f64); 2],
    random: usize,
    seed: u64,
    params: &SfpcaParams,
) -> StartPoints {
    use rand::Rng as _;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut out: StartPoints = starts.iter().map(|(w, s, _)| (w.clone(), *s)).collect();
    for _ in 0..random {
        let w = starts[0]
            .0
            .iter()
            .map(|&w| {
                let z: f64 = rng.sample(rand_distr::StandardNormal);
                (w * (0.5 * z).exp()).max(params.lower_bound)
            })
            .collect();
        out.push((w, WeightSource::Random));
    }
    out
}

/// The lowest of several L-BFGS-B runs ([`lowest_run`]).
struct LowestRun {
    run: WeightRun,
    /// Its start point, that start's source and objective.
    start: Vec<f64>,
    source: WeightSource,
    f_start: f64,
    /// The evaluation counts of all runs (each start's own evaluation included).
    counts: RunCounts,
}

/// L-BFGS-B from every candidate; the lowest run is kept. `done`: the gradient evaluations
/// before these runs, where `progress` counts on from.
fn lowest_run(
    objective: &SfpcaObjective,
    candidates: StartPoints,
    params: &SfpcaParams,
    steps: WeightSteps,
    progress: &dyn Progress,
    done: usize,
) -> Result<LowestRun, ReduceError> {
    let mut counts = RunCounts::default();
    let mut best: Option<LowestRun> = None;
    for (w, source) in candidates {
        let f = objective.evaluate(&w, false)?.0;
        let run = optimize_weights(
            objective,
            (&w, f),
            params,
            steps,
            progress,
            done + counts.gradients,
        )?;
        counts.evaluations += run.counts.evaluations + 1;
        counts.gradients += run.counts.gradients;
        if best.as_ref().is_none_or(|b| run.f_best < b.run.f_best) {
            best = Some(LowestRun {
                run,
                start: w,
                source,
                f_start: f,
                counts: RunCounts::default(),
            });
        }
    }
    let mut lowest = best.ok_or_else(|| ReduceError::Optimizer("no start point".into()))?;
    lowest.counts = counts;
    Ok(lowest)
}

/// The oracle of `bench sfpca-robustness`: full runs from all-ones, normalization and
/// `random_starts` seeded perturbations of the better of them (as [`SfpcaScreening`]'s), on
/// at most `weight_clips` clips; the lowest optimum is kept. Costs as many full fits as starts.
pub fn fit_sfpca_oracle(
    set: &FunctionalSet,
    dims: usize,
    params: &SfpcaParams,
    weight_clips: usize,
    random_starts: usize,
    seed: u64,
) -> Result<Reduction, ReduceError> {
    let started = Instant::now();
    let subset = bounded(set, weight_clips, dims);
    let fit_set = subset.as_ref().unwrap_or(set);
    let objective = sfpca_objective(fit_set, dims);
    let ones = vec![1.0; set.dims];
    let norm = method_weights(set, Method::Nfpca);
    let starts = start_points(&objective, &ones, &norm)?;
    let candidates = candidate_starts(&starts, random_starts, seed, params);
    let progress = crate::progress::NoProgress;
    let lowest = lowest_run(
        &objective,
        candidates,
        params,
        WeightSteps::Linear,
        &progress,
        0,
    )?;
    let report = SfpcaReport {
        dims,
        objective_initial: lowest.f_start,
        objective: lowest.run.f_best,
        iterations: lowest.counts.gradients,
        evaluations: lowest.counts.evaluations,
        seconds: started.elapsed().as_secs_f64(),
        start: lowest.source,
        kept: WeightSource::Optimum,
        selection: SfpcaSelection::Optimum,
        message: lowest.run.message,
    };
    let w = lowest.run.w_best;
    Ok(
        Reduction::fit_weighted(set, Method::Sfpca, w, WeightSource::Optimum, dims)?
            .with_report(report),
    )
}

/// A random subset (seed 0) of at most `clips` of `set`'s clips (at least `dims + 2`), or `None`
/// when `set` is no larger.
fn bounded(set: &FunctionalSet, clips: usize, dims: usize) -> Option<FunctionalSet> {
    bounded_seeded(set, clips, dims, 0)
}

/// [`bounded`] with the subset's seed.
fn bounded_seeded(
    set: &FunctionalSet,
    clips: usize,
    dims: usize,
    seed: u64,
) -> Option<FunctionalSet> {
    let clips = subset_clips(clips, dims);
    if set.len() <= clips {
        return None;
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut rows = rand::seq::index::sample(&mut rng, set.len(), clips).into_vec();
    rows.sort_unstable();
    Some(set.subset(&rows))
}

/// The all-ones and normalization weights with their objectives, the better first (ones on
/// ties).
fn start_points(
    objective: &SfpcaObjective,
    ones: &[f64],
    norm: &[f64],
) -> Result<[(Vec<f64>, WeightSource, f64); 2], ReduceError> {
    let f_ones = objective.evaluate(ones, false)?.0;
    let f_norm = objective.evaluate(norm, false)?.0;
    let ones = (ones.to_vec(), WeightSource::Ones, f_ones);
    let norm = (norm.to_vec(), WeightSource::Normalization, f_norm);
    Ok(if f_norm < f_ones {
        [norm, ones]
    } else {
        [ones, norm]
    })
}

/// Objective and gradient evaluations of an L-BFGS-B run.
#[derive(Clone, Copy, Debug, Default)]
struct RunCounts {
    evaluations: usize,
    gradients: usize,
}

/// One L-BFGS-B run of eq. 7 and the best weights it evaluated.
struct WeightRun {
    f_best: f64,
    w_best: Vec<f64>,
    counts: RunCounts,
    /// The optimizer's stopping message.
    message: String,
}

impl WeightRun {
    /// The lower optimum of two runs, with both runs' counts, and whether it is `other`'s.
    fn lower_of(self, other: WeightRun) -> (WeightRun, bool) {
        let counts = RunCounts {
            evaluations: self.counts.evaluations + other.counts.evaluations,
            gradients: self.counts.gradients + other.counts.gradients,
        };
        let other_lower = other.f_best < self.f_best;
        let mut kept = if other_lower { other } else { self };
        kept.counts = counts;
        (kept, other_lower)
    }
}

/// Minimizes `objective` by L-BFGS-B from `w0` (objective `f0`) in the variables of `steps`,
/// each weight at least `params.lower_bound`. `progress` gets the objective after every gradient evaluation,
/// numbered on from `earlier` iterations of the fit, and is polled for cancellation.
fn optimize_weights(
    objective: &SfpcaObjective,
    (w0, f0): (&[f64], f64),
    params: &SfpcaParams,
    steps: WeightSteps,
    progress: &dyn Progress,
    earlier: usize,
) -> Result<WeightRun, ReduceError> {
    let d = w0.len();
    let steps = StepVariables {
        steps,
        sharing: params.sharing,
        d,
    };
    let (theta0, lower, upper) = steps.start(w0, params.lower_bound);
    let np = theta0.len();
    let bounds = rcompat_lbfgsb::Bounds::new(lower, upper)
        .map_err(|e| ReduceError::Optimizer(format!("{e:?}")))?;
    let mut control = rcompat_lbfgsb::OptimControl::default_for_dimension(np);
    control.maxit = params.max_iterations;
    control.factr = params.factr;
    control.pgtol = params.pgtol;
    let cancelled = std::cell::Cell::new(false);
    let failure = std::cell::RefCell::new(None);
    let evaluations = std::cell::Cell::new(0usize);
    let gradients = std::cell::Cell::new(0usize);
    let best = std::cell::RefCell::new((f0, w0.to_vec()));
    // (parameters, objective, gradient) of the last value evaluation.
    type Evaluated = (Vec<f64>, f64, Vec<f64>);
    let cached: std::cell::RefCell<Option<Evaluated>> = std::cell::RefCell::new(None);
    // Reports an iteration; `false` when the caller asked to stop.
    let on_iter = |iteration: usize, f: f64| {
        progress.objective(earlier + iteration, f);
        !progress.is_cancelled()
    };
    let value = |theta: &[f64]| -> f64 {
        if cancelled.get() {
            return f64::NAN;
        }
        evaluations.set(evaluations.get() + 1);
        let w = steps.weights(theta);
        // The optimizer asks for the gradient at the same point right after the value: compute
        // both at once (the gradient costs less than a second evaluation).
        match objective.evaluate(&w, true) {
            Ok((f, g)) => {
                *cached.borrow_mut() = g.map(|g| (theta.to_vec(), f, g));
                let mut b = best.borrow_mut();
                if f < b.0 {
                    *b = (f, w);
                }
                f
            }
            Err(e) => {
                *failure.borrow_mut() = Some(e);
                f64::NAN
            }
        }
    };
    let grad = |theta: &[f64]| -> Vec<f64> {
        if cancelled.get() {
            return vec![f64::NAN; theta.len()];
        }
        gradients.set(gradients.get() + 1);
        let hit = cached.borrow_mut().take().filter(|(x, _, _)| x == theta);
        if let Some((_, f, g)) = hit {
            if !on_iter(gradients.get(), f) {
                cancelled.set(true);
            }
            return steps.gradient(theta, &g);
        }
        let w = steps.weights(theta);
        match objective.evaluate(&w, true) {
            Ok((f, Some(g))) => {
                if !on_iter(gradients.get(), f) {
                    cancelled.set(true);
                }
                steps.gradient(theta, &g)
            }
            Ok(_) => vec![0.0; theta.len()],
            Err(e) => {
                *failure.borrow_mut() = Some(e);
                vec![f64::NAN; theta.len()]
            }
        }
    };
    let result = rcompat_lbfgsb::optim_lbfgsb_with_gradient(theta0, bounds, value, grad, control);
    if cancelled.get() {
        return Err(ReduceError::Cancelled);
    }
    if let Some(e) = failure.into_inner() {
        return Err(e);
    }
    let message = match &result {
        Ok(r) => r.message.clone(),
        Err(e) => format!("{e:?}"),
    };
    let (f_best, w_best) = best.into_inner();
    Ok(WeightRun {
        f_best,
        w_best,
        counts: RunCounts {
            evaluations: evaluations.get(),
            gradients: gradients.get(),
        },
        message,
    })
}
