//! Scenes (`synthesize --scene`): real starts and stops on the CMU rig, a real reach on the
//! Bandai rig, and bad input. Every check reads the written BVH back through our FK.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use glam::DVec3;
use motion_atlas::analysis::{joint_tracks, max_joint_displacements};
use motion_atlas::bvh::Bvh;
use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
use motion_atlas::motion::{Pose, Side, Take, find_foot};
use motion_atlas::reduce::Method;
use motion_atlas::stats::{ModelParams, MotionModel, save_model};

/// SFPCA (10 dims, fewer where a primitive has fewer clips) models of a scene database, saved
/// once into a folder.
fn models_of(toml: &str, name: &str) -> (PathBuf, Vec<MotionModel>) {
    let toml = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(toml);
    models_of_path(&toml, name)
}

fn models_of_path(toml: &Path, name: &str) -> (PathBuf, Vec<MotionModel>) {
    let db = build_database(&DatabaseConfig::from_path(toml).unwrap(), &NoProgress).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let models = db
        .primitives
        .iter()
        .filter(|p| p.num_clips() >= 2)
        .map(|p| {
            let params = ModelParams::new(Method::Sfpca, 10);
            let m = MotionModel::build(p, &db.name, &params, &NoProgress).unwrap();
            save_model(&m, &dir.join(format!("{}.mamodel", p.name))).unwrap();
            m
        })
        .collect();
    (dir, models)
}

fn cmu_models() -> &'static (PathBuf, Vec<MotionModel>) {
    static MODELS: OnceLock<(PathBuf, Vec<MotionModel>)> = OnceLock::new();
    MODELS.get_or_init(|| models_of("assets/cmu-scene.toml", "cmu-scene-models"))
}

/// The built-in demo database's models (SFPCA, 10 dims).
fn demo_models() -> &'static (PathBuf, Vec<MotionModel>) {
    static MODELS: OnceLock<(PathBuf, Vec<MotionModel>)> = OnceLock::new();
    MODELS.get_or_init(|| {
        let data = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scene-demo-data");
        let toml = motion_atlas::demo::write_demo_database(&data).unwrap();
        models_of_path(&toml, "demo-scene-models")
    })
}

fn bandai_models() -> &'static (PathBuf, Vec<MotionModel>) {
    static MODELS: OnceLock<(PathBuf, Vec<MotionModel>)> = OnceLock::new();
    MODELS.get_or_init(|| models_of("assets/bandai-scene.toml", "bandai-scene-models"))
}

fn cli(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs `synthesize DIR --scene SCENE --out OUT --json` and returns the report and the take.
fn synthesize(dir: &Path, scene: &str, out_dir: &Path) -> (serde_json::Value, Take) {
    let scene_path = out_dir.join("scene.toml");
    std::fs::write(&scene_path, scene).unwrap();
    let out = out_dir.join("scene.bvh");
    let run = cli(&[
        "synthesize".as_ref(),
        dir.as_os_str(),
        "--scene".as_ref(),
        scene_path.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&run.stderr));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let take = Take::from_bvh(&Bvh::from_path(&out).unwrap()).unwrap();
    assert_eq!(take.num_frames() as u64, json["frames"].as_u64().unwrap());
    if let Some(report) = common::run_python_check("check_bvh.py", &[out.as_os_str()], &["bvhio"]) {
        let report: serde_json::Value = serde_json::from_str(&report).unwrap();
        let r = &report[out.to_str().unwrap()];
        assert_eq!(r["frames"].as_u64().unwrap() as usize, take.num_frames());
    }
    (json, take)
}

/// The world positions of `joints` on every frame.
fn tracks(take: &Take, joints: &[usize]) -> Vec<Vec<DVec3>> {
    joint_tracks(take, joints)
}

/// Over `frames`: the root's largest ground speed and each ankle's largest speed (cm/s), each
/// measured over ±0.1 s (the segmenter's rest rule; a per-frame difference at 120 fps is
/// mostly capture jitter).
fn speeds(take: &Take, frames: std::ops::Range<usize>, cm: f64) -> (f64, [f64; 2]) {
    let fps = 1.0 / take.frame_time;
    let half = ((0.1 * fps).round() as usize).max(1);
    let n = take.num_frames();
    let up = take.skeleton.up;
    let root = &take.root_translation;
    let feet: Vec<usize> = [Side::Left, Side::Right]
        .iter()
        .map(|s| find_foot(&take.skeleton, *s).unwrap())
        .collect();
    let ankles = tracks(take, &feet);
    let mut root_speed = 0.0f64;
    let mut feet_speed = [0.0f64; 2];
    for f in frames {
        let (a, b) = (f.saturating_sub(half), (f + half).min(n - 1));
        let dt = (b - a) as f64 / fps;
        root_speed = root_speed.max(up.on_ground(root[b] - root[a]).length() / dt * cm);
        for k in 0..2 {
            feet_speed[k] = feet_speed[k].max(ankles[k][b].distance(ankles[k][a]) / dt * cm);
        }
    }
    (root_speed, feet_speed)
}

/// "At rest": over the first (last) 0.25 s the root's ground speed is below 5 cm/s and both
/// ankles move slower than 5 cm/s (planted).
fn assert_at_rest(take: &Take, cm: f64, ends: &[&str]) {
    let n = take.num_frames();
    let quarter = (0.25 / take.frame_time).round() as usize;
    for (name, range) in [("start", 0..quarter), ("end", n - quarter..n)] {
        if !ends.contains(&name) {
            continue;
        }
        let (root, feet) = speeds(take, range, cm);
        eprintln!("{name}: root {root:.2} cm/s, ankles {feet:.2?} cm/s");
        assert!(root < 5.0, "{name}: root ground speed {root} cm/s");
        assert!(
            feet.iter().all(|v| *v < 5.0),
            "{name}: ankle speeds {feet:?}"
        );
    }
}

/// The frames where one action or step ends and the next begins.
fn joins(json: &serde_json::Value) -> Vec<usize> {
    let mut out: Vec<usize> = json["actions"]
        .as_array()
        .unwrap()
        .iter()
        .chain(json["steps"].as_array().unwrap())
        .map(|a| a["start_frame"].as_u64().unwrap() as usize)
        .filter(|f| *f > 0)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

fn assert_joins_within(take: &Take, json: &serde_json::Value, p99: f64, cm: f64) {
    for b in joins(json) {
        let jump = max_joint_displacements(take, b - 1, b + 1)[0] * cm;
        assert!(jump <= p99, "join at frame {b}: {jump} cm > p99 {p99} cm");
    }
}

/// Each ankle's path length over `frames` (cm).
fn feet_travel(take: &Take, frames: std::ops::Range<usize>, cm: f64) -> [f64; 2] {
    let feet: Vec<usize> = [Side::Left, Side::Right]
        .iter()
        .map(|s| find_foot(&take.skeleton, *s).unwrap())
        .collect();
    let tracks = tracks(take, &feet);
    let mut out = [0.0; 2];
    for (k, t) in tracks.iter().enumerate() {
        out[k] = t[frames.clone()]
            .windows(2)
            .map(|w| w[0].distance(w[1]) * cm)
            .sum();
    }
    out
}

/// The fastest joint's speed (cm/s, frame to frame) over `frames`.
fn fastest_joint(take: &Take, frames: std::ops::Range<usize>) -> f64 {
    // The quality report's speed `k` joins frames `k` and `k + 1`.
    let motion = motion_atlas::analysis::TakeMotion::measure(take);
    motion.speed[frames.start..frames.end.saturating_sub(1)]
        .iter()
        .map(|(v, _)| v * motion.cm_per_unit)
        .fold(0.0, f64::max)
}

/// Real starts and stops: start → 4 m → 90° turn → 3 m → (end, where the takes give a model)
/// → stand 1 s, on the CMU rig.
#[test]
fn a_cmu_scene_follows_its_path_without_skating_or_jumps() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (_, models) = cmu_models();
    let count = |name: &str| {
        models
            .iter()
            .find(|m| m.name == name)
            .map_or(0, |m| m.num_training_clips())
    };
    eprintln!(
        "clips (mirrored): start L {} R {}, cycle L {} R {}, end L {} R {}, stand {}",
        count("walkStart_leftStance"),
        count("walkStart_rightStance"),
        count("walk_leftStance"),
        count("walk_rightStance"),
        count("walkEnd_leftStance"),
        count("walkEnd_rightStance"),
        count("stand")
    );
    let (json, take, cm) = cmu_scene();
    cmu_scene_checks(models, &json, &take, cm);
}

/// The CMU scene: start → 4 m → 90° turn → 3 m → stand 1 s.
fn cmu_scene() -> (serde_json::Value, Take, f64) {
    let (dir, models) = cmu_models();
    let cm = models[0].skeleton.units.cm_per_unit().unwrap();
    let (x, z) = (400.0 / cm, 300.0 / cm);
    let scene =
        format!("[[action]]\nwalk = [[0, 0], [{x}, 0], [{x}, {z}]]\n[[action]]\nstand = 1.0\n");
    let out = tempfile::tempdir().unwrap();
    let (json, take) = synthesize(dir, &scene, out.path());
    (json, take, cm)
}

/// Known gaps on these takes (two start clips per side, so the start models have one spatial
/// dimension): the synthesized start step's root still moves 5.4 cm/s over its first 0.25 s,
/// its join to the first cycle step moves a joint 1.8 cm against a captured p99 of 1.0 cm, and
/// with no end-step model the walk ends mid-stride, so the stand after it begins with a foot
/// in the air.
#[test]
#[ignore = "issue 32: on the CMU takes the start step is not yet at rest nor joined within p99, and there are no end steps"]
fn a_cmu_scene_starts_and_ends_at_rest_with_smooth_joins() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (_, models) = cmu_models();
    let (json, take, cm) = cmu_scene();
    let p99 = common::captured_steps_of(models, cm).displacement_quantile(0.99);
    assert_at_rest(&take, cm, &["start", "end"]);
    assert_joins_within(&take, &json, p99, cm);
}

fn cmu_scene_checks(models: &[MotionModel], json: &serde_json::Value, take: &Take, cm: f64) {
    let steps = json["steps"].as_array().unwrap();
    let kinds: Vec<&str> = steps
        .iter()
        .map(|s| s["primitive"].as_str().unwrap())
        .collect();
    assert!(kinds[0].starts_with("walkStart_"), "{kinds:?}");
    // An end step wherever the folder has one (these takes give too few for a model).
    let has_end = models.iter().any(|m| m.name.starts_with("walkEnd_"));
    assert_eq!(
        kinds[kinds.len() - 1].starts_with("walkEnd_"),
        has_end,
        "{kinds:?}"
    );
    let errors: Vec<f64> = json["waypoint_errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() * cm)
        .collect();
    assert!(
        errors.iter().all(|e| *e <= 10.0),
        "waypoint errors (cm) {errors:?}"
    );
    let captured = common::captured_steps_of(models, cm);
    let skate = common::stance_skate(take, steps, cm);
    let (slide, fast) = (skate.mean_slide(), skate.fast_share());
    let (c_slide, c_fast) = (captured.skate.mean_slide(), captured.skate.fast_share());
    eprintln!(
        "skate (cm / fast share): captured {c_slide:.3} / {c_fast:.4}, scene {slide:.3} / {fast:.4}"
    );
    assert!(
        slide <= 1.2 * c_slide,
        "slide {slide} vs captured {c_slide}"
    );
    assert!(
        fast <= 2.0 * c_fast,
        "fast share {fast} vs captured {c_fast}"
    );
    let stand = &json["actions"][1];
    assert_eq!(stand["kind"], "stand");
    assert_eq!(stand["primitive"], "stand");
}

/// The right hand's position at the apex (farthest from its start) of each captured reach,
/// in the reach's root-normalized frame, from the model's training clips.
fn captured_apexes(model: &MotionModel, hand: usize) -> Vec<DVec3> {
    let d = model.reduction.feature_dims();
    let nj = model.skeleton.num_joints();
    model
        .training_latent
        .chunks(model.latent_dims())
        .map(|x| {
            let clip = model.decode(x);
            let mut positions = vec![DVec3::ZERO; nj];
            let mut start = None;
            let mut best = (f64::NEG_INFINITY, DVec3::ZERO);
            for f in 0..clip.num_frames {
                motion_atlas::motion::features::frame_positions(
                    &model.skeleton,
                    &clip.features[f * d..(f + 1) * d],
                    &mut positions,
                );
                let s = *start.get_or_insert(positions[hand]);
                let dist = positions[hand].distance(s);
                if dist > best.0 {
                    best = (dist, positions[hand]);
                }
            }
            best.1
        })
        .collect()
}

/// The placement of the clip that begins at `frame`: the root's ground position one frame
/// before extrapolated, and the rotation about up from the canonical direction to the hips'
/// heading there (the rule the scene places clips by).
fn placement_at(take: &Take, frame: usize) -> (glam::DQuat, DVec3) {
    let sk = &take.skeleton;
    let mut pose = Pose::new(sk);
    pose.compute(take, frame);
    let forward =
        motion_atlas::motion::heading(sk, &pose.positions, take.rotations[frame * sk.num_joints()]);
    let canonical = motion_atlas::motion::canonical_forward(sk.up);
    let up = sk.up.vector();
    let angle = canonical
        .cross(forward)
        .dot(up)
        .atan2(canonical.dot(forward));
    (
        glam::DQuat::from_axis_angle(up, angle),
        sk.up.on_ground(take.root_translation[frame]),
    )
}

/// A real reach: stand 0.5 s → reach 10 cm from a captured apex → stand 1 s, on the Bandai rig.
#[test]
fn a_bandai_reach_meets_its_target_with_the_feet_still() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (dir, models) = bandai_models();
    let reach = models.iter().find(|m| m.name == "reach_rightHand").unwrap();
    let hand = reach.skeleton.joint_index("Hand_R").unwrap();
    let apexes = captured_apexes(reach, hand);
    let out = tempfile::tempdir().unwrap();
    // Where the reach will stand: solve once with any target, read the placement back.
    let scene = |target: DVec3| {
        format!(
            "[[action]]\nstand = 0.5\n[[action]]\nreach = \"reach_rightHand\"\njoint = \"Hand_R\"\n\
             target = [{}, {}, {}]\n[[action]]\nstand = 1.0\n",
            target.x, target.y, target.z
        )
    };
    let (first, take) = synthesize(dir, &scene(apexes[0]), out.path());
    let start = first["actions"][1]["start_frame"].as_u64().unwrap() as usize;
    let (rotation, offset) = placement_at(&take, start);
    // 10 cm from the first captured apex, sideways and up.
    let local = apexes[0] + DVec3::new(6.0, 8.0, 0.0);
    let target = rotation * local + offset;
    let (json, take) = synthesize(dir, &scene(target), out.path());
    let action = &json["actions"][1];
    assert_eq!(action["kind"], "reach");
    let error = action["target_error"].as_f64().unwrap();
    let frame = action["reach_frame"].as_u64().unwrap() as usize;
    let mut pose = Pose::new(&take.skeleton);
    pose.compute(&take, frame);
    let measured = pose.positions[hand].distance(target);
    eprintln!("reach: hand {measured:.3} cm from the target (report {error:.3}) at frame {frame}");
    assert!(measured < 2.0, "hand {measured} cm from the target");
    assert!((measured - error).abs() < 1e-3, "{measured} vs {error}");
    let range = action["start_frame"].as_u64().unwrap() as usize..take.num_frames();
    let travel = feet_travel(&take, range, 1.0);
    eprintln!("feet travel during the reach and the stand: {travel:.3?} cm");
    assert!(travel.iter().all(|t| *t < 0.5), "{travel:?}");
    // Stands that stand: every joint slower than the rest speed in both (the takes' still
    // stretches hold the hand up, so there is no stand model and each stand holds a pose).
    for i in [0, 2] {
        let a = &json["actions"][i];
        assert_eq!(a["kind"], "stand");
        let range =
            a["start_frame"].as_u64().unwrap() as usize..a["end_frame"].as_u64().unwrap() as usize;
        let fastest = fastest_joint(&take, range.clone());
        eprintln!("stand {range:?}: fastest joint {fastest:.1} cm/s");
        assert!(
            fastest < motion_atlas::motion::REST_SPEED_CM,
            "stand {range:?}: a joint at {fastest} cm/s"
        );
    }
    let captured = common::captured_steps_of(models, 1.0);
    let p99 = captured.displacement_quantile(0.99);
    assert_joins_within(&take, &json, p99, 1.0);
}

/// Walk → reach on the Bandai models (no end steps there): what the join does.
#[test]
fn a_bandai_walk_then_reach_joins_within_the_captured_jumps() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (dir, models) = bandai_models();
    let reach = models.iter().find(|m| m.name == "reach_rightHand").unwrap();
    let hand = reach.skeleton.joint_index("Hand_R").unwrap();
    let apex = captured_apexes(reach, hand)[0];
    let out = tempfile::tempdir().unwrap();
    let scene = |target: DVec3| {
        format!(
            "[[action]]\nwalk = [[0, 0], [0, 300]]\n[[action]]\nreach = \"reach_rightHand\"\n\
             joint = \"Hand_R\"\ntarget = [{}, {}, {}]\n[[action]]\nstand = 1.0\n",
            target.x, target.y, target.z
        )
    };
    let (first, take) = synthesize(dir, &scene(apex), out.path());
    let start = first["actions"][1]["start_frame"].as_u64().unwrap() as usize;
    let (rotation, offset) = placement_at(&take, start);
    let target = rotation * apex + offset;
    let (json, take) = synthesize(dir, &scene(target), out.path());
    let b = json["actions"][1]["start_frame"].as_u64().unwrap() as usize;
    let jump = max_joint_displacements(&take, b - 1, b + 1)[0];
    let fps = 1.0 / take.frame_time;
    let speed = |f: usize| {
        take.skeleton
            .up
            .on_ground(take.root_translation[f] - take.root_translation[f - 1])
            .length()
            * fps
    };
    let quarter = (0.25 * fps).round() as usize;
    eprintln!(
        "walk → reach join at frame {b}: largest joint displacement {jump:.2} cm; root speed \
         {:.1} cm/s before, {:.1} cm/s 0.25 s after",
        speed(b - 1),
        speed(b + quarter)
    );
    let p99 = common::captured_steps_of(models, 1.0).displacement_quantile(0.99);
    assert!(jump <= p99, "join {jump} cm > p99 {p99} cm");
    let error = json["actions"][1]["target_error"].as_f64().unwrap();
    assert!(error < 2.0, "hand {error} cm from the target");
}

/// The built-in demo, the whole scene: start → about 6 m with two 90° turns → end → reach
/// with the right hand 10 cm from a demo reach's apex, where the walk ends → stand 1 s.
#[test]
fn the_demo_makes_the_whole_scene() {
    let (dir, models) = demo_models();
    let reach = models.iter().find(|m| m.name == "reach_rightHand").unwrap();
    let hand = reach.skeleton.joint_index("Hand_R").unwrap();
    let apex = captured_apexes(reach, hand)[0];
    let out = tempfile::tempdir().unwrap();
    let scene = |target: DVec3| {
        format!(
            "[[action]]\nwalk = [[0, 0], [0, 200], [200, 200], [200, 400]]\n[[action]]\n\
             reach = \"reach_rightHand\"\njoint = \"Hand_R\"\ntarget = [{}, {}, {}]\n\
             [[action]]\nstand = 1.0\n",
            target.x, target.y, target.z
        )
    };
    let (first, take) = synthesize(dir, &scene(apex), out.path());
    let start = first["actions"][1]["start_frame"].as_u64().unwrap() as usize;
    let (rotation, offset) = placement_at(&take, start);
    let target = rotation * (apex + DVec3::new(0.0, 6.0, 8.0)) + offset;
    let (json, take) = synthesize(dir, &scene(target), out.path());
    let steps = json["steps"].as_array().unwrap();
    let names: Vec<&str> = steps
        .iter()
        .map(|s| s["primitive"].as_str().unwrap())
        .collect();
    eprintln!("steps: {names:?}");
    assert!(names[0].starts_with("walkStart_"), "{names:?}");
    assert!(names[names.len() - 1].starts_with("walkEnd_"), "{names:?}");
    assert_at_rest(&take, 1.0, &["start", "end"]);
    let errors: Vec<f64> = json["waypoint_errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    eprintln!("waypoint errors (cm) {errors:.2?}");
    assert!(
        errors.iter().all(|e| *e <= 10.0),
        "waypoint errors (cm) {errors:?}"
    );
    for s in steps {
        let model = models.iter().find(|m| m.name == s["primitive"]).unwrap();
        let mut ll = model.training_log_likelihoods();
        ll.sort_by(f64::total_cmp);
        let floor = ll[ll.len() / 100];
        let got = s["log_likelihood"].as_f64().unwrap();
        assert!(
            got >= floor,
            "{}: log-likelihood {got} < 1st percentile {floor}",
            s["primitive"]
        );
    }
    let action = &json["actions"][1];
    let frame = action["reach_frame"].as_u64().unwrap() as usize;
    let mut pose = Pose::new(&take.skeleton);
    pose.compute(&take, frame);
    let error = pose.positions[hand].distance(target);
    eprintln!("reach: hand {error:.3} cm from the target");
    assert!(error < 2.0, "hand {error} cm from the target");
    let captured = common::captured_steps_of(models, 1.0);
    let skate = common::stance_skate(&take, steps, 1.0);
    let (slide, fast) = (skate.mean_slide(), skate.fast_share());
    let (c_slide, c_fast) = (captured.skate.mean_slide(), captured.skate.fast_share());
    eprintln!(
        "skate (cm / fast share): captured {c_slide:.3} / {c_fast:.4}, scene {slide:.3} / {fast:.4}"
    );
    assert!(
        slide <= 1.2 * c_slide,
        "slide {slide} vs captured {c_slide}"
    );
    assert!(
        fast <= 2.0 * c_fast,
        "fast share {fast} vs captured {c_fast}"
    );
    let range = action["start_frame"].as_u64().unwrap() as usize..take.num_frames();
    let travel = feet_travel(&take, range, 1.0);
    eprintln!("feet travel during the reach and the stand: {travel:.3?} cm");
    assert!(travel.iter().all(|t| *t < 0.5), "{travel:?}");
    // The demo's reaches hold the hand at the target; the stand with hanging arms after it
    // lowers the hand over its second, not in one 0.25 s blend (517 cm/s).
    let stand = &json["actions"][2];
    assert_eq!(stand["kind"], "stand");
    let range = stand["start_frame"].as_u64().unwrap() as usize
        ..stand["end_frame"].as_u64().unwrap() as usize;
    let fastest = fastest_joint(&take, range);
    eprintln!("stand after the reach: fastest joint {fastest:.1} cm/s");
    assert!(fastest < 150.0, "{fastest}");
    let p99 = captured.displacement_quantile(0.99);
    assert_joins_within(&take, &json, p99, 1.0);
}

#[test]
fn bad_scenes_get_clear_errors() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let (dir, _) = cmu_models();
    let out = tempfile::tempdir().unwrap();
    let cases = [
        (
            "[[action]]\nreach = \"reach_rightHand\"\njoint = \"RightHand\"\ntarget = [1, 2, 3]\n",
            "no model of primitive `reach_rightHand` (models: stand,",
        ),
        (
            "[[action]]\nreach = \"walk_leftStance\"\njoint = \"RightHand\"\ntarget = [1, 2, 3]\n",
            "is a model of stance steps, not a reach",
        ),
        (
            "[[action]]\nstand = 1\n[[action]]\nwalk = [[0, 0], [30, 0]]\nat = 1\n",
            "line 5: `at`",
        ),
        (
            "[[action]]\nstand = 1\nprimitive = \"nope\"\n",
            "no model of primitive `nope`",
        ),
    ];
    for (scene, expected) in cases {
        let path = out.path().join("bad.toml");
        std::fs::write(&path, scene).unwrap();
        let run = cli(&[
            "synthesize".as_ref(),
            dir.as_os_str(),
            "--scene".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            out.path().join("x.bvh").as_os_str(),
        ]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{scene}");
        assert!(
            stderr.contains(expected) && stderr.contains("bad.toml"),
            "{scene}: {stderr}"
        );
        assert!(!out.path().join("x.bvh").exists());
    }
}
