//! Choosing the number of mixture components by BIC (AIC reported beside it).

use rand::SeedableRng as _;
use rayon::prelude::*;

use super::StatsError;
use super::em::{FittedRun, checked_regularizer, fit_run};
use super::gmm::{Gmm, GmmParams};

/// One candidate number of components.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CandidateScore {
    pub components: usize,
    pub mean_log_likelihood: f64,
    pub bic: f64,
    pub aic: f64,
}

/// The chosen mixture and the scores of every candidate.
#[derive(Clone, Debug)]
pub struct Selection {
    pub gmm: Gmm,
    pub scores: Vec<CandidateScore>,
    /// How many points the candidates were fitted on: all of them, or the subset of
    /// [`BicSearch::max_points`] (the scores are always on all of them).
    pub fitted_on: usize,
}

/// The default candidates: `1..=min(20, n / 10, n / (d + 1))` (at least 1). The last bound
/// keeps at least `d + 1` points per component on average: fewer cannot determine a full
/// covariance, and the regularized fit would win BIC by collapsing onto a few points.
pub fn default_component_range(points: usize, dims: usize) -> std::ops::RangeInclusive<usize> {
    1..=(points / 10).min(points / (dims + 1)).clamp(1, 20)
}

/// How [`select_by_bic_with`] spends its EM runs and points.
#[derive(Clone, Debug, PartialEq)]
pub struct BicSearch {
    /// EM runs per candidate in the screening pass (clamped to `1..=runs` of the mixture; all
    /// of them: no confirmation).
    pub screening_runs: usize,
    /// The candidates with the lowest screened BIC that get the mixture's remaining runs
    /// (seeds `screening_runs..runs`; at least one). Then the neighbours of the best
    /// confirmed count get them too, until both of its neighbours are confirmed.
    pub confirmed: usize,
    /// Fit the candidates on at most this many points: above it on a seeded random subset,
    /// scored on every point, the winner refined by EM on all points ([`Gmm::refine`]).
    pub max_points: usize,
}

impl Default for BicSearch {
    /// Two screening runs, the best three candidates and their neighbours confirmed, on every
    /// point.
    fn default() -> BicSearch {
        BicSearch {
            screening_runs: 2,
            confirmed: 3,
            max_points: usize::MAX,
        }
    }
}

impl BicSearch {
    /// Every candidate with all its runs on every point: what [`Gmm::fit`] gives for each
    /// count, the lowest BIC kept.
    pub fn exhaustive() -> BicSearch {
        BicSearch {
            screening_runs: usize::MAX,
            confirmed: usize::MAX,
            max_points: usize::MAX,
        }
    }
}

/// Fits a mixture for every candidate count (in parallel) on every point and keeps the
/// lowest BIC ([`BicSearch::exhaustive`]).
///
/// ```
/// use motion_atlas::stats::{GmmParams, select_by_bic};
/// // Two tight, well-separated groups in 1-D.
/// let data: Vec<f64> = (0..40).map(|i| if i < 20 { i as f64 * 0.01 } else { 50.0 + i as f64 * 0.01 }).collect();
/// let s = select_by_bic(&data, 1, 1..=4, &GmmParams::new(1)).unwrap();
/// assert_eq!(s.gmm.components(), 2);
/// ```
pub fn select_by_bic(
    data: &[f64],
    d: usize,
    candidates: std::ops::RangeInclusive<usize>,
    params: &GmmParams,
) -> Result<Selection, StatsError> {
    select_by_bic_with(data, d, candidates, params, &BicSearch::exhaustive())
}

/// [`select_by_bic`] with the EM work bounded by `search`.
///
/// Screening: every candidate is fitted with `search.screening_runs` runs. Confirmation: the
/// `search.confirmed` candidates of lowest screened BIC get the remaining runs of
/// `params.runs`, so each of them is [`Gmm::fit`]'s mixture (same seeds, best likelihood kept;
/// equal up to the rounding of parallel sums); then the neighbours (one component more, one
/// less) of the best confirmed candidate, until both of its neighbours are confirmed. The
/// winner is the confirmed candidate of lowest BIC: a local minimum of the BIC among the counts
/// fitted with every run. The other candidates keep their screened scores in
/// [`Selection::scores`], with the BIC of fewer runs (at least the BIC with every run, when
/// fitted and scored on the same points).
///
/// Why confirm neighbours: on 8,391 paper-scale walk steps the exhaustive search picks 20
/// components and two screening runs rank 20 fourth, so the top 3 alone pick 19 and lose
/// 0.17 of held-out log-likelihood per clip.
///
/// With `search.max_points` below the number of points, the candidates are fitted on a seeded
/// random subset and scored on every point, and the winner is refined on all points. That is
/// not the default, because the data say it loses: on 8,391 paper-scale walk steps (20 dims,
/// `motion-atlas bench bounded-fits … --primitive walk_leftStance`) fitting the candidates on
/// 2,000 of them takes 38 s instead of 180 s but supports only 8 components instead of 20,
/// and the held-out log-likelihood falls from 41.02 to 38.85 per clip: a mixture of many
/// components needs the points to fit them.
pub fn select_by_bic_with(
    data: &[f64],
    d: usize,
    candidates: std::ops::RangeInclusive<usize>,
    params: &GmmParams,
    search: &BicSearch,
) -> Result<Selection, StatsError> {
    let n = data.len().checked_div(d).unwrap_or(0);
    if n <= search.max_points.max(1) || d == 0 {
        return fit_and_score(data, data, d, candidates, params, search);
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(params.seed);
    let mut rows = rand::seq::index::sample(&mut rng, n, search.max_points.max(1)).into_vec();
    rows.sort_unstable();
    let subset: Vec<f64> = rows
        .iter()
        .flat_map(|&i| data[i * d..(i + 1) * d].iter().copied())
        .collect();
    let chosen = fit_and_score(&subset, data, d, candidates, params, search)?;
    Ok(Selection {
        gmm: chosen.gmm.refine(data, params)?,
        ..chosen
    })
}

/// One candidate count and its best run so far (`None` before its first run; an error, once
/// one of its runs failed, stays).
struct Candidate {
    components: usize,
    best: Option<Result<FittedRun, StatsError>>,
}

impl Candidate {
    /// Takes in one more run, in run order: a failed run fails the candidate, as in
    /// [`Gmm::fit`]; otherwise the higher likelihood is kept, the earlier run on ties.
    fn take(&mut self, run: Result<FittedRun, StatsError>) {
        match (&self.best, run) {
            (Some(Err(_)), _) => {}
            (_, Err(e)) => self.best = Some(Err(e)),
            (None, Ok(run)) => self.best = Some(Ok(run)),
            (Some(Ok(best)), Ok(run)) => {
                if run.mean_log_likelihood > best.mean_log_likelihood {
                    self.best = Some(Ok(run));
                }
            }
        }
    }
}

/// Every candidate fitted on `fit` and scored on `score` (both row-major with d columns), with
/// the runs of `search`; the lowest BIC wins.
fn fit_and_score(
    fit: &[f64],
    score: &[f64],
    d: usize,
    candidates: std::ops::RangeInclusive<usize>,
    params: &GmmParams,
    search: &BicSearch,
) -> Result<Selection, StatsError> {
    let n = fit.len().checked_div(d).unwrap_or(0);
    let mut pool: Vec<Candidate> = candidates
        .filter(|&k| k >= 1 && k <= n)
        .map(|components| Candidate {
            components,
            best: None,
        })
        .collect();
    if pool.is_empty() {
        return Err(StatsError::Components {
            components: 0,
            points: n,
        });
    }
    let reg = checked_regularizer(fit, d, params)?;
    let runs = params.runs.max(1);
    let screening = search.screening_runs.clamp(1, runs);
    let everyone: Vec<usize> = (0..pool.len()).collect();
    run_candidates(fit, d, params, reg, &mut pool, &everyone, 0..screening);
    let mut scores: Vec<Option<CandidateScore>> = pool.iter().map(|c| score_of(c, score)).collect();
    let bic = |scores: &[Option<CandidateScore>], i: usize| {
        scores[i].as_ref().map_or(f64::INFINITY, |s| s.bic)
    };
    // The candidates that may win: all, or after a screening the confirmed ones.
    let mut eligible = vec![true; pool.len()];
    if screening < runs {
        // The lowest screened BIC on the scoring points first.
        let mut order: Vec<usize> = everyone
            .iter()
            .copied()
            .filter(|&i| scores[i].is_some())
            .collect();
        order.sort_by(|&a, &b| bic(&scores, a).total_cmp(&bic(&scores, b)));
        let mut confirmed = vec![false; pool.len()];
        let mut next: Vec<usize> = order.into_iter().take(search.confirmed.max(1)).collect();
        // Then the neighbours (one component more and one less) of the best confirmed
        // candidate, until both of its neighbours are confirmed: the winner is a local
        // minimum of the BIC over counts with every run.
        while !next.is_empty() {
            run_candidates(fit, d, params, reg, &mut pool, &next, screening..runs);
            for &i in &next {
                confirmed[i] = true;
                scores[i] = score_of(&pool[i], score);
            }
            let best = everyone
                .iter()
                .copied()
                .filter(|&i| confirmed[i])
                .min_by(|&a, &b| bic(&scores, a).total_cmp(&bic(&scores, b)))
                .expect("a confirmed candidate");
            next = [best.wrapping_sub(1), best + 1]
                .into_iter()
                .filter(|&i| i < pool.len() && !confirmed[i] && scores[i].is_some())
                .collect();
        }
        // (Should every confirmed count fail in its later runs, the screened ones still may.)
        if (0..pool.len()).any(|i| confirmed[i] && matches!(pool[i].best, Some(Ok(_)))) {
            eligible = confirmed;
        }
    }
    let mut best: Option<(f64, Gmm)> = None;
    let mut kept = Vec::new();
    let mut first_error = None;
    for ((candidate, scored), eligible) in pool.into_iter().zip(scores).zip(eligible) {
        match (candidate.best, scored) {
            (Some(Ok(run)), Some(scored)) => {
                if eligible && best.as_ref().is_none_or(|(b, _)| scored.bic < *b) {
                    best = Some((scored.bic, run.gmm));
                }
                kept.push(scored);
            }
            // A candidate with too many components for the data (a singular covariance) is
            // skipped; only if all fail is it an error.
            (Some(Err(e)), _) => {
                first_error.get_or_insert(e);
            }
            _ => {}
        }
    }
    match best {
        Some((_, gmm)) => Ok(Selection {
            gmm,
            scores: kept,
            fitted_on: n,
        }),
        None => Err(first_error.expect("no fit and no error")),
    }
}

/// The candidate's best mixture scored on `score` (`None` without a fitted run).
fn score_of(candidate: &Candidate, score: &[f64]) -> Option<CandidateScore> {
    let Some(Ok(run)) = &candidate.best else {
        return None;
    };
    let gmm = &run.gmm;
    Some(CandidateScore {
        components: candidate.components,
        mean_log_likelihood: gmm.mean_log_likelihood(score),
        bic: gmm.bic(score),
        aic: gmm.aic(score),
    })
}

/// Runs `runs` of the candidates `which`, every (candidate, run) pair in parallel, and takes
/// the results in run order ([`Candidate::take`]), so the outcome does not depend on threads.
fn run_candidates(
    fit: &[f64],
    d: usize,
    params: &GmmParams,
    reg: f64,
    pool: &mut [Candidate],
    which: &[usize],
    runs: std::ops::Range<usize>,
) {
    let mut jobs: Vec<(usize, usize)> = which
        .iter()
        .flat_map(|&i| runs.clone().map(move |r| (i, r)))
        .collect();
    // The largest mixtures first: they take longest, and the threads balance the rest.
    jobs.sort_by_key(|&(i, run)| (std::cmp::Reverse(pool[i].components), run));
    let results: Vec<Result<FittedRun, StatsError>> = jobs
        .par_iter()
        .map(|&(i, run)| {
            let mut p = params.clone();
            p.components = pool[i].components;
            fit_run(fit, d, &p, reg, run)
        })
        .collect();
    for (&(i, _), result) in jobs.iter().zip(results) {
        pool[i].take(result);
    }
}
