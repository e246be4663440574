//! `bench gplvm`: DP-Bayesian GPLVM fits (the paper's baseline) per dims, beside FPCA's and
//! the mean clip's errors, and optionally GPy's peer on the same clips.

use std::path::Path;

use crate::cli::CliResult;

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
    let (db, _) =
        crate::cli::database::prepare(bench.db, &crate::cli::database::CacheArgs::default())?;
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
