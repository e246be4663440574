//! SFPCA's eq. 7 fit: the analytic gradient, the optimum and its report, subsets, starts,
//! screening, the continuation and its log steps, and cancel.

use super::*;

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

/// Both close ends on ([`SfpcaScreening::both_ends_within`]): the run from the end lower at
/// the handoff is the one-end fit's own, so with both ends on the fit is no higher than with
/// the lowest only and costs the other end's run; the continuation's 5 % gate gives one of the
/// two, and the report names the start of the end kept.
#[test]
fn both_close_ends_go_on_and_the_lower_optimum_is_kept() {
    use motion_atlas::reduce::{CONTINUATION_BOTH_ENDS_WITHIN, SfpcaScreening};
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let dims = 3;
    let fit =
        |within: Option<f64>| small_continuation(&set, dims, 5, |s| s.both_ends_within = within);
    assert_eq!(
        SfpcaScreening::continuation().both_ends_within,
        Some(CONTINUATION_BOTH_ENDS_WITHIN),
        "the default"
    );
    let report = |r: &motion_atlas::reduce::Reduction| r.sfpca_report().unwrap().clone();
    let (one, both) = (fit(None), fit(Some(f64::INFINITY)));
    assert!(
        report(&both).objective <= report(&one).objective,
        "both ends {} against the lowest end's {}",
        report(&both).objective,
        report(&one).objective
    );
    assert!(report(&both).evaluations > report(&one).evaluations);
    let gated = fit(Some(CONTINUATION_BOTH_ENDS_WITHIN));
    assert!(gated.weights() == one.weights() || gated.weights() == both.weights());
    assert_report_is_the_model(
        &set,
        &FittedReduction::Linear(both),
        dims,
        "reach_rightHand",
    );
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
