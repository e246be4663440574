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
    // Source lengths in character units.
    let units = cm_per_unit(ssk, "source")? / cm_per_unit(tsk, "character")?;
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
    let scale = leg_length(&trig, &rest.positions)
        / (leg_length(&srig, &source_rest.positions) * units).max(1e-12);
    let mapping = Mapping {
        ssk,
        tsk,
        srig: &srig,
        trig: &trig,
        plan: &plan,
        rest: &rest,
        units,
        scale,
        axes: DQuat::from_rotation_arc(ssk.up.vector(), tsk.up.vector()),
    };
    let Traced {
        mut take,
        ankle_tracks,
        wanted_soles,
    } = mapping.trace(source);
    mapping.place_hips(&mut take);
    let fps = 1.0 / source.frame_time.max(1e-9);
    let contacts = foot_contacts(&ankle_tracks, fps, ssk.up, ssk.height, &params.contacts).contacts;
    let floor = mapping.feet_on_the_floor(&mut take, &contacts, &wanted_soles);
    let mut max_residual = 0.0;
    if params.foot_lock
        && let Some(legs) = mapping.character_legs()
    {
        let blend = ((params.blend_seconds * fps).round() as usize).max(1);
        let tracks = ankle_tracks.each_ref().map(|track| {
            track
                .iter()
                .map(|p| mapping.to_target(*p) * scale)
                .collect()
        });
        max_residual = pin_contacts(&mut take, legs, &contacts, &tracks, &wanted_soles, blend);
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
        unmapped_target: (0..tsk.num_joints())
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

/// Centimetres per unit of `sk` (an error naming `which` where its units are unknown).
fn cm_per_unit(sk: &Skeleton, which: &'static str) -> Result<f64, RetargetError> {
    sk.units
        .cm_per_unit()
        .filter(|_| sk.units != Units::Unknown)
        .ok_or(RetargetError::UnknownUnits {
            which,
            height: sk.height,
        })
}

/// The mean of both legs' thigh → knee → ankle lengths at `positions`.
fn leg_length(rig: &BodyRig, positions: &[DVec3]) -> f64 {
    let part = |a: Landmark, b: Landmark| match (rig.get(a), rig.get(b)) {
        (Some(a), Some(b)) => positions[a].distance(positions[b]),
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
}

/// How the source maps onto the character: both skeletons and rigs, the plan of joint rules,
/// the character's rest, the units and the scale between them.
struct Mapping<'a> {
    ssk: &'a Skeleton,
    tsk: &'a Skeleton,
    srig: &'a BodyRig,
    trig: &'a BodyRig,
    plan: &'a Plan,
    rest: &'a Rest,
    /// Source units per character unit.
    units: f64,
    /// Character leg length over the source's.
    scale: f64,
    /// The rotation from the source's up axis to the character's.
    axes: DQuat,
}

/// The character's take before its feet are placed, with what the source's feet did.
struct Traced {
    take: Take,
    /// The source's ankles, per side (source units).
    ankle_tracks: [Vec<DVec3>; 2],
    /// Where the character's soles should be, per side (the source's, scaled).
    wanted_soles: [Vec<f64>; 2],
}

const SIDES: [Side; 2] = [Side::Left, Side::Right];

impl Mapping<'_> {
    /// A source point in the character's units and axes (not yet scaled).
    fn to_target(&self, p: DVec3) -> DVec3 {
        self.axes * (p * self.units)
    }

    fn ankle(rig: &BodyRig, side: Side) -> usize {
        rig.get(Landmark::Ankle(side)).expect("legs are required")
    }

    /// The source, frame by frame: its contacts, soles and the character's pose (the root
    /// translation holding the scaled source hips until [`Mapping::place_hips`]).
    fn trace(&self, source: &Take) -> Traced {
        let (ssk, tsk) = (self.ssk, self.tsk);
        let (n, nj) = (source.num_frames(), tsk.num_joints());
        let mut take = Take {
            skeleton: tsk.clone(),
            frame_time: source.frame_time,
            root_translation: vec![DVec3::ZERO; n],
            rotations: vec![DQuat::IDENTITY; n * nj],
            varying: Vec::new(),
        };
        let source_feet = SIDES.map(|s| foot_joints(ssk, Self::ankle(self.srig, s)));
        let mut source_pose = Pose::new(ssk);
        let mut ankle_tracks = [Vec::with_capacity(n), Vec::with_capacity(n)];
        let mut wanted_soles = [Vec::with_capacity(n), Vec::with_capacity(n)];
        let mut world = vec![DQuat::IDENTITY; nj];
        let mut points = vec![DVec3::ZERO; ssk.num_joints()];
        let hips = self.srig.get(Landmark::Hips).unwrap_or(0);
        for f in 0..n {
            source_pose.compute(source, f);
            for side in 0..2 {
                let ankle = Self::ankle(self.srig, SIDES[side]);
                ankle_tracks[side].push(source_pose.positions[ankle]);
                let sole = foot_lowest(ssk, &source_pose, &source_feet[side]);
                wanted_soles[side].push(sole * self.units * self.scale);
            }
            for (p, s) in points.iter_mut().zip(&source_pose.positions) {
                *p = self.to_target(*s);
            }
            let local = &mut take.rotations[f * nj..(f + 1) * nj];
            self.plan.solve(tsk, self.rest, &points, local, &mut world);
            take.root_translation[f] = points[hips] * self.scale;
        }
        Traced {
            take,
            ankle_tracks,
            wanted_soles,
        }
    }

    /// The root: the character's hips where the source's are, scaled.
    fn place_hips(&self, take: &mut Take) {
        let hips = self.trig.get(Landmark::Hips).unwrap_or(0);
        let mut pose = Pose::new(self.tsk);
        for f in 0..take.num_frames() {
            let wanted = take.root_translation[f];
            take.root_translation[f] = DVec3::ZERO;
            pose.compute(take, f);
            take.root_translation[f] = wanted - pose.positions[hips];
        }
    }

    /// The feet on the floor: the character's soles where the source's are (scaled), by a
    /// vertical shift of the whole take (the median over contact frames); the pins then hold
    /// each contact. Returns the floor (the lowest wanted sole in contact).
    fn feet_on_the_floor(
        &self,
        take: &mut Take,
        contacts: &[Vec<Interval>; 2],
        wanted_soles: &[Vec<f64>; 2],
    ) -> f64 {
        let tsk = self.tsk;
        let n = take.num_frames();
        let target_feet = SIDES.map(|s| foot_joints(tsk, Self::ankle(self.trig, s)));
        let mut pose = Pose::new(tsk);
        let mut gaps = Vec::new();
        for f in 0..n {
            pose.compute(take, f);
            for ((runs, wanted), feet) in contacts.iter().zip(wanted_soles).zip(&target_feet) {
                if runs.iter().any(|&(a, b)| f >= a && f < b) {
                    gaps.push(wanted[f] - foot_lowest(tsk, &pose, feet));
                }
            }
        }
        let shift = median(&mut gaps);
        let up = tsk.up.vector();
        take.root_translation
            .iter_mut()
            .for_each(|t| *t += up * shift);
        (0..2)
            .flat_map(|side| {
                contacts[side]
                    .iter()
                    .flat_map(move |&(a, b)| (a..b.min(n)).map(move |f| wanted_soles[side][f]))
            })
            .min_by(f64::total_cmp)
            .unwrap_or(0.0)
    }

    /// The character's legs where each is a hip → knee → ankle chain (the pins' IK needs
    /// one on both sides).
    fn character_legs(&self) -> Option<[Leg; 2]> {
        let (tsk, trig) = (self.tsk, self.trig);
        let legs = SIDES.map(|s| {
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
        match legs {
            [Some(l), Some(r)] => Some([l, r]),
            _ => None,
        }
    }
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}
