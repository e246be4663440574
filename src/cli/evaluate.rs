//! `evaluate-npz`: FPCA, normalized FPCA and SFPCA errors on an exported primitive, so that any
//! external implementation can be run on identical input.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;

use super::CliResult;
use crate::analysis::reconstruction_errors;
use crate::motion::{Joint, Skeleton, Units, UpAxis};
use crate::reduce::{FunctionalSet, Method, Reduction, SfpcaParams, SfpcaReport, fit_sfpca};

#[derive(clap::Args, Debug)]
pub struct EvaluateNpzArgs {
    /// An `.npz` with `frames` (N, T, D), `parents` (J,), `offsets` (J, 3).
    pub npz: PathBuf,
    /// Number of B-spline basis functions K.
    #[arg(long)]
    pub basis: usize,
    /// Comma-separated numbers of latent dimensions.
    #[arg(long, value_delimiter = ',', default_value = "1,2,5,10")]
    pub dims: Vec<usize>,
    /// Fraction of clips held out for testing (0: all clips train).
    #[arg(long, default_value_t = 0.0)]
    pub test_fraction: f64,
    /// Seed of the train/test split.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Maximum SFPCA iterations.
    #[arg(long, default_value_t = 200)]
    pub max_iterations: usize,
    /// CSV output: method,dims,split,feature_error,euclidean_error,seconds.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

fn read_f64(
    npz: &mut npyz::npz::NpzArchive<std::io::BufReader<std::fs::File>>,
    name: &str,
) -> Result<(Vec<u64>, Vec<f64>), String> {
    let arr = npz
        .by_name(name)
        .map_err(|e| format!("{name}: {e}"))?
        .ok_or_else(|| format!("no array `{name}`"))?;
    let shape = arr.shape().to_vec();
    let data = arr.into_vec::<f64>().map_err(|e| format!("{name}: {e}"))?;
    Ok((shape, data))
}

/// A seeded shuffle (xorshift64*), so splits are reproducible without a random-number crate.
pub fn split(n: usize, test_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut idx: Vec<usize> = (0..n).collect();
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    for i in (1..n).rev() {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        let j = (s.wrapping_mul(0x2545_F491_4F6C_DD1D) % (i as u64 + 1)) as usize;
        idx.swap(i, j);
    }
    let test = ((n as f64) * test_fraction.clamp(0.0, 0.9)).round() as usize;
    let (t, r) = idx.split_at(test);
    let (mut train, mut test) = (r.to_vec(), t.to_vec());
    train.sort_unstable();
    test.sort_unstable();
    (train, test)
}

pub fn run(args: &EvaluateNpzArgs) -> CliResult {
    let path = &args.npz;
    let mut npz =
        npyz::npz::NpzArchive::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (shape, frames) =
        read_f64(&mut npz, "frames").map_err(|e| format!("{}: {e}", path.display()))?;
    let (_, offsets) =
        read_f64(&mut npz, "offsets").map_err(|e| format!("{}: {e}", path.display()))?;
    let parents: Vec<i64> = npz
        .by_name("parents")?
        .ok_or_else(|| format!("{}: no array `parents`", path.display()))?
        .into_vec::<i64>()?;
    if shape.len() != 3
        || shape[2] as usize != 3 + 4 * parents.len()
        || offsets.len() != 3 * parents.len()
    {
        return Err(format!(
            "{}: frames must be (N, T, 3 + 4 J) with J = {} joints; got {shape:?}",
            path.display(),
            parents.len()
        )
        .into());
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
    let (train_idx, test_idx) = split(n, args.test_fraction, args.seed);
    let train = all.subset(&train_idx);
    let test = all.subset(&test_idx);
    let mut csv = String::from("method,dims,split,feature_error,euclidean_error,seconds\n");
    let mut summary: serde_json::Map<String, serde_json::Value> = serde_json::Map::new();
    for method in [Method::Fpca, Method::Nfpca, Method::Sfpca] {
        let mut rows = Vec::new();
        for &dims in &args.dims {
            let started = Instant::now();
            let (model, report): (Reduction, Option<SfpcaReport>) = if method == Method::Sfpca {
                let mut params = SfpcaParams::new(dims);
                params.max_iterations = args.max_iterations;
                let (m, r) = fit_sfpca(&train, &params, |_, _| true)?;
                (m, Some(r))
            } else {
                (Reduction::fit(&train, method, dims)?, None)
            };
            let seconds = started.elapsed().as_secs_f64();
            for (split_name, set) in [("train", &train), ("test", &test)] {
                if set.is_empty() {
                    continue;
                }
                let e = reconstruction_errors(set, &model);
                writeln!(
                    csv,
                    "{},{dims},{split_name},{:?},{:?},{seconds:?}",
                    method.name(),
                    e.feature_error,
                    e.euclidean_error
                )?;
            }
            let mut row = serde_json::json!({"dims": dims, "seconds": seconds});
            if let Some(r) = report {
                row["objective_initial"] = r.objective_initial.into();
                row["objective"] = r.objective.into();
                row["iterations"] = r.iterations.into();
                row["evaluations"] = r.evaluations.into();
            }
            rows.push(row);
        }
        summary.insert(method.name().into(), rows.into());
    }
    match &args.csv {
        Some(out) => crate::fsio::write_atomic(out, csv.as_bytes())
            .map_err(|e| format!("{}: {e}", out.display()))?,
        None if !args.json => print!("{csv}"),
        None => {}
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}
