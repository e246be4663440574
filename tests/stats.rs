//! The statistical motion model: mixture selection, sampling to BVH, model files and
//! constrained synthesis, on synthetic data and on the Bandai captures in `../shared`.

mod common;

use std::path::{Path, PathBuf};

use glam::DVec3;
use motion_atlas::bvh::Bvh;
use motion_atlas::database::{DatabaseConfig, NoProgress, Primitive, build_database};
use motion_atlas::motion::{RotationOrder, Take, features};
use motion_atlas::reduce::{FunctionalSet, Method};
use motion_atlas::stats::{
    BicSearch, Constraint, FrameRef, Gmm, GmmParams, ModelFileError, ModelParams, MotionModel,
    SynthesisParams, decode_model, encode_model, load_model, save_model, select_by_bic,
    select_by_bic_with, synthesize,
};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

fn rng(seed: u64) -> rand_xoshiro::Xoshiro256PlusPlus {
    rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed)
}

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

fn bandai(toml: &str) -> Option<Vec<Primitive>> {
    common::shared_dir()?;
    let config =
        DatabaseConfig::from_path(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(toml)).unwrap();
    Some(build_database(&config, &NoProgress).unwrap().primitives)
}

fn walk_model(method: Method, dims: usize) -> Option<(Primitive, MotionModel)> {
    let p = bandai("assets/bandai-walk.toml")?.swap_remove(0);
    let m = MotionModel::build(
        &p,
        "bandai-walk",
        &ModelParams::new(method, dims),
        &NoProgress,
    )
    .unwrap();
    Some((p, m))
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

/// Bone lengths of every frame of a take, compared to its skeleton's.
fn max_bone_error(take: &Take) -> f64 {
    let mut worst: f64 = 0.0;
    for f in 0..take.num_frames() {
        let p = take.positions(f);
        for (j, joint) in take.skeleton.joints.iter().enumerate() {
            if let Some(parent) = joint.parent {
                worst = worst.max((p[j].distance(p[parent]) - joint.bone.length()).abs());
            }
        }
    }
    worst
}

#[test]
fn sampled_clips_are_valid_bvh_for_us_and_for_bvhio() {
    let Some((_, model)) = walk_model(Method::Fpca, 20) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut r = rng(3);
    let (lo, hi) = (model.temporal.min_length, model.temporal.max_length);
    let mut files = Vec::new();
    let mut lengths = std::collections::BTreeSet::new();
    for i in 0..20 {
        let clip = model.sample(&mut r, None);
        let d = model.reduction.feature_dims();
        assert!(clip.features.iter().all(|v| v.is_finite()));
        for f in 0..clip.num_frames {
            for j in 0..model.skeleton.num_joints() {
                let q = features::quat(&clip.features[f * d..(f + 1) * d], j);
                assert!((q.length() - 1.0).abs() < 1e-12);
            }
        }
        let n = clip.num_frames as f64;
        assert!(
            n >= lo.round() - 1.0 && n <= hi.round() + 1.0,
            "{n} frames, range {lo}..{hi}"
        );
        lengths.insert(clip.num_frames);
        let bvh = model.to_take(&clip).to_bvh(RotationOrder::ZXY);
        let mut bytes = Vec::new();
        motion_atlas::bvh::write_bvh(&bvh, &mut bytes).unwrap();
        let path = dir.path().join(format!("sample_{i}.bvh"));
        std::fs::write(&path, &bytes).unwrap();
        let back = Take::from_bvh(&Bvh::parse(&bytes).unwrap()).unwrap();
        assert_eq!(back.num_frames(), clip.num_frames);
        assert_eq!(back.skeleton.num_joints(), model.skeleton.num_joints());
        let err = max_bone_error(&back);
        assert!(err < 1e-6, "bone length error {err}");
        // The written file shows the pose that was sampled.
        let mut expected = vec![DVec3::ZERO; model.skeleton.num_joints()];
        let last = clip.num_frames - 1;
        features::frame_positions(&model.skeleton, &clip.features[last * d..], &mut expected);
        for (a, b) in back.positions(last).iter().zip(&expected) {
            assert!(a.distance(*b) < 1e-6);
        }
        files.push((path, back));
    }
    assert!(
        lengths.len() > 1,
        "sampled clips should vary in length: {lengths:?}"
    );
    let args: Vec<&std::ffi::OsStr> = files.iter().take(5).map(|(p, _)| p.as_os_str()).collect();
    let Some(out) = common::run_python_check("check_bvh.py", &args, &["bvhio"]) else {
        return;
    };
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    for (path, take) in files.iter().take(5) {
        let r = &report[path.to_str().unwrap()];
        assert_eq!(r["frames"].as_u64().unwrap() as usize, take.num_frames());
        assert!(r["bone_length_error"].as_f64().unwrap() < 0.01, "{r}");
        let ours = take.positions(take.num_frames() - 1);
        for (j, joint) in take.skeleton.joints.iter().enumerate() {
            let p = &r["last"][&joint.name];
            let theirs = DVec3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            );
            assert!(
                ours[j].distance(theirs) < 0.01,
                "{}: ours {} bvhio {theirs}",
                joint.name,
                ours[j]
            );
        }
    }
}

#[test]
fn model_files_round_trip_and_reject_damage() {
    let Some((_, model)) = walk_model(Method::Nfpca, 6) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.mamodel");
    let size = save_model(&model, &path).unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().len() as usize, size);
    let loaded = load_model(&path).unwrap();
    assert_eq!(loaded, model);
    let (a, b) = (
        model.sample(&mut rng(9), None),
        loaded.sample(&mut rng(9), None),
    );
    assert_eq!(a, b, "the same seed must give the same clip after a reload");
    assert_ne!(a, model.sample(&mut rng(10), None));

    let bytes = encode_model(&model).unwrap();
    let p = Path::new("m.mamodel");
    for cut in [0, 3, 10, 19, 20, bytes.len() / 2, bytes.len() - 1] {
        let e = decode_model(&bytes[..cut], p).unwrap_err();
        assert!(
            matches!(
                e,
                ModelFileError::Truncated { .. } | ModelFileError::NotAModel { .. }
            ),
            "cut at {cut}: {e}"
        );
    }
    let mut r = rng(4);
    for _ in 0..200 {
        let mut damaged = bytes.clone();
        let i = r.gen_range(20..damaged.len());
        damaged[i] ^= 1 << r.gen_range(0..8);
        let e = decode_model(&damaged, p).unwrap_err();
        assert!(matches!(e, ModelFileError::Checksum { .. }), "{e}");
    }
    let mut future = bytes.clone();
    future[4] = 99;
    let e = decode_model(&future, p).unwrap_err();
    assert!(e.to_string().contains("newer"), "{e}");
    assert!(matches!(
        decode_model(b"BVH HIERARCHY", p).unwrap_err(),
        ModelFileError::NotAModel { .. }
    ));
}

#[test]
fn constrained_synthesis_reaches_training_hand_targets() {
    let Some(mut prims) = bandai("assets/bandai-reach.toml") else {
        return;
    };
    let p = prims.swap_remove(0);
    let model = MotionModel::build(
        &p,
        "bandai-reach",
        &ModelParams::new(Method::Sfpca, 10),
        &NoProgress,
    )
    .unwrap();
    let hand = model.skeleton.joint_index("Hand_R").unwrap();
    let cm = model.skeleton.units.cm_per_unit().unwrap();
    let set = FunctionalSet::from_primitive(&p, None);
    let (d, t, nj) = (set.dims, set.frames(), model.skeleton.num_joints());
    let mut training = model.training_log_likelihoods();
    training.sort_by(f64::total_cmp);
    let p10 = training[training.len() / 10];
    let mut worst: f64 = 0.0;
    let mut seconds = Vec::new();
    for i in 0..20.min(set.len()) {
        let pos = set.joint_positions(i, t - 1);
        let target = Constraint {
            joint: hand,
            frame: FrameRef::Last,
            position: pos[hand],
            orientation: None,
        };
        let s = synthesize(&model, &[target], &SynthesisParams::default()).unwrap();
        let err_cm = s.position_errors[0] * cm;
        worst = worst.max(err_cm);
        seconds.push(s.seconds);
        // The clip itself ends there.
        let last = s.clip.num_frames - 1;
        let mut end = vec![DVec3::ZERO; nj];
        features::frame_positions(&model.skeleton, &s.clip.features[last * d..], &mut end);
        assert!((end[hand].distance(pos[hand]) * cm - err_cm).abs() < 1e-6);
        assert!(
            err_cm < 2.0,
            "clip {i}: hand ends {err_cm:.3} cm from its target"
        );
        assert!(
            s.log_likelihood > p10,
            "clip {i}: log-likelihood {} below the training 10th percentile {p10}",
            s.log_likelihood
        );
    }
    seconds.sort_by(f64::total_cmp);
    eprintln!(
        "synthesis: worst hand error {worst:.3} cm, median {:.3} s per clip",
        seconds[seconds.len() / 2]
    );
}

#[test]
fn constraint_syntax_errors_are_clear() {
    let Some((_, model)) = walk_model(Method::Fpca, 3) else {
        return;
    };
    let ok = Constraint::parse("Hand_R@last=10,140,30", &model).unwrap();
    assert_eq!(ok.frame, FrameRef::Last);
    let ok = Constraint::parse("Hand_R@4=1,2,3,1,0,0,0", &model).unwrap();
    assert_eq!(ok.frame, FrameRef::Index(4));
    assert!(ok.orientation.is_some());
    for (bad, says) in [
        ("RightHand@last=1,2,3", "no joint `RightHand`"),
        ("Hand_R@soon=1,2,3", "frame `soon`"),
        ("Hand_R@last=1,2", "expected JOINT@FRAME"),
        ("Hand_R=1,2,3", "expected JOINT@FRAME"),
        ("Hand_R@last=1,2,nan", "expected JOINT@FRAME"),
    ] {
        let e = Constraint::parse(bad, &model).unwrap_err().to_string();
        assert!(e.contains(says), "{bad}: {e}");
    }
}

#[test]
fn sample_command_rejects_bad_model_files_and_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&std::ffi::OsStr]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .arg("sample")
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(!stderr.contains("panicked"), "{stderr}");
        stderr
    };
    let out = dir.path().as_os_str();
    let missing = dir.path().join("missing.mamodel");
    let e = run(&[missing.as_os_str(), "--out".as_ref(), out]);
    assert!(e.contains("missing.mamodel"), "{e}");
    let junk = dir.path().join("junk.mamodel");
    std::fs::write(&junk, b"MAMM\x01\x00\x00\x00short").unwrap();
    let e = run(&[junk.as_os_str(), "--out".as_ref(), out]);
    assert!(e.contains("junk.mamodel") && e.contains("truncated"), "{e}");
    let Some((_, model)) = walk_model(Method::Fpca, 3) else {
        return;
    };
    let good = dir.path().join("walk.mamodel");
    save_model(&model, &good).unwrap();
    let e = run(&[
        good.as_os_str(),
        "--out".as_ref(),
        out,
        "--latent".as_ref(),
        "1,x".as_ref(),
    ]);
    assert!(
        e.contains("--latent") && e.contains("comma-separated numbers"),
        "{e}"
    );
    let e = run(&[
        good.as_os_str(),
        "--out".as_ref(),
        out,
        "--component".as_ref(),
        "99".as_ref(),
    ]);
    assert!(e.contains("--component 99"), "{e}");
    let e = run(&[
        good.as_os_str(),
        "--out".as_ref(),
        out,
        "--constrain".as_ref(),
        "Nose@last=1,2,3".as_ref(),
    ]);
    assert!(e.contains("no joint `Nose`"), "{e}");
    // Conflicting, ignored or out-of-range options are errors.
    let with = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![good.as_os_str(), "--out".as_ref(), out];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        run(&args)
    };
    let e = with(&["--n", "5", "--latent", "0.5"]);
    assert!(e.contains("--n must be 1"), "{e}");
    let e = with(&["--component", "0", "--constrain", "Hips@last=0,90,40"]);
    assert!(
        e.contains("does not apply to --latent or --constrain"),
        "{e}"
    );
    let e = with(&["--n", "0"]);
    assert!(e.contains("--n must be between 1 and"), "{e}");
    let e = with(&["--constrain", "Hips@400=0,90,40"]);
    assert!(e.contains("frame 400 is past the longest clip"), "{e}");
}

/// One BVH file of the demo database, written into `dir`.
fn demo_bvh(dir: &Path) -> PathBuf {
    let toml = motion_atlas::demo::write_demo_database(dir).unwrap();
    motion_atlas::fsio::find_bvh_files(toml.parent().unwrap())
        .into_iter()
        .next()
        .unwrap()
}

#[test]
fn a_closed_pipe_ends_the_cli_quietly() {
    use std::io::BufRead as _;
    let dir = tempfile::tempdir().unwrap();
    let bvh = demo_bvh(dir.path());
    // `positions` prints thousands of lines; the reader takes one and closes the pipe.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("positions")
        .arg(&bvh)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert_eq!(first.trim(), "frame,joint,x,y,z");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
    assert!(stderr.is_empty(), "{stderr}");
}

#[test]
fn a_closed_pipe_ends_println_output_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let bvh = demo_bvh(dir.path());
    // `segment` prints with println!. The read end is closed before it has loaded the file, so
    // its first line meets a closed pipe.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("segment")
        .arg(&bvh)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
}

#[test]
fn a_thousand_altered_model_files_never_panic_or_write_non_finite_motion() {
    use rand::SeedableRng as _;
    let dir = tempfile::tempdir().unwrap();
    let toml = motion_atlas::demo::write_demo_database(&dir.path().join("demo")).unwrap();
    let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
    let model = MotionModel::build(
        &db.primitives[0],
        &db.name,
        &ModelParams::new(Method::Fpca, 4),
        &NoProgress,
    )
    .unwrap();
    let bytes = motion_atlas::stats::encode_model(&model).unwrap();
    let (header, payload) = bytes.split_at(20);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2026);
    let (mut rejected, mut sampled, mut refused) = (0, 0, 0);
    let out = dir.path().join("clip.bvh");
    for case in 0..1000 {
        let mut altered = payload.to_vec();
        for _ in 0..rng.gen_range(1..=4) {
            let i = rng.gen_range(0..altered.len());
            altered[i] = rng.r#gen();
        }
        let mut file = header.to_vec();
        file[16..20].copy_from_slice(&crc32fast::hash(&altered).to_le_bytes());
        file.extend_from_slice(&altered);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let Ok(m) = motion_atlas::stats::decode_model(&file, Path::new("altered.mamodel"))
            else {
                return 0;
            };
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(case);
            let clip = m.sample(&mut rng, None);
            let take = m.foot_locked_take(&clip);
            match motion_atlas::stats::write_take(&take, &out) {
                Ok(()) => {
                    let text = std::fs::read_to_string(&out).unwrap();
                    let bad = text.find("NaN").or_else(|| text.find("inf"));
                    assert!(
                        bad.is_none(),
                        "case {case} wrote non-finite values: …{}…",
                        &text[bad.unwrap_or(0).saturating_sub(80)
                            ..(bad.unwrap_or(0) + 20).min(text.len())]
                    );
                    1
                }
                Err(e) => {
                    assert!(e.to_string().contains("non-finite"), "case {case}: {e}");
                    2
                }
            }
        }));
        match outcome {
            Ok(0) => rejected += 1,
            Ok(1) => sampled += 1,
            Ok(_) => refused += 1,
            Err(_) => panic!("altered model file {case} panicked"),
        }
    }
    eprintln!(
        "1000 altered files: {rejected} rejected, {sampled} sampled, {refused} refused to write"
    );
    assert_eq!(rejected + sampled + refused, 1000);
    assert!(
        rejected > 0 && sampled > 0,
        "{rejected} rejected, {sampled} sampled"
    );
}

#[test]
fn a_model_only_fits_the_primitive_it_was_built_for() {
    let dir = tempfile::tempdir().unwrap();
    let toml = motion_atlas::demo::write_demo_database(&dir.path().join("demo")).unwrap();
    let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
    let p = &db.primitives[0];
    let model =
        MotionModel::build(p, &db.name, &ModelParams::new(Method::Fpca, 3), &NoProgress).unwrap();
    assert_eq!(model.mismatch(p), None);
    let mut other = p.clone();
    other.basis_size += 1;
    assert!(model.mismatch(&other).unwrap().contains("K = "));
    let mut other = p.clone();
    other.frames += 2;
    assert!(model.mismatch(&other).unwrap().contains("T = "));
    let mut other = p.clone();
    other.skeleton.joints[3].name = "Elsewhere".into();
    let why = model.mismatch(&other).unwrap();
    assert!(
        why.contains("another skeleton") && why.contains("Elsewhere"),
        "{why}"
    );
}

/// `bench sample --kmeans-starts 10,1` refits the held-out model's mixture once per count: with
/// 10 (the default search's) it is the model's own mixture, to the printed digit.
#[test]
fn bench_sample_refits_the_mixture_per_count_of_kmeans_starts() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["bench", "sample", "assets/bandai-walk.toml", "--n", "10"])
        .args(["--kmeans-starts", "10,1"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let held: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("held-out"))
        .collect();
    assert_eq!(held.len(), 3, "{stdout}");
    let figures = |line: &str| {
        line.split_once(": ")
            .unwrap()
            .1
            .split(", mixture")
            .next()
            .unwrap()
            .to_string()
    };
    assert!(
        held[1].starts_with("held-out (10 k-means start(s)): "),
        "{}",
        held[1]
    );
    assert!(
        held[2].starts_with("held-out (1 k-means start(s)): "),
        "{}",
        held[2]
    );
    assert_eq!(figures(held[0]), figures(held[1]), "{stdout}");
    assert!(held[1].contains(", mixture search ") && !held[0].contains("mixture search"));
}

/// `--kmeans-starts 0` is refused with the value and what was expected, before reading the
/// database, by `bench sample` and `bench bounded-fits`.
#[test]
fn benches_refuse_zero_kmeans_starts() {
    for bench in [
        &["sample", "no-such-db.toml"][..],
        &[
            "bounded-fits",
            "no-such-db.toml",
            "--primitive",
            "walk",
            "--mixture-only",
        ][..],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .arg("bench")
            .args(bench)
            .args(["--kmeans-starts", "10,0"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success()
                && stderr.contains(
                    "--kmeans-starts 0: expected counts of k-means++ clusterings of at least 1"
                )
                && !stderr.contains("panicked"),
            "{bench:?}: {stderr}"
        );
    }
}
