//! `bench sfpca-robustness`: how far the eq. 7 weight fit lands from its best basin. Every
//! listed primitive is fitted on every 80/20 split at every dims by each `--fits` entry (the
//! starts of `--sfpca-start`, and `study`: any checked [`SfpcaStudy`] from the `--study-*`
//! flags), and each fit prints its eq. 7 objective, held-out joint error, evaluations and
//! seconds; the summary counts the fits within 2 % of the oracle's objective.

use std::path::Path;
use std::time::Instant;

use crate::analysis::{reconstruction_errors, train_test_split};
use crate::cli::CliResult;
use crate::progress::NoProgress;
use crate::reduce::{
    CheckedStudy, FittedReduction, FunctionalSet, ReduceError, Reduction, Screening,
    ScreeningSubsets, SfpcaParams, SfpcaStart, SfpcaStudy, WEIGHT_FIT_CLIPS, WeightSteps,
    fit_sfpca_on, fit_sfpca_study,
};

/// What `bench sfpca-robustness` fits.
pub struct RobustnessBench<'a> {
    pub db: &'a Path,
    /// Empty: every primitive with enough training clips.
    pub primitives: &'a [String],
    pub seeds: &'a [u64],
    pub dims: &'a [usize],
    pub test_fraction: f64,
    /// The fits to run, each once, in [`Fit`]'s order.
    pub fits: &'a [Fit],
    /// The plan of [`Fit::Study`].
    pub study: CheckedStudy,
}

/// The `--study-*` flags: a [`SfpcaStudy`], each part [`SfpcaStudy::small_fit`]'s unless
/// given.
#[derive(clap::Args, Debug, Clone)]
pub struct StudyArgs {
    /// Start from the other of all-ones and normalization too (`true` or `false`).
    #[arg(long, value_name = "BOOL")]
    pub study_both_starts: Option<bool>,
    /// Starts between all-ones and normalization on the geometric segment.
    #[arg(long, value_name = "N")]
    pub study_segment: Option<usize>,
    /// Seeded random starts (log-normal perturbations of the better start).
    #[arg(long, value_name = "N")]
    pub study_random: Option<usize>,
    #[arg(long)]
    pub study_seed: Option<u64>,
    /// No screening: every start runs to convergence, the lowest kept.
    #[arg(long)]
    pub study_no_screening: bool,
    /// The screening's iterations per start.
    #[arg(long, value_name = "N", conflicts_with = "study_no_screening")]
    pub study_iterations: Option<usize>,
    /// The screening's subset size (`all`: the fit's clips).
    #[arg(long, value_name = "CLIPS|all", value_parser = parse_clips,
          conflicts_with = "study_no_screening")]
    pub study_clips: Option<ClipsArg>,
    #[arg(long, value_enum, conflicts_with = "study_no_screening")]
    pub study_subsets: Option<SubsetsArg>,
    /// How many of the screening's lowest end points go on.
    #[arg(long, value_name = "N", conflicts_with = "study_no_screening")]
    pub study_keep: Option<usize>,
    /// Other end points within this fraction of the lowest go on too.
    #[arg(long, value_name = "FRACTION", conflicts_with = "study_no_screening")]
    pub study_keep_within: Option<f64>,
    /// Iterations of each run on the fit's clips after the screening (default: the full
    /// budget).
    #[arg(long, value_name = "N")]
    pub study_full_iterations: Option<usize>,
    #[arg(long, value_enum)]
    pub study_steps: Option<StepsArg>,
}

/// `--study-clips`: a count or `all`.
#[derive(Clone, Copy, Debug)]
pub struct ClipsArg(Option<usize>);

fn parse_clips(s: &str) -> anyhow::Result<ClipsArg> {
    match s {
        "all" => Ok(ClipsArg(None)),
        _ => s
            .parse()
            .map(|n| ClipsArg(Some(n)))
            .map_err(|_| anyhow::anyhow!("`{s}`: expected a number of clips or `all`")),
    }
}

/// `--study-steps`: [`WeightSteps`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StepsArg {
    Linear,
    Log,
}

/// `--study-subsets`: [`ScreeningSubsets`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SubsetsArg {
    Shared,
    PerStart,
    Two,
}

impl StudyArgs {
    /// The study of these flags, checked.
    pub fn study(&self) -> Result<CheckedStudy, crate::reduce::StudyError> {
        let base = SfpcaStudy::small_fit();
        let screening = (!self.study_no_screening).then(|| {
            let s = base.screening.clone().unwrap_or_else(Screening::small_fit);
            Screening {
                clips: self.study_clips.map_or(s.clips, |c| c.0),
                subsets: self.study_subsets.map_or(s.subsets, |a| match a {
                    SubsetsArg::Shared => ScreeningSubsets::Shared,
                    SubsetsArg::PerStart => ScreeningSubsets::PerStart,
                    SubsetsArg::Two => ScreeningSubsets::Two,
                }),
                iterations: self.study_iterations.unwrap_or(s.iterations),
                keep: self.study_keep.unwrap_or(s.keep),
                keep_within: self.study_keep_within.or(s.keep_within),
            }
        });
        SfpcaStudy {
            both_starts: self.study_both_starts.unwrap_or(base.both_starts),
            segment_starts: self.study_segment.unwrap_or(base.segment_starts),
            random_starts: self.study_random.unwrap_or(base.random_starts),
            seed: self.study_seed.unwrap_or(base.seed),
            screening,
            full_iterations: self.study_full_iterations.or(base.full_iterations),
            steps: self.study_steps.map_or(base.steps, |s| match s {
                StepsArg::Linear => WeightSteps::Linear,
                StepsArg::Log => WeightSteps::Log,
            }),
        }
        .check()
    }
}

/// One kind of fit of `bench sfpca-robustness` (`--fits`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Fit {
    /// `--sfpca-start single`: one run from the better of all-ones and normalization.
    Single,
    /// `--sfpca-start default`.
    Default,
    /// `--sfpca-start both`.
    Both,
    /// The `--study-*` plan.
    Study,
    /// `--sfpca-start oracle`: full runs from both starts and 4 random ones.
    Oracle,
}

impl Fit {
    const ALL: [Fit; 5] = [
        Fit::Single,
        Fit::Default,
        Fit::Both,
        Fit::Study,
        Fit::Oracle,
    ];

    fn name(self) -> &'static str {
        match self {
            Fit::Single => "single",
            Fit::Default => "default",
            Fit::Both => "both",
            Fit::Study => "study",
            Fit::Oracle => "oracle",
        }
    }

    fn fit(
        self,
        set: &FunctionalSet,
        dims: usize,
        study: &CheckedStudy,
    ) -> Result<Reduction, ReduceError> {
        let start = match self {
            Fit::Single => SfpcaStart::Single,
            Fit::Default => SfpcaStart::Default,
            Fit::Both => SfpcaStart::Both,
            Fit::Oracle => SfpcaStart::Oracle,
            Fit::Study => {
                let params = SfpcaParams::default();
                return fit_sfpca_study(set, dims, &params, study, &NoProgress, WEIGHT_FIT_CLIPS);
            }
        };
        let params = SfpcaParams::default().with_start(start);
        fit_sfpca_on(set, dims, &params, &NoProgress, WEIGHT_FIT_CLIPS)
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
    let (db, _) =
        crate::cli::database::prepare(bench.db, &crate::cli::database::CacheArgs::default())?;
    let names: Vec<String> = if bench.primitives.is_empty() {
        db.primitives.iter().map(|p| p.name.clone()).collect()
    } else {
        bench.primitives.to_vec()
    };
    println!(
        "{}: SFPCA at dims {:?}, weights on at most {WEIGHT_FIT_CLIPS} clips, {} threads; study: {:?}; oracle: both starts + 4 random, full runs",
        db.name,
        bench.dims,
        rayon::current_num_threads(),
        bench.study.study()
    );
    println!(
        "{:<24} {:>4} {:>5} {:>6} {:<9} {:>12} {:>10} {:>7} {:>9}",
        "primitive", "dims", "seed", "train", "fit", "objective", "held out", "evals", "seconds"
    );
    // Per fit (by `Fit as usize`): every row, by primitive.
    let mut all: Vec<Vec<(Key, Row)>> = Fit::ALL.iter().map(|_| Vec::new()).collect();
    for name in &names {
        let p = db.primitive(name)?;
        for (&dims, &seed) in bench
            .dims
            .iter()
            .flat_map(|d| bench.seeds.iter().map(move |s| (d, s)))
        {
            let (train, test) = train_test_split(p.num_clips(), bench.test_fraction, seed);
            if test.is_empty() || train.len() < dims + 2 {
                println!(
                    "{name:<24} {dims:>4} {seed:>5} {:>6} skipped: too few clips",
                    train.len()
                );
                continue;
            }
            let train_set = FunctionalSet::from_primitive(p, Some(&train));
            let test_set = FunctionalSet::from_primitive(p, Some(&test));
            for &fit in &chosen {
                let label = fit.name();
                let started = Instant::now();
                let reduction = fit.fit(&train_set, dims, &bench.study)?;
                let seconds = started.elapsed().as_secs_f64();
                let report = reduction.sfpca_report().cloned();
                let fitted = FittedReduction::Linear(reduction);
                let row = Row {
                    objective: report.as_ref().map_or(f64::NAN, |r| r.objective),
                    held_out: reconstruction_errors(&test_set, &fitted).euclidean_error,
                    evaluations: report.as_ref().map_or(0, |r| r.evaluations),
                    seconds,
                };
                // The objective to 6 significant digits: the 2 % comparison needs them where
                // it is small (a near-static primitive at many dims).
                println!(
                    "{name:<24} {dims:>4} {seed:>5} {:>6} {label:<9} {:>12.5e} {:>10.4} {:>7} {:>9.2}",
                    train.len(),
                    row.objective,
                    row.held_out,
                    row.evaluations,
                    row.seconds
                );
                all[fit as usize].push(((name.clone(), dims), row));
            }
        }
    }
    summarize(&names, bench.dims, &chosen, &all);
    Ok(())
}

/// Per chosen fit: fits within 2 % of the oracle's objective (when the oracle ran), mean
/// held-out error, total seconds; per primitive and dims: the held-out spread over the splits
/// (max − min).
fn summarize(names: &[String], dims: &[usize], chosen: &[Fit], all: &[Vec<(Key, Row)>]) {
    let oracle = chosen
        .contains(&Fit::Oracle)
        .then(|| &all[Fit::Oracle as usize]);
    println!("summary:");
    println!(
        "{:<9} {:>6} {:>18} {:>13} {:>14} {:>11}",
        "fit", "fits", "within 2% of oracle", "worst/oracle", "mean held out", "seconds"
    );
    for &fit in chosen {
        let rows = &all[fit as usize];
        let ratios: Option<Vec<f64>> = oracle.map(|oracle| {
            rows.iter()
                .zip(oracle)
                .map(|(r, o)| r.1.objective / o.1.objective)
                .collect()
        });
        let (within, worst) = match &ratios {
            Some(r) => (
                r.iter().filter(|&&q| q <= 1.02).count().to_string(),
                format!("{:.4}", r.iter().cloned().fold(f64::NEG_INFINITY, f64::max)),
            ),
            None => ("-".into(), "-".into()),
        };
        let n = rows.len().max(1) as f64;
        println!(
            "{:<9} {:>6} {:>18} {:>13} {:>14.4} {:>11.2}",
            fit.name(),
            rows.len(),
            within,
            worst,
            rows.iter().map(|r| r.1.held_out).sum::<f64>() / n,
            rows.iter().map(|r| r.1.seconds).sum::<f64>()
        );
    }
    println!("held-out spread over the splits (max − min):");
    print!("{:<24} {:>4}", "primitive", "dims");
    chosen.iter().for_each(|fit| print!(" {:>10}", fit.name()));
    println!();
    for key in names
        .iter()
        .flat_map(|n| dims.iter().map(move |&d| (n.clone(), d)))
    {
        let spread = |rows: &[(Key, Row)]| {
            let e: Vec<f64> = rows
                .iter()
                .filter(|r| r.0 == key)
                .map(|r| r.1.held_out)
                .collect();
            e.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - e.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        // Primitives skipped at these dims (too few clips) have no row.
        if chosen
            .iter()
            .all(|&fit| all[fit as usize].iter().all(|r| r.0 != key))
        {
            continue;
        }
        print!("{:<24} {:>4}", key.0, key.1);
        chosen
            .iter()
            .for_each(|&fit| print!(" {:>10.4}", spread(&all[fit as usize])));
        println!();
    }
}

/// A fit's primitive and dims.
type Key = (String, usize);
