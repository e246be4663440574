//! `evaluate-npz --gplvm-params`: our DP-Bayesian GPLVM objective at parameters saved by the
//! GPy peer (`../shared/peer/gplvm_peer.py --save-params`), beside GPy's own value.

use std::path::Path;

use super::CliResult;
use crate::reduce::gplvm::{DiscriminativePrior, GplvmParameters, Observations, objective};

use super::npz::{Npz, read_f64};

fn array(npz: &mut Npz, path: &Path, name: &str) -> anyhow::Result<(Vec<u64>, Vec<f64>)> {
    read_f64(npz, name).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

fn scalar(npz: &mut Npz, path: &Path, name: &str) -> anyhow::Result<f64> {
    let (_, v) = array(npz, path, name)?;
    v.first()
        .copied()
        .ok_or_else(|| anyhow::anyhow!("{}: `{name}` is empty", path.display()))
}

/// What `gplvm_peer.py --save-params` wrote: the centred observations, GPy's optimum and
/// its objective there.
struct Saved {
    y: Vec<f64>,
    n: usize,
    p: usize,
    params: GplvmParameters,
    labels: Vec<usize>,
    lamda: Vec<f64>,
    sigma2: f64,
    objective: f64,
}

fn read_saved(path: &Path) -> anyhow::Result<Saved> {
    let mut npz = Npz::open(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let (yshape, y) = array(&mut npz, path, "Y")?;
    let (xshape, mean) = array(&mut npz, path, "X_mean")?;
    let (_, variance) = array(&mut npz, path, "X_variance")?;
    let (_, inducing) = array(&mut npz, path, "Z")?;
    let (_, lengthscale) = array(&mut npz, path, "lengthscale")?;
    let (_, labels) = array(&mut npz, path, "labels")?;
    let (_, lamda) = array(&mut npz, path, "lamda")?;
    let rbf_variance = scalar(&mut npz, path, "rbf_variance")?;
    let white_variance = scalar(&mut npz, path, "white_variance")?;
    let noise_variance = scalar(&mut npz, path, "noise_variance")?;
    let sigma2 = scalar(&mut npz, path, "sigma2")?;
    let objective = scalar(&mut npz, path, "objective")?;
    if yshape.len() != 2 || xshape.len() != 2 || xshape[0] != yshape[0] {
        return Err(anyhow::anyhow!(
            "{}: Y must be (N, P) and X_mean (N, Q); got {yshape:?} and {xshape:?}",
            path.display()
        ));
    }
    let (n, p, q) = (yshape[0] as usize, yshape[1] as usize, xshape[1] as usize);
    let params = GplvmParameters {
        dims: q,
        mean,
        variance,
        inducing,
        rbf_variance,
        lengthscale: if lengthscale.len() == 1 {
            vec![lengthscale[0]; q]
        } else {
            lengthscale
        },
        white_variance,
        noise_variance,
    };
    Ok(Saved {
        y,
        n,
        p,
        params,
        labels: labels.iter().map(|&l| l as usize).collect(),
        lamda,
        sigma2,
        objective,
    })
}

/// Prints `{"ours", "gpy", "relative_difference"}` for the saved parameters.
pub fn compare_at_saved_parameters(path: &Path) -> CliResult {
    let saved = read_saved(path)?;
    let obs = Observations::new(&saved.y, saved.n, saved.p);
    let prior = DiscriminativePrior {
        labels: saved.labels.clone(),
        sigma2: saved.sigma2,
    };
    let with_prior = (!saved.lamda.is_empty()).then_some((&prior, saved.lamda.as_slice()));
    let ours = objective(&obs, &saved.params, with_prior, None)?;
    let gpy = saved.objective;
    let json = serde_json::json!({
        "ours": ours,
        "gpy": gpy,
        "relative_difference": (ours - gpy).abs() / gpy.abs().max(1e-300),
    });
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}

/// `--gplvm-params SAVED --infer-new NEW`: our projection of new observations (our
/// `infer_newX`) beside GPy's, on the model at GPy's saved parameters. NEW is what
/// `tests/python/gplvm_infer.py` writes. Prints, per point, GPy's bound at its optimum, ours
/// at GPy's optimum (the same function: they should agree), ours at our optimum, and the
/// distance between the two optima's means; then the largest of each, and the RMS of the
/// training clips' latent means for scale.
pub fn compare_inference(saved_path: &Path, new_path: &Path) -> CliResult {
    let saved = read_saved(saved_path)?;
    let mut npz =
        Npz::open(new_path).map_err(|e| anyhow::anyhow!("{}: {e}", new_path.display()))?;
    let (shape, y_new) = array(&mut npz, new_path, "Y_new")?;
    let (_, gpy_mean) = array(&mut npz, new_path, "X_mean")?;
    let (_, gpy_variance) = array(&mut npz, new_path, "X_variance")?;
    let (_, gpy_bound) = array(&mut npz, new_path, "bound")?;
    let (p, q) = (saved.p, saved.params.dims);
    let k = gpy_bound.len();
    if shape.len() != 2
        || shape[1] as usize != p
        || y_new.len() != k * p
        || gpy_mean.len() != k * q
        || gpy_variance.len() != k * q
    {
        return Err(anyhow::anyhow!(
            "{}: Y_new must be (points, {p}) with X_mean and X_variance (points, {q}) and one bound per point",
            new_path.display()
        ));
    }
    // The saved observations are centred; the model's coordinates are those observations
    // themselves (identity basis).
    let model = crate::reduce::gplvm::FittedGplvm::at_parameters(
        saved.y.clone(),
        vec![0.0; p],
        saved.params.clone(),
        (saved.lamda.clone(), saved.labels.clone()),
        (faer::Mat::identity(p, p), p, 1),
    )?;
    let mut points = Vec::with_capacity(k);
    let (mut worst_same, mut worst_distance, mut worst_gain) = (0.0f64, 0.0f64, f64::INFINITY);
    for i in 0..k {
        let y = &y_new[i * p..(i + 1) * p];
        let (gm, gv) = (
            &gpy_mean[i * q..(i + 1) * q],
            &gpy_variance[i * q..(i + 1) * q],
        );
        let at_gpy = model.new_point_bound_at(y, gm, gv).ok_or_else(|| {
            anyhow::Error::msg("the model at the saved parameters cannot be evaluated")
        })?;
        let ours = model.infer(y).ok_or_else(|| {
            anyhow::Error::msg("the model at the saved parameters cannot be evaluated")
        })?;
        let distance = ours
            .mean
            .iter()
            .zip(gm)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        let same = (at_gpy - gpy_bound[i]).abs() / gpy_bound[i].abs().max(1e-300);
        worst_same = worst_same.max(same);
        worst_distance = worst_distance.max(distance);
        worst_gain = worst_gain.min(ours.bound - gpy_bound[i]);
        points.push(serde_json::json!({
            "gpy_bound": gpy_bound[i],
            "ours_at_gpy_optimum": at_gpy,
            "ours_bound": ours.bound,
            "mean_distance": distance,
        }));
    }
    let means = &saved.params.mean;
    let rms = (means.iter().map(|v| v * v).sum::<f64>() / means.len().max(1) as f64).sqrt();
    let json = serde_json::json!({
        "points": points,
        "training_mean_rms": rms,
        "max_relative_difference_at_gpy_optimum": worst_same,
        "max_mean_distance": worst_distance,
        "min_ours_minus_gpy_bound": worst_gain,
    });
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}
