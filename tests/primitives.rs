//! Motion primitives on real data: step detection, DTW, root normalization, quaternion
//! continuity, the database build, its cache and the npz export.

mod common;

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use motion_atlas::bvh::Bvh;
use motion_atlas::database::{
    CacheOutcome, DatabaseConfig, DatabaseError, NoProgress, build_database, load_or_build,
};
use motion_atlas::motion::{
    Clip, Side, StepParams, Take, align, align_across_clips, make_continuous, normalize_root,
    resample, segment_steps,
};

fn take(path: &Path) -> Take {
    let bvh = Bvh::from_path(path).unwrap_or_else(|e| panic!("{e}"));
    Take::from_bvh(&bvh).unwrap()
}

fn bandai_walks(shared: &Path) -> Vec<PathBuf> {
    let dir = shared.join("mocap/bandai-namco/dataset-2/data");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("dataset-2_walk_") && n.ends_with(".bvh")
        })
        .collect();
    files.sort();
    files
}

#[test]
fn bandai_walk_steps_alternate_and_sit_on_slow_feet() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let files = bandai_walks(&shared);
    assert_eq!(files.len(), 23);
    let params = StepParams::default();
    let (mut left, mut right) = (0, 0);
    for path in &files {
        let take = take(path);
        let seg = segment_steps(&take, &params).unwrap();
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(
            seg.steps.len() >= 6,
            "{name}: only {} steps",
            seg.steps.len()
        );
        for s in &seg.steps {
            let secs = (s.end - s.start) as f64 / seg.fps;
            assert!(
                (0.3..=1.2).contains(&secs),
                "{name}: step {s:?} lasts {secs} s"
            );
            match s.side {
                Side::Left => left += 1,
                Side::Right => right += 1,
            }
        }
        for w in seg.steps.windows(2) {
            if w[0].end == w[1].start {
                assert_ne!(w[0].side, w[1].side, "{name}: {:?} then {:?}", w[0], w[1]);
            }
        }
        // Contacts coincide with low foot speed: every contact frame is below the threshold
        // and contact frames are far slower on average than swing frames.
        for (contacts, speeds) in [
            (&seg.left_contacts, &seg.speeds[0]),
            (&seg.right_contacts, &seg.speeds[1]),
        ] {
            let mut inside = vec![false; speeds.len()];
            for &(s, e) in contacts {
                inside[s..e].iter_mut().for_each(|x| *x = true);
            }
            let mean = |want: bool| {
                let v: Vec<f64> = speeds
                    .iter()
                    .zip(&inside)
                    .filter(|(_, i)| **i == want)
                    .map(|(s, _)| *s)
                    .collect();
                v.iter().sum::<f64>() / v.len().max(1) as f64
            };
            assert!(
                speeds
                    .iter()
                    .zip(&inside)
                    .all(|(s, i)| !i || *s < seg.speed_threshold)
            );
            assert!(
                mean(true) < 0.2 * mean(false),
                "{name}: contact {} vs swing {}",
                mean(true),
                mean(false)
            );
        }
        // The stance foot of a step is in contact at its start.
        for s in &seg.steps {
            let contacts = if s.side == Side::Left {
                &seg.left_contacts
            } else {
                &seg.right_contacts
            };
            assert!(
                contacts.iter().any(|&(a, b)| a <= s.start && s.start < b),
                "{name}: {s:?}"
            );
        }
    }
    assert!(left >= 100 && right >= 100, "left {left}, right {right}");
}

#[test]
fn dtw_recovers_a_known_warp_of_a_real_clip() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let take =
        take(&shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh"))
            .promote_moving_child_root()
            .unwrap();
    let sk = take.skeleton.clone();
    let nj = sk.num_joints();
    let mut clip = Clip::from_take(&take, 40, 100, "c".into(), "f".into());
    make_continuous(&mut clip.rotations, nj);
    normalize_root(&sk, &mut clip.root, &mut clip.rotations);
    let t = clip.num_frames() as f64;
    // A smooth monotonic warp g: output frame i of 80 reads source time g(i).
    let m = 80;
    let g = |i: f64| {
        let u = i / (m - 1) as f64;
        (t - 1.0)
            * (u + 0.12 * (2.0 * std::f64::consts::PI * u).sin() / (2.0 * std::f64::consts::PI))
    };
    let times: Vec<f64> = (0..m).map(|i| g(i as f64)).collect();
    let (root, rot) = resample(&clip.root, &clip.rotations, nj, &times);
    let warped = Clip {
        root,
        rotations: rot,
        ..clip.clone()
    };
    // Align the warped clip onto the original: reference frame r matches warped time g⁻¹(r).
    let a = align(&clip.positions(&sk), &warped.positions(&sk), nj);
    for (r, w) in a.warp.iter().enumerate() {
        let (mut lo, mut hi) = (0.0, (m - 1) as f64);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if g(mid) < r as f64 {
                lo = mid
            } else {
                hi = mid
            }
        }
        assert!((w - lo).abs() <= 1.0, "frame {r}: warp {w}, truth {lo}");
    }
}

fn rotated_about_up(take: &Take, degrees: f64, shift: DVec3) -> Take {
    let up = take.skeleton.up.vector();
    let r = DQuat::from_axis_angle(up, degrees.to_radians());
    let nj = take.skeleton.num_joints();
    let mut out = take.clone();
    for f in 0..take.num_frames() {
        out.root_translation[f] = r * take.root_translation[f] + shift;
        out.rotations[f * nj] = r * take.rotations[f * nj];
    }
    out
}

#[test]
fn a_clip_rotated_180_degrees_normalizes_to_the_same_clip() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    for file in [
        "cmu-iclone/007_03.bvh",
        "xia-style/neutral_01_000.bvh",
        "bandai-namco/dataset-2/data/dataset-2_walk_normal_002.bvh",
    ] {
        let mut original = take(&shared.join("mocap").join(file));
        if let Some(p) = original.promote_moving_child_root() {
            original = p;
        }
        let sk = original.skeleton.clone();
        let shift = DVec3::new(50.0, 30.0, -20.0);
        let shift = shift - sk.up.vector() * shift.dot(sk.up.vector());
        let turned = rotated_about_up(&original, 180.0, shift);
        let n = original.num_frames().min(60);
        let normalized = |t: &Take| {
            let mut c = Clip::from_take(t, 0, n, "c".into(), "f".into());
            c.placement = normalize_root(&sk, &mut c.root, &mut c.rotations);
            c
        };
        let (a, b) = (normalized(&original), normalized(&turned));
        let (pa, pb) = (a.positions(&sk), b.positions(&sk));
        let worst = pa
            .iter()
            .zip(&pb)
            .map(|(x, y)| x.distance(*y))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9 * sk.height, "{file}: differ by {worst}");
        // Starts on the floor origin, facing the canonical direction.
        let up = sk.up.vector();
        assert!((a.root[0] - up * a.root[0].dot(up)).length() < 1e-9 * sk.height);
        // And the placement puts it back.
        let (back, _) = b
            .placement
            .restore(b.root[5], b.rotations[5 * sk.num_joints()]);
        assert!((back - turned.root_translation[5]).length() < 1e-9 * sk.height);
    }
}

#[test]
fn quaternion_continuity_on_a_clip_turning_180_degrees() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let base = take(&shared.join("mocap/cmu-iclone/007_03.bvh"));
    let nj = base.skeleton.num_joints();
    let up = base.skeleton.up.vector();
    let n = base.num_frames();
    let turning = |total: f64| {
        let mut t = base.clone();
        for f in 0..n {
            let r = DQuat::from_axis_angle(up, (total * f as f64 / (n - 1) as f64).to_radians());
            t.rotations[f * nj] = r * base.rotations[f * nj];
        }
        Clip::from_take(&t, 0, n, "c".into(), "f".into())
    };
    let mut a = turning(180.0);
    let mut b = turning(200.0);
    let truth_a = a.rotations.clone();
    // Scramble signs, and put clip b entirely in the other hemisphere.
    for (i, q) in a.rotations.iter_mut().enumerate() {
        if i % 3 == 0 {
            *q = -*q;
        }
    }
    b.rotations.iter_mut().for_each(|q| *q = -*q);
    make_continuous(&mut a.rotations, nj);
    make_continuous(&mut b.rotations, nj);
    for f in 1..n {
        for j in 0..nj {
            assert!(a.rotations[f * nj + j].dot(a.rotations[(f - 1) * nj + j]) > 0.0);
        }
    }
    // Same rotations as before the scrambling.
    for (q, t) in a.rotations.iter().zip(&truth_a) {
        assert!((q.dot(*t).abs() - 1.0).abs() < 1e-12);
    }
    let mut clips = vec![a.rotations.clone(), b.rotations.clone()];
    align_across_clips(&mut clips, nj, 0);
    for (k, (qa, qb)) in clips[0].iter().zip(&clips[1]).enumerate() {
        assert!(qa.dot(*qb) > 0.0, "frame {} joint {}", k / nj, k % nj);
    }
    // The root at the end has turned 180° from its start, yet stays continuous: the naive
    // flip towards frame 0 would have put it in the other hemisphere of its neighbour.
    let (first, last) = (clips[0][0], clips[0][(n - 1) * nj]);
    assert!(
        first.dot(last).abs() < 0.2,
        "the test clip really turns: {}",
        first.dot(last)
    );
}

fn write_config(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("db.toml");
    std::fs::write(&path, text).unwrap();
    path
}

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

#[test]
fn segment_command_prints_the_documented_json() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["segment", "--json"])
        .arg(shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fps"].as_f64().unwrap().round(), 30.0);
    let steps = v["steps"].as_array().unwrap();
    assert!(steps.len() >= 10);
    for s in steps {
        let side = s["side"].as_str().unwrap();
        assert!(side == "left" || side == "right");
        assert!(s["start"].as_u64().unwrap() < s["end"].as_u64().unwrap());
        let kind = s["kind"].as_str().unwrap();
        assert!(["start", "cycle", "end"].contains(&kind), "{kind}");
    }
    assert!(v["standing"].is_array(), "{}", v["standing"]);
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

/// The take played backwards in time.
fn reversed(take: &Take) -> Take {
    let nj = take.skeleton.num_joints();
    let n = take.num_frames();
    let mut out = take.clone();
    out.root_translation.reverse();
    out.rotations = (0..n)
        .rev()
        .flat_map(|f| take.rotations[f * nj..(f + 1) * nj].to_vec())
        .collect();
    for v in &mut out.varying {
        v.values.reverse();
    }
    out
}

#[test]
fn steps_are_labelled_by_direction_and_a_reversed_walk_walks_backwards() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    use motion_atlas::motion::StepDirection;
    let file = &bandai_walks(&shared)[0];
    let mut forward = take(file);
    if let Some(p) = forward.promote_moving_child_root() {
        forward = p;
    }
    let count = |t: &Take, d: StepDirection| {
        let seg = segment_steps(t, &StepParams::default()).unwrap();
        (
            seg.steps.iter().filter(|s| s.direction == d).count(),
            seg.steps.len(),
        )
    };
    let (ahead, all) = count(&forward, StepDirection::Forward);
    assert!(all >= 4 && ahead == all, "{ahead} of {all} steps forward");
    let (back, all) = count(&reversed(&forward), StepDirection::Backward);
    assert!(
        all >= 4 && back == all,
        "{back} of {all} reversed steps backward"
    );
    // `segment --json` reports the direction of every step.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["segment", "--json"])
        .arg(file)
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = json["steps"].as_array().unwrap();
    assert!(
        !steps.is_empty() && steps.iter().all(|s| s["direction"] == "forward"),
        "{json}"
    );
    // A database keeps the directions it asks for.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "name = \"d\"\n[[primitive]]\nname = \"back\"\nfiles = [{:?}]\nrule = \"steps\"\nside = \"left\"\ndirections = [\"backward\"]\n",
        file.display().to_string()
    );
    let config = DatabaseConfig::from_path(&write_config(dir.path(), &text)).unwrap();
    let err = build_database(&config, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no left-stance step"), "{err}");
    // An unknown direction is a clear error naming the file and the value.
    let bad = write_config(dir.path(), &text.replace("backward", "upward"));
    let err = DatabaseConfig::from_path(&bad).unwrap_err().to_string();
    assert!(err.contains("upward") && err.contains(".toml"), "{err}");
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

/// The one shared Bandai walk that begins with both feet planted (frames 0–16) is not at rest:
/// its file root (`joint_Root`) is static, but the hips already move faster than 5 cm/s within
/// the first 0.25 s (a weight shift). The rest rule reads the pelvis, so it finds no standing
/// and no start step there.
#[test]
fn a_static_file_root_does_not_make_a_moving_body_rest() {
    use motion_atlas::motion::StepKind;
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let take = take(&path);
    let seg = segment_steps(&take, &StepParams::default()).unwrap();
    let planted = |c: &[(usize, usize)]| c.first().is_some_and(|&(s, e)| s == 0 && e >= 16);
    assert!(planted(&seg.left_contacts) && planted(&seg.right_contacts));
    let root_still = (1..8).all(|f| take.root_translation[f] == take.root_translation[0]);
    assert!(root_still, "the file root is static");
    let hips = take.skeleton.joint_index("Hips").unwrap();
    let up = take.skeleton.up;
    let (p0, p7) = (take.positions(0)[hips], take.positions(7)[hips]);
    assert!(
        up.on_ground(p7 - p0).length() * seg.fps / 7.0 > 5.0,
        "the hips move"
    );
    assert!(seg.standing.is_empty(), "{:?}", seg.standing);
    assert_eq!(seg.steps[0].kind, StepKind::Cycle);
}

/// A CMU-rig take that starts standing (PFNN's `NewCaptures10_000.bvh`): its first step is a
/// start step from rest to the first heel strike.
#[test]
fn a_walk_from_standing_has_a_start_step_from_rest_to_the_first_strike() {
    use motion_atlas::motion::StepKind;
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/pfnn-edinburgh/NewCaptures10_000.bvh");
    let take = take(&path);
    let seg = segment_steps(&take, &StepParams::default()).unwrap();
    assert_eq!(seg.standing.len(), 1, "{:?}", seg.standing);
    let (s0, s1) = seg.standing[0];
    assert!(s0 == 0 && s1 as f64 >= 0.5 * seg.fps, "{:?}", seg.standing);
    let first = &seg.steps[0];
    assert_eq!(first.kind, StepKind::Start, "{first:?}");
    // It ends at the first heel strike after the rest, of the foot that swung.
    let strike = seg
        .left_contacts
        .iter()
        .chain(&seg.right_contacts)
        .map(|c| c.0)
        .filter(|&s| s >= s1)
        .min()
        .unwrap();
    assert_eq!(first.end, strike);
    let swing = if seg.right_contacts.iter().any(|c| c.0 == strike) {
        Side::Right
    } else {
        Side::Left
    };
    assert_eq!(
        first.side,
        swing.other(),
        "the stance foot is the one that stays planted"
    );
    // It starts at rest: its first 0.25 s inside the standing stretch, both feet planted, the
    // hips' ground speed below 5 cm/s (the rig's units are converted to centimetres).
    let lead = (0.25 * seg.fps).round() as usize;
    assert!(first.start >= s0 && first.start + lead <= s1, "{first:?}");
    let cm = take.skeleton.units.cm_per_unit().unwrap();
    let hips = take.skeleton.joint_index("Hips").unwrap();
    let (a, b) = (
        take.positions(first.start)[hips],
        take.positions(first.start + lead)[hips],
    );
    let speed = take.skeleton.up.on_ground(b - a).length() * cm * seg.fps / lead as f64;
    assert!(speed < 5.0, "{speed} cm/s");
    // The step after it is a cycle step from its end.
    assert_eq!(seg.steps[1].start, first.end);
    assert_eq!(seg.steps[1].kind, StepKind::Cycle);
}

#[test]
fn a_cmu_rig_take_has_end_steps_into_rest_and_standing() {
    use motion_atlas::motion::StepKind;
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/cmu-cgspeed/01_01.bvh");
    let take = take(&path);
    let seg = segment_steps(&take, &StepParams::default()).unwrap();
    let stand = (0.5 * seg.fps).round() as usize;
    assert!(!seg.standing.is_empty(), "no standing stretch");
    for &(s, e) in &seg.standing {
        assert!(e - s >= stand, "{s}..{e} is shorter than 0.5 s");
        let planted = |c: &[(usize, usize)]| c.iter().any(|&(a, b)| a <= s && e <= b);
        assert!(
            planted(&seg.left_contacts) && planted(&seg.right_contacts),
            "{s}..{e}"
        );
    }
    let ends: Vec<_> = seg
        .steps
        .iter()
        .filter(|s| s.kind == StepKind::End)
        .collect();
    assert!(!ends.is_empty(), "no end step in {:?}", seg.steps);
    let lead = (0.25 * seg.fps).round() as usize;
    for end in ends {
        // It begins at a strike of its stance foot and its last 0.25 s are at rest (both feet
        // planted; CMU-rig units are not centimetres, so only the feet are checked here).
        let stance = match end.side {
            Side::Left => &seg.left_contacts,
            Side::Right => &seg.right_contacts,
        };
        assert!(stance.iter().any(|c| c.0 == end.start), "{end:?}");
        let planted = |c: &[(usize, usize)], f: usize| c.iter().any(|&(a, b)| a <= f && f < b);
        assert!(
            (end.end - lead..end.end)
                .all(|f| planted(&seg.left_contacts, f) && planted(&seg.right_contacts, f)),
            "{end:?}"
        );
    }
}

#[test]
fn a_mirrored_take_swaps_the_stance_sides_of_every_step() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let take = take(&path);
    let mirror = motion_atlas::motion::mirrored(&take).unwrap();
    // Twice is the original.
    let twice = motion_atlas::motion::mirrored(&mirror).unwrap();
    for f in [0, 100, 200] {
        let (a, b) = (take.positions(f), twice.positions(f));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f64::max);
        eprintln!("frame {f}: mirrored twice, largest joint distance {worst:.2e} cm");
        assert!(worst < 1e-9, "frame {f}: {worst} cm");
    }
    // The body is reflected: the mirrored left foot is where the right foot was, reflected in
    // a vertical plane (its height the same, to the rig's own left–right differences of up to
    // 0.04 cm per bone).
    let sk = &take.skeleton;
    let (l, r) = (
        motion_atlas::motion::find_foot(sk, Side::Left).unwrap(),
        motion_atlas::motion::find_foot(sk, Side::Right).unwrap(),
    );
    let up = sk.up.vector();
    for f in [0, 50, 150] {
        let (p, q) = (take.positions(f), mirror.positions(f));
        let (a, b) = (p[r].dot(up), q[l].dot(up));
        eprintln!("frame {f}: right foot height {a:.3}, mirrored left foot {b:.3}");
        assert!((a - b).abs() < 0.05, "frame {f}: {a} vs {b}");
    }
    let a = segment_steps(&take, &StepParams::default()).unwrap();
    let b = segment_steps(&mirror, &StepParams::default()).unwrap();
    assert_eq!(a.left_contacts, b.right_contacts);
    assert_eq!(a.right_contacts, b.left_contacts);
    assert_eq!(a.steps.len(), b.steps.len());
    for (x, y) in a.steps.iter().zip(&b.steps) {
        assert_eq!((x.start, x.end, x.kind), (y.start, y.end, y.kind));
        assert_eq!(x.side, y.side.other());
    }
}
