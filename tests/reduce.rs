//! FPCA, normalized FPCA and SFPCA on real primitives: the analytic SFPCA gradient against
//! central differences, the paper's orderings of the errors, and degenerate input.

mod common;

use std::path::PathBuf;

use motion_atlas::analysis::{
    CurveParams, CurveSummary, Split, error_curves, kfold_splits, make_folds, max_dims,
    reconstruction_errors, summarize,
};
use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
use motion_atlas::progress::Progress;
use motion_atlas::reduce::{
    FittedReduction, FunctionalSet, Method, ReduceError, ReductionParams, SfpcaParams,
    SfpcaSelection, WeightSource, fit_sfpca_on, sfpca_objective,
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
fn squared_joint_error(set: &FunctionalSet, model: &FittedReduction) -> f64 {
    sfpca_objective(set, model.dims())
        .evaluate(model.weights().unwrap(), false)
        .unwrap()
        .0
}

fn fit(set: &FunctionalSet, method: Method, dims: usize) -> FittedReduction {
    ReductionParams::new(method, dims)
        .fit(set, &NoProgress)
        .unwrap()
}

#[test]
fn sfpca_is_the_eq7_optimum_and_its_report_matches_the_model() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    for (toml, name) in [
        ("bandai-walk.toml", "walk_leftStance"),
        ("bandai-reach.toml", "reach_rightHand"),
    ] {
        let set = primitive_set(toml, name);
        for dims in [1, 5] {
            let sfpca = fit(&set, Method::Sfpca, dims);
            let report = sfpca.sfpca_report().unwrap();
            // The default keeps the optimum: no selection by the reported error.
            assert_eq!(sfpca.weight_source(), WeightSource::Optimum);
            assert_eq!(report.kept, WeightSource::Optimum);
            assert_eq!(sfpca.name(), "sfpca");
            // The optimizer moved off its start point and the model is the one it reports.
            assert!(
                report.objective < report.objective_initial,
                "{name} dims {dims}: {report:?}"
            );
            assert_report_is_the_model(&set, &sfpca, dims, name);
        }
    }
}

/// The SFPCA report's objective is the model's eq. 7 error, and its initial objective that of
/// the start point it names (FPCA for all-ones weights, NFPCA for normalization), to 1e-9.
fn assert_report_is_the_model(
    set: &FunctionalSet,
    sfpca: &FittedReduction,
    dims: usize,
    name: &str,
) {
    let report = sfpca.sfpca_report().unwrap();
    let sq = squared_joint_error(set, sfpca);
    assert!(
        (sq - report.objective).abs() <= 1e-9 * report.objective,
        "{name} dims {dims}: model {sq}, report {}",
        report.objective
    );
    let start = match report.start {
        WeightSource::Ones => Method::Fpca,
        WeightSource::Normalization => Method::Nfpca,
        other => panic!("start point {other:?}"),
    };
    let initial = squared_joint_error(set, &fit(set, start, dims));
    assert!(
        (initial - report.objective_initial).abs() <= 1e-9 * initial,
        "{name} dims {dims}: start {initial}, report {}",
        report.objective_initial
    );
}

/// Weights fitted on a subset of the clips (what primitives above `WEIGHT_FIT_CLIPS` get):
/// with the bound at least the clips, the fit is the ordinary one; with a bound of a third of
/// them, the weights are fitted there (they differ), the report's objective is the
/// subset's, and on all clips the eq. 7 error stays within 10 % of the full fit's.
#[test]
fn sfpca_weights_fitted_on_a_subset_stay_close_to_the_full_fit() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-walk.toml", "walk_leftStance");
    let params = SfpcaParams::default();
    let dims = 5;
    let full =
        FittedReduction::Linear(fit_sfpca_on(&set, dims, &params, &NoProgress, set.len()).unwrap());
    assert_eq!(
        full.weights().unwrap(),
        fit(&set, Method::Sfpca, dims).weights().unwrap(),
        "no bound in effect: the ordinary fit"
    );
    let third = set.len() / 3;
    let bounded =
        FittedReduction::Linear(fit_sfpca_on(&set, dims, &params, &NoProgress, third).unwrap());
    assert_ne!(bounded.weights(), full.weights());
    let (e_full, e_bounded) = (
        squared_joint_error(&set, &full),
        squared_joint_error(&set, &bounded),
    );
    assert!(
        e_bounded <= 1.10 * e_full,
        "eq. 7 error on all clips: full fit {e_full}, fit on {third} clips {e_bounded}"
    );
    assert!(
        (bounded.sfpca_report().unwrap().objective - e_bounded).abs() > 1e-12 * e_bounded,
        "the report's objective is measured on the subset"
    );
}

/// `both_starts` runs L-BFGS-B from the all-ones and the normalization weights and keeps the
/// lower optimum: never above the single run from the better start, more iterations, and the
/// report names the start of the kept run, whose objective it gives.
#[test]
fn sfpca_from_both_starts_keeps_the_lower_optimum() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    // Cases where the other start wins (walk at 3 dims, reach at 2) and where it does not.
    let mut won = [0, 0];
    for (toml, name, dims) in [
        ("bandai-walk.toml", "walk_leftStance", 3),
        ("bandai-walk.toml", "walk_leftStance", 10),
        ("bandai-reach.toml", "reach_rightHand", 2),
    ] {
        let set = primitive_set(toml, name);
        let one =
            fit_sfpca_on(&set, dims, &SfpcaParams::default(), &NoProgress, set.len()).unwrap();
        let both_params = SfpcaParams {
            both_starts: true,
            ..SfpcaParams::default()
        };
        let both = fit_sfpca_on(&set, dims, &both_params, &NoProgress, set.len()).unwrap();
        let (r1, r2) = (
            one.sfpca_report().unwrap().clone(),
            both.sfpca_report().unwrap().clone(),
        );
        assert!(
            r2.objective <= r1.objective,
            "{name}: {r2:?} against {r1:?}"
        );
        assert!(r2.iterations > r1.iterations, "{name}: two runs, {r2:?}");
        if r2.objective < r1.objective {
            assert_ne!(r2.start, r1.start, "{name}: the other start won");
            won[1] += 1;
        } else {
            won[0] += 1;
            assert_eq!(
                both.weights(),
                one.weights(),
                "{name}: the better start's run kept"
            );
        }
        assert_report_is_the_model(&set, &FittedReduction::Linear(both), dims, name);
    }
    // (Today 1 and 2.) Which optimum wins moves with the objective's last bits: should no
    // case exercise the other start, pick new cases.
    assert!(
        won[1] >= 1,
        "kept from the better start / the other one: {won:?}"
    );
}

/// The screened fit and the oracle (`bench sfpca-robustness`) are reproducible, report the
/// model they return, and the oracle, which runs both starts among others, ends no higher than
/// the default's run from the better start.
#[test]
fn screened_fits_and_the_oracle_are_reproducible_and_the_oracle_is_lowest() {
    use motion_atlas::reduce::{SfpcaScreening, fit_sfpca_oracle};
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let dims = 3;
    let screened = SfpcaParams {
        screening: Some(SfpcaScreening {
            clips: 12,
            iterations: 5,
            ..SfpcaScreening::default()
        }),
        ..SfpcaParams::default()
    };
    let a = fit_sfpca_on(&set, dims, &screened, &NoProgress, set.len()).unwrap();
    let b = fit_sfpca_on(&set, dims, &screened, &NoProgress, set.len()).unwrap();
    assert_eq!(a.weights(), b.weights(), "the same seed, the same fit");
    let one = fit_sfpca_on(&set, dims, &SfpcaParams::default(), &NoProgress, set.len()).unwrap();
    let (ra, r1) = (a.sfpca_report().unwrap(), one.sfpca_report().unwrap());
    assert!(
        ra.evaluations > 6 * 2,
        "the screening's evaluations are counted: {ra:?}"
    );
    assert!(ra.objective.is_finite() && ra.objective > 0.0, "{ra:?}");
    let same = |model: &FittedReduction| {
        let report = model.sfpca_report().unwrap();
        let sq = squared_joint_error(&set, model);
        assert!(
            (sq - report.objective).abs() <= 1e-9 * report.objective,
            "{sq} {report:?}"
        );
    };
    same(&FittedReduction::Linear(a));
    let oracle = fit_sfpca_oracle(&set, dims, &SfpcaParams::default(), set.len(), 4, 0).unwrap();
    let ro = oracle.sfpca_report().unwrap().clone();
    assert!(ro.objective <= r1.objective, "{ro:?} against {r1:?}");
    assert!(ro.evaluations > r1.evaluations, "six full runs: {ro:?}");
    same(&FittedReduction::Linear(oracle));
}

/// The continuation from fewer clips (`SfpcaScreening::continuation`, the default): on a set no
/// larger than its subset it has no cheaper stage and is the single run from the better start,
/// weight for weight; on a larger one (a 12-clip subset here) it ends no higher than where its
/// screening ended, its report names the winning start's objective, and it is reproducible.
#[test]
fn the_continuation_is_the_single_start_on_small_sets_and_reproducible() {
    use motion_atlas::reduce::SfpcaScreening;
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    assert!(
        set.len() <= SfpcaScreening::continuation().clips,
        "{}",
        set.len()
    );
    let dims = 3;
    let fit = |params: &SfpcaParams| fit_sfpca_on(&set, dims, params, &NoProgress, set.len());
    let single = SfpcaParams::default().with_single_start();
    let (c, one) = (fit(&SfpcaParams::default()).unwrap(), fit(&single).unwrap());
    assert_eq!(c.weights(), one.weights(), "the same single run");
    assert_eq!(
        c.sfpca_report().unwrap().objective,
        one.sfpca_report().unwrap().objective
    );
    // The continuation from a 12-clip subset, with 5 or no iterations on every clip after it.
    let on_subset = |full: usize| small_continuation(&set, dims, full, |_| {});
    let (a, again, stop) = (on_subset(5), on_subset(5), on_subset(0));
    assert_eq!(a.weights(), again.weights(), "the same seed, the same fit");
    let (ra, rs) = (a.sfpca_report().unwrap(), stop.sfpca_report().unwrap());
    assert!(ra.objective <= rs.objective, "{ra:?} against {rs:?}");
    assert!(ra.evaluations > rs.evaluations, "{ra:?} against {rs:?}");
    assert_report_is_the_model(&set, &FittedReduction::Linear(a), dims, "reach_rightHand");
    assert_report_is_the_model(
        &set,
        &FittedReduction::Linear(stop),
        dims,
        "reach_rightHand",
    );
}

/// The continuation ([`SfpcaScreening::continuation`], changed by `adjust`) from a 12-clip
/// subset of `set`, with at most `full` iterations on all of `set` after it.
fn small_continuation(
    set: &FunctionalSet,
    dims: usize,
    full: usize,
    adjust: impl FnOnce(&mut motion_atlas::reduce::SfpcaScreening),
) -> motion_atlas::reduce::Reduction {
    let mut screening = motion_atlas::reduce::SfpcaScreening {
        clips: 12,
        full_iterations: Some(full),
        ..motion_atlas::reduce::SfpcaScreening::continuation()
    };
    adjust(&mut screening);
    let params = SfpcaParams {
        screening: Some(screening),
        ..SfpcaParams::default()
    };
    fit_sfpca_on(set, dims, &params, &NoProgress, set.len()).unwrap()
}

/// Every weight of `fit`, a continuation stopped at its subset stage in log steps, lies within
/// a factor [`LOG_STEP_BOX`] of the start its report names (and at or above the lower bound).
fn assert_within_the_log_box_of_its_start(
    set: &FunctionalSet,
    fit: &motion_atlas::reduce::Reduction,
) {
    use motion_atlas::reduce::{LOG_STEP_BOX, normalization_weights};
    let start = match fit.sfpca_report().unwrap().start {
        WeightSource::Ones => vec![1.0; set.dims],
        WeightSource::Normalization => normalization_weights(set),
        other => panic!("a continuation starts from ones or normalization, not {other:?}"),
    };
    let lower = SfpcaParams::default().lower_bound;
    for (i, (&w, &w0)) in fit.weights().iter().zip(&start).enumerate() {
        let (low, high) = ((w0 / LOG_STEP_BOX).max(lower), w0 * LOG_STEP_BOX);
        assert!(
            w >= low * (1.0 - 1e-9) && w <= high * (1.0 + 1e-9),
            "weight {i}: {w} outside [{low}, {high}]"
        );
    }
}

/// A continuation in log steps ([`WeightSteps::Log`]) keeps every weight of its subset stage
/// within a factor [`LOG_STEP_BOX`] of the start it names, is reproducible, and is not the
/// continuation in linear steps; its report is its model.
#[test]
fn log_steps_stay_within_their_box_of_the_start() {
    use motion_atlas::reduce::WeightSteps;
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let dims = 3;
    let fit =
        |steps: WeightSteps, full: usize| small_continuation(&set, dims, full, |s| s.steps = steps);
    // The subset's weights only: one run per start, each within the box of its start.
    let boxed = fit(WeightSteps::Log, 0);
    assert_within_the_log_box_of_its_start(&set, &boxed);
    let (log, again, linear) = (
        fit(WeightSteps::Log, 5),
        fit(WeightSteps::Log, 5),
        fit(WeightSteps::Linear, 5),
    );
    assert_eq!(
        log.weights(),
        again.weights(),
        "the same seed, the same fit"
    );
    assert_ne!(log.weights(), linear.weights(), "log steps are other steps");
    assert_report_is_the_model(&set, &FittedReduction::Linear(log), dims, "reach_rightHand");
}

/// The continuation's subsets ([`ScreeningSubsets`]): one per start (the default) is
/// reproducible, is not the shared subset's fit, keeps its subset stage within the box of the
/// start it names, and its report is its model; two subsets for every start include the
/// shared subset's runs, so the end they hand on is no higher on the fit's clips than the
/// shared subset's.
#[test]
fn subsets_per_start_and_two_hand_on_the_end_lowest_on_the_fit_clips() {
    use motion_atlas::reduce::{ScreeningSubsets, SfpcaScreening};
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let dims = 3;
    let fit = |subsets: ScreeningSubsets, full: usize| {
        small_continuation(&set, dims, full, |s| s.subsets = subsets)
    };
    assert_eq!(
        SfpcaScreening::continuation().subsets,
        ScreeningSubsets::PerStart,
        "the default"
    );
    let per_start = fit(ScreeningSubsets::PerStart, 0);
    assert_within_the_log_box_of_its_start(&set, &per_start);
    let shared = fit(ScreeningSubsets::Shared, 0);
    assert_ne!(per_start.weights(), shared.weights(), "other subsets");
    let two = fit(ScreeningSubsets::Two, 0);
    let objective = |r: &motion_atlas::reduce::Reduction| r.sfpca_report().unwrap().objective;
    assert!(
        objective(&two) <= objective(&shared),
        "two subsets {} against the shared one's {}",
        objective(&two),
        objective(&shared)
    );
    let (a, again) = (
        fit(ScreeningSubsets::PerStart, 5),
        fit(ScreeningSubsets::PerStart, 5),
    );
    assert_eq!(a.weights(), again.weights(), "the same seeds, the same fit");
    assert!(objective(&a) <= objective(&per_start));
    assert_report_is_the_model(&set, &FittedReduction::Linear(a), dims, "reach_rightHand");
    assert_report_is_the_model(&set, &FittedReduction::Linear(two), dims, "reach_rightHand");
}

#[test]
fn best_of_selection_is_explicit_and_labelled() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let params = ReductionParams::new(Method::Sfpca, 2).map_method(|m| {
        m.with_sfpca(|s| {
            s.selection = SfpcaSelection::BestOf;
            s.max_iterations = 30;
        })
    });
    let fitted = params.fit(&set, &NoProgress).unwrap();
    assert_eq!(fitted.name(), "sfpca-best");
    assert_eq!(params.method.name(), "sfpca-best");
    let report = fitted.sfpca_report().unwrap();
    assert_eq!(report.selection, SfpcaSelection::BestOf);
    assert_eq!(fitted.weight_source(), report.kept);
}

/// Paper Fig. 3 by 5-fold cross-validation, every method fitted on the training folds only.
/// Returns the summaries at `dims`.
fn five_fold(toml: &str, name: &str, dims: &[usize]) -> Vec<CurveSummary> {
    let set = primitive_set(toml, name);
    let folds = make_folds(&set, &kfold_splits(set.len(), 5, 0));
    let dims: Vec<usize> = dims
        .iter()
        .copied()
        .filter(|&p| p <= max_dims(&folds))
        .collect();
    let rows = error_curves(&folds, &CurveParams::new(dims), &NoProgress).unwrap();
    summarize(&rows)
}

fn mean(rows: &[CurveSummary], method: &str, dims: usize, split: Split) -> (f64, f64) {
    let r = rows
        .iter()
        .find(|r| r.name == method && r.dims == dims && r.split == split)
        .unwrap_or_else(|| panic!("no {method} {dims} {split:?} row"));
    (r.feature_error.mean, r.euclidean_error.mean)
}

/// The paper's claims, measured honestly: SFPCA (the eq. 7 optimum) has the lower mean held-out
/// joint error than FPCA at dims 5, 10 and 20, and FPCA the lowest training feature error.
fn check_paper_orderings(toml: &str, name: &str) {
    let rows = five_fold(toml, name, &[5, 10, 20]);
    let mut dims: Vec<usize> = rows.iter().map(|r| r.dims).collect();
    dims.dedup();
    assert!(dims.len() >= 2, "{name}: dims {dims:?}");
    for &p in &dims {
        let (_, fpca_test) = mean(&rows, "fpca", p, Split::Test);
        let (_, sfpca_test) = mean(&rows, "sfpca", p, Split::Test);
        assert!(
            sfpca_test < fpca_test,
            "{name} dims {p}: held-out joint error SFPCA {sfpca_test} vs FPCA {fpca_test}"
        );
        let train: Vec<f64> = ["fpca", "nfpca", "sfpca"]
            .map(|m| mean(&rows, m, p, Split::Train).0)
            .to_vec();
        assert!(
            train[0] <= train[1] && train[0] <= train[2],
            "{name} dims {p}: training feature errors FPCA/NFPCA/SFPCA {train:?}"
        );
    }
}

#[test]
fn five_fold_walk_sfpca_beats_fpca_held_out_and_fpca_wins_features() {
    if common::shared_dir().is_none() {
        return;
    }
    check_paper_orderings("bandai-walk.toml", "walk_leftStance");
}

#[test]
fn five_fold_reach_sfpca_beats_fpca_held_out_and_fpca_wins_features() {
    if common::shared_dir().is_none() {
        return;
    }
    check_paper_orderings("bandai-reach.toml", "reach_rightHand");
}

#[test]
fn fpca_training_error_falls_with_dims() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    for (toml, name) in [
        ("bandai-walk.toml", "walk_leftStance"),
        ("bandai-reach.toml", "reach_rightHand"),
    ] {
        let set = primitive_set(toml, name);
        let mut previous = f64::INFINITY;
        for dims in [1, 2, 5, 10] {
            let e = reconstruction_errors(&set, &fit(&set, Method::Fpca, dims));
            assert!(
                e.euclidean_error < previous,
                "{name}: FPCA error must fall with dims"
            );
            previous = e.euclidean_error;
        }
    }
}

#[test]
fn kfold_holds_every_clip_out_once() {
    let splits = kfold_splits(23, 5, 4);
    assert_eq!(splits.len(), 5);
    let mut held: Vec<usize> = splits.iter().flat_map(|(_, t)| t.clone()).collect();
    held.sort_unstable();
    assert_eq!(held, (0..23).collect::<Vec<_>>());
    for (train, test) in &splits {
        assert!(test.len() == 4 || test.len() == 5, "{}", test.len());
        assert_eq!(train.len() + test.len(), 23);
        assert!(train.iter().all(|i| !test.contains(i)));
    }
    assert_ne!(kfold_splits(23, 5, 4), kfold_splits(23, 5, 5));
}

#[test]
fn full_rank_reconstruction_is_exact_and_degenerate_input_errs() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let n = set.len();
    let full = fit(&set, Method::Fpca, n - 1);
    let e = reconstruction_errors(&set, &full);
    assert!(e.euclidean_error < 1e-8 && e.feature_error < 1e-8, "{e:?}");
    assert!(matches!(
        ReductionParams::new(Method::Fpca, n).fit(&set, &NoProgress),
        Err(ReduceError::TooManyDims { .. })
    ));
    let one = set.subset(&[0]);
    assert!(matches!(
        ReductionParams::new(Method::Fpca, 1).fit(&one, &NoProgress),
        Err(ReduceError::TooFewClips(1))
    ));
    // Projection and back-projection are inverse on the latent space.
    let m = fit(&set, Method::Nfpca, 5);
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

/// Cancels after `limit` optimizer reports.
struct CancelAfter {
    limit: usize,
    calls: std::sync::atomic::AtomicUsize,
}

impl Progress for CancelAfter {
    fn objective(&self, _: usize, _: f64) {
        self.calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
    fn is_cancelled(&self) -> bool {
        self.calls.load(std::sync::atomic::Ordering::Relaxed) >= self.limit
    }
}

#[test]
fn sfpca_can_be_cancelled_through_its_progress() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let progress = CancelAfter {
        limit: 3,
        calls: Default::default(),
    };
    let result = ReductionParams::new(Method::Sfpca, 5).fit(&set, &progress);
    assert!(matches!(result, Err(ReduceError::Cancelled)), "{result:?}");
    assert_eq!(
        progress.calls.load(std::sync::atomic::Ordering::Relaxed),
        3,
        "the optimizer stops at the first refusal"
    );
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
            && stderr.contains("possible values: single, default, screened, both, oracle")
            && !stderr.contains("panicked"),
        "{stderr}"
    );
}

/// `build --sfpca-screen` fits with the screened start (`SfpcaParams::screening`) and says so
/// in the model's settings; `--sfpca-continue` and no flag with the continuation (the default),
/// `--sfpca-steps linear` with the continuation in linear steps, `--sfpca-subsets shared`
/// with the continuation on one subset, `--sfpca-single-start` with none; `--sfpca-screen`
/// and `--sfpca-continue` are refused together, as are `--sfpca-single-start` and
/// `--sfpca-steps`, and `--sfpca-both-starts` and `--sfpca-subsets`.
#[test]
fn build_with_sfpca_screen_keeps_the_screening_in_the_model() {
    use motion_atlas::reduce::{MethodParams, ScreeningSubsets, SfpcaScreening, WeightSteps};
    let Some(_) = common::shared_dir() else {
        return;
    };
    let reach = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-reach.toml");
    let screening = |extra: &[&str]| {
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
        (s.screening, evaluations)
    };
    let (screened, screened_evaluations) = screening(&["--sfpca-screen"]);
    assert_eq!(screened, Some(SfpcaScreening::default()));
    let (continued, _) = screening(&["--sfpca-continue"]);
    assert_eq!(continued, Some(SfpcaScreening::continuation()));
    let (default, _) = screening(&[]);
    assert_eq!(default, Some(SfpcaScreening::continuation()), "the default");
    // Contradictory flags are refused by clap before any work.
    let refused = |flags: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .arg("build")
            .args(flags)
            .args(["--out", "unused"])
            .arg(&reach)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains("cannot be used with"),
            "{flags:?}: {stderr}"
        );
    };
    refused(&["--sfpca-screen", "--sfpca-continue"]);
    refused(&["--sfpca-single-start", "--sfpca-steps", "log"]);
    let (linear, _) = screening(&["--sfpca-steps", "linear"]);
    assert_eq!(
        linear,
        Some(SfpcaScreening {
            steps: WeightSteps::Linear,
            ..SfpcaScreening::continuation()
        })
    );
    let (shared, _) = screening(&["--sfpca-subsets", "shared"]);
    assert_eq!(
        shared,
        Some(SfpcaScreening {
            subsets: ScreeningSubsets::Shared,
            ..SfpcaScreening::continuation()
        })
    );
    refused(&["--sfpca-both-starts", "--sfpca-subsets", "two"]);
    let (single, single_evaluations) = screening(&["--sfpca-single-start"]);
    assert_eq!(single, None);
    assert!(
        screened_evaluations > single_evaluations,
        "the screening's evaluations: {screened_evaluations} against {single_evaluations}"
    );
}
