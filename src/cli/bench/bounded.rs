//! `bench bounded-fits`: what fitting the SFPCA weights on at most [`WEIGHT_FIT_CLIPS`]
//! clips (the default) or half as many, the screened mixture search (the default,
//! [`BicSearch::default`]) and fitting the mixture's candidates on at most [`MIXTURE_SUBSET`]
//! points (an option, [`BicSearch::max_points`]) cost and change, against fitting both with
//! every run on every training clip, measured on held-out clips of the same primitive.

use std::path::Path;
use std::time::Instant;

use crate::analysis::{reconstruction_errors, train_test_split};
use crate::cli::CliResult;
use crate::progress::NoProgress;
use crate::reduce::{FittedReduction, FunctionalSet, SfpcaParams, WEIGHT_FIT_CLIPS, fit_sfpca_on};
use crate::stats::{BicSearch, GmmParams, default_component_range, select_by_bic_with};

/// The subset the mixture's candidates are fitted on in the bounded variants.
const MIXTURE_SUBSET: usize = 2000;

/// What `bench bounded-fits` compares, and on which split.
pub struct BoundedRows {
    pub test_fraction: f64,
    pub seed: u64,
    /// Only the bounded SFPCA fit, then the mixture variants.
    pub mixture_only: bool,
    /// The SFPCA rows only.
    pub sfpca_only: bool,
    /// When not empty, the SFPCA rows are the default fit on at most each of these many clips.
    pub weight_clips: Vec<usize>,
    /// With `weight_clips`: one row per count and per L-BFGS-B `factr` of this list (empty:
    /// the default's).
    pub factr: Vec<f64>,
    /// When not empty, the mixture rows are the screened search with each of these counts of
    /// k-means++ clusterings starting a candidate's first EM run.
    pub kmeans_starts: Vec<usize>,
}

/// The SFPCA rows: (label, clips the weights are fitted on, parameters). With
/// `--weight-clips`, each count at each `--factr`; else the fixed comparison (only the bounded
/// default with `--mixture-only`).
fn sfpca_rows(rows: &BoundedRows) -> Vec<(String, usize, SfpcaParams)> {
    let defaults = SfpcaParams::default();
    let with_factr = |factr: f64| SfpcaParams {
        factr,
        ..defaults.clone()
    };
    let both = defaults.clone().with_start(crate::reduce::SfpcaStart::Both);
    if !rows.weight_clips.is_empty() {
        let factrs = if rows.factr.is_empty() {
            vec![defaults.factr]
        } else {
            rows.factr.clone()
        };
        rows.weight_clips
            .iter()
            .flat_map(|&clips| {
                factrs.iter().map(move |&factr| {
                    let label = if factr == defaults.factr {
                        "default".to_string()
                    } else {
                        format!("factr {factr:e}")
                    };
                    (label, clips, with_factr(factr))
                })
            })
            .collect()
    } else {
        let fixed: Vec<(&str, usize, SfpcaParams)> = if rows.mixture_only {
            vec![("bounded", WEIGHT_FIT_CLIPS, defaults.clone())]
        } else {
            vec![
                ("all", usize::MAX, defaults.clone()),
                ("bounded", WEIGHT_FIT_CLIPS, defaults.clone()),
                ("half", WEIGHT_FIT_CLIPS / 2, defaults.clone()),
                ("bounded, both starts", WEIGHT_FIT_CLIPS, both.clone()),
                ("half, both starts", WEIGHT_FIT_CLIPS / 2, both.clone()),
                ("bounded, factr 1e9", WEIGHT_FIT_CLIPS, with_factr(1e9)),
                ("bounded, factr 1e10", WEIGHT_FIT_CLIPS, with_factr(1e10)),
                ("bounded, factr 1e11", WEIGHT_FIT_CLIPS, with_factr(1e11)),
            ]
        };
        fixed
            .into_iter()
            .map(|(label, clips, params)| (label.to_string(), clips, params))
            .collect()
    }
}

pub fn bench_bounded_fits(
    db: &Path,
    primitive: &str,
    dims: usize,
    rows: &BoundedRows,
) -> CliResult {
    let (test_fraction, seed) = (rows.test_fraction, rows.seed);
    super::model::check_kmeans_starts(&rows.kmeans_starts)?;
    if let Some(bad) = rows.factr.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
        return Err(anyhow::anyhow!(
            "--factr {bad}: expected positive finite values, e.g. 1e7,1e10"
        ));
    }
    let (db, _) = crate::cli::database::prepare(db, &crate::cli::database::CacheArgs::default())?;
    let p = db.primitive(primitive)?;
    let (train, test) = train_test_split(p.num_clips(), test_fraction, seed);
    if test.is_empty() || train.len() < dims + 2 {
        return Err(anyhow::anyhow!(
            "{primitive}: {} training and {} held-out clips; {dims} dims need at least {} training clips and one held out",
            train.len(),
            test.len(),
            dims + 2
        ));
    }
    let train_set = FunctionalSet::from_primitive(p, Some(&train));
    let test_set = FunctionalSet::from_primitive(p, Some(&test));
    println!(
        "{} / {}: {} training clips, {} held out (seed {seed}), {dims} dims, {} threads",
        db.name,
        p.name,
        train.len(),
        test.len(),
        rayon::current_num_threads()
    );
    println!(
        "SFPCA weights (mean joint error, file units; the PCA at the weights uses every training clip):"
    );
    println!(
        "{:<20} {:>12} {:>9} {:>6} {:>12} {:>12} {:>12}",
        "fit on", "weight clips", "seconds", "evals", "objective", "train", "held out"
    );
    let mut bounded = None;
    let defaults = SfpcaParams::default();
    for (label, limit, params) in sfpca_rows(rows) {
        let started = Instant::now();
        let reduction = fit_sfpca_on(&train_set, dims, &params, &NoProgress, limit)?;
        let seconds = started.elapsed().as_secs_f64();
        let report = reduction.sfpca_report().cloned();
        let fitted = FittedReduction::Linear(reduction);
        println!(
            "{label:<20} {:>12} {seconds:>9.1} {:>6} {:>12.4} {:>12.4} {:>12.4}",
            train.len().min(limit),
            report.as_ref().map_or(0, |r| r.evaluations),
            report.as_ref().map_or(f64::NAN, |r| r.objective),
            reconstruction_errors(&train_set, &fitted).euclidean_error,
            reconstruction_errors(&test_set, &fitted).euclidean_error,
        );
        if limit == WEIGHT_FIT_CLIPS && params == defaults {
            bounded = Some(fitted);
        }
    }
    if rows.sfpca_only {
        return Ok(());
    }
    let fitted = bounded.expect("a bounded fit");
    let scores = |set: &FunctionalSet| -> Vec<f64> {
        (0..set.len())
            .flat_map(|i| fitted.project(set.clip(i)))
            .collect()
    };
    let (latent_train, latent_test) = (scores(&train_set), scores(&test_set));
    let q = fitted.dims();
    let range = default_component_range(train.len(), q);
    println!(
        "Mixture over the bounded SFPCA scores, BIC over {}..={} components (mean log-likelihood per clip):",
        range.start(),
        range.end()
    );
    println!(
        "{:<32} {:>7} {:>9} {:>11} {:>11} {:>12} {:>12}",
        "candidates fitted on", "points", "seconds", "components", "EM iters", "train", "held out"
    );
    let defaults = GmmParams::new(1);
    let variants: Vec<(String, BicSearch)> = if rows.kmeans_starts.is_empty() {
        fixed_mixture_variants()
    } else {
        rows.kmeans_starts
            .iter()
            .map(|&starts| {
                (
                    format!("screened, {starts} k-means start(s)"),
                    BicSearch {
                        first_kmeans_starts: starts,
                        ..BicSearch::default()
                    },
                )
            })
            .collect()
    };
    for (label, search) in variants {
        let started = Instant::now();
        let selection = select_by_bic_with(&latent_train, q, range.clone(), &defaults, &search)?;
        println!(
            "{label:<32} {:>7} {:>9.1} {:>11} {:>11} {:>12.4} {:>12.4}",
            selection.fitted_on,
            started.elapsed().as_secs_f64(),
            selection.gmm.components(),
            selection.gmm.iterations,
            selection.gmm.mean_log_likelihood(&latent_train),
            selection.gmm.mean_log_likelihood(&latent_test),
        );
    }
    Ok(())
}

/// The mixture searches compared by default: every run on every point (with and without the
/// loose first stop), screened (without and with it, the default), and on a subset.
fn fixed_mixture_variants() -> Vec<(String, BicSearch)> {
    let subset = BicSearch {
        max_points: MIXTURE_SUBSET,
        ..BicSearch::exhaustive()
    };
    let loose = |loose_tolerance: f64, finished_runs: usize, search: BicSearch| BicSearch {
        loose_tolerance,
        finished_runs,
        ..search
    };
    [
        ("every run on all points", BicSearch::exhaustive()),
        (
            "every run, loose stop",
            loose(
                BicSearch::default().loose_tolerance,
                2,
                BicSearch::exhaustive(),
            ),
        ),
        (
            "screened, no loose stop",
            loose(0.0, 1, BicSearch::default()),
        ),
        ("screened (the default)", BicSearch::default()),
        ("subset (an option)", subset),
    ]
    .into_iter()
    .map(|(label, search)| (label.to_string(), search))
    .collect()
}
