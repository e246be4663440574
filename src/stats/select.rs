//! Choosing the number of mixture components by BIC (AIC reported beside it).

use rand::SeedableRng as _;
use rayon::prelude::*;

use super::StatsError;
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
    /// [`select_by_bic_on`] (the scores are always on all of them).
    pub fitted_on: usize,
}

/// The default candidates: `1..=min(20, n / 10, n / (d + 1))` (at least 1). The last bound
/// keeps at least `d + 1` points per component on average: fewer cannot determine a full
/// covariance, and the regularized fit would win BIC by collapsing onto a few points.
pub fn default_component_range(points: usize, dims: usize) -> std::ops::RangeInclusive<usize> {
    1..=(points / 10).min(points / (dims + 1)).clamp(1, 20)
}

/// Fits a mixture for every candidate count (in parallel) on every point and keeps the
/// lowest BIC.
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
    select_by_bic_on(data, d, candidates, params, usize::MAX)
}

/// [`select_by_bic`] with the candidates fitted on at most `max_points` points: above it, on
/// a seeded random subset of that size, each scored (likelihood, BIC, AIC) on every point, and
/// the winner then refined by EM on all points ([`Gmm::refine`]). The EM cost of the search is
/// that of the subset.
///
/// Not the default, because the data say it loses: on 8,391 paper-scale walk steps (20 dims,
/// `motion-atlas bench bounded-fits … --primitive walk_leftStance`) fitting the candidates on
/// 2,000 of them takes 50 s instead of 211 s but supports only 8 components instead of 20,
/// and the held-out log-likelihood falls from 41.02 to 38.85 per clip: a mixture of many
/// components needs the points to fit them.
pub fn select_by_bic_on(
    data: &[f64],
    d: usize,
    candidates: std::ops::RangeInclusive<usize>,
    params: &GmmParams,
    max_points: usize,
) -> Result<Selection, StatsError> {
    let n = data.len().checked_div(d).unwrap_or(0);
    if n <= max_points.max(1) || d == 0 {
        return fit_and_score(data, data, d, candidates, params);
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(params.seed);
    let mut rows = rand::seq::index::sample(&mut rng, n, max_points.max(1)).into_vec();
    rows.sort_unstable();
    let subset: Vec<f64> = rows
        .iter()
        .flat_map(|&i| data[i * d..(i + 1) * d].iter().copied())
        .collect();
    let chosen = fit_and_score(&subset, data, d, candidates, params)?;
    Ok(Selection {
        gmm: chosen.gmm.refine(data, params)?,
        ..chosen
    })
}

/// Every candidate fitted on `fit` and scored on `score` (both row-major with d columns); the
/// lowest BIC wins.
fn fit_and_score(
    fit: &[f64],
    score: &[f64],
    d: usize,
    candidates: std::ops::RangeInclusive<usize>,
    params: &GmmParams,
) -> Result<Selection, StatsError> {
    let n = fit.len().checked_div(d).unwrap_or(0);
    let ks: Vec<usize> = candidates.filter(|&k| k >= 1 && k <= n).collect();
    if ks.is_empty() {
        return Err(StatsError::Components {
            components: 0,
            points: n,
        });
    }
    let fits: Vec<Result<(Gmm, CandidateScore), StatsError>> = ks
        .par_iter()
        .map(|&k| {
            let mut p = params.clone();
            p.components = k;
            let gmm = Gmm::fit(fit, d, &p)?;
            let score = CandidateScore {
                components: k,
                mean_log_likelihood: gmm.mean_log_likelihood(score),
                bic: gmm.bic(score),
                aic: gmm.aic(score),
            };
            Ok((gmm, score))
        })
        .collect();
    let mut best: Option<(f64, Gmm)> = None;
    let mut scores = Vec::new();
    let mut first_error = None;
    for fit in fits {
        match fit {
            Ok((gmm, score)) => {
                if best.as_ref().is_none_or(|(b, _)| score.bic < *b) {
                    best = Some((score.bic, gmm));
                }
                scores.push(score);
            }
            // A candidate with too many components for the data (a singular covariance) is
            // skipped; only if all fail is it an error.
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    match best {
        Some((_, gmm)) => Ok(Selection {
            gmm,
            scores,
            fitted_on: n,
        }),
        None => Err(first_error.expect("no fit and no error")),
    }
}
