//! The `evaluate`, `evaluate-npz`, `build` and bench commands: their files, output and refused
//! arguments.

use super::*;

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
        Some("method,weights,dims,split,feature_error,euclidean_error,seconds")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3 * 2 * 2);
    for r in &rows {
        assert!(["fpca", "nfpca", "sfpca"].contains(&r[0]) && ["train", "test"].contains(&r[3]));
        let weights = if r[0] == "sfpca" { "optimum" } else { "fixed" };
        assert_eq!(r[1], weights, "{r:?}");
        assert!(r[4..].iter().all(|v| v.parse::<f64>().unwrap().is_finite()));
    }
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sfpca = json["sfpca"].as_array().unwrap();
    assert_eq!(sfpca.len(), 2);
    for row in sfpca {
        assert!(row["objective"].as_f64().unwrap() <= row["objective_initial"].as_f64().unwrap());
        assert!(row["iterations"].as_u64().unwrap() >= 1);
        assert_eq!(row["weights"], "optimum");
    }
    assert_eq!(json["fpca"][0]["weights"], "fixed");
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
        Some("method,weights,dims,split,fold,feature_error,euclidean_error")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3 * 3 * 2);
    for r in &rows {
        assert_eq!(r.len(), 7);
        assert_eq!(r[4], "0", "a single split is fold 0");
        assert!(r[5].parse::<f64>().unwrap() > 0.0 && r[6].parse::<f64>().unwrap() > 0.0);
    }
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (1200, 900));
    // Not a blank canvas: curves in several colours.
    let rgb = image.to_rgb8();
    let coloured = rgb.pixels().filter(|p| p[0].abs_diff(p[2]) > 60).count();
    assert!(coloured > 500, "{coloured} coloured pixels");
}

#[test]
fn evaluate_with_folds_writes_one_row_per_fold_and_prints_mean_and_sd() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cv.csv");
    let reach = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-reach.toml");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .arg("evaluate")
            .arg(&reach)
            .args(["--primitive", "reach_rightHand", "--dims", "2,4"])
            .args(["--max-iterations", "15", "--no-cache"])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&[
        "--folds",
        "4",
        "--methods",
        "fpca,sfpca,pca",
        "--sfpca-select",
        "best",
    ]);
    let out = {
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        stdout
    };
    assert!(out.contains(" ± "), "{out}");
    assert!(out.contains("(mean ± sd over 4 folds)"), "{out}");
    assert!(out.contains("sfpca-best"), "{out}");
    let out = run(&["--folds", "4", "--csv", csv.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    // 3 methods × 2 dims × 2 splits × 4 folds, no aggregate rows.
    assert_eq!(rows.len(), 3 * 2 * 2 * 4);
    for fold in 0..4 {
        let f = fold.to_string();
        assert_eq!(rows.iter().filter(|r| r[4] == f).count(), 12);
    }
    // --folds with an explicit --test-fraction is an error.
    let out = run(&["--folds", "4", "--test-fraction", "0.2"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--folds and --test-fraction"), "{stderr}");
}

/// `bench bounded-fits --factr` refuses a tolerance L-BFGS-B cannot use, with the value and
/// what was expected, before reading the database; a word is clap's error.
#[test]
fn bounded_fits_refuses_a_bad_factr() {
    for (bad, expected) in [
        ("-1", "--factr -1: expected positive finite values"),
        ("0", "--factr 0: expected positive finite values"),
        ("NaN", "--factr NaN: expected positive finite values"),
        ("abc", "invalid value 'abc'"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .args([
                "bench",
                "bounded-fits",
                "no-such-db.toml",
                "--primitive",
                "walk",
            ])
            .args(["--sfpca-only", "--weight-clips", "500", "--factr"])
            .arg(format!("1e7,{bad}"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains(expected) && !stderr.contains("panicked"),
            "{bad}: {stderr}"
        );
    }
}

#[test]
fn sfpca_robustness_refuses_an_unknown_fit() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["bench", "sfpca-robustness", "no-such-db.toml"])
        .args(["--fits", "default,best"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && stderr.contains("invalid value 'best' for '--fits <FITS>'")
            && stderr.contains("possible values: single, default, both, study, oracle")
            && !stderr.contains("panicked"),
        "{stderr}"
    );
}

/// `build --sfpca-start` fits with the chosen start and keeps it in the model's settings (no
/// flag: `default`); the oracle's six full runs cost more evaluations than the single start.
#[test]
fn build_keeps_the_sfpca_start_in_the_model() {
    use motion_atlas::reduce::{MethodParams, SfpcaStart};
    let Some(_) = common::shared_dir() else {
        return;
    };
    let reach = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-reach.toml");
    let fitted = |extra: &[&str]| {
        let tmp = tempfile::tempdir().unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .args(["build", "--no-cache", "--method", "sfpca", "--dims", "3"])
            .args(["--primitive", "reach_rightHand"])
            .args(extra)
            .arg("--out")
            .arg(tmp.path())
            .arg(&reach)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let model =
            motion_atlas::stats::load_model(&tmp.path().join("reach_rightHand.mamodel")).unwrap();
        let MethodParams::Sfpca(s) = model.params.reduction.method else {
            panic!("{:?}", model.params.reduction.method);
        };
        let evaluations = model.reduction.sfpca_report().unwrap().evaluations;
        (s.start, evaluations)
    };
    assert_eq!(fitted(&[]).0, SfpcaStart::Default, "the default");
    let (oracle, oracle_evaluations) = fitted(&["--sfpca-start", "oracle"]);
    assert_eq!(oracle, SfpcaStart::Oracle);
    let (single, single_evaluations) = fitted(&["--sfpca-start", "single"]);
    assert_eq!(single, SfpcaStart::Single);
    assert!(
        oracle_evaluations > single_evaluations,
        "the oracle's evaluations: {oracle_evaluations} against {single_evaluations}"
    );
}

/// The start flags `--sfpca-start` replaced are refused by every fitting command before any
/// work, and the error names what to write instead.
#[test]
fn the_replaced_sfpca_flags_name_sfpca_start() {
    let cases: [(&[&str], &str); 7] = [
        (&["--sfpca-both-starts"], "`--sfpca-start both`"),
        (&["--sfpca-single-start"], "`--sfpca-start single`"),
        (&["--sfpca-continue"], "`--sfpca-start default`"),
        (&["--sfpca-screen"], "bench sfpca-robustness --study-"),
        (&["--sfpca-steps", "log"], "bench sfpca-robustness --study-"),
        (
            &["--sfpca-subsets", "two"],
            "bench sfpca-robustness --study-",
        ),
        (
            &["--sfpca-both-ends-within=0.1"],
            "bench sfpca-robustness --study-",
        ),
    ];
    let commands: [&[&str]; 5] = [
        &["build", "db.toml", "--out", "unused"],
        &["evaluate", "db.toml"],
        &["evaluate-npz", "clips.npz"],
        &["latent", "db.toml"],
        &["bench", "paper-scale"],
    ];
    for (flag, says) in cases {
        for command in commands {
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
                .args(command)
                .args(flag)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{command:?} {flag:?}: {stderr}");
            assert!(
                stderr.contains(flag[0].split('=').next().unwrap())
                    && stderr.contains("--sfpca-start")
                    && stderr.contains(says),
                "{command:?} {flag:?}: {stderr}"
            );
        }
    }
    // A start that does not exist is refused with the ones that do.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args([
            "build",
            "db.toml",
            "--out",
            "unused",
            "--sfpca-start",
            "twice",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("default, single, both, oracle"),
        "{stderr}"
    );
}

/// `bench sfpca-robustness`'s study flags are checked before any work: a study part that does
/// nothing and a subset size that is no number are refused with the reason.
#[test]
fn sfpca_robustness_refuses_a_study_that_does_nothing() {
    let run = |flags: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .args([
                "bench",
                "sfpca-robustness",
                "no-such-db.toml",
                "--fits",
                "study",
            ])
            .args(flags)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{flags:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let keep = run(&["--study-keep", "0"]);
    assert!(keep.contains("keeps no end point"), "{keep}");
    let subsets = run(&["--study-subsets", "two"]);
    assert!(subsets.contains("fewer clips than the fit's"), "{subsets}");
    let clips = run(&["--study-clips", "many"]);
    assert!(
        clips.contains("expected a number of clips or `all`"),
        "{clips}"
    );
    for stderr in [keep, subsets, clips] {
        assert!(
            !stderr.contains("panicked") && !stderr.contains("no-such-db"),
            "{stderr}"
        );
    }
}
