//! `bench walk`: walk synthesis on the Bandai walk (and turn) stance-step models.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng as _;

use crate::analysis::{
    CapturedSteps, FootSkate, SkateParams, captured_steps, foot_skate, joint_tracks,
};
use crate::cli::CliResult;
use crate::motion::{Side, Take, find_foot};
use crate::progress::NoProgress;
use crate::reduce::Method;
use crate::stats::{
    ModelParams, MotionModel, WalkModels, WalkParams, build_models, ground_point, synthesize_walk,
};

/// The skate of each step's stance foot over its frames (as the captured steps are measured).
pub fn walk_skate(
    take: &Take,
    steps: &[crate::stats::WalkStep],
    params: &SkateParams,
) -> FootSkate {
    let mut out = FootSkate::default();
    let feet: Vec<Option<usize>> = [Side::Left, Side::Right]
        .iter()
        .map(|s| find_foot(&take.skeleton, *s))
        .collect();
    let tracks: Vec<Vec<glam::DVec3>> = feet
        .iter()
        .map(|f| f.map_or_else(Vec::new, |f| joint_tracks(take, &[f]).remove(0)))
        .collect();
    for s in steps {
        let side = match s.stance {
            Some(Side::Left) => 0,
            Some(Side::Right) => 1,
            None => continue,
        };
        if let Some(track) = tracks[side].get(s.start_frame..s.end_frame) {
            out.add(foot_skate(
                track,
                take.skeleton.up,
                1.0 / take.frame_time,
                params,
            ));
        }
    }
    out
}

/// The skate of the stance foot of `model`'s samples (unlocked, locked).
pub fn sample_skate(
    model: &MotionModel,
    n: usize,
    seed: u64,
    params: &SkateParams,
) -> (FootSkate, FootSkate) {
    let side = model.steps.as_ref().map_or(Side::Left, |s| s.stance);
    let Some(foot) = find_foot(&model.skeleton, side) else {
        return Default::default();
    };
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let (mut unlocked, mut locked) = (FootSkate::default(), FootSkate::default());
    let fps = 1.0 / model.frame_time;
    for _ in 0..n {
        let clip = model.sample(&mut rng, None);
        for (take, out) in [
            (model.to_take(&clip), &mut unlocked),
            (model.foot_locked_take(&clip), &mut locked),
        ] {
            out.add(foot_skate(
                &joint_tracks(&take, &[foot])[0],
                model.skeleton.up,
                fps,
                params,
            ));
        }
    }
    (unlocked, locked)
}

/// The captured steps of every stance model, pooled.
pub fn models_captured(models: &[&MotionModel]) -> anyhow::Result<CapturedSteps> {
    let mut all = CapturedSteps::default();
    for m in models {
        let Some(steps) = &m.steps else { continue };
        let files: Vec<PathBuf> = m.source.files.iter().map(PathBuf::from).collect();
        let cm = m.skeleton.units.cm_per_unit().unwrap_or(1.0);
        let c = captured_steps(&files, steps.stance, &steps.kinds, cm)?;
        all.steps += c.steps;
        all.skate.add(c.skate);
        all.displacements.extend(c.displacements);
    }
    all.displacements.sort_by(f64::total_cmp);
    Ok(all)
}

fn figures(s: &FootSkate, cm: f64) -> String {
    format!(
        "{:.3} cm / {:.1} %",
        s.mean_slide() * cm,
        100.0 * s.fast_share()
    )
}

pub fn bench_walk(db: &Path, models_dir: Option<&Path>, dims: usize, repeat: usize) -> CliResult {
    let models: Vec<MotionModel> = match models_dir {
        Some(dir) => crate::cli::walk::load_models(dir)?
            .into_iter()
            .map(|(_, m)| m)
            .collect(),
        None => {
            let (db, _) =
                crate::cli::database::prepare(db, &crate::cli::database::CacheArgs::default())?;
            let started = Instant::now();
            let primitives: Vec<&crate::database::Primitive> = db.primitives.iter().collect();
            let progress: Vec<&dyn crate::progress::Progress> = primitives
                .iter()
                .map(|_| &NoProgress as &dyn crate::progress::Progress)
                .collect();
            let built = build_models(
                &primitives,
                &db.name,
                &ModelParams::new(Method::Sfpca, dims),
                &progress,
            );
            let models = built.into_iter().collect::<Result<Vec<_>, _>>()?;
            println!(
                "built {} SFPCA models ({dims} dims) of {} in {:.1} s",
                models.len(),
                db.name,
                started.elapsed().as_secs_f64()
            );
            models
        }
    };
    let refs: Vec<&MotionModel> = models.iter().collect();
    let walk_models = WalkModels::from_models(&refs);
    let first = *walk_models
        .cycle
        .first()
        .ok_or_else(|| anyhow::Error::msg("no stance cycle-step models"))?;
    let sk = &first.skeleton;
    let cm = sk.units.cm_per_unit().unwrap_or(1.0);
    let unit = |cm_value: f64| cm_value / cm;
    // 10 m with a 90° turn after 5 m, four waypoints.
    let path = [
        ground_point(sk.up, 0.0, 0.0),
        ground_point(sk.up, 0.0, unit(250.0)),
        ground_point(sk.up, 0.0, unit(500.0)),
        ground_point(sk.up, unit(500.0), unit(500.0)),
    ];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let params = WalkParams::default();
    let run = |path: &[glam::DVec3]| -> Result<(crate::stats::Walk, f64), crate::stats::WalkError> {
        let mut best = f64::INFINITY;
        let mut walk = None;
        for _ in 0..repeat.max(1) {
            let t = Instant::now();
            let w = pool.install(|| synthesize_walk(&walk_models, path, &params, &NoProgress))?;
            best = best.min(t.elapsed().as_secs_f64());
            walk = Some(w);
        }
        Ok((walk.expect("ran once"), best))
    };
    let (walk, seconds) = run(&path)?;
    let steps = walk.steps.len();
    println!(
        "10 m walk with a 90° turn: {steps} steps, {} frames ({:.1} s of motion); on one core {:.1} ms per walk, {:.2} ms per step (best of {repeat})",
        walk.take.num_frames(),
        walk.take.num_frames() as f64 * walk.take.frame_time,
        seconds * 1e3,
        seconds * 1e3 / steps as f64
    );
    println!(
        "waypoint errors (cm): {}; step target errors: max {:.2} cm",
        walk.waypoint_errors
            .iter()
            .map(|e| format!("{:.2}", e * cm))
            .collect::<Vec<_>>()
            .join(", "),
        walk.steps
            .iter()
            .map(|s| s.target_error * cm)
            .fold(0.0, f64::max)
    );
    // 20 steps straight ahead.
    let stride = unit(1000.0) / steps as f64;
    let straight = [
        ground_point(sk.up, 0.0, 0.0),
        ground_point(sk.up, 0.0, 20.0 * stride),
    ];
    let (walk20, seconds20) = run(&straight)?;
    println!(
        "straight walk: {} steps ({:.1} s of motion) in {:.1} ms on one core",
        walk20.steps.len(),
        walk20.take.num_frames() as f64 * walk20.take.frame_time,
        seconds20 * 1e3
    );
    let skate = SkateParams::from_cm_per_unit(cm);
    let captured = models_captured(&refs)?;
    println!("foot skate (slide per contact frame / share of contact frames faster than 50 cm/s):");
    println!(
        "  captured steps ({}):   {}",
        captured.steps,
        figures(&captured.skate, cm)
    );
    println!(
        "  walk unlocked / locked: {} / {}",
        figures(&walk_skate(&walk.unlocked, &walk.steps, &skate), cm),
        figures(&walk_skate(&walk.take, &walk.steps, &skate), cm)
    );
    for m in &walk_models.cycle {
        let (u, l) = sample_skate(m, 40, 1, &skate);
        println!(
            "  40 samples of {}, unlocked / locked: {} / {}",
            m.name,
            figures(&u, cm),
            figures(&l, cm)
        );
    }
    let boundary = |take: &Take| {
        walk.steps
            .iter()
            .skip(1)
            .map(|s| {
                crate::analysis::max_joint_displacements(take, s.start_frame - 1, s.start_frame + 1)
                    [0]
            })
            .fold(0.0, f64::max)
    };
    let inside = crate::analysis::max_joint_displacements(&walk.take, 0, walk.take.num_frames())
        .into_iter()
        .fold(0.0, f64::max);
    println!(
        "largest joint displacement at a step boundary, unlocked / locked: {:.2} / {:.2} cm (anywhere in the walk {:.2} cm); captured 99th percentile {:.2} cm",
        boundary(&walk.unlocked) * cm,
        boundary(&walk.take) * cm,
        inside * cm,
        captured.displacement_quantile(0.99) * cm
    );
    Ok(())
}
