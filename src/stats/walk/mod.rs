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

use glam::DVec3;
use rand::SeedableRng as _;

mod context;
mod footprints;
mod plan;
mod step;
pub mod track;

use super::StatsError;
use super::model::MotionModel;
use crate::motion::{FootLockParams, Side, StepKind, Take, UpAxis, features, lock_feet};
use crate::progress::Progress;
pub use context::{WalkContext, WalkEnds, WalkInputs, WalkedPath, skeleton_difference};

pub(crate) use footprints::footprints;
pub(crate) use step::{minimize_in_box, pullback};
use track::Track;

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
    /// Tolerance of a start (end) step's root moving over its first (last) 0.3 s (cm).
    pub sigma_rest_cm: f64,
    /// Tolerance of a step's log-likelihood below its model's 1st percentile plus
    /// [`FLOOR_MARGIN`] (nats): the likelihood floor, near hard (at the 1st percentile itself
    /// the penalty costs what a 50 cm miss of a waypoint does).
    pub sigma_floor: f64,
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
            sigma_rest_cm: 1.0,
            sigma_floor: 0.01,
            starts: 16,
            optimized_starts: 2,
            max_iterations: 150,
        }
    }
}

/// How far above the 1st-percentile log-likelihood (nats) the floor's penalty begins, so that
/// the steps it holds up stay above the percentile itself.
pub const FLOOR_MARGIN: f64 = 1.0;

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
    #[error("models `{first}` and `{other}` have different skeletons: {difference}")]
    DifferentSkeletons {
        first: String,
        other: String,
        difference: String,
    },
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
    /// The model's 1st-percentile log-likelihood over its training clips: the floor the step
    /// search holds a step above (a step at it is as unlikely as the search allows).
    pub floor: f64,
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

/// Synthesizes a walk along `waypoints` (ground points in file units, see [`ground_point`]),
/// from standing to standing where the models include start and end steps.
pub fn synthesize_walk(
    models: &WalkModels<'_>,
    waypoints: &[DVec3],
    params: &WalkParams,
    progress: &dyn Progress,
) -> Result<Walk, WalkError> {
    let started = Instant::now();
    let context = WalkContext::new(models)?;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(params.seed);
    let mut track = Track::default();
    let ends = WalkEnds {
        from_rest: true,
        to_rest: true,
    };
    let inputs = WalkInputs {
        from: None,
        params,
        warm: None,
        rng: &mut rng,
        track: &mut track,
    };
    let walked = context.walk_into(waypoints, ends, inputs, progress)?;
    let stance: Vec<Option<Side>> = walked
        .steps
        .iter()
        .flat_map(|s| std::iter::repeat_n(s.stance, s.end_frame - s.start_frame))
        .collect();
    let unlocked = take_of_rows(&context.skeleton, context.frame_time, &track.rows)
        .map_err(|frame| WalkError::NonFinite(primitive_at(&walked.steps, frame, models)))?;
    let mut take = unlocked.clone();
    if params.foot_lock {
        lock_feet(&mut take, &stance, &FootLockParams::default());
    }
    let waypoint_errors = nearest_approaches(&take.root_translation, take.skeleton.up, waypoints);
    let mut warnings = walked.warnings;
    warnings.extend(waypoint_warnings(
        &context,
        &waypoint_errors,
        &WalkSpan {
            roots: &take.root_translation,
            first_frame: 0,
            waypoints,
            steps: &walked.steps,
        },
    ));
    let footprints = footprints::footprints(&take, &stance);
    Ok(Walk {
        take,
        unlocked,
        steps: walked.steps,
        footprints,
        stance,
        targets: walked.targets,
        waypoint_errors,
        warnings,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The primitive that made output frame `frame`.
fn primitive_at(steps: &[WalkStep], frame: usize, models: &WalkModels<'_>) -> String {
    steps
        .iter()
        .find(|s| frame < s.end_frame)
        .map(|s| s.primitive.clone())
        .or_else(|| models.cycle.first().map(|m| m.name.clone()))
        .unwrap_or_default()
}

/// A take from world feature rows; `Err(frame)` names the first frame with a non-finite value.
pub fn take_of_rows(
    sk: &crate::motion::Skeleton,
    frame_time: f64,
    rows: &[f64],
) -> Result<Take, usize> {
    let d = features::dims(sk);
    if let Some(bad) = rows.iter().position(|v| !v.is_finite()) {
        return Err(bad / d);
    }
    let mut take = features::take_from_features(sk, frame_time, rows);
    take.rotations.iter_mut().for_each(|q| *q = q.normalize());
    Ok(take)
}

/// Per waypoint: the nearest ground approach of the root positions `roots` (file units).
pub fn nearest_approaches(roots: &[DVec3], up: UpAxis, waypoints: &[DVec3]) -> Vec<f64> {
    waypoints
        .iter()
        .map(|w| {
            roots
                .iter()
                .map(|r| up.on_ground(*r - up.on_ground(*w)).length())
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// A walk's frames as the waypoint check sees them: its root positions, where they start in
/// the output, its waypoints and its steps (whose frames count from the output's first).
pub(crate) struct WalkSpan<'a> {
    pub roots: &'a [DVec3],
    pub first_frame: usize,
    pub waypoints: &'a [DVec3],
    pub steps: &'a [WalkStep],
}

/// A step at most this far above its floor (nats) is held there by the search.
const AT_FLOOR_NATS: f64 = FLOOR_MARGIN + 0.5;

/// A warning per waypoint missed by more than 10 cm, naming the steps about the nearest
/// approach that the likelihood floor held (the steps that could not turn or stretch further).
pub(crate) fn waypoint_warnings(
    context: &WalkContext<'_>,
    errors: &[f64],
    span: &WalkSpan<'_>,
) -> Vec<String> {
    let tolerance = context.to_units(10.0);
    let up = context.skeleton.up;
    errors
        .iter()
        .enumerate()
        .filter(|(_, e)| **e > tolerance)
        .map(|(i, e)| {
            let held = span.waypoints.get(i).map_or(String::new(), |w| {
                let nearest = (0..span.roots.len())
                    .min_by(|&a, &b| {
                        let d = |f: usize| up.on_ground(span.roots[f] - up.on_ground(*w)).length();
                        d(a).total_cmp(&d(b))
                    })
                    .unwrap_or(0)
                    + span.first_frame;
                let around = span
                    .steps
                    .iter()
                    .position(|s| nearest < s.end_frame)
                    .unwrap_or(span.steps.len().saturating_sub(1));
                let held: Vec<String> = (around.saturating_sub(1)..(around + 2).min(span.steps.len()))
                    .filter(|&s| {
                        span.steps[s].log_likelihood < span.steps[s].floor + AT_FLOOR_NATS
                    })
                    .map(|s| format!("step {}", s + 1))
                    .collect();
                if held.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; {} could not turn or stretch further without leaving the data (held at \
                         the likelihood floor)",
                        held.join(" and ")
                    )
                }
            });
            format!(
                "the walk passes waypoint {} at {e:.2} file units (more than {tolerance:.2}){held}; \
                 segments much shorter than a step ({:.1} file units) cannot be walked exactly",
                i + 1,
                context.stride
            )
        })
        .collect()
}
