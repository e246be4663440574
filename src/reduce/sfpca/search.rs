//! The runs of a [`CheckedStudy`]: its start points ([`start_points`]), the screening of them
//! on their subsets ([`screen`]), and the runs to convergence of the survivors, the lowest
//! optimum kept ([`search`]).

use rand::SeedableRng as _;

use super::objective::{SfpcaObjective, sfpca_objective};
use super::params::SfpcaParams;
use super::run::{RunCounts, WeightRun, optimize_weights};
use super::study::{CheckedStudy, Screening, ScreeningSubsets};
use crate::progress::Progress;
use crate::reduce::WeightSource;
use crate::reduce::data::FunctionalSet;
use crate::reduce::error::ReduceError;

/// A start point: its weights, where they come from, and its objective on the fit's clips
/// where it is known.
#[derive(Clone, Debug)]
pub(super) struct Start {
    pub w: Vec<f64>,
    pub source: WeightSource,
    pub f: Option<f64>,
}

/// What a study found: the run that was kept (its counts those of every run of the study),
/// its start's source and that start's objective on the fit's clips.
pub(super) struct Found {
    pub run: WeightRun,
    pub source: WeightSource,
    pub f_start: f64,
}

/// The all-ones and normalization weights with their objectives on the fit's clips, the
/// better first (ones on ties).
pub(super) fn better_first(
    objective: &SfpcaObjective,
    ones: Vec<f64>,
    norm: Vec<f64>,
) -> Result<[Start; 2], ReduceError> {
    let f_ones = objective.evaluate(&ones, false)?.0;
    let f_norm = objective.evaluate(&norm, false)?.0;
    let ones = Start {
        w: ones,
        source: WeightSource::Ones,
        f: Some(f_ones),
    };
    let norm = Start {
        w: norm,
        source: WeightSource::Normalization,
        f: Some(f_norm),
    };
    Ok(if f_norm < f_ones {
        [norm, ones]
    } else {
        [ones, norm]
    })
}

/// The study's start points, in order: the better of the two, the other, the points between
/// them, the random ones.
pub(super) fn start_points(
    [better, other]: &[Start; 2],
    study: &CheckedStudy,
    params: &SfpcaParams,
) -> Vec<Start> {
    use rand::Rng as _;
    let mut out = vec![better.clone()];
    if study.both_starts {
        out.push(other.clone());
    }
    let n = study.segment_starts;
    for i in 1..=n {
        let t = i as f64 / (n + 1) as f64;
        let w = better
            .w
            .iter()
            .zip(&other.w)
            .map(|(a, b)| {
                (a.ln() * (1.0 - t) + b.ln() * t)
                    .exp()
                    .max(params.lower_bound)
            })
            .collect();
        out.push(Start {
            w,
            source: WeightSource::Segment,
            f: None,
        });
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(study.seed);
    for _ in 0..study.random_starts {
        let w = better
            .w
            .iter()
            .map(|&w| {
                let z: f64 = rng.sample(rand_distr::StandardNormal);
                (w * (0.5 * z).exp()).max(params.lower_bound)
            })
            .collect();
        out.push(Start {
            w,
            source: WeightSource::Random,
            f: None,
        });
    }
    out
}

/// Runs `study` from `starts` on `fit_set` (whose objective is `objective`).
pub(super) fn search(
    fit_set: &FunctionalSet,
    objective: &SfpcaObjective,
    dims: usize,
    starts: &mut [Start],
    params: &SfpcaParams,
    study: &CheckedStudy,
    progress: &dyn Progress,
) -> Result<Found, ReduceError> {
    let full = SfpcaParams {
        max_iterations: study.full_iterations.unwrap_or(params.max_iterations),
        ..params.clone()
    };
    let mut counts = RunCounts::default();
    // (the point a run to convergence starts from, its objective on the fit's clips where
    // known, the index of its start).
    let survivors: Vec<(Vec<f64>, Option<f64>, usize)> = match &study.screening {
        None => starts
            .iter()
            .enumerate()
            .map(|(j, s)| (s.w.clone(), s.f, j))
            .collect(),
        Some(screening) => {
            let fit = FitClips {
                set: fit_set,
                objective,
                dims,
            };
            let mut ends = screen(
                &fit,
                starts,
                params,
                study,
                screening,
                progress,
                &mut counts,
            )?;
            ends.sort_by(|a, b| a.f.total_cmp(&b.f));
            let f_lowest = ends[0].f;
            let within = |f: f64| {
                screening
                    .keep_within
                    .is_some_and(|d| f <= (1.0 + d) * f_lowest)
            };
            if full.max_iterations == 0 {
                let end = ends.swap_remove(0);
                let f_start = objective_of(objective, &mut starts[end.start], &mut counts)?;
                let start = &starts[end.start];
                return Ok(Found {
                    run: WeightRun {
                        f_best: end.f,
                        w_best: end.w,
                        counts,
                        message: "the screening's weights (no run on the fit's clips)".into(),
                    },
                    source: start.source,
                    f_start,
                });
            }
            ends.into_iter()
                .enumerate()
                .filter(|(i, e)| *i < screening.keep || within(e.f))
                .map(|(_, e)| (e.w, Some(e.f), e.start))
                .collect()
        }
    };
    // Each survivor runs on the fit's clips; the lowest optimum is kept, the earlier on ties.
    let mut kept: Option<(WeightRun, usize)> = None;
    for (w, f, j) in survivors {
        let f = match f {
            Some(f) => f,
            None => objective_of(objective, &mut starts[j], &mut counts)?,
        };
        let run = optimize_weights(
            objective,
            (&w, f),
            &full,
            study.steps,
            progress,
            counts.gradients,
        )?;
        counts.add(run.counts);
        if kept.as_ref().is_none_or(|(k, _)| run.f_best < k.f_best) {
            kept = Some((run, j));
        }
    }
    let (mut run, j) = kept.ok_or_else(|| ReduceError::Optimizer("no start point".into()))?;
    // The report's initial objective is that of the named start, on the fit's clips.
    let f_start = objective_of(objective, &mut starts[j], &mut counts)?;
    run.counts = counts;
    Ok(Found {
        run,
        source: starts[j].source,
        f_start,
    })
}

/// A screened run's end point: its weights, its objective on the fit's clips, and the index
/// of its start.
struct End {
    w: Vec<f64>,
    f: f64,
    start: usize,
}

/// The clips a weight fit runs on: the set, its eq. 7 objective, and the dims.
struct FitClips<'a> {
    set: &'a FunctionalSet,
    objective: &'a SfpcaObjective<'a>,
    dims: usize,
}

/// Every start's screening run(s) on its subset(s), each end measured on the fit's clips.
fn screen(
    fit: &FitClips<'_>,
    starts: &mut [Start],
    params: &SfpcaParams,
    study: &CheckedStudy,
    screening: &Screening,
    progress: &dyn Progress,
    counts: &mut RunCounts,
) -> Result<Vec<End>, ReduceError> {
    let short = SfpcaParams {
        max_iterations: screening.iterations,
        ..params.clone()
    };
    // (subset seed, the starts run on it).
    let all: Vec<usize> = (0..starts.len()).collect();
    let plan: Vec<(u64, Vec<usize>)> = match screening.subsets {
        ScreeningSubsets::Shared => vec![(0, all)],
        ScreeningSubsets::PerStart => all.iter().map(|&j| (j as u64, vec![j])).collect(),
        ScreeningSubsets::Two => vec![(0, all.clone()), (1, all)],
    };
    let FitClips {
        set: fit_set,
        objective,
        dims,
    } = *fit;
    let mut ends = Vec::new();
    for (seed, on_it) in plan {
        let subset = screening
            .clips
            .and_then(|clips| bounded_seeded(fit_set, clips, dims, seed));
        let small = subset.as_ref().map(|s| sfpca_objective(s, dims));
        let run_objective = small.as_ref().unwrap_or(objective);
        for j in on_it {
            // The start's objective on the clips this run uses (kept where those are the
            // fit's clips: the report and the runs after need it there).
            let f0 = match &small {
                None => objective_of(objective, &mut starts[j], counts)?,
                Some(small) => {
                    counts.evaluations += 1;
                    small.evaluate(&starts[j].w, false)?.0
                }
            };
            let start = &starts[j];
            let run = optimize_weights(
                run_objective,
                (&start.w, f0),
                &short,
                study.steps,
                progress,
                counts.gradients,
            )?;
            counts.add(run.counts);
            let f = if small.is_some() {
                counts.evaluations += 1;
                objective.evaluate(&run.w_best, false)?.0
            } else {
                run.f_best
            };
            ends.push(End {
                w: run.w_best,
                f,
                start: j,
            });
        }
    }
    Ok(ends)
}

/// The start's objective on the fit's clips: known, or evaluated (counted) and kept in it.
fn objective_of(
    objective: &SfpcaObjective,
    start: &mut Start,
    counts: &mut RunCounts,
) -> Result<f64, ReduceError> {
    if let Some(f) = start.f {
        return Ok(f);
    }
    counts.evaluations += 1;
    let f = objective.evaluate(&start.w, false)?.0;
    start.f = Some(f);
    Ok(f)
}

/// A random subset (seed `seed`) of at most `clips` of `set`'s clips (at least `dims + 2`), or
/// `None` when `set` is no larger.
pub(super) fn bounded_seeded(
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

/// The clips of a bounded subset of a fit's clips (the weight fit's and a screening's):
/// `clips`, but at least `dims + 2`.
pub(super) fn subset_clips(clips: usize, dims: usize) -> usize {
    clips.max(dims + 2)
}
