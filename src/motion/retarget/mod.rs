//! Retargeting: a take moved onto another rig (the animator's character), after the approach
//! of anim_utils' analytical retargeting: joints matched by body landmark, each character bone
//! turned onto the source bone's world direction (both rigs' rest poses drop out), the root's
//! motion scaled by the ratio of the leg lengths (hip → knee → ankle), and the source's foot
//! contacts pinned on the character with the foot lock's two-bone IK.
//!
//! ```no_run
//! use motion_atlas::bvh::Bvh;
//! use motion_atlas::motion::Take;
//! use motion_atlas::motion::retarget::{Character, RestPose, RetargetParams, retarget};
//! let walk = Take::from_bvh(&Bvh::from_path("walk.bvh").unwrap()).unwrap();
//! let rig = Take::from_bvh(&Bvh::from_path("character.bvh").unwrap()).unwrap();
//! let character = Character::from_take(&rig, RestPose::Zero);
//! let out = retarget(&walk, &character, &RetargetParams::default()).unwrap();
//! println!("scale {:.3}, {} joints mapped", out.scale, out.pairs.len());
//! ```

mod character;
mod contacts;
mod joint_map;
mod plan;
mod rig;

use glam::{DQuat, DVec3};

pub use character::{Character, CharacterBody, CharacterError, RestPose};
pub use joint_map::{JointMapError, parse_joint_map};
pub use rig::{BodyRig, Landmark, RigError};

use self::contacts::{foot_joints, foot_lowest, pin_contacts};
use self::plan::{Plan, Rest};
use super::fk::Pose;
use super::footlock::Leg;
use super::names::Side;
use super::segment::foot_contacts;
use super::skeleton::{Skeleton, Take};
use super::steps::{Interval, StepParams};
use super::units::Units;

/// Retargeting settings.
#[derive(Clone, Debug, PartialEq)]
pub struct RetargetParams {
    /// Pin the source's foot contacts on the character.
    pub foot_lock: bool,
    /// The contact rule applied to the source.
    pub contacts: StepParams,
    /// Seconds over which a pin is blended in and out.
    pub blend_seconds: f64,
    /// User pairs (source joint, character joint), with the line each was written on (0 when
    /// not from a file); they override the landmarks found by name and structure.
    pub map: Vec<(String, String, usize)>,
}

impl Default for RetargetParams {
    fn default() -> RetargetParams {
        RetargetParams {
            foot_lock: true,
            contacts: StepParams::default(),
            blend_seconds: 0.12,
            map: Vec::new(),
        }
    }
}

/// Why a take cannot be retargeted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RetargetError {
    #[error("the {which}: {source}")]
    Rig {
        which: &'static str,
        #[source]
        source: RigError,
    },
    #[error(
        "the {which}'s units are unknown (standing height {height:.3} file units); give them \
         with --units m|cm|mm|in|cmu"
    )]
    UnknownUnits { which: &'static str, height: f64 },
    #[error("line {line}: the {which} has no joint `{name}`")]
    UnknownJoint {
        line: usize,
        which: &'static str,
        name: String,
    },
    #[error("the source take has no frames")]
    NoFrames,
}

/// A retargeted take and what was done to make it.
#[derive(Clone, Debug, PartialEq)]
pub struct Retargeted {
    /// The motion on the character's skeleton, in its units and axes.
    pub take: Take,
    /// (source joint, character joint) of every landmark both rigs have and every user pair.
    pub pairs: Vec<(String, String)>,
    /// Source joints no character joint follows.
    pub unmapped_source: Vec<String>,
    /// Character joints that keep their rest rotation.
    pub unmapped_target: Vec<String>,
    /// Landmarks of the source that the character does not have (an arm without a hand):
    /// the bones beyond them follow their parents at rest.
    pub missing: Vec<Landmark>,
    /// Character leg length over the source's (both in centimetres).
    pub scale: f64,
    /// The source's foot contacts (left, right), pinned where `foot_lock` is on.
    pub contacts: [Vec<Interval>; 2],
    /// The floor of the result along its up axis (the source's, scaled).
    pub floor: f64,
    /// Largest distance between a pin and the ankle reached (character units).
    pub max_residual: f64,
}

/// The take as the animator's character plays it (retargeted with the default parameters), or
/// the take itself where there is no character: what every export onto the character writes.
pub fn onto_character(source: &Take, character: Option<&Character>) -> Result<Take, RetargetError> {
    match character {
        Some(c) => retarget(source, c, &RetargetParams::default()).map(|r| r.take),
        None => Ok(source.clone()),
    }
}

/// Retargets `source` onto `character`.
pub fn retarget(
    source: &Take,
    character: &Character,
    params: &RetargetParams,
) -> Result<Retargeted, RetargetError> {
    let n = source.num_frames();
    if n == 0 {
        return Err(RetargetError::NoFrames);
    }
    let (ssk, tsk) = (&source.skeleton, &character.skeleton);
    let cm = |sk: &Skeleton, which| {
        sk.units
            .cm_per_unit()
            .filter(|_| sk.units != Units::Unknown)
            .ok_or(RetargetError::UnknownUnits {
                which,
                height: sk.height,
            })
    };
    // Source lengths in character units.
    let units = cm(ssk, "source")? / cm(tsk, "character")?;
    let rig_error = |which| move |source| RetargetError::Rig { which, source };
    let mut srig = BodyRig::find(ssk).map_err(rig_error("source"))?;
    let mut trig = BodyRig::find(tsk).map_err(rig_error("character"))?;
    let direct = joint_map::apply_user_pairs(&params.map, (ssk, &mut srig), (tsk, &mut trig))?;
    let rest = Rest::new(tsk, character.rest.clone());
    let source_rest = Rest::new(ssk, vec![DQuat::IDENTITY; ssk.num_joints()]);
    let plan = Plan::new(
        (ssk, &srig, &source_rest.positions),
        (tsk, &trig, &rest),
        &direct,
    );
    let leg_length = |rig: &BodyRig, p: &[DVec3]| {
        let part = |a: Landmark, b: Landmark| match (rig.get(a), rig.get(b)) {
            (Some(a), Some(b)) => p[a].distance(p[b]),
            _ => 0.0,
        };
        [Side::Left, Side::Right]
            .iter()
            .map(|&s| {
                part(Landmark::Thigh(s), Landmark::Knee(s))
                    + part(Landmark::Knee(s), Landmark::Ankle(s))
            })
            .sum::<f64>()
            / 2.0
    };
    let scale = leg_length(&trig, &rest.positions)
        / (leg_length(&srig, &source_rest.positions) * units).max(1e-12);
    let axes = DQuat::from_rotation_arc(ssk.up.vector(), tsk.up.vector());
    let to_target = |p: DVec3| axes * (p * units);

    // The source, frame by frame: its contacts, soles and the character's pose.
    let nj = tsk.num_joints();
    let mut take = Take {
        skeleton: tsk.clone(),
        frame_time: source.frame_time,
        root_translation: vec![DVec3::ZERO; n],
        rotations: vec![DQuat::IDENTITY; n * nj],
        varying: Vec::new(),
    };
    let sides = [Side::Left, Side::Right];
    let ankle_of = |rig: &BodyRig, s| rig.get(Landmark::Ankle(s)).expect("legs are required");
    let source_feet = sides.map(|s| foot_joints(ssk, ankle_of(&srig, s)));
    let mut source_pose = Pose::new(ssk);
    let mut ankle_tracks = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut wanted_soles = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut world = vec![DQuat::IDENTITY; nj];
    let mut points = vec![DVec3::ZERO; ssk.num_joints()];
    let hips_s = srig.get(Landmark::Hips).unwrap_or(0);
    let hips_t = trig.get(Landmark::Hips).unwrap_or(0);
    for f in 0..n {
        source_pose.compute(source, f);
        for side in 0..2 {
            ankle_tracks[side].push(source_pose.positions[ankle_of(&srig, sides[side])]);
            let sole = foot_lowest(ssk, &source_pose, &source_feet[side]);
            wanted_soles[side].push(sole * units * scale);
        }
        for (p, s) in points.iter_mut().zip(&source_pose.positions) {
            *p = to_target(*s);
        }
        let local = &mut take.rotations[f * nj..(f + 1) * nj];
        plan.solve(tsk, &rest, &points, local, &mut world);
        take.root_translation[f] = points[hips_s] * scale;
    }
    // The root: the character's hips where the source's are, scaled.
    let mut pose = Pose::new(tsk);
    for f in 0..n {
        let wanted = take.root_translation[f];
        take.root_translation[f] = DVec3::ZERO;
        pose.compute(&take, f);
        take.root_translation[f] = wanted - pose.positions[hips_t];
    }
    let fps = 1.0 / source.frame_time.max(1e-9);
    let contacts = foot_contacts(&ankle_tracks, fps, ssk.up, ssk.height, &params.contacts).contacts;
    // The feet on the floor: the character's soles where the source's are (scaled), by a
    // vertical shift of the whole take (the median over contact frames), then per contact by
    // the pins.
    let target_feet = sides.map(|s| foot_joints(tsk, ankle_of(&trig, s)));
    let mut gaps = Vec::new();
    for f in 0..n {
        pose.compute(&take, f);
        for ((runs, wanted), feet) in contacts.iter().zip(&wanted_soles).zip(&target_feet) {
            if runs.iter().any(|&(a, b)| f >= a && f < b) {
                gaps.push(wanted[f] - foot_lowest(tsk, &pose, feet));
            }
        }
    }
    let shift = median(&mut gaps);
    let up_t = tsk.up.vector();
    take.root_translation
        .iter_mut()
        .for_each(|t| *t += up_t * shift);
    let mut all: Vec<f64> = (0..2)
        .flat_map(|side| {
            contacts[side]
                .iter()
                .flat_map(|&(a, b)| (a..b.min(n)).map(move |f| (side, f)))
                .collect::<Vec<_>>()
        })
        .map(|(side, f)| wanted_soles[side][f])
        .collect();
    all.sort_by(f64::total_cmp);
    let floor = all.first().copied().unwrap_or(0.0);
    let mut max_residual = 0.0;
    if params.foot_lock {
        let legs = sides.map(|s| {
            let (hip, knee, ankle) = (
                trig.get(Landmark::Thigh(s))?,
                trig.get(Landmark::Knee(s))?,
                trig.get(Landmark::Ankle(s))?,
            );
            (tsk.joints[knee].parent == Some(hip) && tsk.joints[ankle].parent == Some(knee))
                .then_some(Leg {
                    hip,
                    knee,
                    ankle,
                    toe: trig.get(Landmark::Toe(s)),
                })
        });
        if let [Some(l), Some(r)] = legs {
            let blend = ((params.blend_seconds * fps).round() as usize).max(1);
            let tracks = ankle_tracks
                .each_ref()
                .map(|track| track.iter().map(|p| to_target(*p) * scale).collect());
            max_residual =
                pin_contacts(&mut take, [l, r], &contacts, &tracks, &wanted_soles, blend);
        }
    }
    let name = |sk: &Skeleton, j: usize| sk.joints[j].name.clone();
    Ok(Retargeted {
        pairs: plan
            .pairs
            .iter()
            .map(|&(s, t)| (name(ssk, s), name(tsk, t)))
            .collect(),
        unmapped_source: (0..ssk.num_joints())
            .filter(|&j| !plan.source_used[j])
            .map(|j| name(ssk, j))
            .collect(),
        unmapped_target: (0..nj)
            .filter(|&j| matches!(plan.rules[j], plan::Rule::Keep))
            .map(|j| name(tsk, j))
            .collect(),
        missing: srig
            .landmarks
            .keys()
            .filter(|l| trig.get(**l).is_none())
            .copied()
            .collect(),
        take,
        scale,
        contacts,
        floor,
        max_residual,
    })
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}
