//! A walk's prepared step models, and the walking of one path onto a [`Track`].

use glam::{DQuat, DVec3};

use super::plan::plan;
use super::step::{StepEnergy, StepGoal, StepModel, solve_step};
use super::track::{Continuation, Track, place, planted_of};
use super::{WalkError, WalkModels, WalkParams, WalkStep, signed_angle};
use crate::motion::{Skeleton, canonical_forward, features};
use crate::progress::Progress;
use crate::stats::model::MotionModel;

/// The step models of a walk, checked and prepared once (a scene walks several paths with
/// them; a live edit re-walks one many times).
pub struct WalkContext<'a> {
    cycle: Vec<StepModel<'a>>,
    starts: Vec<StepModel<'a>>,
    ends: Vec<StepModel<'a>>,
    pub(crate) skeleton: Skeleton,
    /// The mean stride of the cycle steps (file units).
    pub(crate) stride: f64,
    pub(crate) frame_time: f64,
}

/// What a walk continues from and writes into: the previous action's continuation (if any),
/// the settings, a warm start (one latent vector per planned step), the random source of the
/// search, and the track its rows are appended to.
pub struct WalkInputs<'a> {
    pub from: Option<&'a Continuation>,
    pub params: &'a WalkParams,
    pub warm: Option<&'a [Vec<f64>]>,
    pub rng: &'a mut rand_xoshiro::Xoshiro256PlusPlus,
    pub track: &'a mut Track,
}

/// Where a walk begins and ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WalkEnds {
    /// Begin with a start step (from standing), where a model of its stance side exists.
    pub from_rest: bool,
    /// End with an end step (to standing), where a model of its stance side exists.
    pub to_rest: bool,
}

/// What walking one path added to a track.
#[derive(Clone, Debug, Default)]
pub struct WalkedPath {
    pub steps: Vec<WalkStep>,
    /// Each step's latent vector (a warm start for the next solve of the same path).
    pub latents: Vec<Vec<f64>>,
    /// The step targets (root ground position at each step's last frame).
    pub targets: Vec<DVec3>,
    pub warnings: Vec<String>,
}

impl<'a> WalkContext<'a> {
    /// Checks and prepares the models: cycle steps are needed, every model must be of stance
    /// steps, on one skeleton, with a linear reduction.
    pub fn new(models: &WalkModels<'a>) -> Result<WalkContext<'a>, WalkError> {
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
            if let Some(difference) = skeleton_difference(&first.skeleton, &m.skeleton) {
                return Err(WalkError::DifferentSkeletons {
                    first: first.name.clone(),
                    other: m.name.clone(),
                    difference,
                });
            }
        }
        fn prepare<'a>(list: &[&'a MotionModel]) -> Result<Vec<StepModel<'a>>, WalkError> {
            list.iter().map(|m| StepModel::new(m)).collect()
        }
        let cycle = prepare(&models.cycle)?;
        let stride = cycle.iter().map(|s| s.stride).sum::<f64>() / cycle.len() as f64;
        Ok(WalkContext {
            starts: prepare(&models.start)?,
            ends: prepare(&models.end)?,
            skeleton: models.cycle[0].skeleton.clone(),
            frame_time: models.cycle[0].frame_time,
            stride,
            cycle,
        })
    }

    /// Converts centimetres to file units (0.3 % of the height per cm without units).
    pub(crate) fn to_units(&self, cm_value: f64) -> f64 {
        let sk = &self.skeleton;
        sk.units
            .cm_per_unit()
            .map_or(0.003 * sk.height.max(1e-9) * cm_value, |c| cm_value / c)
    }

    /// The step model of step `m` of `total`: the start (end) model of the cycle step's
    /// stance side for the first (last) step when asked and available, else the cycle step.
    fn step_model(&self, m: usize, total: usize, ends: WalkEnds) -> &StepModel<'a> {
        let cyc = &self.cycle[m % self.cycle.len()];
        let special = if m == 0 && ends.from_rest {
            self.starts.iter().find(|s| s.stance == cyc.stance)
        } else if m + 1 == total && m > 0 && ends.to_rest {
            self.ends.iter().find(|s| s.stance == cyc.stance)
        } else {
            None
        };
        special.unwrap_or(cyc)
    }

    /// Walks `waypoints` (ground points; see [`super::ground_point`]) onto the inputs' track,
    /// from their continuation (continuous with its pose; the walk starts from its root and
    /// heading) or, with none, from the first waypoint facing the second. A warm start with one
    /// latent vector per planned step replaces the search's starting points (a live re-solve).
    pub fn walk_into(
        &self,
        waypoints: &[DVec3],
        ends: WalkEnds,
        inputs: WalkInputs<'_>,
        progress: &dyn Progress,
    ) -> Result<WalkedPath, WalkError> {
        let WalkInputs {
            from,
            params,
            warm,
            rng,
            track,
        } = inputs;
        if waypoints.len() < 2 {
            return Err(WalkError::TooFewWaypoints(waypoints.len()));
        }
        for (i, w) in waypoints.windows(2).enumerate() {
            if w[0].distance(w[1]) < 1e-9 {
                return Err(WalkError::RepeatedWaypoint(i, i + 1));
            }
        }
        let sk = &self.skeleton;
        let up = sk.up.vector();
        let d = features::dims(sk);
        let waypoints: Vec<DVec3> = waypoints.iter().map(|w| sk.up.on_ground(*w)).collect();
        // Plan with the start and end steps' own strides where they will be used. The end
        // step's side depends on the number of steps: where only the other side has an end
        // model, the last segment takes one more step.
        let first_stride = ends
            .from_rest
            .then(|| self.step_model(0, 2, ends))
            .filter(|s| !std::ptr::eq(*s, &self.cycle[0]))
            .map(|s| s.stride);
        let mut planned = plan(&waypoints, self.stride, first_stride, None, 0);
        if ends.to_rest {
            for extra in [0, 1] {
                let with_end = plan(
                    &waypoints,
                    self.stride,
                    first_stride,
                    Some(self.end_stride()),
                    extra,
                );
                let total = with_end.len();
                let last = self.step_model(total - 1, total, ends);
                if total > 1 && !std::ptr::eq(last, &self.cycle[(total - 1) % self.cycle.len()]) {
                    planned = with_end;
                    break;
                }
            }
        }
        let total = planned.len();
        let warm = warm.filter(|w| w.len() == total);
        let forward = canonical_forward(sk.up);
        // Placement of the current step: world = rotation · local + offset.
        let (mut rotation, mut offset) = match from {
            Some(c) => c.placement(sk),
            None => {
                let start_dir = (waypoints[1] - waypoints[0]).normalize();
                let travel = self.step_model(0, total, ends).travel_angle;
                (
                    DQuat::from_axis_angle(up, signed_angle(forward, start_dir, up) - travel),
                    waypoints[0],
                )
            }
        };
        let mut previous = from.cloned();
        let mut out = WalkedPath::default();
        for (m, planned_step) in planned.iter().enumerate() {
            if progress.is_cancelled() {
                return Err(WalkError::Cancelled);
            }
            progress.report("walk", m, total);
            let step = self.step_model(m, total, ends);
            let model = step.model;
            let inv = rotation.inverse();
            let wanted =
                DQuat::from_axis_angle(up, step.end_heading_offset) * planned_step.direction;
            let goal = StepGoal {
                target: inv * (planned_step.target - offset),
                heading: sk.up.on_ground(inv * wanted).normalize(),
                first_pose: previous.as_ref().map(|c| c.local_pose(rotation, offset)),
            };
            let sigma = |cm_value: f64| {
                let s = self.to_units(cm_value);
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
                inv_var_rest: sigma(params.sigma_rest_cm),
                inv_var_floor: 1.0 / (params.sigma_floor * params.sigma_floor),
            };
            let x = solve_step(&energy, params, warm.map(|w| w[m].as_slice()), rng)?;
            let clip = model.decode(&x);
            let n = clip.num_frames;
            let mut world = place(&clip.features, d, rotation, offset);
            if let Some(c) = &previous {
                super::track::join(c, &mut world, d, self.frame_time, params.blend_seconds);
            }
            let last = &world[(n - 1) * d..n * d];
            let target_error = sk
                .up
                .on_ground(DVec3::new(last[0], last[1], last[2]) - planned_step.target)
                .length();
            let start_frame = track.frames(d);
            let log_likelihood = model.log_likelihood(&x);
            if log_likelihood < step.unlikely_below {
                out.warnings.push(format!(
                    "step {} ({}) is unlikely under its model: log-likelihood {log_likelihood:.1}, \
                     below {:.1} (1 % of its training clips); the path asks for a step the data \
                     hardly contain",
                    m + 1,
                    model.name,
                    step.unlikely_below
                ));
            }
            out.steps.push(WalkStep {
                primitive: model.name.clone(),
                stance: step.stance,
                start_frame,
                end_frame: start_frame + n,
                log_likelihood,
                floor: step.unlikely_below,
                target_error,
            });
            let next = Continuation::after(sk, &world);
            (rotation, offset) = next.placement(sk);
            track.push(&world, d, planted_of(step.stance));
            previous = Some(next);
            out.latents.push(x);
        }
        progress.report("walk", total, total);
        out.targets = planned.iter().map(|p| p.target).collect();
        Ok(out)
    }

    /// The mean stride of the end steps (the cycle's when there are none).
    fn end_stride(&self) -> f64 {
        if self.ends.is_empty() {
            return self.stride;
        }
        self.ends.iter().map(|s| s.stride).sum::<f64>() / self.ends.len() as f64
    }
}

/// How far (a fraction of the standing height) a bone of one model may differ from another's
/// for their clips to be chained: models of one capture setup differ by the performers' fit,
/// and every clip is played on the first model's skeleton.
pub const BONE_TOLERANCE: f64 = 0.05;

/// What keeps clips of `other` from being played on `first` (joint names, hierarchy, or a bone
/// longer or shorter by more than [`BONE_TOLERANCE`] of the height), if anything. The root's
/// offset is not a bone: the root translation places the body.
pub fn skeleton_difference(first: &Skeleton, other: &Skeleton) -> Option<String> {
    let mut other = other.clone();
    if let (Some(a), Some(b)) = (other.joints.first_mut(), first.joints.first()) {
        a.bone = b.bone;
    }
    other.structure_difference(first, BONE_TOLERANCE * first.height.max(1e-9))
}
