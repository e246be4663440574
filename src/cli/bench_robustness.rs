//! `bench sfpca-robustness`: how far the eq. 7 weight fit lands from its best basin. Every
//! listed primitive is fitted on every 80/20 split with today's default (the better of
//! all-ones and normalization), the screened fit ([`SfpcaScreening`]) and an oracle (full
//! runs from both starts and 4 random ones, the lowest kept), and each fit prints its eq. 7
//! objective, held-out joint error, evaluations and seconds.

use std::path::Path;
use std::time::Instant;

use super::CliResult;
use crate::analysis::{reconstruction_errors, train_test_split};
use crate::progress::NoProgress;
use crate::reduce::{
    FittedReduction, FunctionalSet, Reduction, SfpcaParams, SfpcaScreening, WEIGHT_FIT_CLIPS,
    fit_sfpca_on, fit_sfpca_oracle,
};

/// What `bench sfpca-robustness` fits.
pub struct RobustnessBench<'a> {
    pub db: &'a Path,
    /// Empty: every primitive with enough training clips.
    pub primitives: &'a [String],
    pub seeds: &'a [u64],
    pub dims: usize,
    pub test_fraction: f64,
    /// Which of [`VARIANTS`] to fit, by name.
    pub fits: &'a [String],
}

const VARIANTS: [&str; 3] = ["default", "screened", "oracle"];

/// One fit's figures.
struct Row {
    objective: f64,
    held_out: f64,
    evaluations: usize,
    seconds: f64,
}

pub fn bench_sfpca_robustness(bench: &RobustnessBench) -> CliResult {
    let mut chosen = Vec::new();
    for fit in bench.fits {
        let v = VARIANTS.iter().position(|v| v == fit).ok_or_else(|| {
            format!(
                "--fits: unknown fit {fit:?}, expected some of {}",
                VARIANTS.join(", ")
            )
        })?;
        if !chosen.contains(&v) {
            chosen.push(v);
        }
    }
    chosen.sort_unstable();
    let (db, _) = super::database::prepare(bench.db, &super::database::CacheArgs::default())?;
    let names: Vec<String> = if bench.primitives.is_empty() {
        db.primitives.iter().map(|p| p.name.clone()).collect()
    } else {
        bench.primitives.to_vec()
    };
    println!(
        "{}: SFPCA at {} dims, weights on at most {WEIGHT_FIT_CLIPS} clips, {} threads; screened: {:?}; oracle: both starts + 4 random, full runs",
        db.name,
        bench.dims,
        rayon::current_num_threads(),
        SfpcaScreening::default()
    );
    println!(
        "{:<24} {:>5} {:>6} {:<9} {:>12} {:>10} {:>7} {:>9}",
        "primitive", "seed", "train", "fit", "objective", "held out", "evals", "seconds"
    );
    // Per variant: every row, by primitive.
    let mut all: Vec<Vec<(String, Row)>> = (0..VARIANTS.len()).map(|_| Vec::new()).collect();
    for name in &names {
        let p = db.primitive(name)?;
        for &seed in bench.seeds {
            let (train, test) = train_test_split(p.num_clips(), bench.test_fraction, seed);
            if test.is_empty() || train.len() < bench.dims + 2 {
                println!(
                    "{name:<24} {seed:>5} {:>6} skipped: too few clips",
                    train.len()
                );
                continue;
            }
            let train_set = FunctionalSet::from_primitive(p, Some(&train));
            let test_set = FunctionalSet::from_primitive(p, Some(&test));
            for &v in &chosen {
                let label = VARIANTS[v];
                let started = Instant::now();
                let reduction = fit_variant(v, &train_set, bench.dims)?;
                let seconds = started.elapsed().as_secs_f64();
                let report = reduction.sfpca_report().cloned();
                let fitted = FittedReduction::Linear(reduction);
                let row = Row {
                    objective: report.as_ref().map_or(f64::NAN, |r| r.objective),
                    held_out: reconstruction_errors(&test_set, &fitted).euclidean_error,
                    evaluations: report.as_ref().map_or(0, |r| r.evaluations),
                    seconds,
                };
                println!(
                    "{name:<24} {seed:>5} {:>6} {label:<9} {:>12.4} {:>10.4} {:>7} {:>9.1}",
                    train.len(),
                    row.objective,
                    row.held_out,
                    row.evaluations,
                    row.seconds
                );
                all[v].push((name.clone(), row));
            }
        }
    }
    summarize(&names, &chosen, &all);
    Ok(())
}

fn fit_variant(
    variant: usize,
    set: &FunctionalSet,
    dims: usize,
) -> Result<Reduction, crate::reduce::ReduceError> {
    let defaults = SfpcaParams::default();
    match variant {
        0 => fit_sfpca_on(set, dims, &defaults, &NoProgress, WEIGHT_FIT_CLIPS),
        1 => {
            let screened = SfpcaParams {
                screening: Some(SfpcaScreening::default()),
                ..defaults
            };
            fit_sfpca_on(set, dims, &screened, &NoProgress, WEIGHT_FIT_CLIPS)
        }
        _ => fit_sfpca_oracle(set, dims, &defaults, WEIGHT_FIT_CLIPS, 4, 0),
    }
}

/// Per chosen variant: fits within 2 % of the oracle's objective (when the oracle ran), mean
/// held-out error, total seconds; per primitive: the held-out spread over the splits (max − min).
fn summarize(names: &[String], chosen: &[usize], all: &[Vec<(String, Row)>]) {
    let oracle = chosen
        .contains(&(VARIANTS.len() - 1))
        .then(|| &all[VARIANTS.len() - 1]);
    println!("summary:");
    println!(
        "{:<9} {:>6} {:>18} {:>14} {:>11}",
        "fit", "fits", "within 2% of oracle", "mean held out", "seconds"
    );
    for &v in chosen {
        let rows = &all[v];
        let within = oracle.map_or("-".to_string(), |oracle| {
            rows.iter()
                .zip(oracle)
                .filter(|(r, o)| r.1.objective <= 1.02 * o.1.objective)
                .count()
                .to_string()
        });
        let n = rows.len().max(1) as f64;
        println!(
            "{:<9} {:>6} {:>18} {:>14.4} {:>11.1}",
            VARIANTS[v],
            rows.len(),
            within,
            rows.iter().map(|r| r.1.held_out).sum::<f64>() / n,
            rows.iter().map(|r| r.1.seconds).sum::<f64>()
        );
    }
    println!("held-out spread over the splits (max − min):");
    print!("{:<24}", "primitive");
    chosen.iter().for_each(|&v| print!(" {:>10}", VARIANTS[v]));
    println!();
    for name in names {
        let spread = |rows: &[(String, Row)]| {
            let e: Vec<f64> = rows
                .iter()
                .filter(|r| &r.0 == name)
                .map(|r| r.1.held_out)
                .collect();
            e.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - e.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        print!("{name:<24}");
        chosen
            .iter()
            .for_each(|&v| print!(" {:>10.4}", spread(&all[v])));
        println!();
    }
}
