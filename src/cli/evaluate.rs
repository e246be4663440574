//! `evaluate`: paper Fig. 3 on a primitive of a database — reconstruction error against the
//! number of dimensions for FPCA, normalized FPCA and SFPCA, on training and held-out clips.

use std::path::PathBuf;

use super::database::{BarProgress, CacheArgs, prepare};
use super::{CliResult, DimsList};
use crate::analysis::{CurveParams, CurveRow, Split, curves_csv, error_curves, train_test_split};
use crate::reduce::{FunctionalSet, Method};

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
    /// Fraction of clips held out for testing.
    #[arg(long, default_value_t = 0.2)]
    pub test_fraction: f64,
    /// Seed of the train/test split.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Maximum SFPCA iterations per fit.
    #[arg(long, default_value_t = 200)]
    pub max_iterations: usize,
    /// CSV output: method,dims,split,feature_error,euclidean_error.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// PNG output: the four panels of Fig. 3.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub cache: CacheArgs,
}

pub fn run(args: &EvaluateArgs) -> CliResult {
    if !(0.0..1.0).contains(&args.test_fraction) {
        return Err(format!(
            "--test-fraction must be in [0, 1), got {}",
            args.test_fraction
        )
        .into());
    }
    let (db, _) = prepare(&args.db, &args.cache)?;
    let primitive = db.primitive(&args.primitive)?;
    let all = FunctionalSet::from_primitive(primitive, None);
    let (train_idx, test_idx) = train_test_split(all.len(), args.test_fraction, args.seed);
    let train = all.subset(&train_idx);
    let test = all.subset(&test_idx);
    let mut params = CurveParams::new(args.dims.0.clone());
    params.sfpca.max_iterations = args.max_iterations;
    let skipped: Vec<usize> = params
        .dims
        .iter()
        .copied()
        .filter(|&p| p > crate::analysis::max_dims(&train))
        .collect();
    if !skipped.is_empty() {
        eprintln!(
            "note: {} training clips span at most {} dims; skipping dims {skipped:?}",
            train.len(),
            crate::analysis::max_dims(&train)
        );
    }
    let progress = BarProgress::new();
    let rows = error_curves(&train, &test, &params, &progress);
    progress.finish();
    let rows = rows?;
    let cm = primitive.skeleton.units.cm_per_unit();
    print_table(&rows, cm);
    if let Some(out) = &args.csv {
        crate::fsio::write_atomic(out, curves_csv(&rows, false).as_bytes())
            .map_err(|e| format!("{}: {e}", out.display()))?;
        println!("wrote {}", out.display());
    }
    if let Some(out) = &args.plot {
        let title = format!(
            "{} / {}: {} training, {} held-out clips, K = {}",
            db.name,
            primitive.name,
            train.len(),
            test.len(),
            primitive.basis_size
        );
        let (units, scale) = match cm {
            Some(c) => ("cm", c),
            None => ("file units", 1.0),
        };
        crate::plot::error_curves_png(&rows, &title, units, scale, out)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn print_table(rows: &[CurveRow], cm: Option<f64>) {
    println!(
        "{:<6} {:>4} {:<5} {:>14} {:>16} {:>10} {:>9}",
        "method", "dims", "split", "feature_error", "euclidean_error", "cm", "seconds"
    );
    for r in rows {
        let cm = cm.map_or("-".to_string(), |c| {
            format!("{:.3}", r.errors.euclidean_error * c)
        });
        println!(
            "{:<6} {:>4} {:<5} {:>14.6} {:>16.6} {:>10} {:>9.3}",
            r.method.name(),
            r.dims,
            r.split.name(),
            r.errors.feature_error,
            r.errors.euclidean_error,
            cm,
            r.seconds
        );
    }
    // One line per method: where SFPCA wins in joint space.
    let sfpca: Vec<&CurveRow> = rows.iter().filter(|r| r.method == Method::Sfpca).collect();
    for split in [Split::Train, Split::Test] {
        let mine: Vec<&&CurveRow> = sfpca.iter().filter(|r| r.split == split).collect();
        if mine.is_empty() {
            continue;
        }
        // At full rank every error is 0 up to rounding (~1e-13): ties within 1e-9 of the
        // largest error count as ties, not losses.
        let scale = rows
            .iter()
            .map(|r| r.errors.euclidean_error)
            .fold(0.0, f64::max);
        let wins = mine
            .iter()
            .filter(|s| {
                rows.iter()
                    .filter(|r| r.split == split && r.dims == s.dims && r.method != Method::Sfpca)
                    .all(|r| s.errors.euclidean_error <= r.errors.euclidean_error + 1e-9 * scale)
            })
            .count();
        println!(
            "SFPCA has the lowest {} joint-space error at {wins} of {} dims",
            split.name(),
            mine.len()
        );
    }
}
