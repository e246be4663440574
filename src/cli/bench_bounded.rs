//! `bench bounded-fits`: what fitting the SFPCA weights on at most [`WEIGHT_FIT_CLIPS`]
//! clips (the default) or half as many, the screened mixture search (the default,
//! [`BicSearch::default`]) and fitting the mixture's candidates on at most [`MIXTURE_SUBSET`]
//! points (an option, [`BicSearch::max_points`]) cost and change, against fitting both with
//! every run on every training clip, measured on held-out clips of the same primitive.

use std::path::Path;
use std::time::Instant;

use super::CliResult;
use crate::analysis::{reconstruction_errors, train_test_split};
use crate::progress::NoProgress;
use crate::reduce::{FittedReduction, FunctionalSet, SfpcaParams, WEIGHT_FIT_CLIPS, fit_sfpca_on};
use crate::stats::{BicSearch, GmmParams, default_component_range, select_by_bic_with};

/// The subset the mixture's candidates are fitted on in the bounded variants.
const MIXTURE_SUBSET: usize = 2000;

pub fn bench_bounded_fits(
    db: &Path,
    primitive: &str,
    dims: usize,
    test_fraction: f64,
    seed: u64,
    mixture_only: bool,
    sfpca_only: bool,
) -> CliResult {
    let (db, _) = super::database::prepare(db, &super::database::CacheArgs::default())?;
    let p = db.primitive(primitive)?;
    let (train, test) = train_test_split(p.num_clips(), test_fraction, seed);
    if test.is_empty() || train.len() < dims + 2 {
        return Err(format!(
            "{primitive}: {} training and {} held-out clips; {dims} dims need at least {} training clips and one held out",
            train.len(),
            test.len(),
            dims + 2
        )
        .into());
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
        "{:<9} {:>12} {:>9} {:>6} {:>12} {:>12} {:>12}",
        "fit on", "weight clips", "seconds", "evals", "objective", "train", "held out"
    );
    let mut bounded = None;
    let limits: &[(&str, usize)] = if mixture_only {
        &[("bounded", WEIGHT_FIT_CLIPS)]
    } else {
        &[
            ("all", usize::MAX),
            ("bounded", WEIGHT_FIT_CLIPS),
            ("half", WEIGHT_FIT_CLIPS / 2),
        ]
    };
    for &(label, limit) in limits {
        let started = Instant::now();
        let reduction = fit_sfpca_on(
            &train_set,
            dims,
            &SfpcaParams::default(),
            &NoProgress,
            limit,
        )?;
        let seconds = started.elapsed().as_secs_f64();
        let report = reduction.sfpca_report().cloned();
        let fitted = FittedReduction::Linear(reduction);
        println!(
            "{label:<9} {:>12} {seconds:>9.1} {:>6} {:>12.4} {:>12.4} {:>12.4}",
            train.len().min(limit),
            report.as_ref().map_or(0, |r| r.evaluations),
            report.as_ref().map_or(f64::NAN, |r| r.objective),
            reconstruction_errors(&train_set, &fitted).euclidean_error,
            reconstruction_errors(&test_set, &fitted).euclidean_error,
        );
        if limit == WEIGHT_FIT_CLIPS {
            bounded = Some(fitted);
        }
    }
    if sfpca_only {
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
        "{:<28} {:>7} {:>9} {:>11} {:>11} {:>12} {:>12}",
        "candidates fitted on", "points", "seconds", "components", "EM iters", "train", "held out"
    );
    let defaults = GmmParams::new(1);
    let with_tolerance = |tolerance: f64| GmmParams {
        tolerance,
        ..defaults.clone()
    };
    let subset = BicSearch {
        max_points: MIXTURE_SUBSET,
        ..BicSearch::exhaustive()
    };
    let variants = [
        (
            "every run on all points",
            BicSearch::exhaustive(),
            defaults.clone(),
        ),
        (
            "screened (the default)",
            BicSearch::default(),
            defaults.clone(),
        ),
        ("subset (an option)", subset, defaults.clone()),
        (
            "every run, tolerance 1e-5",
            BicSearch::exhaustive(),
            with_tolerance(1e-5),
        ),
        (
            "screened, tolerance 1e-5",
            BicSearch::default(),
            with_tolerance(1e-5),
        ),
    ];
    for (label, search, params) in variants {
        let started = Instant::now();
        let selection = select_by_bic_with(&latent_train, q, range.clone(), &params, &search)?;
        println!(
            "{label:<28} {:>7} {:>9.1} {:>11} {:>11} {:>12.4} {:>12.4}",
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
