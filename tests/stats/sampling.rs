//! Sampled clips as BVH (read back by us and by bvhio) and constrained synthesis (eq. 8).

use super::*;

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
