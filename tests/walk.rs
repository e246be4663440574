//! Walks along a path from chained stance-step models (Bandai walks with turns), foot locking,
//! and bad input of `synthesize`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use motion_atlas::analysis::{
    FootSkate, SkateParams, foot_skate, joint_tracks, max_joint_displacements,
};
use motion_atlas::bvh::Bvh;
use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
use motion_atlas::motion::{Side, Take, find_foot};
use motion_atlas::reduce::Method;
use motion_atlas::stats::{ModelParams, MotionModel, save_model};

/// SFPCA (10 dims) models of the Bandai walk + turn steps, saved once into a folder.
fn walk_models() -> &'static (PathBuf, Vec<MotionModel>) {
    static MODELS: OnceLock<(PathBuf, Vec<MotionModel>)> = OnceLock::new();
    MODELS.get_or_init(|| {
        let toml = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-walk-turn.toml");
        let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("walk-models");
        std::fs::create_dir_all(&dir).unwrap();
        let models: Vec<MotionModel> = db
            .primitives
            .iter()
            .map(|p| {
                let m = MotionModel::build(
                    p,
                    &db.name,
                    &ModelParams::new(Method::Sfpca, 10),
                    &NoProgress,
                )
                .unwrap();
                save_model(&m, &dir.join(format!("{}.mamodel", p.name))).unwrap();
                m
            })
            .collect();
        (dir, models)
    })
}

fn cli(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(args)
        .output()
        .unwrap()
}

fn read_take(path: &Path) -> Take {
    let mut take = Take::from_bvh(&Bvh::from_path(path).unwrap()).unwrap();
    take.skeleton.units = motion_atlas::motion::Units::Centimetres;
    take
}

const PATH: &str = "0,0 0,250 0,500 500,500";

#[test]
fn a_walk_with_a_turn_follows_the_path_without_skating_or_jumps() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (dir, models) = walk_models();
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("walk.bvh");
    let run = cli(&[
        "synthesize".as_ref(),
        dir.as_os_str(),
        "--path".as_ref(),
        PATH.as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let steps = json["steps"].as_array().unwrap();
    assert!(steps.len() >= 14, "{} steps", steps.len());
    for pair in steps.windows(2) {
        assert_ne!(
            pair[0]["primitive"], pair[1]["primitive"],
            "steps alternate"
        );
        assert_eq!(pair[0]["end_frame"], pair[1]["start_frame"]);
    }
    let waypoint_errors: Vec<f64> = json["waypoint_errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(waypoint_errors.len(), 4);
    assert!(
        waypoint_errors.iter().all(|e| *e <= 10.0),
        "waypoint errors (cm) {waypoint_errors:?}"
    );
    // The written file: its skeleton's bone lengths, its frames.
    let take = read_take(&out);
    assert_eq!(take.num_frames() as u64, json["frames"].as_u64().unwrap());
    let sk = &models[0].skeleton;
    for (a, b) in take.skeleton.joints.iter().zip(&sk.joints) {
        assert!(
            (a.bone.length() - b.bone.length()).abs() < 1e-6,
            "{}",
            a.name
        );
    }
    // Foot skating against the captured steps the models were built from.
    let captured = common::captured_steps_of(models, 1.0);
    let walk = common::stance_skate(&take, steps, 1.0);
    let (slide, fast) = (walk.mean_slide(), walk.fast_share());
    let (c_slide, c_fast) = (captured.skate.mean_slide(), captured.skate.fast_share());
    eprintln!(
        "skate (cm / fast share): captured {c_slide:.3} / {c_fast:.4}, walk {slide:.3} / {fast:.4}"
    );
    assert!(
        slide <= 1.2 * c_slide,
        "walk slide {slide} vs captured {c_slide}"
    );
    assert!(
        fast <= 2.0 * c_fast,
        "walk fast share {fast} vs captured {c_fast}"
    );
    // Continuity: no boundary moves a joint more than the captured 99th percentile.
    let p99 = captured.displacement_quantile(0.99);
    for s in &steps[1..] {
        let b = s["start_frame"].as_u64().unwrap() as usize;
        let jump = max_joint_displacements(&take, b - 1, b + 1)[0];
        assert!(
            jump <= p99,
            "boundary at frame {b}: {jump} cm > p99 {p99} cm"
        );
    }
    // An independent reader agrees on frames and bone lengths.
    if let Some(report) = common::run_python_check("check_bvh.py", &[out.as_os_str()], &["bvhio"]) {
        let report: serde_json::Value = serde_json::from_str(&report).unwrap();
        let r = &report[out.to_str().unwrap()];
        assert_eq!(r["frames"].as_u64().unwrap() as usize, take.num_frames());
        assert!(r["bone_length_error"].as_f64().unwrap() < 0.01, "{r}");
    }
}

#[test]
fn foot_locked_samples_skate_no_more_than_the_captured_steps() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (dir, models) = walk_models();
    let captured = common::captured_steps_of(models, 1.0);
    let out = tempfile::tempdir().unwrap();
    let model = dir.join("walk_leftStance.mamodel");
    for lock in ["on", "off"] {
        let run = cli(&[
            "sample".as_ref(),
            model.as_os_str(),
            "--n".as_ref(),
            "40".as_ref(),
            "--seed".as_ref(),
            "1".as_ref(),
            "--foot-lock".as_ref(),
            lock.as_ref(),
            "--out".as_ref(),
            out.path().join(lock).as_os_str(),
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
    let params = SkateParams::from_cm_per_unit(1.0);
    let skate_of = |lock: &str| {
        let mut s = FootSkate::default();
        for entry in std::fs::read_dir(out.path().join(lock)).unwrap() {
            let take = read_take(&entry.unwrap().path());
            let foot = find_foot(&take.skeleton, Side::Left).unwrap();
            let track = &joint_tracks(&take, &[foot])[0];
            s.add(foot_skate(
                track,
                take.skeleton.up,
                1.0 / take.frame_time,
                &params,
            ));
        }
        s
    };
    let (locked, unlocked) = (skate_of("on"), skate_of("off"));
    eprintln!(
        "left-stance skate (cm / fast share): captured {:.3} / {:.4}, unlocked {:.3} / {:.4}, locked {:.3} / {:.4}",
        captured.skate.mean_slide(),
        captured.skate.fast_share(),
        unlocked.mean_slide(),
        unlocked.fast_share(),
        locked.mean_slide(),
        locked.fast_share()
    );
    assert!(locked.mean_slide() <= 1.2 * captured.skate.mean_slide());
    assert!(locked.fast_share() <= 2.0 * captured.skate.fast_share());
}

#[test]
fn a_walk_on_the_cmu_rig_as_glb_is_valid_gltf_with_our_poses() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let (dir, _) = walk_models();
    let character = shared.join("mocap/cmu-bvh11/131_01.bvh");
    let out = tempfile::tempdir().unwrap();
    let (glb, bvh) = (out.path().join("walk.glb"), out.path().join("walk.bvh"));
    for file in [&glb, &bvh] {
        let run = cli(&[
            "synthesize".as_ref(),
            dir.as_os_str(),
            "--path".as_ref(),
            PATH.as_ref(),
            "--character".as_ref(),
            character.as_os_str(),
            "--out".as_ref(),
            file.as_os_str(),
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
    common::assert_valid_gltf(&[&glb]);
    // The same walk as BVH on the same rig: its FK is what the glTF nodes must give, and
    // bvhio reads it.
    let take = Take::from_bvh(&Bvh::from_path(&bvh).unwrap()).unwrap();
    if let Some(report) = common::run_python_check("check_bvh.py", &[bvh.as_os_str()], &["bvhio"]) {
        let report: serde_json::Value = serde_json::from_str(&report).unwrap();
        let r = &report[bvh.to_str().unwrap()];
        assert_eq!(r["frames"].as_u64().unwrap() as usize, take.num_frames());
        assert!(
            r["bone_length_error"].as_f64().unwrap() < 1e-3,
            "{}",
            r["bone_length_error"]
        );
    }
    let rig = Take::from_bvh(&Bvh::from_path(&character).unwrap()).unwrap();
    assert_eq!(take.skeleton.num_joints(), rig.skeleton.num_joints());
    let metres = rig.skeleton.units.cm_per_unit().unwrap() / 100.0;
    let poses = common::GlbPoses::read(&glb);
    assert_eq!(poses.frames, take.num_frames());
    let names: Vec<&str> = take
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(poses.names, names);
    let n = take.num_frames();
    let mut worst: f64 = 0.0;
    for f in [0, n / 2, n - 1] {
        let ours = take.positions(f);
        for (a, b) in ours.iter().zip(poses.positions(f)) {
            worst = worst.max((*a * metres).distance(b));
        }
    }
    eprintln!(
        "glTF joints vs BVH FK: largest difference {:.4} cm",
        worst * 100.0
    );
    assert!(worst < 0.001, "{worst} m");
    // Blender's importer: bone heads at the first, middle and last frame (its Z-up axes are
    // glTF's (x, -z, y)).
    let fps = (1.0 / take.frame_time).round() as u32;
    let frames = [0, n / 2, n - 1];
    if let Some(heads) = common::blender_bone_heads(&glb, fps, &frames) {
        let mut worst: f64 = 0.0;
        for f in frames {
            let ours = take.positions(f);
            for (joint, p) in take.skeleton.joints.iter().zip(ours) {
                let h = &heads[f.to_string()][&joint.name];
                let h: Vec<f64> = h
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                let p = p * metres;
                worst = worst.max(glam::DVec3::new(h[0], h[2], -h[1]).distance(p));
            }
        }
        eprintln!(
            "Blender's bone heads vs our FK: largest difference {:.4} cm",
            worst * 100.0
        );
        assert!(worst < 0.001, "{} cm", worst * 100.0);
    }
}

#[test]
fn a_sample_at_60_fps_has_twice_the_frames_of_one_at_30_and_the_same_duration() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (dir, models) = walk_models();
    let model = dir.join(format!("{}.mamodel", models[0].name));
    let out = tempfile::tempdir().unwrap();
    let mut takes = Vec::new();
    for (fps, format) in [("30", "bvh"), ("60", "bvh"), ("60", "glb")] {
        let folder = out.path().join(format!("{fps}-{format}"));
        let run = cli(&[
            "sample".as_ref(),
            model.as_os_str(),
            "--out".as_ref(),
            folder.as_os_str(),
            "--fps".as_ref(),
            fps.as_ref(),
            "--format".as_ref(),
            format.as_ref(),
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let file = std::fs::read_dir(&folder)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        if format == "glb" {
            common::assert_valid_gltf(&[&file]);
            assert_eq!(
                common::GlbPoses::read(&file).frames,
                takes.last().map_or(0, Take::num_frames)
            );
        } else {
            takes.push(read_take(&file));
        }
    }
    let (a, b) = (&takes[0], &takes[1]);
    assert!((a.frame_time - 1.0 / 30.0).abs() < 1e-6 && (b.frame_time - 1.0 / 60.0).abs() < 1e-6);
    assert_eq!(
        b.num_frames(),
        2 * a.num_frames() - 1,
        "frames at 60 and at 30 fps"
    );
    let duration = |t: &Take| (t.num_frames() - 1) as f64 * t.frame_time;
    assert!(
        (duration(a) - duration(b)).abs() < 1e-4,
        "{} s and {} s",
        duration(a),
        duration(b)
    );
    // Every other frame at 60 fps is a frame at 30 fps.
    for f in 0..a.num_frames() {
        let d = (a.root_translation[f] - b.root_translation[2 * f]).length();
        assert!(d < 1e-3, "frame {f}: {d}");
    }
    // A rate of zero is refused before anything is written.
    let bad = out.path().join("zero");
    let run = cli(&[
        "sample".as_ref(),
        model.as_os_str(),
        "--out".as_ref(),
        bad.as_os_str(),
        "--fps".as_ref(),
        "0".as_ref(),
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && err.contains("--fps 0"), "{err}");
    assert!(!bad.exists());
}

#[test]
fn synthesize_rejects_bad_input_and_leaves_no_file() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (dir, _) = walk_models();
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("bad.bvh");
    let fail = |extra: &[&str], expected: &str| {
        let mut args: Vec<&std::ffi::OsStr> = vec!["synthesize".as_ref(), dir.as_os_str()];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        args.extend(["--out".as_ref(), out.as_os_str()]);
        let run = cli(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{extra:?} should fail");
        assert!(stderr.contains(expected), "{extra:?}: {stderr}");
        assert!(!out.exists(), "{extra:?} left a file");
    };
    fail(&["--path", "0,0 0,abc"], "waypoint 2 `0,abc`: expected X,Z");
    fail(&["--path", "0,0"], "at least 2 waypoints");
    fail(
        &["--path", "0,0 0,500", "--fps", "0"],
        "--fps 0: expected a positive number",
    );
    fail(
        &["--path", "0,0 0,500", "--fps", "-30"],
        "--fps -30: expected a positive number",
    );
    fail(
        &["--path", "0,0 0,0 5,5"],
        "waypoints 0 and 1 are the same point",
    );
    fail(
        &["--path", "0,0 0,500", "--sequence", "walk_leftStance,jump"],
        "no model of primitive `jump`",
    );
    // A folder with models of another skeleton.
    let demo_dir = out_dir.path().join("demo");
    let demo = motion_atlas::demo::write_demo_database(&demo_dir).unwrap();
    let db = build_database(&DatabaseConfig::from_path(&demo).unwrap(), &NoProgress).unwrap();
    let mixed = out_dir.path().join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    std::fs::copy(
        dir.join("walk_leftStance.mamodel"),
        mixed.join("walk_leftStance.mamodel"),
    )
    .unwrap();
    let p = db.primitives.iter().find(|p| p.steps.is_some()).unwrap();
    let mut m =
        MotionModel::build(p, &db.name, &ModelParams::new(Method::Fpca, 4), &NoProgress).unwrap();
    m.name = "demo_step".into();
    save_model(&m, &mixed.join("other.mamodel")).unwrap();
    let run = cli(&[
        "synthesize".as_ref(),
        mixed.as_os_str(),
        "--path".as_ref(),
        "0,0 0,500".as_ref(),
        "--sequence".as_ref(),
        format!("walk_leftStance,{}", m.name).as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && stderr.contains("different skeletons"),
        "{stderr}"
    );
    assert!(!out.exists());
    // Waypoints 5 cm apart, much shorter than a step: a file, and either a warning with the
    // achieved error or every waypoint met, with no step below its model's floor.
    let run = cli(&[
        "synthesize".as_ref(),
        dir.as_os_str(),
        "--path".as_ref(),
        "0,0 0,5 5,5".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let warned = stderr.contains("warning: the walk passes waypoint")
        || stderr.contains("is unlikely under its model");
    if !warned {
        let errors = json["waypoint_errors"].as_array().unwrap();
        assert!(errors.iter().all(|e| e.as_f64().unwrap() <= 10.0), "{json}");
        for step in json["steps"].as_array().unwrap() {
            let (l, floor) = (
                step["log_likelihood"].as_f64().unwrap(),
                step["floor"].as_f64().unwrap(),
            );
            assert!(l >= floor, "step below its floor without a warning: {step}");
        }
    }
    assert!(out.exists());
}
