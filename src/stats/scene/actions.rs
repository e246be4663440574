//! Solving each kind of action onto the scene's track: a walk (its steps, from standing or
//! from where the previous action left the character), a reach (eq. 8 placed at the
//! character's root and heading) and a stand.

use glam::DVec3;

use super::posed::{
    self, PosedGoal, PosedSearch, apex, canonical_time_of_mean_frame, frame_nearest, solve_posed,
};
use super::{Action, ActionReport, BOTH, ReachAt, SceneContext, SceneError, SceneParams};
use crate::motion::Skeleton;
use crate::motion::features;
use crate::motion::{Side, find_upper_leg};
use crate::progress::Progress;
use crate::stats::affine::AffineCurves;
use crate::stats::model::MotionModel;
use crate::stats::walk::track::{Continuation, Track, join, join_per_joint, place, resample};
use crate::stats::walk::{WalkEnds, WalkError, WalkInputs, WalkStep, skeleton_difference};

/// What every action of a scene is solved with: its index in the scene, the pose the scene
/// stands in before it (none for the first), the settings, the latents of a warm start, the
/// scene's random numbers and the track the action extends.
pub(super) struct ActionInputs<'a> {
    pub action: usize,
    pub from: Option<&'a Continuation>,
    pub params: &'a SceneParams,
    pub warm: Option<&'a [Vec<f64>]>,
    pub rng: &'a mut rand_xoshiro::Xoshiro256PlusPlus,
    pub track: &'a mut Track,
}

impl<'a> SceneContext<'a> {
    pub(super) fn walk_action(
        &self,
        inputs: ActionInputs<'_>,
        waypoints: &[DVec3],
        ends: WalkEnds,
        progress: &dyn Progress,
    ) -> Result<ActionPart, SceneError> {
        let ActionInputs {
            action,
            from,
            params,
            warm,
            rng,
            track,
        } = inputs;
        let walk_err = |source| SceneError::Walk {
            action: action + 1,
            source,
        };
        let context = self
            .walk
            .as_ref()
            .ok_or_else(|| walk_err(WalkError::NoModels))?;
        let sk = &context.skeleton;
        // After another action the walk starts where the character stands; a first waypoint
        // within half a stride of it is taken as that position.
        let path: Vec<DVec3> = match from {
            Some(c) => {
                let here = sk.up.on_ground(DVec3::new(c.next[0], c.next[1], c.next[2]));
                let rest = match waypoints.first() {
                    Some(w) if sk.up.on_ground(*w).distance(here) < 0.5 * context.stride => {
                        &waypoints[1..]
                    }
                    _ => waypoints,
                };
                std::iter::once(here).chain(rest.iter().copied()).collect()
            }
            None => waypoints.to_vec(),
        };
        let walked = context
            .walk_into(
                &path,
                ends,
                WalkInputs {
                    from,
                    params: &params.walk,
                    warm,
                    rng,
                    track,
                },
                progress,
            )
            .map_err(|e| match e {
                WalkError::Cancelled => SceneError::Cancelled,
                e => walk_err(e),
            })?;
        let report = ActionReport {
            kind: "walk",
            primitive: None,
            primitives: Some(walked.steps.iter().map(|s| s.primitive.clone()).collect()),
            start_frame: 0,
            end_frame: 0,
            log_likelihood: walked
                .steps
                .iter()
                .map(|s| s.log_likelihood)
                .reduce(f64::min),
            target_error: None,
            reach_frame: None,
        };
        Ok(ActionPart {
            latents: walked.latents,
            report,
            steps: walked.steps,
            warnings: walked.warnings,
            waypoints: waypoints.to_vec(),
            targets: walked.targets,
        })
    }

    /// The placement of a posed clip: after `from`, or at the origin facing the canonical
    /// direction.
    fn placement(&self, from: Option<&Continuation>) -> (glam::DQuat, DVec3) {
        let sk = &self.first.skeleton;
        from.map_or((glam::DQuat::IDENTITY, DVec3::ZERO), |c| c.placement(sk))
    }

    fn model_for(&self, action: usize, name: &str) -> Result<&'a MotionModel, SceneError> {
        let model = self
            .models
            .named(name)
            .ok_or_else(|| SceneError::UnknownPrimitive {
                action: action + 1,
                name: name.to_string(),
                models: self.models.names(),
            })?;
        if let Some(difference) = skeleton_difference(&self.first.skeleton, &model.skeleton) {
            return Err(SceneError::DifferentSkeletons {
                first: self.first.name.clone(),
                other: model.name.clone(),
                difference,
            });
        }
        Ok(model)
    }

    pub(super) fn reach_action(
        &self,
        inputs: ActionInputs<'_>,
        (name, joint_name, target, at): (&str, &str, DVec3, ReachAt),
    ) -> Result<ActionPart, SceneError> {
        let ActionInputs {
            action,
            from,
            params,
            warm,
            rng,
            track,
        } = inputs;
        let model = self.model_for(action, name)?;
        if model.steps.is_some() {
            let reaches: Vec<&str> = self
                .models
                .all
                .iter()
                .filter(|m| m.steps.is_none() && m.name != "stand")
                .map(|m| m.name.as_str())
                .collect();
            return Err(SceneError::NotReach {
                action: action + 1,
                name: name.to_string(),
                reaches: reaches.join(", "),
            });
        }
        let sk = &model.skeleton;
        let joint = sk
            .joint_index(joint_name)
            .ok_or_else(|| SceneError::UnknownJoint {
                action: action + 1,
                joint: joint_name.to_string(),
                model: name.to_string(),
                joints: sk
                    .joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
        let tau = match at {
            ReachAt::Apex => apex(model, joint).1,
            ReachAt::Seconds(s) => {
                let frame = (s / model.frame_time).round() as usize;
                canonical_time_of_mean_frame(model, frame).ok_or_else(|| {
                    let mean = posed::mixture_mean(model);
                    SceneError::PastTheEnd {
                        action: action + 1,
                        seconds: s,
                        model: name.to_string(),
                        length: model.decode(&mean).num_frames as f64 * model.frame_time,
                    }
                })?
            }
        };
        let (rotation, offset) = self.placement(from);
        let curves =
            AffineCurves::new(model).ok_or_else(|| SceneError::NotLinear(model.name.clone()))?;
        let sigma = |cm: f64| {
            let s = self.to_units(cm);
            1.0 / (s * s)
        };
        let goal = PosedGoal {
            first_pose: from.map(|c| c.local_pose(rotation, offset)),
            target: Some((joint, tau, rotation.inverse() * (target - offset))),
            inv_var_pose: sigma(params.walk.sigma_pose_cm),
            inv_var_target: sigma(params.sigma_reach_cm),
        };
        let x = solve_posed(
            &curves,
            &goal,
            &self.search(params),
            warm.and_then(|w| w.first()).map(Vec::as_slice),
            rng,
        )?;
        let start = track.frames(features::dims(sk));
        self.push_clip(model, &x, (rotation, offset), from, params, track);
        come_to_rest(track, sk, model.frame_time, params.walk.blend_seconds);
        let report = ActionReport {
            kind: "reach",
            primitive: Some(name.to_string()),
            primitives: None,
            start_frame: 0,
            end_frame: 0,
            log_likelihood: Some(model.log_likelihood(&x)),
            target_error: None,
            reach_frame: Some(start + frame_nearest(model, &x, tau)),
        };
        let mut warnings = Vec::new();
        let unlikely = model.log_likelihood_percentile(1);
        if model.log_likelihood(&x) < unlikely {
            warnings.push(format!(
                "the reach is unlikely under `{name}`: log-likelihood {:.1}, below {unlikely:.1} \
                 (1 % of its training clips); the target asks for a reach the data hardly contain",
                model.log_likelihood(&x)
            ));
        }
        Ok(ActionPart {
            latents: vec![x],
            warnings,
            ..ActionPart::new(report)
        })
    }

    pub(super) fn stand_action(
        &self,
        inputs: ActionInputs<'_>,
        seconds: f64,
        primitive: Option<&str>,
        then: Option<&Action>,
    ) -> Result<ActionPart, SceneError> {
        let ActionInputs {
            action,
            from,
            params,
            warm,
            rng,
            track,
        } = inputs;
        let sk = &self.first.skeleton;
        let d = features::dims(sk);
        let frame_time = self.first.frame_time;
        let frames = ((seconds / frame_time).round() as usize).max(1);
        let model = match primitive {
            Some(name) => Some(self.model_for(action, name)?),
            None => self
                .models
                .named("stand")
                .map(|_| self.model_for(action, "stand"))
                .transpose()?,
        };
        let Some(model) = model else {
            // No stand model: the pose the motion comes to rest in held (or the first model's mean
            // pose at the start).
            let still = match from {
                Some(c) => c.coming_to_rest(sk, frame_time, params.walk.blend_seconds),
                None => {
                    // The pose the next action starts from, where it is a reach or a stand of
                    // its own primitive; else the first model's.
                    let opening = match then {
                        Some(Action::Reach { primitive, .. })
                        | Some(Action::Stand {
                            primitive: Some(primitive),
                            ..
                        }) => self.model_for(action + 1, primitive)?,
                        _ => self.first,
                    };
                    let clip = opening.decode(&posed::mixture_mean(opening));
                    Continuation::at_rest(sk, &clip.features[..d])
                }
            };
            let world = held_rows(&still, from, frames, frame_time, params.walk.blend_seconds);
            track.push(&world, d, BOTH);
            let report = ActionReport {
                kind: "stand",
                primitive: None,
                primitives: None,
                start_frame: 0,
                end_frame: 0,
                log_likelihood: None,
                target_error: None,
                reach_frame: None,
            };
            return Ok(ActionPart::new(report));
        };
        let curves =
            AffineCurves::new(model).ok_or_else(|| SceneError::NotLinear(model.name.clone()))?;
        let clip_frames = model.decode(&posed::mixture_mean(model)).num_frames.max(2);
        // One clip played at up to a third of its speed; longer stands chain clips.
        let count = frames.div_ceil(3 * clip_frames).max(1);
        let mut latents = Vec::new();
        let mut previous = from.cloned();
        let mut lowest = f64::INFINITY;
        for c in 0..count {
            let (rotation, offset) = self.placement(previous.as_ref());
            let goal = PosedGoal {
                first_pose: previous.as_ref().map(|p| p.local_pose(rotation, offset)),
                target: None,
                inv_var_pose: {
                    let s = self.to_units(params.walk.sigma_pose_cm);
                    1.0 / (s * s)
                },
                inv_var_target: 0.0,
            };
            let warm_x = warm.and_then(|w| w.get(c)).map(Vec::as_slice);
            let x = solve_posed(&curves, &goal, &self.search(params), warm_x, rng)?;
            // This clip's share of the stand's frames.
            let share = frames * (c + 1) / count - frames * c / count;
            let decoded = model.decode(&x);
            // Slower than captured where the stand is longer than the clip, never quicker:
            // a shorter stand plays the clip's first frames.
            let share = share.max(1);
            let local = if share < decoded.num_frames {
                decoded.features[..share * d].to_vec()
            } else {
                resample(&decoded.features, d, share)
            };
            let mut world = place(&local, d, rotation, offset);
            if let Some(p) = &previous {
                let blends = self.settling_blends(p, &world[..d], params.walk.blend_seconds);
                join_per_joint(p, &mut world, d, frame_time, &blends);
            }
            track.push(&world, d, BOTH);
            previous = Some(Continuation::after(sk, &track.rows));
            lowest = lowest.min(model.log_likelihood(&x));
            latents.push(x);
        }
        let report = ActionReport {
            kind: "stand",
            primitive: Some(model.name.clone()),
            primitives: None,
            start_frame: 0,
            end_frame: 0,
            log_likelihood: Some(lowest),
            target_error: None,
            reach_frame: None,
        };
        Ok(ActionPart {
            latents,
            ..ActionPart::new(report)
        })
    }

    /// How long a join into a stand takes, per joint: `blend_seconds`, or for the joints above
    /// the hips (spine, arms, head) longer where the stand's first pose is far from where the
    /// body is (a reach that holds its hand up before a stand with hanging arms), so that no
    /// joint moves faster than [`SETTLE_SPEED_CM`] (the quintic's peak speed is 1.875 × offset /
    /// time). The root and the legs keep `blend_seconds`, so the planted feet stay put.
    fn settling_blends(
        &self,
        from: &Continuation,
        first_row: &[f64],
        blend_seconds: f64,
    ) -> Vec<f64> {
        let sk = &self.first.skeleton;
        let mut pose = vec![DVec3::ZERO; sk.num_joints()];
        features::frame_positions(sk, first_row, &mut pose);
        let offset = from
            .pose
            .iter()
            .zip(&pose)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f64::max);
        let slow = blend_seconds.max(1.875 * offset / self.to_units(SETTLE_SPEED_CM));
        let legs: Vec<usize> = [Side::Left, Side::Right]
            .into_iter()
            .filter_map(|side| find_upper_leg(sk, side))
            .collect();
        let chain = |mut j: usize| {
            let mut up = vec![j];
            while let Some(p) = sk.joints[j].parent {
                up.push(p);
                j = p;
            }
            up
        };
        // The legs, and the joints from the root down to the pelvis, carry the feet.
        let pelvis: Vec<usize> = legs.iter().flat_map(|&l| chain(l)).collect();
        (0..sk.num_joints())
            .map(|j| {
                let below = chain(j).iter().any(|a| legs.contains(a));
                if below || pelvis.contains(&j) {
                    blend_seconds
                } else {
                    slow
                }
            })
            .collect()
    }

    fn search(&self, params: &SceneParams) -> PosedSearch {
        PosedSearch {
            starts: params.starts,
            optimized_starts: params.optimized_starts,
            max_iterations: params.max_iterations,
        }
    }

    /// Decodes, places (`rotation`, then `offset`) and joins one clip onto the track with both
    /// feet planted.
    fn push_clip(
        &self,
        model: &MotionModel,
        x: &[f64],
        (rotation, offset): (glam::DQuat, DVec3),
        from: Option<&Continuation>,
        params: &SceneParams,
        track: &mut Track,
    ) {
        let d = features::dims(&model.skeleton);
        let clip = model.decode(x);
        let mut world = place(&clip.features, d, rotation, offset);
        if let Some(c) = from {
            join(
                c,
                &mut world,
                d,
                model.frame_time,
                params.walk.blend_seconds,
            );
        }
        track.push(&world, d, BOTH);
    }
}

/// The fastest a join into a stand moves a joint (cm/s): about a relaxed arm's lowering.
pub const SETTLE_SPEED_CM: f64 = 100.0;

/// Brings the track's last motion to rest over `blend_seconds` with both feet planted (the
/// frames appended): a reach ends standing, as the takes it comes from do, so what follows it
/// (a stand, a start step) begins still instead of decelerating the hand in its own frames.
fn come_to_rest(track: &mut Track, sk: &Skeleton, frame_time: f64, blend_seconds: f64) {
    let d = features::dims(sk);
    if track.frames(d) < 2 {
        return;
    }
    let moving = Continuation::after(sk, &track.rows);
    let rest = moving.coming_to_rest(sk, frame_time, blend_seconds);
    let frames = (blend_seconds / frame_time).ceil() as usize + 2;
    let world = held_rows(&rest, Some(&moving), frames, frame_time, blend_seconds);
    track.push(&world, d, BOTH);
}

/// `frames` world rows holding `still`'s pose, joined onto `from` (where there is one) over
/// `blend_seconds`.
fn held_rows(
    still: &Continuation,
    from: Option<&Continuation>,
    frames: usize,
    frame_time: f64,
    blend_seconds: f64,
) -> Vec<f64> {
    let d = still.next.len();
    let mut world: Vec<f64> = std::iter::repeat_n(still.next.clone(), frames)
        .flatten()
        .collect();
    if let Some(c) = from {
        join(c, &mut world, d, frame_time, blend_seconds);
    }
    world
}

/// What solving one action gives.
pub(super) struct ActionPart {
    pub(super) latents: Vec<Vec<f64>>,
    pub(super) report: ActionReport,
    pub(super) steps: Vec<WalkStep>,
    pub(super) warnings: Vec<String>,
    pub(super) waypoints: Vec<DVec3>,
    pub(super) targets: Vec<DVec3>,
}

impl ActionPart {
    fn new(report: ActionReport) -> ActionPart {
        ActionPart {
            latents: Vec::new(),
            report,
            steps: Vec::new(),
            warnings: Vec::new(),
            waypoints: Vec::new(),
            targets: Vec::new(),
        }
    }
}
