//! The DP-Bayesian GPLVM: the same objective as GPy at GPy's parameters, fits that improve it,
//! the common reduction interface, and clear errors on degenerate input.

mod common;

use std::path::{Path, PathBuf};

use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
use motion_atlas::reduce::{FunctionalSet, Method, MethodParams, ReductionParams};

fn demo_set(primitive: usize) -> (FunctionalSet, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gplvm-demo");
    let toml = motion_atlas::demo::write_demo_database(&dir).unwrap();
    let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
    (
        FunctionalSet::from_primitive(&db.primitives[primitive], None),
        toml,
    )
}

/// The demo reach exported as `.npz` and the GPy peer's fit of it at 2 dims (40
/// evaluations) with its parameters saved: (temporary folder, npz, saved parameters).
/// `None` only where no Python with GPy is found outside CI.
fn gpy_fit_of_the_demo_reach() -> Option<(tempfile::TempDir, PathBuf, PathBuf)> {
    let (set, toml) = demo_set(2);
    let tmp = tempfile::tempdir().unwrap();
    let npz = tmp.path().join("reach.npz");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args([
            "export-npz",
            "--no-cache",
            "--primitive",
            "reach_rightHand",
            "--out",
        ])
        .arg(&npz)
        .arg(&toml)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let prefix = tmp.path().join("gpy_");
    let basis = set.basis_size().to_string();
    let args: Vec<std::ffi::OsString> = vec![
        npz.clone().into(),
        "--basis".into(),
        basis.into(),
        "--dims".into(),
        "2".into(),
        "--maxiter".into(),
        "40".into(),
        "--save-params".into(),
        prefix.clone().into(),
    ];
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    common::run_python_check("gplvm_saved.py", &refs, &["GPy", "sklearn"])?;
    let saved = tmp.path().join("gpy_2.npz");
    Some((tmp, npz, saved))
}

/// `motion-atlas evaluate-npz NPZ --basis 6 --gplvm-params SAVED [EXTRA...]` as JSON.
fn evaluate_at_saved(npz: &Path, saved: &Path, extra: &[&std::ffi::OsStr]) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("evaluate-npz")
        .arg(npz)
        .args(["--basis", "6", "--gplvm-params"])
        .arg(saved)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn our_objective_equals_gpys_at_the_parameters_gpy_saved() {
    let Some((_tmp, npz, saved)) = gpy_fit_of_the_demo_reach() else {
        return;
    };
    let json = evaluate_at_saved(&npz, &saved, &[]);
    let rel = json["relative_difference"].as_f64().unwrap();
    assert!(
        rel < 1e-6,
        "ours {} vs GPy {}: {rel:e}",
        json["ours"],
        json["gpy"]
    );
}

/// Our projection of new clips against GPy's `infer_newX` on the same model (GPy's saved
/// parameters): the new point's bound is the same function, and both optimizations end at
/// the same q(x*).
#[test]
fn our_projection_of_new_clips_matches_gpys_infer_newx() {
    let Some((tmp, npz, saved)) = gpy_fit_of_the_demo_reach() else {
        return;
    };
    let new = tmp.path().join("new.npz");
    let args = [saved.as_os_str(), new.as_os_str()];
    common::run_python_check("gplvm_infer.py", &args, &["GPy"]).unwrap();
    let json = evaluate_at_saved(&npz, &saved, &["--infer-new".as_ref(), new.as_os_str()]);
    let same = json["max_relative_difference_at_gpy_optimum"]
        .as_f64()
        .unwrap();
    assert!(same < 1e-7, "our bound at GPy's optimum differs: {json:#}");
    let distance = json["max_mean_distance"].as_f64().unwrap();
    let scale = json["training_mean_rms"].as_f64().unwrap();
    assert!(
        distance < 1e-3 * scale,
        "the optima's means differ by {distance} (latent RMS {scale}): {json:#}"
    );
    // Bad new-point files are clear errors naming the file: not an npz, and an npz without
    // the new observations (the saved parameters themselves).
    let garbage = tmp.path().join("garbage.npz");
    std::fs::write(&garbage, b"not a zip archive").unwrap();
    for (bad, expected) in [(&garbage, "garbage.npz"), (&saved, "Y_new")] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .arg("evaluate-npz")
            .arg(&npz)
            .args(["--basis", "6", "--gplvm-params"])
            .arg(&saved)
            .arg("--infer-new")
            .arg(bad)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains(expected) && !stderr.contains("panicked"),
            "{}: {stderr}",
            bad.display()
        );
    }
    for point in json["points"].as_array().unwrap() {
        let (ours, gpy) = (
            point["ours_bound"].as_f64().unwrap(),
            point["gpy_bound"].as_f64().unwrap(),
        );
        assert!(
            ours >= gpy - 1e-6 * gpy.abs(),
            "our optimum is worse than GPy's: {json:#}"
        );
    }
}

#[test]
fn a_fit_improves_the_objective_and_reconstructs_through_the_common_interface() {
    let (set, _) = demo_set(2);
    let params = ReductionParams {
        method: MethodParams::Gplvm(motion_atlas::reduce::gplvm::GplvmParams {
            max_iterations: 150,
            ..Default::default()
        }),
        dims: 2,
    };
    let fitted = params.fit(&set, &NoProgress).unwrap();
    assert_eq!(fitted.method(), Method::Gplvm);
    assert_eq!(fitted.name(), "gplvm");
    assert_eq!(fitted.weight_source().name(), "none");
    assert_eq!(fitted.dims(), 2);
    let g = fitted.gplvm().unwrap();
    assert!(
        g.objective < g.objective_initial,
        "{} → {}",
        g.objective_initial,
        g.objective
    );
    // Training clips project to their latent means; their reconstruction beats the mean clip.
    let n = set.len();
    let k_d = set.basis_size() * set.dims;
    let mut mean = vec![0.0; k_d];
    for i in 0..n {
        for (m, v) in mean.iter_mut().zip(set.clip(i)) {
            *m += v / n as f64;
        }
    }
    let (mut rec_err, mut mean_err) = (0.0, 0.0);
    for i in 0..n {
        let z = fitted.project(set.clip(i));
        assert_eq!(z, g.params.mean[i * 2..i * 2 + 2]);
        let c = fitted.back_project(&z);
        rec_err += c
            .iter()
            .zip(set.clip(i))
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>();
        mean_err += mean
            .iter()
            .zip(set.clip(i))
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>();
    }
    assert!(
        rec_err < 0.5 * mean_err,
        "{rec_err} vs the mean clip's {mean_err}"
    );
    // A held-out clip (a training clip, slightly changed) projects by optimization.
    let mut other = set.clip(0).to_vec();
    other[0] += 0.5;
    let z = fitted.project(&other);
    assert!(z.iter().all(|v| v.is_finite()));
    // The model file round trip keeps it.
    assert!(fitted.validate(set.basis_size(), set.dims).is_ok());
}

#[test]
fn degenerate_input_is_a_clear_error_not_nan() {
    let (set, _) = demo_set(2);
    let params = |dims| ReductionParams::new(Method::Gplvm, dims);
    let err = params(set.len()).fit(&set, &NoProgress).unwrap_err();
    assert!(err.to_string().contains("dims"), "{err}");
    let constant = set.subset(&[0; 6]);
    let err = params(2).fit(&constant, &NoProgress).unwrap_err();
    assert!(err.to_string().contains("identical"), "{err}");
}

#[test]
fn the_standardized_start_has_unit_scores_and_gpys_lengthscales() {
    use motion_atlas::reduce::gplvm::{GplvmInit, initial_parameters};
    // Centred data with decreasing spread per direction (scales 30, 10, 3 plus noise).
    let (n, p, q) = (40, 6, 3);
    let mut y = vec![0.0; n * p];
    let mut state = 1u64;
    let mut noise = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for i in 0..n {
        for (j, scale) in [30.0, 10.0, 3.0, 0.3, 0.2, 0.1].iter().enumerate() {
            y[i * p + j] = scale * noise();
        }
    }
    for j in 0..p {
        let m = (0..n).map(|i| y[i * p + j]).sum::<f64>() / n as f64;
        (0..n).for_each(|i| y[i * p + j] -= m);
    }
    let raw = initial_parameters(&y, (n, p), q, 10, 0, GplvmInit::Raw).unwrap();
    let std = initial_parameters(&y, (n, p), q, 10, 0, GplvmInit::Standardized).unwrap();
    assert_eq!(raw.lengthscale, vec![1.0; q]);
    let column = |x: &[f64], k: usize| (0..n).map(|i| x[i * q + k]).collect::<Vec<_>>();
    for k in 0..q {
        let c = column(&std.mean, k);
        let mean = c.iter().sum::<f64>() / n as f64;
        let var = c.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-12,
            "{k}: {mean} {var}"
        );
        // GPy: lengthscale = largest variance fraction / this one = (raw sd₀ / raw sd_k)².
        let r = column(&raw.mean, k);
        let r0 = column(&raw.mean, 0);
        let sd = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let expected = (sd(&r0) / sd(&r)).powi(2);
        assert!(
            (std.lengthscale[k] - expected).abs() < 1e-9 * expected,
            "{k}: {} vs {expected}",
            std.lengthscale[k]
        );
    }
    assert!(std.lengthscale[0] == 1.0 && std.lengthscale[2] > std.lengthscale[1]);
    // The inducing inputs are latent means of training clips, in the same (standardized) units.
    let z0 = &std.inducing[..q];
    assert!((0..n).any(|i| &std.mean[i * q..(i + 1) * q] == z0));
}

/// The Bandai dataset-1 walks in every direction (forward, left, right; 45 left-stance steps,
/// K = 8): from the raw FPCA scores the fit slid to the mean clip (12.5 cm at dims 5); from
/// GPy's own start it reconstructs its training clips at least as well as FPCA at every dims.
#[test]
fn the_gplvm_does_not_collapse_to_the_mean_on_walks_in_every_direction() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let glob = shared.join("mocap/bandai-namco/dataset-1/data/dataset-1_walk*.bvh");
    let toml = tmp.path().join("walks.toml");
    std::fs::write(
        &toml,
        format!(
            "name = \"dataset-1-walks\"\n\n[[primitive]]\nname = \"walk_leftStance\"\n\
             files = [\"{}\"]\nrule = \"steps\"\nside = \"left\"\nbasis = 8\n",
            glob.display()
        ),
    )
    .unwrap();
    let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
    let set = FunctionalSet::from_primitive(&db.primitives[0], None);
    assert!(set.len() >= 40, "{} steps", set.len());
    let mean = motion_atlas::analysis::mean_clip_errors(&set);
    for dims in [2, 5, 10] {
        let fitted =
            motion_atlas::reduce::gplvm::fit_gplvm(&set, dims, &Default::default(), &NoProgress)
                .unwrap();
        let ours = motion_atlas::analysis::gplvm_training_errors(&set, &fitted);
        let fpca = ReductionParams::new(Method::Fpca, dims)
            .fit(&set, &NoProgress)
            .unwrap();
        let fpca = motion_atlas::analysis::reconstruction_errors(&set, &fpca);
        eprintln!(
            "dims {dims}: GPLVM joint {:.3} feature {:.3}; FPCA joint {:.3}; mean clip joint {:.3} feature {:.3}",
            ours.euclidean_error,
            ours.feature_error,
            fpca.euclidean_error,
            mean.euclidean_error,
            mean.feature_error
        );
        assert!(
            ours.feature_error < 0.5 * mean.feature_error,
            "dims {dims}: collapsed towards the mean: feature error {} against the mean clip's {}",
            ours.feature_error,
            mean.feature_error
        );
        assert!(
            ours.euclidean_error <= fpca.euclidean_error,
            "dims {dims}: GPLVM training joint error {} above FPCA's {}",
            ours.euclidean_error,
            fpca.euclidean_error
        );
    }
}
