//! Choosing the number of mixture components by BIC (AIC reported beside it).

use rand::SeedableRng as _;
use rayon::prelude::*;

use super::StatsError;
use super::em::{FIRST_RUN_KMEANS_STARTS, FittedRun, checked_regularizer, continue_run, fit_run};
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
    /// Every EM run first stops at this tolerance (when looser than the mixture's); only the
    /// `finished_runs` best runs of a candidate that may win are then taken on to the
    /// mixture's tolerance. EM goes on from where it stopped, so a finished run is the run
    /// that the mixture's tolerance gives from the start.
    pub loose_tolerance: f64,
    /// Runs per candidate taken from `loose_tolerance` on to the mixture's tolerance.
    pub finished_runs: usize,
    /// The k-means++ clusterings whose lowest inertia starts each candidate's first EM run
    /// (every later run starts from one; 0 counts as 1): 10, as [`Gmm::fit`]. 1 starts every
    /// run from one clustering, as scikit-learn's `GaussianMixture` does: less search time, but
    /// not the default, as it picked other component counts and lost held-out likelihood on a
    /// paper-scale model (docs/results.md, "Mixture search").
    pub first_kmeans_starts: usize,
}

impl Default for BicSearch {
    /// Two screening runs, the best three candidates and their neighbours confirmed, on every
    /// point.
    fn default() -> BicSearch {
        BicSearch {
            screening_runs: 2,
            confirmed: 3,
            max_points: usize::MAX,
            loose_tolerance: 1e-3,
            finished_runs: 2,
            first_kmeans_starts: FIRST_RUN_KMEANS_STARTS,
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
            loose_tolerance: 0.0,
            finished_runs: 1,
            first_kmeans_starts: FIRST_RUN_KMEANS_STARTS,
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
/// equal up to the rounding of parallel sums; with `search.first_kmeans_starts` other than 10
/// its first run starts otherwise); then the neighbours (one component more, one less) of the
/// best confirmed candidate, until both of its neighbours are confirmed. The winner is the
/// confirmed candidate of lowest BIC: a local minimum of the BIC among the counts fitted with
/// every run. The other candidates keep their screened scores in [`Selection::scores`], with
/// the BIC of fewer runs (at least the BIC with every run, when fitted and scored on the same
/// points).
///
/// Every run first stops at `search.loose_tolerance` (scikit-learn's default tolerance, 1e-3
/// per point, in [`BicSearch::default`]); a candidate keeps its `search.finished_runs` best
/// runs by that likelihood, and once it has all its runs (confirmed, or every candidate when
/// nothing is screened) those are taken on to `params.tolerance` and the best kept. EM goes on
/// from where it stopped, so a finished run is the run the tight tolerance gives from the start;
/// the candidate is `Gmm::fit`'s mixture unless its best run ranked below `finished_runs` at
/// the loose stop. Screened-only candidates keep the BIC of their loose runs.
///
/// Why confirm neighbours: a screening run can rank the best count below the top three, and
/// then the top three alone pick a worse mixture (docs/method.md's paper-scale figures, from
/// `motion-atlas bench bounded-fits … --mixture-only`).
///
/// With `search.max_points` below the number of points, the candidates are fitted on a seeded
/// random subset and scored on every point, and the winner is refined on all points. That is
/// not the default, because on the paper-scale walk steps it supports far fewer components and
/// loses held-out log-likelihood (docs/method.md): a mixture of many components needs the points to
/// fit them.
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

/// One candidate count and its best runs so far, best first (none before its first run; an
/// error, once one of its runs failed, stays).
struct Candidate {
    components: usize,
    runs: Result<Vec<FittedRun>, StatsError>,
}

impl Candidate {
    /// Takes in one more run, in run order, keeping the `kept` best: a failed run fails the
    /// candidate, as in [`Gmm::fit`]; otherwise higher likelihoods first, the earlier run on
    /// ties.
    fn take(&mut self, run: Result<FittedRun, StatsError>, kept: usize) {
        let Ok(runs) = &mut self.runs else {
            return;
        };
        match run {
            Err(e) => self.runs = Err(e),
            Ok(run) => {
                let at = runs.partition_point(|r| r.mean_log_likelihood >= run.mean_log_likelihood);
                runs.insert(at, run);
                runs.truncate(kept.max(1));
            }
        }
    }

    /// The best run so far.
    fn best(&self) -> Option<&FittedRun> {
        self.runs.as_ref().ok().and_then(|runs| runs.first())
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
            runs: Ok(Vec::new()),
        })
        .collect();
    if pool.is_empty() {
        return Err(StatsError::Components {
            components: 0,
            points: n,
        });
    }
    let jobs = Jobs {
        fit,
        d,
        params,
        loose: GmmParams {
            tolerance: search.loose_tolerance.max(params.tolerance),
            ..params.clone()
        },
        reg: checked_regularizer(fit, d, params)?,
        first_kmeans_starts: search.first_kmeans_starts,
        kept: if search.loose_tolerance > params.tolerance {
            search.finished_runs.max(1)
        } else {
            1
        },
    };
    let runs = params.runs.max(1);
    let screening = search.screening_runs.clamp(1, runs);
    let everyone: Vec<usize> = (0..pool.len()).collect();
    jobs.run(&mut pool, &everyone, 0..screening);
    if screening == runs {
        jobs.finish(&mut pool, &everyone);
    }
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
            jobs.run(&mut pool, &next, screening..runs);
            jobs.finish(&mut pool, &next);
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
        if (0..pool.len()).any(|i| confirmed[i] && pool[i].best().is_some()) {
            eligible = confirmed;
        }
    }
    let mut best: Option<(f64, Gmm)> = None;
    let mut kept = Vec::new();
    let mut first_error = None;
    for ((candidate, scored), eligible) in pool.into_iter().zip(scores).zip(eligible) {
        match (candidate.runs, scored) {
            (Ok(mut runs), Some(scored)) if !runs.is_empty() => {
                if eligible && best.as_ref().is_none_or(|(b, _)| scored.bic < *b) {
                    best = Some((scored.bic, runs.swap_remove(0).gmm));
                }
                kept.push(scored);
            }
            // A candidate with too many components for the data (a singular covariance) is
            // skipped; only if all fail is it an error.
            (Err(e), _) => {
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
    let gmm = &candidate.best()?.gmm;
    let mean_log_likelihood = gmm.mean_log_likelihood(score);
    let n = score.len() / gmm.dims;
    Some(CandidateScore {
        components: candidate.components,
        mean_log_likelihood,
        bic: gmm.bic_at(mean_log_likelihood, n),
        aic: gmm.aic_at(mean_log_likelihood, n),
    })
}

/// What every EM job of one search shares.
struct Jobs<'a> {
    fit: &'a [f64],
    d: usize,
    /// The mixture's settings; its tolerance is where finished runs stop.
    params: &'a GmmParams,
    /// The same with [`BicSearch::loose_tolerance`], where every run first stops.
    loose: GmmParams,
    reg: f64,
    /// Runs kept per candidate until it is finished.
    kept: usize,
    /// [`BicSearch::first_kmeans_starts`].
    first_kmeans_starts: usize,
}

impl Jobs<'_> {
    /// Runs `runs` of the candidates `which` at the loose tolerance, every (candidate, run)
    /// pair in parallel, and takes the results in run order ([`Candidate::take`]), so the
    /// outcome does not depend on threads.
    fn run(&self, pool: &mut [Candidate], which: &[usize], runs: std::ops::Range<usize>) {
        let mut jobs: Vec<(usize, usize)> = which
            .iter()
            .flat_map(|&i| runs.clone().map(move |r| (i, r)))
            .collect();
        // The largest mixtures first: they take longest, and the threads balance the rest.
        jobs.sort_by_key(|&(i, run)| (std::cmp::Reverse(pool[i].components), run));
        let results: Vec<Result<FittedRun, StatsError>> = jobs
            .par_iter()
            .map(|&(i, run)| {
                let mut p = self.loose.clone();
                p.components = pool[i].components;
                fit_run(
                    self.fit,
                    self.d,
                    &p,
                    self.reg,
                    run,
                    self.first_kmeans_starts,
                )
            })
            .collect();
        for (&(i, _), result) in jobs.iter().zip(results) {
            pool[i].take(result, self.kept);
        }
    }

    /// Takes the kept runs of the candidates `which` on to the mixture's tolerance (all in
    /// parallel) and keeps each candidate's best, the better loose run on ties.
    fn finish(&self, pool: &mut [Candidate], which: &[usize]) {
        let mut jobs: Vec<(usize, FittedRun)> = Vec::new();
        for &i in which {
            if let Ok(runs) = &mut pool[i].runs {
                jobs.extend(runs.drain(..).map(|run| (i, run)));
            }
        }
        let results: Vec<(usize, Result<FittedRun, StatsError>)> = jobs
            .into_par_iter()
            .map(|(i, run)| {
                let mut p = self.params.clone();
                p.components = pool[i].components;
                (i, continue_run(self.fit, self.d, &p, self.reg, run))
            })
            .collect();
        for (i, result) in results {
            pool[i].take(result, 1);
        }
    }
}
