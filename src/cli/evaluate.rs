//! `evaluate`: paper Fig. 3 on a primitive of a database — reconstruction error against the
//! number of dimensions per method, on training and held-out clips, for one train/test split
//! or k-fold cross-validation (mean ± sd over folds).

use std::path::PathBuf;

use super::database::{BarProgress, CacheArgs, prepare};
use super::reduction_args::ReductionArgs;
use super::{CliResult, DimsList};
use crate::analysis::{
    CsvColumns, CurveParams, CurveSummary, Split, curves_csv, error_curves, kfold_splits,
    make_folds, max_dims, summarize, train_test_split,
};
use crate::reduce::{FunctionalSet, Method};

/// The default held-out fraction of a single split.
const DEFAULT_TEST_FRACTION: f64 = 0.2;

#[derive(clap::Args, Debug)]
pub struct EvaluateArgs {
    /// The database description (TOML).
    pub db: PathBuf,
    /// The primitive to evaluate.
    #[arg(long)]
    pub primitive: String,
    /// Numbers of latent dimensions: `1..30`, `1,2,5,10` or mixed. Values above the training
    /// clips' rank are skipped.
    #[arg(long, default_value = "1..30")]
    pub dims: DimsList,
    /// Fraction of clips held out for testing in a single split (default 0.2; not with
    /// `--folds`).
    #[arg(long)]
    pub test_fraction: Option<f64>,
    /// k-fold cross-validation: each fold is held out once and every method (SFPCA weights
    /// included) is fitted on the other folds.
    #[arg(long)]
    pub folds: Option<usize>,
    /// Seed of the split (or of the fold assignment).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub reduction: ReductionArgs,
    /// CSV output: method,weights,dims,split,fold,feature_error,euclidean_error (one row per
    /// fold; fold 0 for a single split).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// PNG output: the four panels of Fig. 3 (mean with a ±1 sd band over folds).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// Training and held-out clip indices.
type IndexSplit = (Vec<usize>, Vec<usize>);

/// The index pairs of a single split or of k folds, checked against `n` clips.
fn splits(args: &EvaluateArgs, n: usize) -> anyhow::Result<Vec<IndexSplit>> {
    match (args.folds, args.test_fraction) {
        (Some(k), _) => {
            if k < 2 || k > n {
                return Err(anyhow::anyhow!(
                    "--folds must be between 2 and the {n} clips, got {k}"
                ));
            }
            Ok(kfold_splits(n, k, args.seed))
        }
        (None, fraction) => {
            let f = fraction.unwrap_or(DEFAULT_TEST_FRACTION);
            if !(0.0..1.0).contains(&f) {
                return Err(anyhow::anyhow!(
                    "--test-fraction must be in [0, 1), got {f}"
                ));
            }
            Ok(vec![train_test_split(n, f, args.seed)])
        }
    }
}

pub fn run(args: &EvaluateArgs) -> CliResult {
    if args.folds.is_some() && args.test_fraction.is_some() {
        return Err(anyhow::Error::msg(
            "--folds and --test-fraction exclude each other (k folds hold out 1/k each)",
        ));
    }
    let (db, _) = prepare(&args.db, &args.cache)?;
    let primitive = db.primitive(&args.primitive)?;
    let all = FunctionalSet::from_primitive(primitive, None);
    let folds = make_folds(&all, &splits(args, all.len())?);
    let params = CurveParams {
        methods: args.reduction.method_params(),
        dims: args.dims.0.clone(),
    };
    let limit = max_dims(&folds);
    let skipped: Vec<usize> = params.dims.iter().copied().filter(|&p| p > limit).collect();
    if !skipped.is_empty() {
        eprintln!(
            "note: the training clips of every fold span at most {limit} dims; skipping dims {skipped:?}"
        );
    }
    let progress = BarProgress::new();
    let rows = error_curves(&folds, &params, &progress);
    progress.finish();
    let rows = rows?;
    let summary = summarize(&rows);
    let cm = primitive.skeleton.units.cm_per_unit();
    print_table(&summary, cm);
    if let Some(out) = &args.csv {
        let columns = CsvColumns {
            fold: true,
            seconds: false,
        };
        crate::fsio::write_atomic(out, curves_csv(&rows, columns).as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
        println!("wrote {}", out.display());
    }
    if let Some(out) = &args.plot {
        let (train, test) = (folds[0].train.len(), folds[0].test.len());
        let split = match args.folds {
            Some(k) => format!(
                "{k}-fold cross-validation (mean ± 1 sd), ~{train} training / {test} held-out"
            ),
            None => format!("{train} training, {test} held-out clips"),
        };
        let title = format!(
            "{} / {}: {split}, K = {}",
            db.name, primitive.name, primitive.basis_size
        );
        let (units, scale) = match cm {
            Some(c) => ("cm", c),
            None => ("file units", 1.0),
        };
        crate::plot::error_curves_png(&summary, &title, units, scale, out)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn print_table(rows: &[CurveSummary], cm: Option<f64>) {
    let folds = rows.iter().map(|r| r.folds).max().unwrap_or(1);
    let pm = |m: f64, s: f64, digits: usize| {
        if folds > 1 {
            format!("{m:.digits$} ± {s:.digits$}")
        } else {
            format!("{m:.digits$}")
        }
    };
    println!(
        "{:<10} {:<13} {:>4} {:<5} {:>22} {:>22} {:>16}",
        "method", "weights", "dims", "split", "feature_error", "euclidean_error", "cm"
    );
    for r in rows {
        let (e, f) = (r.euclidean_error, r.feature_error);
        let cm = cm.map_or("-".to_string(), |c| pm(e.mean * c, e.sd * c, 3));
        println!(
            "{:<10} {:<13} {:>4} {:<5} {:>22} {:>22} {:>16}",
            r.name,
            r.weights,
            r.dims,
            r.split.name(),
            pm(f.mean, f.sd, 6),
            pm(e.mean, e.sd, 6),
            cm
        );
    }
    if folds > 1 {
        println!("(mean ± sd over {folds} folds)");
    }
    // Where each SFPCA variant has the lowest mean joint-space error. At full rank every error
    // is 0 up to rounding (~1e-13): ties within 1e-9 of the largest error count as ties.
    let scale = rows
        .iter()
        .map(|r| r.euclidean_error.mean)
        .fold(0.0, f64::max);
    let mut names: Vec<&str> = rows
        .iter()
        .filter(|r| r.method == Method::Sfpca)
        .map(|r| r.name)
        .collect();
    names.dedup();
    for name in names {
        for split in [Split::Train, Split::Test] {
            let mine: Vec<&CurveSummary> = rows
                .iter()
                .filter(|r| r.name == name && r.split == split)
                .collect();
            if mine.is_empty() {
                continue;
            }
            let wins = mine
                .iter()
                .filter(|s| {
                    rows.iter()
                        .filter(|r| r.split == split && r.dims == s.dims && r.name != name)
                        .all(|r| s.euclidean_error.mean <= r.euclidean_error.mean + 1e-9 * scale)
                })
                .count();
            println!(
                "{name} has the lowest {} joint-space error at {wins} of {} dims",
                split.name(),
                mine.len()
            );
        }
    }
}
