//! Walks along a ground path from chained stance-step primitives.
//!
//! **Placement.** A decoded step is root-normalized: it starts on the floor origin, its hips
//! facing the canonical direction. Steps are chained by composing placements: step k + 1 starts
//! where step k's root would be one frame after its last frame (linear extrapolation), turned
//! to the heading of its hips there ([`crate::motion::heading`], the rule normalization used).
//!
//! **Path following.** Each path segment is divided into a whole number of steps of about the
//! models' typical stride, so every waypoint is the root's ground position at the last frame of
//! some step. Each step's latent vector is the MAP of paper eq. 8 under three constraints:
//! its root's ground position at its last frame on the step's target, its hips' heading there
//! along the path (plus the heading offset the model's steps show at that phase), and — for
//! every step after the first — its first pose on the previous step's extrapolated pose
//! (continuity). The constraints are at canonical frames 0 and T − 1, where the decoded
//! features are affine in the spatial scores, so the gradient is analytic (FK adjoint).
//!
//! **Joins.** Neighbouring steps are joined by inertialization (Bollo 2016): the feature offset
//! and velocity offset between the previous step's extrapolated frame and the new step's first
//! frame decay to zero with a quintic over 0.25 s, so positions and velocities are continuous.
//!
//! **Foot lock** ([`crate::motion::lock_feet`]) then pins each stance foot.

use std::time::Instant;

use glam::{DQuat, DVec3};
use rand::SeedableRng as _;

mod footprints;
mod plan;
mod step;

use super::StatsError;
use super::model::{MotionModel, normalize_quaternions};
use crate::motion::{
    FootLockParams, Side, StepKind, Take, UpAxis, canonical_forward, features, heading, lock_feet,
};
use crate::progress::Progress;
use plan::{inertialize, plan};
use step::{StepEnergy, StepGoal, StepModel, solve_step};

/// Walk-synthesis settings.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkParams {
    pub seed: u64,
    /// Pin the stance feet afterwards.
    pub foot_lock: bool,
    /// Inertialization time of each join (seconds).
    pub blend_seconds: f64,
    /// Tolerance of the root's end position (cm, or 0.3 % of the height without units).
    pub sigma_target_cm: f64,
    /// Tolerance of the hips' heading, on `1 − cos θ`.
    pub sigma_heading: f64,
    /// Tolerance of the continuity of each joint with the previous step (cm).
    pub sigma_pose_cm: f64,
    /// Mixture samples scored as starting points (the component means always are).
    pub starts: usize,
    /// How many of the best starting points are optimized.
    pub optimized_starts: usize,
    pub max_iterations: usize,
}

impl Default for WalkParams {
    fn default() -> WalkParams {
        WalkParams {
            seed: 0,
            foot_lock: true,
            blend_seconds: 0.25,
            sigma_target_cm: 1.0,
            sigma_heading: 0.02,
            sigma_pose_cm: 2.0,
            starts: 16,
            optimized_starts: 2,
            max_iterations: 150,
        }
    }
}

/// Why a walk cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum WalkError {
    #[error("a path needs at least 2 waypoints, got {0}")]
    TooFewWaypoints(usize),
    #[error("waypoints {0} and {1} are the same point")]
    RepeatedWaypoint(usize, usize),
    #[error("no step models given")]
    NoModels,
    #[error("model `{0}` is not a primitive of stance steps (build it from a `steps` primitive)")]
    NotSteps(String),
    #[error("models `{0}` and `{1}` have different skeletons")]
    DifferentSkeletons(String, String),
    #[error("model `{0}`: walk synthesis needs a linear reduction")]
    NotLinear(String),
    #[error("model `{0}`: no left and right upper-leg joints to measure the heading")]
    NoHips(String),
    #[error("the synthesized walk has non-finite values (model `{0}`)")]
    NonFinite(String),
    #[error(transparent)]
    Stats(#[from] StatsError),
    #[error("cancelled")]
    Cancelled,
}

/// The step models of a walk: cycle steps alternated in order, and optional start / end steps
/// used for the first / last step when their stance side matches.
#[derive(Clone, Debug, Default)]
pub struct WalkModels<'a> {
    pub cycle: Vec<&'a MotionModel>,
    pub start: Vec<&'a MotionModel>,
    pub end: Vec<&'a MotionModel>,
}

impl<'a> WalkModels<'a> {
    /// Sorts models by their step kinds: `cycle` ones alternate left / right (left first),
    /// `start` / `end` ones are kept for the first and last step.
    pub fn from_models(models: &[&'a MotionModel]) -> WalkModels<'a> {
        let mut out = WalkModels::default();
        let has =
            |m: &MotionModel, k: StepKind| m.steps.as_ref().is_some_and(|s| s.kinds.contains(&k));
        for side in [Side::Left, Side::Right] {
            let of_side = |m: &&&MotionModel| m.steps.as_ref().is_some_and(|s| s.stance == side);
            if let Some(m) = models
                .iter()
                .filter(of_side)
                .find(|m| has(m, StepKind::Cycle))
            {
                out.cycle.push(m);
            }
            out.start.extend(
                models
                    .iter()
                    .filter(of_side)
                    .filter(|m| has(m, StepKind::Start) && !has(m, StepKind::Cycle)),
            );
            out.end.extend(
                models
                    .iter()
                    .filter(of_side)
                    .filter(|m| has(m, StepKind::End) && !has(m, StepKind::Cycle)),
            );
        }
        out
    }
}

/// One step of a walk.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WalkStep {
    pub primitive: String,
    /// The stance foot (`left` / `right`).
    pub stance: Option<Side>,
    /// Output frames `start_frame..end_frame` (end exclusive).
    pub start_frame: usize,
    pub end_frame: usize,
    pub log_likelihood: f64,
    /// Ground distance from the root at the step's last frame to its target (file units).
    pub target_error: f64,
}

/// A synthesized walk.
#[derive(Clone, Debug)]
pub struct Walk {
    /// The walk (foot-locked when asked), at the models' frame rate, on their skeleton.
    pub take: Take,
    /// The same walk before foot locking.
    pub unlocked: Take,
    pub steps: Vec<WalkStep>,
    /// The stance foot of each output frame.
    pub stance: Vec<Option<Side>>,
    /// The step targets (root ground position at each step's last frame).
    pub targets: Vec<DVec3>,
    /// Per waypoint: the root's nearest ground approach (file units).
    pub waypoint_errors: Vec<f64>,
    /// Where the feet are pinned: per stance run of each foot (left runs first), the mean
    /// ground position of its ankle over the run, on the walk's floor (the lowest ankle).
    pub footprints: Vec<DVec3>,
    /// What the user should know: missed waypoints, steps unlikely under their model.
    pub warnings: Vec<String>,
    pub seconds: f64,
}

/// A ground point from its two ground coordinates.
pub fn ground_point(up: UpAxis, a: f64, b: f64) -> DVec3 {
    let mut p = DVec3::ZERO;
    let [i, k] = up.ground_indices();
    p[i] = a;
    p[k] = b;
    p
}

/// Signed angle about `up` from `a` to `b`.
pub(super) fn signed_angle(a: DVec3, b: DVec3, up: DVec3) -> f64 {
    a.cross(b).dot(up).atan2(a.dot(b))
}

/// Synthesizes a walk along `waypoints` (ground points in file units, see [`ground_point`]).
pub fn synthesize_walk(
    models: &WalkModels<'_>,
    waypoints: &[DVec3],
    params: &WalkParams,
    progress: &dyn Progress,
) -> Result<Walk, WalkError> {
    let started = Instant::now();
    if waypoints.len() < 2 {
        return Err(WalkError::TooFewWaypoints(waypoints.len()));
    }
    for (i, w) in waypoints.windows(2).enumerate() {
        if w[0].distance(w[1]) < 1e-9 {
            return Err(WalkError::RepeatedWaypoint(i, i + 1));
        }
    }
    let all: Vec<&MotionModel> = models
        .cycle
        .iter()
        .chain(&models.start)
        .chain(&models.end)
        .copied()
        .collect();
    let first = *all.first().ok_or(WalkError::NoModels)?;
    if models.cycle.is_empty() {
        return Err(WalkError::NoModels);
    }
    for m in &all {
        if m.steps.is_none() {
            return Err(WalkError::NotSteps(m.name.clone()));
        }
        if !m
            .skeleton
            .same_structure(&first.skeleton, 1e-6 * first.skeleton.height.max(1.0))
        {
            return Err(WalkError::DifferentSkeletons(
                first.name.clone(),
                m.name.clone(),
            ));
        }
    }
    fn prepare<'a>(list: &[&'a MotionModel]) -> Result<Vec<StepModel<'a>>, WalkError> {
        list.iter().map(|m| StepModel::new(m)).collect()
    }
    let cycle = prepare(&models.cycle)?;
    let starts = prepare(&models.start)?;
    let ends = prepare(&models.end)?;
    let sk = first.skeleton.clone();
    let up = sk.up.vector();
    let nj = sk.num_joints();
    let d = features::dims(&sk);
    let cm = sk.units.cm_per_unit();
    let to_units =
        |cm_value: f64| cm.map_or(0.003 * sk.height.max(1e-9) * cm_value, |c| cm_value / c);
    let stride = cycle.iter().map(|s| s.stride).sum::<f64>() / cycle.len() as f64;
    let waypoints: Vec<DVec3> = waypoints.iter().map(|w| sk.up.on_ground(*w)).collect();
    let planned = plan(&waypoints, stride);
    let total = planned.len();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(params.seed);
    let frame_time = first.frame_time;
    let blend = params.blend_seconds;
    // Placement of the current step: world = rotation · local + offset.
    let forward = canonical_forward(sk.up);
    let start_dir = (waypoints[1] - waypoints[0]).normalize();
    let first_travel = cycle[0].travel_angle;
    let mut rotation =
        DQuat::from_axis_angle(up, signed_angle(forward, start_dir, up) - first_travel);
    let mut offset = waypoints[0];
    // Previous step's extrapolated frame (world features), its velocity, and its world pose.
    let mut previous: Option<(Vec<f64>, Vec<f64>, Vec<DVec3>)> = None;
    let mut rows: Vec<f64> = Vec::new();
    let mut stance = Vec::new();
    let mut steps = Vec::new();
    let mut warnings = Vec::new();
    let mut positions = vec![DVec3::ZERO; nj];
    for (m, planned_step) in planned.iter().enumerate() {
        let (target, path_dir) = (&planned_step.target, &planned_step.direction);
        if progress.is_cancelled() {
            return Err(WalkError::Cancelled);
        }
        progress.report("walk", m, total);
        let cyc = &cycle[m % cycle.len()];
        // A start (end) step of the same stance side replaces the first (last) cycle step.
        let special = match (m == 0, m + 1 == total && m > 0) {
            (true, _) => starts.iter().find(|s| s.stance == cyc.stance),
            (_, true) => ends.iter().find(|s| s.stance == cyc.stance),
            _ => None,
        };
        let step = special.unwrap_or(cyc);
        let model = step.model;
        let inv = rotation.inverse();
        let wanted = DQuat::from_axis_angle(up, step.end_heading_offset) * *path_dir;
        let goal = StepGoal {
            target: inv * (*target - offset),
            heading: sk.up.on_ground(inv * wanted).normalize(),
            first_pose: previous
                .as_ref()
                .map(|(_, _, pose)| pose.iter().map(|p| inv * (*p - offset)).collect()),
        };
        let sigma = |cm_value: f64| {
            let s = to_units(cm_value);
            1.0 / (s * s)
        };
        let energy = StepEnergy {
            step,
            goal: &goal,
            // Waypoints are where the path is checked: 4× the weight there.
            inv_var_target: sigma(params.sigma_target_cm)
                * if planned_step.waypoint { 4.0 } else { 1.0 },
            inv_var_heading: 1.0 / (params.sigma_heading * params.sigma_heading),
            inv_var_pose: sigma(params.sigma_pose_cm),
        };
        let x = solve_step(&energy, params, &mut rng)?;
        let clip = model.decode(&x);
        let n = clip.num_frames;
        // To world coordinates.
        let mut world: Vec<f64> = clip.features.clone();
        for row in world.chunks_exact_mut(d) {
            let root = rotation * DVec3::new(row[0], row[1], row[2]) + offset;
            row[..3].copy_from_slice(&root.to_array());
            let q = rotation * features::quat(row, 0);
            row[3..7].copy_from_slice(&[q.w, q.x, q.y, q.z]);
        }
        if let Some((prev_row, prev_vel, _)) = &previous {
            // Same hemisphere as the previous frame, then inertialize the join.
            for j in 0..nj {
                let k = 3 + 4 * j;
                let dot: f64 = (0..4).map(|c| prev_row[k + c] * world[k + c]).sum();
                if dot < 0.0 {
                    for f in 0..n {
                        for c in 0..4 {
                            world[f * d + k + c] = -world[f * d + k + c];
                        }
                    }
                }
            }
            let t1 = blend.min((n.saturating_sub(2)) as f64 * frame_time);
            let x0: Vec<f64> = (0..d).map(|i| prev_row[i] - world[i]).collect();
            let v0: Vec<f64> = (0..d)
                .map(|i| {
                    let own = if n > 1 { world[d + i] - world[i] } else { 0.0 };
                    (prev_vel[i] - own) / frame_time
                })
                .collect();
            for f in 0..n {
                let t = f as f64 * frame_time;
                for i in 0..d {
                    world[f * d + i] += inertialize(x0[i], v0[i], t1, t);
                }
                normalize_quaternions(&mut world[f * d..(f + 1) * d]);
            }
        }
        // The last frame's root against its target.
        let last = &world[(n - 1) * d..n * d];
        let target_error = sk
            .up
            .on_ground(DVec3::new(last[0], last[1], last[2]) - *target)
            .length();
        // The extrapolated frame after the last: the next step's start.
        let prev_row = if n > 1 {
            &world[(n - 2) * d..(n - 1) * d]
        } else {
            last
        };
        let velocity: Vec<f64> = last.iter().zip(prev_row).map(|(a, b)| a - b).collect();
        let mut next: Vec<f64> = last.iter().zip(&velocity).map(|(a, v)| a + v).collect();
        normalize_quaternions(&mut next);
        features::frame_positions(&sk, &next, &mut positions);
        let hips = heading(&sk, &positions, features::quat(&next, 0));
        rotation = DQuat::from_axis_angle(up, signed_angle(forward, hips, up));
        offset = sk.up.on_ground(DVec3::new(next[0], next[1], next[2]));
        let start_frame = rows.len() / d;
        let log_likelihood = model.log_likelihood(&x);
        if log_likelihood < step.unlikely_below {
            warnings.push(format!(
                "step {} ({}) is unlikely under its model: log-likelihood {log_likelihood:.1}, below \
                 {:.1} (1 % of its training clips); the path asks for a step the data hardly contain",
                m + 1,
                model.name,
                step.unlikely_below
            ));
        }
        steps.push(WalkStep {
            primitive: model.name.clone(),
            stance: step.stance,
            start_frame,
            end_frame: start_frame + n,
            log_likelihood,
            target_error,
        });
        stance.extend(std::iter::repeat_n(step.stance, n));
        rows.extend_from_slice(&world);
        previous = Some((next, velocity, positions.clone()));
    }
    progress.report("walk", total, total);
    if let Some(bad) = rows.iter().position(|v| !v.is_finite()) {
        let frame = bad / d;
        let name = steps
            .iter()
            .find(|s| frame < s.end_frame)
            .map_or_else(|| first.name.clone(), |s| s.primitive.clone());
        return Err(WalkError::NonFinite(name));
    }
    let frames = rows.len() / d;
    let mut root = Vec::with_capacity(frames);
    let mut rotations = Vec::with_capacity(frames * nj);
    for row in rows.chunks_exact(d) {
        root.push(DVec3::new(row[0], row[1], row[2]));
        rotations.extend((0..nj).map(|j| features::quat(row, j).normalize()));
    }
    let unlocked = Take {
        skeleton: sk.clone(),
        frame_time,
        root_translation: root,
        rotations,
        varying: Vec::new(),
    };
    let mut take = unlocked.clone();
    if params.foot_lock {
        lock_feet(&mut take, &stance, &FootLockParams::default());
    }
    let waypoint_errors: Vec<f64> = waypoints
        .iter()
        .map(|w| {
            take.root_translation
                .iter()
                .map(|r| sk.up.on_ground(*r - *w).length())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let tolerance = to_units(10.0);
    for (i, e) in waypoint_errors.iter().enumerate() {
        if *e > tolerance {
            warnings.push(format!(
                "the walk passes waypoint {} at {e:.2} file units (more than {tolerance:.2}); \
                 segments much shorter than a step ({stride:.1} file units) cannot be walked exactly",
                i + 1
            ));
        }
    }
    let footprints = footprints::footprints(&take, &stance);
    Ok(Walk {
        take,
        unlocked,
        steps,
        footprints,
        stance,
        targets: planned.iter().map(|p| p.target).collect(),
        waypoint_errors,
        warnings,
        seconds: started.elapsed().as_secs_f64(),
    })
}
