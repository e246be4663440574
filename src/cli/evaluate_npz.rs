//! `evaluate-npz`: FPCA, normalized FPCA and SFPCA errors on an exported primitive, so that any
//! external implementation can be run on identical input.

use std::path::PathBuf;

use glam::DVec3;

use super::CliResult;
use super::npz::read_f64;
use super::reduction_args::ReductionArgs;
use crate::analysis::{
    CsvColumns, CurveParams, Fold, Split, curves_csv, error_curves, train_test_split,
};
use crate::database::NoProgress;
use crate::motion::{Joint, Skeleton, Units, UpAxis};
use crate::reduce::FunctionalSet;

#[derive(clap::Args, Debug)]
pub struct EvaluateNpzArgs {
    /// An `.npz` with `frames` (N, T, D), `parents` (J,), `offsets` (J, 3).
    pub npz: PathBuf,
    /// Number of B-spline basis functions K.
    #[arg(long)]
    pub basis: usize,
    /// Numbers of latent dimensions: a list and/or ranges, e.g. `1,2,5,10` or `1..30`.
    #[arg(long, default_value = "1,2,5,10")]
    pub dims: super::DimsList,
    /// Fraction of clips held out for testing (0: all clips train).
    #[arg(long, default_value_t = 0.0)]
    pub test_fraction: f64,
    /// Seed of the train/test split.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub reduction: ReductionArgs,
    /// CSV output: method,weights,dims,split,feature_error,euclidean_error,seconds.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// Parameters saved by `gplvm_peer.py --save-params`: print our DP-Bayesian GPLVM
    /// objective at them beside GPy's (no spline fit, no other method).
    #[arg(long)]
    pub gplvm_params: Option<PathBuf>,
    /// With `--gplvm-params`: new observations and GPy's `infer_newX` of each (written by
    /// `tests/python/gplvm_infer.py`); prints our projection of them beside GPy's.
    #[arg(long, requires = "gplvm_params")]
    pub infer_new: Option<PathBuf>,
}

pub fn run(args: &EvaluateNpzArgs) -> CliResult {
    if let Some(saved) = &args.gplvm_params {
        return match &args.infer_new {
            Some(new) => super::gplvm::compare_inference(saved, new),
            None => super::gplvm::compare_at_saved_parameters(saved),
        };
    }
    let path = &args.npz;
    let mut npz = npyz::npz::NpzArchive::open(path)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let (shape, frames) =
        read_f64(&mut npz, "frames").map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let (_, offsets) =
        read_f64(&mut npz, "offsets").map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let parents: Vec<i64> = npz
        .by_name("parents")?
        .ok_or_else(|| anyhow::anyhow!("{}: no array `parents`", path.display()))?
        .into_vec::<i64>()?;
    if shape.len() != 3
        || shape[2] as usize != 3 + 4 * parents.len()
        || offsets.len() != 3 * parents.len()
    {
        return Err(anyhow::anyhow!(
            "{}: frames must be (N, T, 3 + 4 J) with J = {} joints; got {shape:?}",
            path.display(),
            parents.len()
        ));
    }
    let (n, t) = (shape[0] as usize, shape[1] as usize);
    let joints = parents
        .iter()
        .enumerate()
        .map(|(j, &p)| Joint {
            name: format!("j{j}"),
            parent: usize::try_from(p).ok().filter(|&p| p < j),
            bone: DVec3::new(offsets[3 * j], offsets[3 * j + 1], offsets[3 * j + 2]),
        })
        .collect();
    let skeleton = Skeleton {
        joints,
        end_sites: Vec::new(),
        units: Units::Unknown,
        up: UpAxis::Y,
        height: 1.0,
    };
    let names = (0..n).map(|i| format!("clip{i}")).collect();
    let all = FunctionalSet::from_frames(skeleton, &frames, n, t, args.basis, names)?;
    let (train_idx, test_idx) = train_test_split(n, args.test_fraction, args.seed);
    let folds = [Fold {
        train: all.subset(&train_idx),
        test: all.subset(&test_idx),
    }];
    let params = CurveParams {
        methods: args.reduction.method_params(),
        dims: args.dims.0.clone(),
    };
    let rows = error_curves(&folds, &params, &NoProgress)?;
    let columns = CsvColumns {
        fold: false,
        seconds: true,
    };
    let csv = curves_csv(&rows, columns);
    let mut summary: serde_json::Map<String, serde_json::Value> = serde_json::Map::new();
    for method in &params.methods {
        let entries: Vec<serde_json::Value> = rows
            .iter()
            .filter(|r| r.name == method.name() && r.split == Split::Train)
            .map(|r| {
                let mut row = serde_json::json!({
                    "dims": r.dims,
                    "weights": r.weights.name(),
                    "seconds": r.seconds,
                });
                if let Some(rep) = &r.gplvm {
                    row["objective_initial"] = rep.objective_initial.into();
                    row["objective"] = rep.objective.into();
                    row["iterations"] = rep.iterations.into();
                    row["evaluations"] = rep.evaluations.into();
                }
                if let Some(rep) = &r.sfpca {
                    row["objective_initial"] = rep.objective_initial.into();
                    row["objective"] = rep.objective.into();
                    row["iterations"] = rep.iterations.into();
                    row["evaluations"] = rep.evaluations.into();
                }
                row
            })
            .collect();
        summary.insert(method.name().into(), entries.into());
    }
    match &args.csv {
        Some(out) => crate::fsio::write_atomic(out, csv.as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?,
        None if !args.json => print!("{csv}"),
        None => {}
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}
