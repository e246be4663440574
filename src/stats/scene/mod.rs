//! Scenes: an ordered list of actions (walk along a path, reach for a point, stand) made into
//! one continuous take.
//!
//! - A **walk** chains stance steps along its waypoints ([`crate::stats::walk`]). It begins
//!   with a start step when it starts from standing (the first action, or after a reach or a
//!   stand) and ends with an end step when standing follows, wherever the folder has those
//!   models. After another action it starts where the character stands, facing where it faces.
//! - A **reach** is constrained synthesis (paper eq. 8) of a reach primitive placed at the
//!   character's root and heading: the joint at the target at the reach time (`apex`: when
//!   the model's mean clip moves the joint farthest from its start) and the first pose on the
//!   previous action's last.
//! - A **stand** holds a standing pose for some seconds: a clip of the `stand` primitive
//!   played at up to a third of its speed (longer stands chain clips, each continuous with the
//!   one before), or the last pose held where the folder has none.
//!
//! Every join is inertialized as a walk's are, and the feet are locked over the whole scene:
//! the stance foot during a step, both during a reach or a stand, so a foot planted across a
//! join stays where it was.
//!
//! A solved scene keeps what it made per action ([`SceneSolution`]); solving an edited scene
//! from it reuses the unchanged actions before the first edit and starts every later search
//! from its previous latent vectors (a live edit while the mouse drags).

use std::time::Instant;

use glam::DVec3;
use rand::SeedableRng as _;

mod actions;
use actions::ActionInputs;
mod file;
mod posed;

pub use file::SceneFileError;

use super::StatsError;
use super::model::MotionModel;
use super::walk::track::{Continuation, Planted, Track};
use super::walk::{
    WalkContext, WalkEnds, WalkError, WalkModels, WalkParams, WalkSpan, WalkStep,
    nearest_approaches, take_of_rows, waypoint_warnings,
};
use crate::motion::{FootLockParams, Take, features, lock_planted_feet};
use crate::progress::Progress;

/// When a reach's joint must be at its target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReachAt {
    /// When the model's mean clip moves the joint farthest from its start position.
    Apex,
    /// Seconds from the reach's start (on the model's mean clip's timing).
    Seconds(f64),
}

/// One action of a scene.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Walk through ground waypoints (file units, see [`super::ground_point`]).
    Walk { waypoints: Vec<DVec3> },
    /// Put `joint` at `target` (world, file units) with the `primitive`'s motion.
    Reach {
        primitive: String,
        joint: String,
        target: DVec3,
        at: ReachAt,
    },
    /// Stand for `seconds`, from `primitive` (default `stand`) where the folder has it.
    Stand {
        seconds: f64,
        primitive: Option<String>,
    },
}

/// An ordered list of actions.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scene {
    pub actions: Vec<Action>,
}

impl Scene {
    /// The one-walk scene of a path.
    pub fn walk(waypoints: Vec<DVec3>) -> Scene {
        Scene {
            actions: vec![Action::Walk { waypoints }],
        }
    }
}

/// Scene-synthesis settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneParams {
    /// The walks' settings (seed, foot lock and join time apply to the whole scene).
    pub walk: WalkParams,
    /// Tolerance of a reach's joint at its target (cm, or 0.3 % of the height without units).
    pub sigma_reach_cm: f64,
    /// Mixture samples scored as starting points of a reach or a stand.
    pub starts: usize,
    pub optimized_starts: usize,
    pub max_iterations: usize,
}

impl Default for SceneParams {
    fn default() -> SceneParams {
        SceneParams {
            walk: WalkParams::default(),
            sigma_reach_cm: 0.25,
            starts: 32,
            optimized_starts: 3,
            max_iterations: 200,
        }
    }
}

/// Why a scene cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("the scene has no actions")]
    Empty,
    #[error("action {action}: no model of primitive `{name}` (models: {models})")]
    UnknownPrimitive {
        action: usize,
        name: String,
        models: String,
    },
    #[error(
        "action {action}: `{name}` is a model of stance steps, not a reach (reach models: {reaches})"
    )]
    NotReach {
        action: usize,
        name: String,
        reaches: String,
    },
    #[error("action {action}: no joint `{joint}` in `{model}` (joints: {joints})")]
    UnknownJoint {
        action: usize,
        joint: String,
        model: String,
        joints: String,
    },
    #[error(
        "action {action}: at = {seconds} s is past the end of `{model}`'s mean clip ({length:.2} s)"
    )]
    PastTheEnd {
        action: usize,
        seconds: f64,
        model: String,
        length: f64,
    },
    #[error("action {action}: a walk needs the folder's stance-step models: {source}")]
    Walk { action: usize, source: WalkError },
    #[error("models `{first}` and `{other}` have different skeletons: {difference}")]
    DifferentSkeletons {
        first: String,
        other: String,
        difference: String,
    },
    #[error("model `{0}`: scene synthesis needs a linear reduction")]
    NotLinear(String),
    #[error("the synthesized scene has non-finite values (action {0})")]
    NonFinite(usize),
    #[error(transparent)]
    Stats(#[from] StatsError),
    #[error("cancelled")]
    Cancelled,
}

/// The models a scene draws on: the walk's step models and every model by name.
#[derive(Clone, Debug, Default)]
pub struct SceneModels<'a> {
    pub walk: WalkModels<'a>,
    pub all: Vec<&'a MotionModel>,
}

impl<'a> SceneModels<'a> {
    pub fn from_models(models: &[&'a MotionModel]) -> SceneModels<'a> {
        SceneModels {
            walk: WalkModels::from_models(models),
            all: models.to_vec(),
        }
    }

    fn named(&self, name: &str) -> Option<&'a MotionModel> {
        self.all.iter().copied().find(|m| m.name == name)
    }

    fn names(&self) -> String {
        self.all
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// What one action made, in the JSON report's shape.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ActionReport {
    /// `walk`, `reach` or `stand`.
    pub kind: &'static str,
    /// The primitive of a reach or a stand (`null` for a stand with no model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub primitive: Option<String>,
    /// The step primitives of a walk, in order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub primitives: Option<Vec<String>>,
    /// Output frames `start_frame..end_frame` (end exclusive).
    pub start_frame: usize,
    pub end_frame: usize,
    /// The lowest log-likelihood of the action's clips under their models.
    pub log_likelihood: Option<f64>,
    /// A walk: its largest waypoint error; a reach: the joint's distance to the target at the
    /// reach frame (file units).
    pub target_error: Option<f64>,
    /// A reach: the output frame at which the joint is at the target.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reach_frame: Option<usize>,
}

/// What a solve keeps per action to re-solve an edited scene quickly.
#[derive(Clone, Debug, Default)]
pub struct SceneSolution {
    parts: Vec<SolvedAction>,
}

#[derive(Clone, Debug)]
struct SolvedAction {
    action: Action,
    /// Latent vectors of its clips (steps of a walk, clips of a reach or a stand).
    latents: Vec<Vec<f64>>,
    /// The track up to and including this action.
    track: Track,
    report: ActionReport,
    steps: Vec<WalkStep>,
    warnings: Vec<String>,
    /// A walk's waypoints (for the waypoint errors) and step targets.
    waypoints: Vec<DVec3>,
    targets: Vec<DVec3>,
}

/// A synthesized scene.
#[derive(Clone, Debug)]
pub struct Shot {
    /// The scene (foot-locked when asked), at the models' frame rate, on their skeleton.
    pub take: Take,
    /// The same before foot locking.
    pub unlocked: Take,
    pub actions: Vec<ActionReport>,
    /// Every walk's steps, in order.
    pub steps: Vec<WalkStep>,
    /// Per waypoint of every walk, in order: the root's nearest ground approach during its
    /// walk (file units).
    pub waypoint_errors: Vec<f64>,
    /// Per frame: which feet carry the body.
    pub planted: Vec<Planted>,
    pub warnings: Vec<String>,
    /// Wall time of the solve (seconds).
    pub seconds: f64,
    /// What a warm re-solve starts from.
    pub solution: SceneSolution,
}

impl Shot {
    /// The shot as a walk (stance per frame, footprints, step targets), for what shows and
    /// exports walks.
    pub fn to_walk(&self) -> super::Walk {
        let stance: Vec<Option<crate::motion::Side>> = self
            .planted
            .iter()
            .map(|p| match p {
                [true, false] => Some(crate::motion::Side::Left),
                [false, true] => Some(crate::motion::Side::Right),
                _ => None,
            })
            .collect();
        super::Walk {
            footprints: super::walk::footprints(&self.take, &stance),
            take: self.take.clone(),
            unlocked: self.unlocked.clone(),
            steps: self.steps.clone(),
            stance,
            targets: self
                .solution
                .parts
                .iter()
                .flat_map(|p| p.targets.iter().copied())
                .collect(),
            waypoint_errors: self.waypoint_errors.clone(),
            warnings: self.warnings.clone(),
            seconds: self.seconds,
        }
    }
}

/// The prepared models of a scene (prepare once, solve many times while editing).
pub struct SceneContext<'a> {
    models: SceneModels<'a>,
    walk: Option<WalkContext<'a>>,
    /// The skeleton and frame time every clip is on.
    first: &'a MotionModel,
}

/// Both feet on the ground.
const BOTH: Planted = [true, true];

impl<'a> SceneContext<'a> {
    /// Prepares the walk's step models where the folder has them. Every model a scene uses must
    /// be on their skeleton (checked where it is used).
    pub fn new(models: SceneModels<'a>) -> Result<SceneContext<'a>, SceneError> {
        let first = models
            .walk
            .cycle
            .first()
            .or(models.all.first())
            .copied()
            .ok_or(SceneError::Empty)?;
        let walk = if models.walk.cycle.is_empty() {
            None
        } else {
            Some(
                WalkContext::new(&models.walk)
                    .map_err(|source| SceneError::Walk { action: 1, source })?,
            )
        };
        Ok(SceneContext {
            models,
            walk,
            first,
        })
    }

    /// Solves `scene`; with `warm` (the solution of an earlier version of it), the actions
    /// before the first changed one are reused and later searches start from their previous
    /// latent vectors.
    pub fn solve(
        &self,
        scene: &Scene,
        params: &SceneParams,
        warm: Option<&SceneSolution>,
        progress: &dyn Progress,
    ) -> Result<Shot, SceneError> {
        let started = Instant::now();
        if scene.actions.is_empty() {
            return Err(SceneError::Empty);
        }
        let sk = &self.first.skeleton;
        let d = features::dims(sk);
        // Reuse the unchanged prefix.
        let reused = warm.map_or(0, |w| {
            w.parts
                .iter()
                .zip(&scene.actions)
                .take_while(|(p, a)| p.action == **a)
                .count()
        });
        let mut parts: Vec<SolvedAction> =
            warm.map_or_else(Vec::new, |w| w.parts[..reused].to_vec());
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(params.walk.seed);
        for (i, action) in scene.actions.iter().enumerate().skip(reused) {
            if progress.is_cancelled() {
                return Err(SceneError::Cancelled);
            }
            progress.report("scene", i, scene.actions.len());
            let mut track = parts
                .last()
                .map_or_else(Track::default, |p| p.track.clone());
            let from = parts.last().map(|_| Continuation::after(sk, &track.rows));
            let from_rest = i == 0 || !matches!(scene.actions[i - 1], Action::Walk { .. });
            let to_rest = !matches!(scene.actions.get(i + 1), Some(Action::Walk { .. }));
            let warm_latents = warm
                .and_then(|w| w.parts.get(i))
                .filter(|p| std::mem::discriminant(&p.action) == std::mem::discriminant(action))
                .map(|p| p.latents.as_slice());
            let start_frame = track.frames(d);
            let inputs = ActionInputs {
                action: i,
                from: from.as_ref(),
                params,
                warm: warm_latents,
                rng: &mut rng,
                track: &mut track,
            };
            let part = match action {
                Action::Walk { waypoints } => {
                    self.walk_action(inputs, waypoints, WalkEnds { from_rest, to_rest }, progress)?
                }
                Action::Reach {
                    primitive,
                    joint,
                    target,
                    at,
                } => self.reach_action(inputs, (primitive, joint, *target, *at))?,
                Action::Stand { seconds, primitive } => {
                    let then = scene.actions.get(i + 1);
                    self.stand_action(inputs, *seconds, primitive.as_deref(), then)?
                }
            };
            let mut report = part.report;
            report.start_frame = start_frame;
            report.end_frame = track.frames(d);
            parts.push(SolvedAction {
                action: action.clone(),
                latents: part.latents,
                track,
                report,
                steps: part.steps,
                warnings: part.warnings,
                waypoints: part.waypoints,
                targets: part.targets,
            });
        }
        progress.report("scene", scene.actions.len(), scene.actions.len());
        self.finish(parts, params, started)
    }

    /// The take, foot lock, waypoint and target errors of solved actions.
    fn finish(
        &self,
        parts: Vec<SolvedAction>,
        params: &SceneParams,
        started: Instant,
    ) -> Result<Shot, SceneError> {
        let sk = &self.first.skeleton;
        let last = parts.last().ok_or(SceneError::Empty)?;
        let track = &last.track;
        let unlocked = take_of_rows(sk, self.first.frame_time, &track.rows).map_err(|frame| {
            SceneError::NonFinite(
                parts
                    .iter()
                    .position(|p| frame < p.report.end_frame)
                    .map_or(parts.len(), |i| i + 1),
            )
        })?;
        let mut take = unlocked.clone();
        if params.walk.foot_lock {
            lock_planted_feet(&mut take, &track.planted, &FootLockParams::default());
        }
        let mut actions = Vec::new();
        let mut steps = Vec::new();
        let mut waypoint_errors = Vec::new();
        let mut warnings = Vec::new();
        let mut pose = crate::motion::Pose::new(sk);
        // A one-action scene (a `--path` walk) words its warnings as a walk does.
        let prefix = |i: usize, kind: &str| {
            if parts.len() > 1 {
                format!("action {} ({kind}): ", i + 1)
            } else {
                String::new()
            }
        };
        for (i, part) in parts.iter().enumerate() {
            let mut report = part.report.clone();
            steps.extend(part.steps.iter().cloned());
            warnings.extend(
                part.warnings
                    .iter()
                    .map(|w| format!("{}{w}", prefix(i, report.kind))),
            );
            match &part.action {
                Action::Walk { .. } => {
                    let roots = &take.root_translation[report.start_frame..report.end_frame];
                    let errors = nearest_approaches(roots, sk.up, &part.waypoints);
                    if let Some(context) = &self.walk {
                        warnings.extend(
                            waypoint_warnings(
                                context,
                                &errors,
                                &WalkSpan {
                                    roots,
                                    first_frame: report.start_frame,
                                    waypoints: &part.waypoints,
                                    steps: &part.steps,
                                },
                            )
                            .into_iter()
                            .map(|w| format!("{}{w}", prefix(i, "walk"))),
                        );
                    }
                    report.target_error = Some(errors.iter().fold(0.0, |a: f64, b| a.max(*b)));
                    waypoint_errors.extend(errors);
                }
                Action::Reach { joint, target, .. } => {
                    if let (Some(f), Some(j)) = (report.reach_frame, sk.joint_index(joint)) {
                        pose.compute(&take, f);
                        let error = pose.positions[j].distance(*target);
                        report.target_error = Some(error);
                        let tolerance = self.to_units(2.0);
                        if error > tolerance {
                            warnings.push(format!(
                                "{}`{joint}` ends {error:.2} file units from the target (more \
                                 than {tolerance:.2}); the target may be out of the model's reach",
                                prefix(i, "reach")
                            ));
                        }
                    }
                }
                Action::Stand { .. } => {}
            }
            actions.push(report);
        }
        Ok(Shot {
            take,
            unlocked,
            actions,
            steps,
            waypoint_errors,
            planted: track.planted.clone(),
            warnings,
            seconds: started.elapsed().as_secs_f64(),
            solution: SceneSolution { parts },
        })
    }

    fn to_units(&self, cm_value: f64) -> f64 {
        let sk = &self.first.skeleton;
        sk.units
            .cm_per_unit()
            .map_or(0.003 * sk.height.max(1e-9) * cm_value, |c| cm_value / c)
    }
}

/// Solves a scene from scratch (see [`SceneContext`] to solve edits of it).
pub fn synthesize_scene(
    models: SceneModels<'_>,
    scene: &Scene,
    params: &SceneParams,
    progress: &dyn Progress,
) -> Result<Shot, SceneError> {
    SceneContext::new(models)?.solve(scene, params, None, progress)
}
