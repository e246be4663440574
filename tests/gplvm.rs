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
