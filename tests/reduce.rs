//! FPCA, normalized FPCA and SFPCA on real primitives: the analytic SFPCA gradient against
//! central differences, the paper's orderings of the errors, and degenerate input.

mod common;

use std::path::PathBuf;

use motion_atlas::analysis::reconstruction_errors;
use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
use motion_atlas::reduce::{
    FunctionalSet, Method, ReduceError, Reduction, SfpcaParams, fit_sfpca, sfpca_objective,
};

fn primitive_set(toml: &str, name: &str) -> FunctionalSet {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(toml);
    let config = DatabaseConfig::from_path(&path).unwrap();
    let db = build_database(&config, &NoProgress).unwrap();
    FunctionalSet::from_primitive(db.primitive(name).unwrap(), None)
}

#[test]
fn analytic_gradient_matches_central_differences_on_real_data() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-walk.toml", "walk_leftStance");
    let d = set.dims;
    for dims in [3, 8] {
        let objective = sfpca_objective(&set, dims);
        // A generic point: weights between 0.5 and 2.
        let w: Vec<f64> = (0..d)
            .map(|i| 0.5 + 1.5 * ((i * 37 % 17) as f64 / 16.0))
            .collect();
        let (_, g) = objective.evaluate(&w, true).unwrap();
        let g = g.unwrap();
        let mut worst: f64 = 0.0;
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        for i in (0..d).step_by(5).chain([0, 1, 2, d - 1]) {
            let h = 1e-5 * w[i];
            let mut wp = w.clone();
            wp[i] += h;
            let mut wm = w.clone();
            wm[i] -= h;
            let fd = (objective.evaluate(&wp, false).unwrap().0
                - objective.evaluate(&wm, false).unwrap().0)
                / (2.0 * h);
            let rel = (fd - g[i]).abs() / norm.max(1e-300);
            worst = worst.max(rel);
        }
        assert!(worst < 1e-5, "dims {dims}: relative gradient error {worst}");
    }
}

/// Mean squared joint distance (the eq. 7 objective) of a fitted model on its training set.
fn squared_joint_error(set: &FunctionalSet, model: &Reduction) -> f64 {
    sfpca_objective(set, model.dims())
        .evaluate(&model.weights, false)
        .unwrap()
        .0
}

#[test]
fn sfpca_wins_in_joint_space_fpca_in_feature_space() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    for (toml, name) in [
        ("bandai-walk.toml", "walk_leftStance"),
        ("bandai-reach.toml", "reach_rightHand"),
    ] {
        let set = primitive_set(toml, name);
        let mut previous_fpca = f64::INFINITY;
        for dims in [1, 2, 5, 10] {
            let fpca_model = Reduction::fit(&set, Method::Fpca, dims).unwrap();
            let nfpca_model = Reduction::fit(&set, Method::Nfpca, dims).unwrap();
            let mut params = SfpcaParams::new(dims);
            params.max_iterations = 60;
            let (sfpca_model, report) = fit_sfpca(&set, &params, |_, _| true).unwrap();
            assert!(report.objective <= report.objective_initial);
            // SFPCA's own objective (eq. 7, the mean squared joint distance) is the lowest at
            // every dims when the optimum is kept.
            let sq =
                [&fpca_model, &nfpca_model, &sfpca_model].map(|m| squared_joint_error(&set, m));
            if report.chosen == "optimum" {
                assert!(
                    sq[2] <= sq[0] && sq[2] <= sq[1],
                    "{name} dims {dims}: squared joint errors {sq:?}"
                );
            }
            let [fpca, nfpca, sfpca] =
                [&fpca_model, &nfpca_model, &sfpca_model].map(|m| reconstruction_errors(&set, m));
            // The reported mean distance (euclidean_error) is the lowest at every dims: where the
            // eq. 7 optimum costs mean distance (walk, 1–2 dims) the start weights are kept.
            assert!(
                sfpca.euclidean_error <= fpca.euclidean_error
                    && sfpca.euclidean_error <= nfpca.euclidean_error,
                "{name} dims {dims}: sfpca {sfpca:?} fpca {fpca:?} nfpca {nfpca:?} ({})",
                report.chosen
            );
            assert!(
                fpca.feature_error <= nfpca.feature_error
                    && fpca.feature_error <= sfpca.feature_error + 1e-12,
                "{name} dims {dims}: fpca {fpca:?} nfpca {nfpca:?} sfpca {sfpca:?}"
            );
            assert!(
                fpca.euclidean_error < previous_fpca,
                "{name}: FPCA error must fall with dims"
            );
            previous_fpca = fpca.euclidean_error;
        }
    }
}

#[test]
fn full_rank_reconstruction_is_exact_and_degenerate_input_errs() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let n = set.len();
    let full = Reduction::fit(&set, Method::Fpca, n - 1).unwrap();
    let e = reconstruction_errors(&set, &full);
    assert!(e.euclidean_error < 1e-8 && e.feature_error < 1e-8, "{e:?}");
    assert!(matches!(
        Reduction::fit(&set, Method::Fpca, n),
        Err(ReduceError::TooManyDims { .. })
    ));
    let one = set.subset(&[0]);
    assert!(matches!(
        Reduction::fit(&one, Method::Fpca, 1),
        Err(ReduceError::TooFewClips(1))
    ));
    // Projection and back-projection are inverse on the latent space.
    let m = Reduction::fit(&set, Method::Nfpca, 5).unwrap();
    let s = m.project(set.clip(3));
    let s2 = m.project(&m.back_project(&s));
    for (a, b) in s.iter().zip(&s2) {
        assert!((a - b).abs() < 1e-9 * (1.0 + a.abs()));
    }
    assert!(
        m.explained_variance_ratio()
            .iter()
            .all(|r| r.is_finite() && *r > 0.0)
    );
}

#[test]
fn evaluate_npz_writes_the_documented_csv_and_json() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-reach.toml");
    let db = build_database(&DatabaseConfig::from_path(&path).unwrap(), &NoProgress).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let npz = dir.path().join("reach.npz");
    motion_atlas::database::write_npz(db.primitive("reach_rightHand").unwrap(), &npz).unwrap();
    let csv = dir.path().join("out.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("evaluate-npz")
        .arg(&npz)
        .args([
            "--basis",
            "8",
            "--dims",
            "1,3",
            "--test-fraction",
            "0.25",
            "--seed",
            "7",
            "--max-iterations",
            "20",
            "--json",
            "--csv",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("method,dims,split,feature_error,euclidean_error,seconds")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3 * 2 * 2);
    for r in &rows {
        assert!(["fpca", "nfpca", "sfpca"].contains(&r[0]) && ["train", "test"].contains(&r[2]));
        assert!(r[3..].iter().all(|v| v.parse::<f64>().unwrap().is_finite()));
    }
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sfpca = json["sfpca"].as_array().unwrap();
    assert_eq!(sfpca.len(), 2);
    for row in sfpca {
        assert!(row["objective"].as_f64().unwrap() <= row["objective_initial"].as_f64().unwrap());
        assert!(row["iterations"].as_u64().unwrap() >= 1);
    }
}

#[test]
fn evaluate_writes_fig3_csv_and_plot() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (csv, png) = (dir.path().join("fig3.csv"), dir.path().join("fig3.png"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("evaluate")
        .arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-reach.toml"))
        .args(["--primitive", "reach_rightHand", "--dims", "1..3,40"])
        .args([
            "--test-fraction",
            "0.2",
            "--seed",
            "3",
            "--max-iterations",
            "20",
        ])
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&png)
        .arg("--no-cache")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // 24 clips, 19 train: 40 dims is skipped with a note.
    assert!(stderr.contains("skipping dims [40]"), "{stderr}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("method,dims,split,feature_error,euclidean_error")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3 * 3 * 2);
    for r in &rows {
        assert_eq!(r.len(), 5);
        assert!(r[3].parse::<f64>().unwrap() > 0.0 && r[4].parse::<f64>().unwrap() > 0.0);
    }
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (1200, 900));
    // Not a blank canvas: curves in several colours.
    let rgb = image.to_rgb8();
    let coloured = rgb.pixels().filter(|p| p[0].abs_diff(p[2]) > 60).count();
    assert!(coloured > 500, "{coloured} coloured pixels");
}

#[test]
fn sfpca_can_be_cancelled_from_its_callback() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let mut calls = 0;
    let result = fit_sfpca(&set, &SfpcaParams::new(5), |_, _| {
        calls += 1;
        calls < 3
    });
    assert!(
        matches!(result, Err(motion_atlas::reduce::ReduceError::Cancelled)),
        "{result:?}"
    );
    assert_eq!(calls, 3, "the optimizer stops at the first refusal");
}
