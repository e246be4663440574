//! `evaluate-npz --gplvm-params`: our DP-Bayesian GPLVM objective at parameters saved by the
//! GPy peer (`../shared/peer/gplvm_peer.py --save-params`), beside GPy's own value; and
//! `bench gplvm`.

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

/// What `bench gplvm` fits.
pub struct GplvmBench<'a> {
    pub db: &'a Path,
    pub primitive: &'a str,
    pub dims: &'a [usize],
    pub max_iterations: usize,
    pub init: crate::reduce::gplvm::GplvmInit,
    /// Also run GPy's peer with this evaluation budget.
    pub peer_max_iterations: Option<usize>,
}

/// Fits the GPLVM at every dims and prints its objective, cost and training errors beside
/// FPCA's and the mean clip's (a fit whose feature error is above half the mean clip's has
/// collapsed towards the mean); then, with the peer, GPy's fit of the same clips.
pub fn bench_gplvm(bench: &GplvmBench) -> CliResult {
    let (db, _) = super::database::prepare(bench.db, &super::database::CacheArgs::default())?;
    let p = db.primitive(bench.primitive)?;
    let set = crate::reduce::FunctionalSet::from_primitive(p, None);
    let mean_clip = crate::analysis::mean_clip_errors(&set);
    println!(
        "{}: {} clips, K = {}, {} observed dims; start {}; one thread; every clip as the mean \
         clip: feature error {:.3}, joint error {:.3}",
        bench.primitive,
        set.len(),
        set.basis_size(),
        set.basis_size() * set.dims,
        bench.init.name(),
        mean_clip.feature_error,
        mean_clip.euclidean_error,
    );
    let settings = crate::reduce::gplvm::GplvmParams {
        max_iterations: bench.max_iterations,
        init: bench.init,
        ..Default::default()
    };
    // The k-means++ labels of the prior, timed on their own: the peer computes them before
    // its clock starts, so `seconds − labels` is the figure to compare with its `seconds`.
    let started = std::time::Instant::now();
    crate::reduce::gplvm::prior_labels(&set, settings.clusters, settings.seed)?;
    let labels = started.elapsed().as_secs_f64();
    println!("prior labels (k-means++, 10 starts): {labels:.3} s, included in `seconds`");
    println!(
        "{:>5} {:>16} {:>16} {:>6} {:>6} {:>9} {:>16} {:>8} {:>12} {:>13} {:>11} {:>10}",
        "dims",
        "objective_start",
        "objective",
        "iters",
        "evals",
        "seconds",
        "seconds−labels",
        "ms/eval",
        "joint_error",
        "feature_error",
        "fpca_joint",
        "collapsed"
    );
    let mut ours = Vec::new();
    for &q in bench.dims {
        let fitted =
            crate::reduce::gplvm::fit_gplvm(&set, q, &settings, &crate::progress::NoProgress)?;
        let errors = crate::analysis::gplvm_training_errors(&set, &fitted);
        let fpca = crate::reduce::ReductionParams::new(crate::reduce::Method::Fpca, q)
            .fit(&set, &crate::progress::NoProgress)?;
        let fpca = crate::analysis::reconstruction_errors(&set, &fpca);
        ours.push((q, fitted.objective, fitted.seconds, fitted.evaluations));
        println!(
            "{q:>5} {:>16.3} {:>16.3} {:>6} {:>6} {:>9.2} {:>16.2} {:>8.2} {:>12.3} {:>13.3} {:>11.3} {:>10}",
            fitted.objective_initial,
            fitted.objective,
            fitted.iterations,
            fitted.evaluations,
            fitted.seconds,
            (fitted.seconds - labels).max(0.0),
            1000.0 * fitted.seconds / fitted.evaluations.max(1) as f64,
            errors.euclidean_error,
            errors.feature_error,
            fpca.euclidean_error,
            if errors.feature_error > 0.5 * mean_clip.feature_error {
                "yes"
            } else {
                "no"
            },
        );
    }
    if let Some(peer_budget) = bench.peer_max_iterations {
        let npz = std::env::temp_dir().join(format!(
            "motion-atlas-bench-gplvm-{}-{}.npz",
            std::process::id(),
            bench.primitive
        ));
        crate::database::write_npz(p, &npz)?;
        let peer = PeerRun {
            npz: &npz,
            basis: set.basis_size(),
            init: bench.init,
            max_iterations: peer_budget,
        };
        let compared = side_by_side_with_gpy(&peer, &ours, labels);
        let _ = std::fs::remove_file(&npz);
        compared?;
    }
    Ok(())
}

/// One run of GPy's peer.
struct PeerRun<'a> {
    npz: &'a Path,
    basis: usize,
    init: crate::reduce::gplvm::GplvmInit,
    max_iterations: usize,
}

/// Runs GPy's peer at the dims of `ours` ((dims, objective, seconds, evaluations) per row)
/// from the same start, one BLAS thread, and prints both side by side.
fn side_by_side_with_gpy(
    peer: &PeerRun,
    ours: &[(usize, f64, f64, usize)],
    labels: f64,
) -> CliResult {
    let PeerRun {
        npz,
        basis,
        init,
        max_iterations,
    } = *peer;
    let python = std::env::var_os("MOTION_ATLAS_PYTHON").unwrap_or_else(|| "python3".into());
    let script = std::env::var_os("MOTION_ATLAS_GPLVM_PEER")
        .unwrap_or_else(|| "../shared/peer/gplvm_peer.py".into());
    let dims: Vec<String> = ours.iter().map(|r| r.0.to_string()).collect();
    println!(
        "GPy peer ({}), same clips, dims {} and start ({}), {max_iterations} evaluations at most, OMP/OPENBLAS/MKL threads = 1:",
        Path::new(&script).display(),
        dims.join(","),
        init.name()
    );
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(npz)
        .args(["--basis", &basis.to_string(), "--dims", &dims.join(",")])
        .args(["--maxiter", &max_iterations.to_string()])
        .args(["--init", init.name()])
        .envs(["OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"].map(|v| (v, "1")))
        .output()
        .map_err(|e| anyhow::anyhow!("{}: {e}", Path::new(&python).display()))?;
    if !out.status.success() {
        return Err(anyhow::anyhow!(
            "the GPy peer failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let json: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let runs = json["gplvm"]
        .as_array()
        .ok_or_else(|| anyhow::Error::msg("the GPy peer printed no `gplvm` runs"))?;
    println!(
        "{:>5} {:>16} {:>16} {:>10} {:>8} {:>8} {:>12} {:>9}",
        "dims", "ours", "GPy", "ours−GPy", "ours s", "GPy s", "GPy evals", "speed-up"
    );
    for (&(q, f, seconds, _), run) in ours.iter().zip(runs) {
        let gpy = run["objective"].as_f64().unwrap_or(f64::NAN);
        let gpy_seconds = run["seconds"].as_f64().unwrap_or(f64::NAN);
        // The peer computes its labels before its clock starts; so does this comparison.
        let ours_seconds = (seconds - labels).max(1e-9);
        println!(
            "{q:>5} {f:>16.3} {gpy:>16.3} {:>10.3} {ours_seconds:>8.2} {gpy_seconds:>8.2} {:>12} {:>8.1}×",
            f - gpy,
            run["iterations"],
            gpy_seconds / ours_seconds
        );
    }
    Ok(())
}
