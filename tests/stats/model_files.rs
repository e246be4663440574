//! Model files: round trips, damaged and altered files, and a model used on another primitive.

use super::*;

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
