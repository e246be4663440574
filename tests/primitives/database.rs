//! The database build: its cache and npz export, annotated ranges, small primitives, and clear
//! errors for mixed skeletons, bad descriptions and takes that cannot be loaded.

use super::*;

#[test]
fn database_build_cache_and_npz_export() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let config = DatabaseConfig::from_path(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-walk.toml"),
    )
    .unwrap();
    let cache = tempfile::tempdir().unwrap();
    let (db, outcome) = load_or_build(&config, Some(cache.path()), &NoProgress).unwrap();
    assert!(matches!(outcome, CacheOutcome::Built(_)), "{outcome:?}");
    let (again, outcome) = load_or_build(&config, Some(cache.path()), &NoProgress).unwrap();
    let CacheOutcome::Hit(file) = outcome else {
        panic!("expected a cache hit, got {outcome:?}")
    };
    assert_eq!(again, db);
    // A corrupted cache is rebuilt, never trusted.
    let mut bytes = std::fs::read(&file).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x55;
    std::fs::write(&file, &bytes).unwrap();
    let (_, outcome) = load_or_build(&config, Some(cache.path()), &NoProgress).unwrap();
    assert!(matches!(outcome, CacheOutcome::Built(_)));

    for p in &db.primitives {
        assert!(p.num_clips() >= 100, "{}: {} clips", p.name, p.num_clips());
        assert_eq!(p.features.len(), p.num_clips() * p.frames * p.dims);
        assert_eq!(p.coefficients.len(), p.num_clips() * p.basis_size * p.dims);
        assert!(p.basis_size >= 4 && p.basis_size <= p.frames);
        assert_eq!(
            p.skeleton.joints[0].name, "Hips",
            "the static joint_Root is folded into Hips"
        );
        for c in &p.clips {
            assert!(c.warp.windows(2).all(|w| w[1] >= w[0]));
            assert!(*c.warp.last().unwrap() <= (c.end - c.start - 1) as f64 + 1e-9);
        }
        // The spline fit is close: features vs reconstruction from coefficients.
        let fitter = motion_atlas::functional::SplineFitter::new(p.basis_size, p.frames).unwrap();
        let back = fitter.evaluate(p.clip_coefficients(0), p.dims);
        let err = back
            .iter()
            .zip(p.clip_features(0))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.05 * p.skeleton.height, "fit error {err}");
    }
    let p = &db.primitives[0];
    let out = tempfile::tempdir().unwrap();
    let npz = out.path().join("walk.npz");
    motion_atlas::database::write_npz(p, &npz).unwrap();
    run_numpy_check(&npz, p.num_clips(), p.frames, p.skeleton.num_joints());
    let _ = shared;
}

fn run_numpy_check(npz: &Path, n: usize, t: usize, j: usize) {
    let (n, t, j) = (n.to_string(), t.to_string(), j.to_string());
    common::run_python_check(
        "check_npz.py",
        &[npz.as_os_str(), n.as_ref(), t.as_ref(), j.as_ref()],
        &["numpy"],
    );
}

#[test]
fn mixing_skeletons_is_a_clear_error() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mocap = shared.join("mocap/cmu-iclone").canonicalize().unwrap();
    let text = format!(
        "[[primitive]]\nname = \"w\"\nfiles = [\"{0}/007_01.bvh\", \"{0}/007_02.bvh\"]\nrule = \"whole\"\n",
        mocap.display()
    );
    let config = DatabaseConfig::from_path(&write_config(dir.path(), &text)).unwrap();
    let err = build_database(&config, &NoProgress).unwrap_err();
    assert!(matches!(err, DatabaseError::MixedSkeletons { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("007_02.bvh") && msg.contains("101"), "{msg}");
}

#[test]
fn segments_csv_and_annotation_rules() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let data = shared
        .join("mocap/bandai-namco/dataset-2/data")
        .canonicalize()
        .unwrap();
    let csv = format!(
        "file,primitive,start,end\n{0}/dataset-2_walk_normal_001.bvh,step,30,49\n{0}/dataset-2_walk_normal_001.bvh,other,49,66\n{0}/dataset-2_walk_normal_002.bvh,step,20,38\n",
        data.display()
    );
    std::fs::write(dir.path().join("seg.csv"), csv).unwrap();
    let annotations = format!(
        "{0}/dataset-2_walk_normal_003.bvh\nwalk step 10 28\nwalk step 28 45\n",
        data.display()
    );
    std::fs::write(dir.path().join("ann.txt"), annotations).unwrap();
    let text = "[[primitive]]\nname = \"step\"\nrule = \"segments\"\nsegments = \"seg.csv\"\nbasis = 5\n\n[[primitive]]\nname = \"walk_step\"\nrule = \"segments\"\nannotations = \"ann.txt\"\nbasis = 5\n";
    let config = DatabaseConfig::from_path(&write_config(dir.path(), text)).unwrap();
    let db = build_database(&config, &NoProgress).unwrap();
    assert_eq!(db.primitives[0].num_clips(), 2);
    assert_eq!(db.primitives[1].num_clips(), 2);
    assert_eq!(db.primitives[0].basis_size, 5);
    // A bad row names its line.
    std::fs::write(
        dir.path().join("seg.csv"),
        "file,primitive,start,end\nx.bvh,step,ten,20\n",
    )
    .unwrap();
    let err = build_database(&config, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(err.contains("seg.csv:2") && err.contains("ten"), "{err}");
}

#[test]
fn bad_descriptions_name_the_problem() {
    let cases = [
        (
            "[[primitive]]\nname = \"a\"\nrule = \"steps\"\nfiles = [\"x\"]\n",
            "side",
        ),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"sometimes\"\nfiles = [\"x\"]\n",
            "sometimes",
        ),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"whole\"\nfiles = [\"x\"]\nbasis = 2\n",
            "at least 4",
        ),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"whole\"\nfiles = [\"x\"]\ncolour = 1\n",
            "colour",
        ),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"whole\"\nfiles = [\n",
            "line",
        ),
        ("name = \"nothing\"\n", "no [[primitive]]"),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"steps\"\nside = \"left\"\nkinds = []\nfiles = [\"x\"]\n",
            "kinds = []",
        ),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"steps\"\nkinds = [\"stand\", \"cycle\"]\nfiles = [\"x\"]\n",
            "side",
        ),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"steps\"\nkinds = [\"sit\"]\nfiles = [\"x\"]\n",
            "sit",
        ),
        (
            "[[primitive]]\nname = \"a\"\nrule = \"whole\"\nmirror = \"yes\"\nfiles = [\"x\"]\n",
            "mirror",
        ),
    ];
    // Standing needs no stance side.
    let stand =
        "[[primitive]]\nname = \"a\"\nrule = \"steps\"\nkinds = [\"stand\"]\nfiles = [\"x\"]\n";
    assert!(DatabaseConfig::from_str(stand, Path::new("db.toml")).is_ok());
    for (text, needle) in cases {
        let err = DatabaseConfig::from_str(text, Path::new("db.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("db.toml") && err.contains(needle),
            "{needle}: {err}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let path = write_config(
        dir.path(),
        "[[primitive]]\nname = \"a\"\nrule = \"whole\"\nfiles = [\"missing/*.bvh\"]\n",
    );
    let config = DatabaseConfig::from_path(&path).unwrap();
    let err = build_database(&config, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(err.contains("matches no file"), "{err}");
}

/// A primitive with fewer clips than the dims asked is built at clips − 1 dims with a warning
/// (the CMU scene database's start steps: 2 clips each).
#[test]
fn a_small_primitive_is_built_at_fewer_dims_with_a_warning() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let toml = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/cmu-scene.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["build", "--no-cache", "--method", "fpca", "--dims", "10"])
        .args(["--primitive", "walkStart_leftStance,walk_leftStance"])
        .arg("--out")
        .arg(tmp.path())
        .arg(&toml)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: walkStart_leftStance: 2 clips allow at most 1 latent dims"),
        "{stderr}"
    );
    assert!(!stderr.contains("warning: walk_leftStance"), "{stderr}");
    let model =
        motion_atlas::stats::load_model(&tmp.path().join("walkStart_leftStance.mamodel")).unwrap();
    assert_eq!(model.spatial_dims(), 1);
}

#[test]
fn a_whole_source_take_that_cannot_be_loaded_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let toml = motion_atlas::demo::write_demo_database(dir.path()).unwrap();
    let config = motion_atlas::database::DatabaseConfig::from_path(&toml).unwrap();
    let db = motion_atlas::database::build_database(&config, &motion_atlas::database::NoProgress)
        .unwrap();
    let p = &db.primitives[0];
    let source = PathBuf::from(&p.clips[0].source);
    let load = |primitive: &str, source: &Path| {
        motion_atlas::database::load_source_take(&config, primitive, source, &p.skeleton)
    };
    // The real take loads, longer than its clip.
    let whole = load(&p.name, &source).unwrap();
    assert!(whole.num_frames() > p.frames);
    // A primitive the description does not have.
    let e = load("no_such_primitive", &source).unwrap_err().to_string();
    assert!(e.contains("no_such_primitive"), "{e}");
    // A source file that went away.
    let gone = dir.path().join("gone.bvh");
    let e = load(&p.name, &gone).unwrap_err().to_string();
    assert!(e.contains("gone.bvh"), "{e}");
    // A file of another skeleton (fewer joints).
    let other = dir.path().join("other.bvh");
    std::fs::write(
        &other,
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0\n0 90 0 0 0 0\n",
    )
    .unwrap();
    let e = load(&p.name, &other).unwrap_err().to_string();
    assert!(e.contains("other.bvh") && e.contains("joints"), "{e}");
}
