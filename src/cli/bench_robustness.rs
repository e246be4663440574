//! `bench sfpca-robustness`: how far the eq. 7 weight fit lands from its best basin. Every
//! listed primitive is fitted on every 80/20 split with the earlier default (`single`: one
//! run from the better of all-ones and normalization), today's default (the continuation from
//! 250 clips, [`SfpcaScreening::continuation`]) and an oracle (full runs from both starts and
//! 4 random ones, the lowest kept), or any of them, `screened` and `both`
//! (`--sfpca-both-starts`) by `--fits`, and each fit prints its eq. 7 objective, held-out joint
//! error, evaluations and seconds.

use std::path::Path;
use std::time::Instant;

use super::CliResult;
use crate::analysis::{reconstruction_errors, train_test_split};
use crate::progress::NoProgress;
use crate::reduce::{
    FittedReduction, FunctionalSet, ReduceError, Reduction, SfpcaParams, SfpcaScreening,
    WEIGHT_FIT_CLIPS, fit_sfpca_on, fit_sfpca_oracle,
};

/// What `bench sfpca-robustness` fits.
pub struct RobustnessBench<'a> {
    pub db: &'a Path,
    /// Empty: every primitive with enough training clips.
    pub primitives: &'a [String],
    pub seeds: &'a [u64],
    pub dims: usize,
    pub test_fraction: f64,
    /// The fits to run, each once, in [`Fit`]'s order.
    pub fits: &'a [Fit],
    /// The screened fit's settings (`--screen-random`, `--screen-clips`, `--screen-iterations`,
    /// `--screen-full-iterations`, `--screen-steps`, `--screen-subsets`,
    /// `--screen-both-ends-within`).
    pub screening: SfpcaScreening,
}

/// One kind of fit of `bench sfpca-robustness` (`--fits`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Fit {
    /// The default until 2026-12-22 (`--sfpca-single-start`): one L-BFGS-B run on the fit's
    /// clips from the better of all-ones and normalization.
    Single,
    /// Today's default, [`SfpcaScreening::continuation`]: each start to convergence on its own
    /// 250-clip subset, then at most 30 iterations on the fit's clips from the end lower there,
    /// and from the other too where it is within 5 % (the one-end handoff of 2026-12-23/24:
    /// `screened` with `--screen-random 0 --screen-iterations 200 --screen-full-iterations 30
    /// --screen-steps log --screen-subsets per-start`; the shared subset of the default until
    /// 2026-12-23: the same with `--screen-subsets shared`).
    Default,
    /// The screening of `--screen-*` ([`SfpcaScreening::default`] unless given) before the
    /// full run.
    Screened,
    /// Full runs from both starts, the lower kept (`--sfpca-both-starts`).
    Both,
    /// Full runs from both starts and 4 random ones, the lowest kept.
    Oracle,
}

impl Fit {
    const ALL: [Fit; 5] = [
        Fit::Single,
        Fit::Default,
        Fit::Screened,
        Fit::Both,
        Fit::Oracle,
    ];

    fn name(self) -> &'static str {
        match self {
            Fit::Single => "single",
            Fit::Default => "default",
            Fit::Screened => "screened",
            Fit::Both => "both",
            Fit::Oracle => "oracle",
        }
    }

    /// The fit's settings (the oracle's: those of its every run).
    fn params(self, screening: &SfpcaScreening) -> SfpcaParams {
        let defaults = SfpcaParams::default();
        match self {
            Fit::Default | Fit::Oracle => defaults,
            Fit::Single => defaults.with_single_start(),
            Fit::Screened => SfpcaParams {
                screening: Some(screening.clone()),
                ..defaults
            },
            Fit::Both => defaults.with_both_starts(),
        }
    }

    fn fit(
        self,
        set: &FunctionalSet,
        dims: usize,
        screening: &SfpcaScreening,
    ) -> Result<Reduction, ReduceError> {
        let params = self.params(screening);
        match self {
            Fit::Oracle => fit_sfpca_oracle(set, dims, &params, WEIGHT_FIT_CLIPS, 4, 0),
            _ => fit_sfpca_on(set, dims, &params, &NoProgress, WEIGHT_FIT_CLIPS),
        }
    }
}

/// One fit's figures.
struct Row {
    objective: f64,
    held_out: f64,
    evaluations: usize,
    seconds: f64,
}

pub fn bench_sfpca_robustness(bench: &RobustnessBench) -> CliResult {
    let mut chosen = bench.fits.to_vec();
    chosen.sort_unstable();
    chosen.dedup();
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
        bench.screening
    );
    println!(
        "{:<24} {:>5} {:>6} {:<9} {:>12} {:>10} {:>7} {:>9}",
        "primitive", "seed", "train", "fit", "objective", "held out", "evals", "seconds"
    );
    // Per fit (by `Fit as usize`): every row, by primitive.
    let mut all: Vec<Vec<(String, Row)>> = Fit::ALL.iter().map(|_| Vec::new()).collect();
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
            for &fit in &chosen {
                let label = fit.name();
                let started = Instant::now();
                let reduction = fit.fit(&train_set, bench.dims, &bench.screening)?;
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
                all[fit as usize].push((name.clone(), row));
            }
        }
    }
    summarize(&names, &chosen, &all);
    Ok(())
}

/// Per chosen fit: fits within 2 % of the oracle's objective (when the oracle ran), mean
/// held-out error, total seconds; per primitive: the held-out spread over the splits (max − min).
fn summarize(names: &[String], chosen: &[Fit], all: &[Vec<(String, Row)>]) {
    let oracle = chosen
        .contains(&Fit::Oracle)
        .then(|| &all[Fit::Oracle as usize]);
    println!("summary:");
    println!(
        "{:<9} {:>6} {:>18} {:>14} {:>11}",
        "fit", "fits", "within 2% of oracle", "mean held out", "seconds"
    );
    for &fit in chosen {
        let rows = &all[fit as usize];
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
            fit.name(),
            rows.len(),
            within,
            rows.iter().map(|r| r.1.held_out).sum::<f64>() / n,
            rows.iter().map(|r| r.1.seconds).sum::<f64>()
        );
    }
    println!("held-out spread over the splits (max − min):");
    print!("{:<24}", "primitive");
    chosen.iter().for_each(|fit| print!(" {:>10}", fit.name()));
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
            .for_each(|&fit| print!(" {:>10.4}", spread(&all[fit as usize])));
        println!();
    }
}
