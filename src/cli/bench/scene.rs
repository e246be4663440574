//! `bench scene`: a whole scene (start → walk with two 90° turns → end → reach → stand) from
//! scratch, then warm re-solves while a waypoint or the reach target moves, as a live edit
//! does; and a 16-step walk's warm re-solves. One core.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;

use crate::cli::CliResult;
use crate::database::{DatabaseConfig, build_database};
use crate::motion::features;
use crate::progress::NoProgress;
use crate::reduce::Method;
use crate::stats::{
    Action, ModelParams, MotionModel, ReachAt, Scene, SceneContext, SceneError, SceneModels,
    SceneParams, SceneSolution, Shot, build_models, ground_point,
};

/// The models: a folder of model files, or SFPCA (10 dims) models of a database (the built-in
/// demo by default).
fn models(source: Option<&Path>) -> anyhow::Result<Vec<MotionModel>> {
    if let Some(dir) = source.filter(|p| p.is_dir()) {
        return Ok(crate::cli::walk::load_models(dir)?
            .into_iter()
            .map(|(_, m)| m)
            .collect());
    }
    let toml: PathBuf = match source {
        Some(p) => p.to_path_buf(),
        None => crate::demo::write_demo_database(&crate::demo::default_demo_dir())?,
    };
    let started = Instant::now();
    let db = build_database(&DatabaseConfig::from_path(&toml)?, &NoProgress)?;
    let primitives: Vec<&crate::database::Primitive> = db
        .primitives
        .iter()
        .filter(|p| p.num_clips() >= 2)
        .collect();
    let progress: Vec<&dyn crate::progress::Progress> =
        primitives.iter().map(|_| &NoProgress as _).collect();
    let models = build_models(
        &primitives,
        &db.name,
        &ModelParams::new(Method::Sfpca, 10),
        &progress,
    )
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    println!(
        "built {} SFPCA models (10 dims) of {} in {:.1} s",
        models.len(),
        db.name,
        started.elapsed().as_secs_f64()
    );
    Ok(models)
}

/// Mean and max of a list of milliseconds.
fn mean_max(ms: &[f64]) -> (f64, f64) {
    let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
    (mean, ms.iter().fold(0.0, |a: f64, b| a.max(*b)))
}

/// The largest difference between two shots' waypoint errors and reach target errors.
fn error_difference(a: &Shot, b: &Shot) -> (f64, f64) {
    let waypoints = a
        .waypoint_errors
        .iter()
        .zip(&b.waypoint_errors)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let targets = a
        .actions
        .iter()
        .zip(&b.actions)
        .filter_map(|(x, y)| Some((x.target_error? - y.target_error?).abs()))
        .fold(0.0, f64::max);
    (waypoints, targets)
}

/// Re-solves `scene` 20 times, each after `edit` moves something, warm from the previous
/// solution; prints mean and max ms and the largest error difference to a full solve.
fn warm_run(
    label: &str,
    context: &SceneContext<'_>,
    scene: &Scene,
    start: &SceneSolution,
    params: &SceneParams,
    cm: f64,
    edit: impl Fn(&mut Scene, usize),
) -> Result<(), SceneError> {
    let mut times = Vec::new();
    let (mut worst_waypoint, mut worst_target) = (0.0f64, 0.0f64);
    let mut solution = start.clone();
    for i in 0..20 {
        let mut moved = scene.clone();
        edit(&mut moved, i);
        let t = Instant::now();
        let warm = context.solve(&moved, params, Some(&solution), &NoProgress)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        let full = context.solve(&moved, params, None, &NoProgress)?;
        let (w, r) = error_difference(&warm, &full);
        worst_waypoint = worst_waypoint.max(w * cm);
        worst_target = worst_target.max(r * cm);
        solution = warm.solution;
    }
    let (mean, max) = mean_max(&times);
    println!(
        "{label} (20×, warm): mean {mean:.1} ms, max {max:.1} ms; against a full solve: waypoint \
         errors within {worst_waypoint:.2} cm, target errors within {worst_target:.2} cm"
    );
    Ok(())
}

/// The `reach_rightHand` model and its right hand.
fn reach_and_hand<'a>(refs: &[&'a MotionModel]) -> anyhow::Result<(&'a MotionModel, usize)> {
    let reach = refs
        .iter()
        .find(|m| m.name == "reach_rightHand")
        .ok_or_else(|| anyhow::Error::msg("no `reach_rightHand` model"))?;
    let hand = reach
        .skeleton
        .joint_index("Hand_R")
        .or_else(|| reach.skeleton.joint_index("RightHand"))
        .ok_or_else(|| anyhow::Error::msg("no right-hand joint"))?;
    Ok((reach, hand))
}

/// The apex of the first captured reach (its hand farthest from where it starts), in the
/// reach's own frame.
fn reach_apex(reach: &MotionModel, hand: usize) -> DVec3 {
    let x = &reach.training_latent[..reach.latent_dims()];
    let clip = reach.decode(x);
    let d = features::dims(&reach.skeleton);
    let mut positions = vec![DVec3::ZERO; reach.skeleton.num_joints()];
    let mut start = None;
    let mut best = (f64::NEG_INFINITY, DVec3::ZERO);
    for row in clip.features.chunks_exact(d) {
        features::frame_positions(&reach.skeleton, row, &mut positions);
        let s = *start.get_or_insert(positions[hand]);
        if positions[hand].distance(s) > best.0 {
            best = (positions[hand].distance(s), positions[hand]);
        }
    }
    best.1
}

/// `apex` (in the reach's frame) moved 6 cm up and 8 cm forward, placed where the shot is on
/// `frame` (its root on the ground, its heading).
fn at_walk_end(shot: &crate::stats::Shot, frame: usize, apex: DVec3, cm: f64) -> DVec3 {
    let sk = &shot.take.skeleton;
    let mut pose = crate::motion::Pose::new(sk);
    pose.compute(&shot.take, frame);
    let up = sk.up.vector();
    let forward = crate::motion::heading(
        sk,
        &pose.positions,
        shot.take.rotations[frame * sk.num_joints()],
    );
    let canonical = crate::motion::canonical_forward(sk.up);
    let rotation = glam::DQuat::from_axis_angle(
        up,
        canonical
            .cross(forward)
            .dot(up)
            .atan2(canonical.dot(forward)),
    );
    let offset = sk.up.on_ground(shot.take.root_translation[frame]);
    rotation * (apex + (up * 6.0 + canonical * 8.0) / cm) + offset
}

pub fn bench_scene(source: Option<&Path>, repeat: usize) -> CliResult {
    let models = models(source)?;
    let refs: Vec<&MotionModel> = models.iter().collect();
    let context = SceneContext::new(SceneModels::from_models(&refs))?;
    let first = refs
        .iter()
        .find(|m| m.steps.is_some())
        .ok_or_else(|| anyhow::Error::msg("no stance-step models"))?;
    let sk = &first.skeleton;
    let cm = sk.units.cm_per_unit().unwrap_or(1.0);
    let at = |x: f64, z: f64| ground_point(sk.up, x / cm, z / cm);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let params = SceneParams::default();
    let (reach, hand) = reach_and_hand(&refs)?;
    let hand_name = reach.skeleton.joints[hand].name.clone();
    // The scene: about 6 m with two 90° turns, then a reach 10 cm from the mean reach's apex
    // where the walk ends, then 1 s standing.
    let mut scene = Scene {
        actions: vec![
            Action::Walk {
                waypoints: vec![
                    at(0.0, 0.0),
                    at(0.0, 200.0),
                    at(200.0, 200.0),
                    at(200.0, 400.0),
                ],
            },
            Action::Reach {
                primitive: reach.name.clone(),
                joint: hand_name.clone(),
                target: DVec3::ZERO,
                at: ReachAt::Apex,
            },
            Action::Stand {
                seconds: 1.0,
                primitive: None,
            },
        ],
    };
    // The apex of the first captured reach, placed where the walk ends.
    let apex = reach_apex(reach, hand);
    let probe = pool.install(|| context.solve(&scene, &params, None, &NoProgress))?;
    let target = at_walk_end(&probe, probe.actions[1].start_frame, apex, cm);
    let up = sk.up.vector();
    if let Action::Reach { target: t, .. } = &mut scene.actions[1] {
        *t = target;
    }
    let mut best = f64::INFINITY;
    let mut shot = None;
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        let s = pool.install(|| context.solve(&scene, &params, None, &NoProgress))?;
        best = best.min(t.elapsed().as_secs_f64());
        shot = Some(s);
    }
    let shot = shot.expect("solved once");
    println!(
        "scene from scratch: {} actions, {} steps, {} frames ({:.1} s of motion); on one core \
         {:.1} ms (best of {repeat}); largest waypoint error {:.2} cm, hand {:.2} cm from its \
         target",
        shot.actions.len(),
        shot.steps.len(),
        shot.take.num_frames(),
        shot.take.num_frames() as f64 * shot.take.frame_time,
        best * 1e3,
        shot.waypoint_errors.iter().fold(0.0f64, |a, b| a.max(*b)) * cm,
        shot.actions[1].target_error.unwrap_or(f64::NAN) * cm
    );
    for w in &shot.warnings {
        println!("  warning: {w}");
    }
    let last_waypoint = |scene: &mut Scene, i: usize| {
        if let Action::Walk { waypoints } = &mut scene.actions[0] {
            let sign = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
            let last = waypoints.len() - 1;
            waypoints[last] += ground_point(sk.up, sign * 20.0 / cm, 0.0);
        }
    };
    pool.install(|| {
        warm_run(
            "scene, last waypoint moved 20 cm",
            &context,
            &scene,
            &shot.solution,
            &params,
            cm,
            last_waypoint,
        )
    })?;
    pool.install(|| {
        warm_run(
            "scene, reach target moved 5 cm",
            &context,
            &scene,
            &shot.solution,
            &params,
            cm,
            |scene: &mut Scene, i: usize| {
                if let Action::Reach { target, .. } = &mut scene.actions[1] {
                    let sign = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
                    *target += up * (sign * 5.0 / cm);
                }
            },
        )
    })?;
    // A 16-step walk (about 8 m with two turns).
    let walk = Scene::walk(vec![
        at(0.0, 0.0),
        at(0.0, 300.0),
        at(300.0, 300.0),
        at(300.0, 500.0),
    ]);
    let t = Instant::now();
    let full = pool.install(|| context.solve(&walk, &params, None, &NoProgress))?;
    println!(
        "walk of {} steps from scratch: {:.1} ms",
        full.steps.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
    pool.install(|| {
        warm_run(
            &format!("{}-step walk, last waypoint moved 20 cm", full.steps.len()),
            &context,
            &walk,
            &full.solution,
            &params,
            cm,
            last_waypoint,
        )
    })?;
    Ok(())
}
