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
        WeightSource::Segment | WeightSource::Random => {
            // A start of a plan's own (between the two, or random): its run only descends.
            assert!(
                report.objective <= report.objective_initial,
                "{name} dims {dims}: {report:?}"
            );
            return;
        }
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
    // The single start on both sides, so that the bound is what differs (the default's
    // screening picks its basin on each set of clips on its own).
    let params = SfpcaParams::default().with_start(SfpcaStart::Single);
    let dims = 5;
    let full =
        FittedReduction::Linear(fit_sfpca_on(&set, dims, &params, &NoProgress, set.len()).unwrap());
    assert_eq!(
        full.weights().unwrap(),
        fit_sfpca_on(&set, dims, &params, &NoProgress, WEIGHT_FIT_CLIPS)
            .unwrap()
            .weights(),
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

/// The `both` start runs L-BFGS-B from the all-ones and the normalization weights and keeps
/// the lower optimum: never above the single run from the better start, more iterations, and
/// the report names the start of the kept run, whose objective it gives.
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
        let single = SfpcaParams::default().with_start(SfpcaStart::Single);
        let one = fit_sfpca_on(&set, dims, &single, &NoProgress, set.len()).unwrap();
        let both_params = SfpcaParams::default().with_start(SfpcaStart::Both);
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

/// A screened study and the oracle (`bench sfpca-robustness`) are reproducible, report the
/// model they return, and the oracle, which runs both starts among others, ends no higher than
/// the run from the better start.
#[test]
fn screened_studies_and_the_oracle_are_reproducible_and_the_oracle_is_lowest() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let dims = 3;
    let params = SfpcaParams::default();
    let screened = SfpcaStudy {
        random_starts: 4,
        screening: Some(Screening {
            clips: Some(12),
            subsets: ScreeningSubsets::Shared,
            iterations: 5,
            keep: 1,
            keep_within: None,
        }),
        ..SfpcaStudy::both()
    }
    .check()
    .unwrap();
    let study = |study: &CheckedStudy| {
        fit_sfpca_study(&set, dims, &params, study, &NoProgress, set.len()).unwrap()
    };
    let (a, b) = (study(&screened), study(&screened));
    assert_eq!(a.weights(), b.weights(), "the same seed, the same fit");
    let single = params.clone().with_start(SfpcaStart::Single);
    let one = fit_sfpca_on(&set, dims, &single, &NoProgress, set.len()).unwrap();
    let (ra, r1) = (a.sfpca_report().unwrap(), one.sfpca_report().unwrap());
    assert!(
        ra.evaluations > 6 * 2,
        "the screening's evaluations are counted: {ra:?}"
    );
    assert!(ra.objective.is_finite() && ra.objective > 0.0, "{ra:?}");
    assert_report_is_the_model(&set, &FittedReduction::Linear(a), dims, "reach_rightHand");
    let oracle_params = params.clone().with_start(SfpcaStart::Oracle);
    let oracle = fit_sfpca_on(&set, dims, &oracle_params, &NoProgress, set.len()).unwrap();
    let ro = oracle.sfpca_report().unwrap().clone();
    assert!(ro.objective <= r1.objective, "{ro:?} against {r1:?}");
    assert!(ro.evaluations > r1.evaluations, "six full runs: {ro:?}");
    assert_report_is_the_model(
        &set,
        &FittedReduction::Linear(oracle),
        dims,
        "reach_rightHand",
    );
}

/// The default start runs [`SfpcaStudy::small_fit`] on sets of at most
/// [`CONTINUATION_CLIPS`] clips, weight for weight, with its six starts' screening counted,
/// and is reproducible; the continuation from fewer clips (a 12-clip subset here) ends no
/// higher than where its screening ended, and its report names the winning start's objective.
#[test]
fn the_default_is_the_small_fit_on_small_sets_and_the_continuation_is_reproducible() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    assert!(set.len() <= CONTINUATION_CLIPS, "{}", set.len());
    let dims = 3;
    let params = SfpcaParams::default();
    let by_start = |start: SfpcaStart| {
        let params = params.clone().with_start(start);
        fit_sfpca_on(&set, dims, &params, &NoProgress, set.len()).unwrap()
    };
    let small = SfpcaStudy::small_fit().check().unwrap();
    let study = fit_sfpca_study(&set, dims, &params, &small, &NoProgress, set.len()).unwrap();
    let (default, again) = (by_start(SfpcaStart::Default), by_start(SfpcaStart::Default));
    assert_eq!(default.weights(), study.weights(), "the small fit's plan");
    assert_eq!(default.weights(), again.weights(), "reproducible");
    let single = by_start(SfpcaStart::Single);
    let (rd, r1) = (
        default.sfpca_report().unwrap(),
        single.sfpca_report().unwrap(),
    );
    assert!(rd.evaluations > r1.evaluations, "{rd:?} against {r1:?}");
    assert_report_is_the_model(
        &set,
        &FittedReduction::Linear(default),
        dims,
        "reach_rightHand",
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

/// The continuation ([`SfpcaStudy::continuation`], changed by `adjust`) from a 12-clip subset
/// of `set`, with at most `full` iterations on all of `set` after it.
fn small_continuation(
    set: &FunctionalSet,
    dims: usize,
    full: usize,
    adjust: impl FnOnce(&mut SfpcaStudy),
) -> motion_atlas::reduce::Reduction {
    let mut study = SfpcaStudy {
        full_iterations: Some(full),
        ..SfpcaStudy::continuation()
    };
    if let Some(s) = study.screening.as_mut() {
        s.clips = Some(12);
        if full == 0 {
            // No run after the screening: only its lowest end counts.
            s.keep_within = None;
        }
    }
    adjust(&mut study);
    let study = study.check().unwrap();
    fit_sfpca_study(
        set,
        dims,
        &SfpcaParams::default(),
        &study,
        &NoProgress,
        set.len(),
    )
    .unwrap()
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
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let dims = 3;
    let fit = |subsets: ScreeningSubsets, full: usize| {
        small_continuation(&set, dims, full, |s| {
            s.screening.as_mut().unwrap().subsets = subsets;
        })
    };
    assert_eq!(
        SfpcaStudy::continuation().screening.unwrap().subsets,
        ScreeningSubsets::PerStart,
        "the continuation's"
    );
    let per_start = fit(ScreeningSubsets::PerStart, 0);
    assert_within_the_log_box_of_its_start(&set, &per_start);
    let shared = fit(ScreeningSubsets::Shared, 0);
    let two = fit(ScreeningSubsets::Two, 0);
    let objective = |r: &motion_atlas::reduce::Reduction| r.sfpca_report().unwrap().objective;
    // Two subsets for every start run every start on seed 0's subset (the shared one's runs)
    // and on seed 1's (start 1's own): the end handed on is no higher than either's.
    for (other, name) in [(&shared, "shared"), (&per_start, "per-start")] {
        assert!(
            objective(&two) <= objective(other),
            "two subsets {} against the {name} subsets' {}",
            objective(&two),
            objective(other)
        );
    }
    let (a, again) = (
        fit(ScreeningSubsets::PerStart, 5),
        fit(ScreeningSubsets::PerStart, 5),
    );
    assert_eq!(a.weights(), again.weights(), "the same seeds, the same fit");
    assert!(objective(&a) <= objective(&per_start));
    assert_report_is_the_model(&set, &FittedReduction::Linear(a), dims, "reach_rightHand");
    assert_report_is_the_model(&set, &FittedReduction::Linear(two), dims, "reach_rightHand");
}

/// Both close ends on ([`Screening::keep_within`]): the run from the end lower at
/// the handoff is the one-end fit's own, so with both ends on the fit is no higher than with
/// the lowest only and costs the other end's run; the continuation's 5 % gate gives one of the
/// two, and the report names the start of the end kept.
#[test]
fn both_close_ends_go_on_and_the_lower_optimum_is_kept() {
    use motion_atlas::reduce::CONTINUATION_BOTH_ENDS_WITHIN;
    let Some(_) = common::shared_dir() else {
        return;
    };
    let set = primitive_set("bandai-reach.toml", "reach_rightHand");
    let dims = 3;
    let fit = |within: Option<f64>| {
        small_continuation(&set, dims, 5, |s| {
            s.screening.as_mut().unwrap().keep_within = within;
        })
    };
    assert_eq!(
        SfpcaStudy::continuation().screening.unwrap().keep_within,
        Some(CONTINUATION_BOTH_ENDS_WITHIN),
        "the continuation's"
    );
    let report = |r: &motion_atlas::reduce::Reduction| r.sfpca_report().unwrap().clone();
    // A fraction no end misses: both go on.
    let (one, both) = (fit(None), fit(Some(1e12)));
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
