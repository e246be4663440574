//! Gaussian mixtures and their BIC search on synthetic clusters, bad input, and the log-likelihood
//! against scikit-learn's.

use super::*;

/// `n` points per centre in 3-D, unit variance around each centre.
fn clusters(centres: &[[f64; 3]], n: usize, seed: u64) -> Vec<f64> {
    let mut r = rng(seed);
    let mut data = Vec::new();
    for c in centres {
        for _ in 0..n {
            for v in c {
                data.push(v + r.sample::<f64, _>(StandardNormal));
            }
        }
    }
    data
}

#[test]
fn bic_picks_three_separated_gaussians_and_one_for_one() {
    let three = clusters(
        &[[0.0, 0.0, 0.0], [12.0, 0.0, 0.0], [0.0, 12.0, 6.0]],
        100,
        1,
    );
    let s = select_by_bic(&three, 3, 1..=8, &GmmParams::new(1)).unwrap();
    assert_eq!(s.gmm.components(), 3, "scores: {:?}", s.scores);
    for w in &s.gmm.weights {
        assert!((w - 1.0 / 3.0).abs() < 0.05, "weights {:?}", s.gmm.weights);
    }
    let one = clusters(&[[5.0, -2.0, 1.0]], 300, 2);
    let s = select_by_bic(&one, 3, 1..=8, &GmmParams::new(1)).unwrap();
    assert_eq!(s.gmm.components(), 1, "scores: {:?}", s.scores);
    // The fitted single Gaussian has the data's mean and (unit) covariance.
    let mean = &s.gmm.means[0];
    assert!(
        (mean[0] - 5.0).abs() < 0.2 && (mean[1] + 2.0).abs() < 0.2,
        "{mean:?}"
    );
    assert!((s.gmm.covariance(0).matrix()[0] - 1.0).abs() < 0.25);
}

/// Above the selection bound, the candidates are fitted on a subset, scored on all points,
/// and the winner is refined on all points: on three separated groups it still finds three,
/// the scores are those of all points, the refinement does not lower the likelihood, and its
/// fit agrees with a search on all points.
#[test]
fn a_bic_search_on_a_subset_refined_on_all_points_matches_the_full_search() {
    let data = clusters(
        &[[0.0, 0.0, 0.0], [12.0, 0.0, 0.0], [0.0, 12.0, 6.0]],
        400,
        3,
    );
    let params = GmmParams::new(1);
    let full = select_by_bic(&data, 3, 1..=6, &params).unwrap();
    let subset = BicSearch {
        max_points: 300,
        ..BicSearch::exhaustive()
    };
    let bounded = select_by_bic_with(&data, 3, 1..=6, &params, &subset).unwrap();
    assert_eq!(full.fitted_on, 1200);
    assert_eq!(bounded.fitted_on, 300);
    assert_eq!(bounded.gmm.components(), 3, "scores {:?}", bounded.scores);
    // The candidates' scores are those of all 1,200 points (BIC with n = 1,200), and the
    // refinement on all points only improves the winner's likelihood there.
    let three = bounded.scores.iter().find(|c| c.components == 3).unwrap();
    let n = 1200.0f64;
    let bic = -2.0 * three.mean_log_likelihood * n + bounded.gmm.num_parameters() as f64 * n.ln();
    assert!(
        (three.bic - bic).abs() < 1e-9 * bic.abs(),
        "the 3-component score is on all 1,200 points: {three:?}"
    );
    assert!(
        bounded.gmm.mean_log_likelihood(&data) >= three.mean_log_likelihood - 1e-12,
        "refined {} against the subset fit's {}",
        bounded.gmm.mean_log_likelihood(&data),
        three.mean_log_likelihood
    );
    let (ll_full, ll_bounded) = (
        full.gmm.mean_log_likelihood(&data),
        bounded.gmm.mean_log_likelihood(&data),
    );
    assert!(
        (ll_full - ll_bounded).abs() < 1e-6 * ll_full.abs(),
        "all points {ll_full}, subset then refined {ll_bounded}"
    );
    // Refining from a rough start only improves it.
    let rough = Gmm::fit(&data[..300 * 3], 3, &GmmParams::new(3)).unwrap();
    let refined = rough.refine(&data, &params).unwrap();
    assert!(refined.mean_log_likelihood(&data) >= rough.mean_log_likelihood(&data) - 1e-12);
    assert!(
        rough.refine(&data[..4], &params).is_err(),
        "4 values are not n × 3"
    );
}

/// A screened search (a few runs per candidate, the remaining runs for the best few and the
/// winner's neighbours) gives each confirmed candidate the mixture of a full fit, every
/// candidate a BIC between the full fit's and its first run's, and on separated groups the
/// same winner as the exhaustive search.
#[test]
fn a_screened_bic_search_confirms_its_best_candidates_with_every_run() {
    let data = clusters(
        &[
            [0.0, 0.0, 0.0],
            [9.0, 0.0, 0.0],
            [0.0, 9.0, 4.0],
            [6.0, 6.0, -6.0],
        ],
        150,
        4,
    );
    let params = GmmParams {
        runs: 4,
        ..GmmParams::new(1)
    };
    let exhaustive = select_by_bic(&data, 3, 1..=7, &params).unwrap();
    // Every candidate's first run alone: what the screening sees.
    let first_runs = select_by_bic(
        &data,
        3,
        1..=7,
        &GmmParams {
            runs: 1,
            ..params.clone()
        },
    )
    .unwrap();
    let search = BicSearch {
        screening_runs: 1,
        confirmed: 2,
        ..BicSearch::exhaustive()
    };
    let screened = select_by_bic_with(&data, 3, 1..=7, &params, &search).unwrap();
    assert_eq!(exhaustive.gmm.components(), 4, "{:?}", exhaustive.scores);
    assert_eq!(screened.gmm.components(), 4, "{:?}", screened.scores);
    // The winner is what `Gmm::fit` gives with all four runs (to rounding: the parallel sums
    // may add in another order).
    let full = Gmm::fit(
        &data,
        3,
        &GmmParams {
            components: 4,
            ..params.clone()
        },
    )
    .unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    assert!(close(
        screened.gmm.mean_log_likelihood(&data),
        full.mean_log_likelihood(&data)
    ));
    assert_eq!(screened.gmm.iterations, full.iterations);
    // Each candidate is either confirmed (the exhaustive search's score) or keeps its first
    // run's, never below the exhaustive BIC nor above the first run's, and the winner's
    // neighbours are confirmed.
    assert_eq!(exhaustive.scores.len(), 7);
    assert_eq!(screened.scores.len(), 7);
    assert_eq!(first_runs.scores.len(), 7);
    let all = exhaustive
        .scores
        .iter()
        .zip(&screened.scores)
        .zip(&first_runs.scores);
    for ((e, s), o) in all {
        assert_eq!((e.components, s.components), (o.components, o.components));
        assert!(
            close(s.bic, e.bic) || close(s.bic, o.bic),
            "{s:?} is neither {e:?} nor {o:?}"
        );
        assert!(e.bic <= s.bic + 1e-9 * e.bic.abs() && s.bic <= o.bic + 1e-9 * o.bic.abs());
        if s.components == 3 || s.components == 5 {
            assert!(
                close(s.bic, e.bic),
                "a neighbour of the winner is confirmed: {s:?}, {e:?}"
            );
        }
    }
    let unconfirmed = screened
        .scores
        .iter()
        .zip(&exhaustive.scores)
        .filter(|(s, e)| !close(s.bic, e.bic))
        .count();
    assert!(
        unconfirmed > 0,
        "the first run is not the best of four for any count"
    );
}

/// Runs stopped at a loose tolerance, with only each candidate's best two taken on to the
/// mixture's: every candidate's BIC is that of one of its runs (never below the exhaustive
/// search's), and the winner is the exhaustive search's mixture, iterations included.
#[test]
fn a_bic_search_with_a_loose_first_stop_finishes_the_winner_to_the_tolerance() {
    let data = clusters(
        &[
            [0.0, 0.0, 0.0],
            [5.0, 0.0, 0.0],
            [0.0, 5.0, 2.0],
            [3.0, 3.0, -3.0],
        ],
        150,
        5,
    );
    let params = GmmParams {
        runs: 4,
        ..GmmParams::new(1)
    };
    let exhaustive = select_by_bic(&data, 3, 1..=6, &params).unwrap();
    let search = BicSearch {
        loose_tolerance: 1e-2,
        finished_runs: 2,
        ..BicSearch::exhaustive()
    };
    let loose = select_by_bic_with(&data, 3, 1..=6, &params, &search).unwrap();
    assert_eq!(exhaustive.gmm.components(), 4, "{:?}", exhaustive.scores);
    assert_eq!(loose.gmm.components(), 4, "{:?}", loose.scores);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    assert!(close(
        loose.gmm.mean_log_likelihood(&data),
        exhaustive.gmm.mean_log_likelihood(&data)
    ));
    assert_eq!(loose.gmm.iterations, exhaustive.gmm.iterations);
    assert_eq!(loose.scores.len(), exhaustive.scores.len());
    for (l, e) in loose.scores.iter().zip(&exhaustive.scores) {
        assert_eq!(l.components, e.components);
        assert!(e.bic <= l.bic + 1e-9 * e.bic.abs(), "{l:?} below {e:?}");
    }
    // The default search stops loosely too, and finds the same mixture here; so does it with
    // every run from one k-means++ clustering (the first run's too).
    let default = select_by_bic_with(&data, 3, 1..=6, &params, &BicSearch::default()).unwrap();
    assert!(BicSearch::default().loose_tolerance > params.tolerance);
    assert_eq!(default.gmm.components(), 4);
    assert_eq!(default.gmm.iterations, exhaustive.gmm.iterations);
    let one_start = BicSearch {
        first_kmeans_starts: 1,
        ..BicSearch::default()
    };
    let one = select_by_bic_with(&data, 3, 1..=6, &params, &one_start).unwrap();
    assert_eq!(one.gmm.components(), 4);
    assert!(close(
        default.gmm.mean_log_likelihood(&data),
        one.gmm.mean_log_likelihood(&data)
    ));
}

/// A candidate's first EM run starts from the best of `first_kmeans_starts` k-means++
/// clusterings: with one run per candidate and six overlapping groups, one clustering and the
/// best of ten start EM at different labels for some count, and the exhaustive search (ten,
/// as `Gmm::fit`) is `Gmm::fit`'s mixture for each count.
#[test]
fn the_first_em_run_starts_from_the_chosen_number_of_clusterings() {
    let data = clusters(
        &[
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 1.0],
            [2.0, 2.0, -1.0],
            [1.0, 1.0, 2.0],
            [3.0, 1.0, 1.0],
        ],
        60,
        11,
    );
    let params = GmmParams {
        runs: 1,
        ..GmmParams::new(1)
    };
    let scores = |starts: usize| -> Vec<(usize, f64)> {
        let search = BicSearch {
            first_kmeans_starts: starts,
            ..BicSearch::exhaustive()
        };
        select_by_bic_with(&data, 3, 1..=8, &params, &search)
            .unwrap()
            .scores
            .iter()
            .map(|s| (s.components, s.mean_log_likelihood))
            .collect()
    };
    let (one, ten) = (scores(1), scores(10));
    assert_eq!(one.len(), 8);
    assert_eq!(ten.len(), 8);
    assert_eq!(one[0], ten[0], "one component has one clustering");
    assert!(
        one.iter().zip(&ten).any(|(a, b)| a != b),
        "one clustering and the best of ten start every count alike: {one:?} {ten:?}"
    );
    for &(components, likelihood) in &ten {
        let fit = Gmm::fit(
            &data,
            3,
            &GmmParams {
                components,
                ..params.clone()
            },
        )
        .unwrap();
        let expected = fit.mean_log_likelihood(&data);
        assert!(
            (likelihood - expected).abs() <= 1e-9 * expected.abs().max(1.0),
            "{components} components: {likelihood} against Gmm::fit's {expected}"
        );
    }
}

#[test]
fn gmm_rejects_bad_input_without_panicking() {
    assert!(Gmm::fit(&[1.0, f64::NAN, 2.0, 3.0], 2, &GmmParams::new(1)).is_err());
    assert!(Gmm::fit(&[1.0, 2.0], 2, &GmmParams::new(2)).is_err());
    assert!(Gmm::fit(&[1.0, 2.0, 3.0], 2, &GmmParams::new(1)).is_err());
    // Identical points: the regularizer keeps the covariance positive definite.
    let same = vec![1.0; 20];
    let g = Gmm::fit(&same, 2, &GmmParams::new(1)).unwrap();
    assert!(g.mean_log_likelihood(&same).is_finite());
}

#[test]
fn gmm_log_likelihood_matches_scikit_learn() {
    let Some((_, model)) = walk_model(Method::Fpca, 8) else {
        return;
    };
    let d = model.latent_dims();
    let data = &model.training_latent;
    let n = data.len() / d;
    let mut params = GmmParams::new(3);
    params.reg_covar_relative = 0.0;
    params.runs = 40;
    let ours = Gmm::fit(data, d, &params).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("latent.npy");
    {
        use npyz::WriterBuilder as _;
        let mut w = npyz::WriteOptions::<f64>::new()
            .default_dtype()
            .shape(&[n as u64, d as u64])
            .writer(std::io::BufWriter::new(
                std::fs::File::create(&npy).unwrap(),
            ))
            .begin_nd()
            .unwrap();
        w.extend(data.iter().copied()).unwrap();
        w.finish().unwrap();
    }
    let Some(out) = common::run_python_check(
        "gmm_sklearn.py",
        &[npy.as_os_str(), "3".as_ref(), "1e-6".as_ref()],
        &["numpy", "sklearn"],
    ) else {
        return;
    };
    let sk: serde_json::Value = serde_json::from_str(&out).unwrap();
    let sk_ll = sk["mean_log_likelihood"].as_f64().unwrap();
    let our_ll = ours.mean_log_likelihood(data);
    eprintln!("mean log-likelihood, 3 components, {n} × {d}: ours {our_ll:.4}, sklearn {sk_ll:.4}");
    assert!(
        (our_ll - sk_ll).abs() <= 0.01 * sk_ll.abs(),
        "ours {our_ll}, scikit-learn {sk_ll}"
    );
}
