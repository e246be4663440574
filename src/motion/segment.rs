//! Automatic step segmentation of locomotion from foot contacts.
//!
//! **Contacts.** A foot (its ankle joint, found by name or given) is in contact on a frame when
//! its height above the floor is below `height_fraction × H` and its speed below
//! `speed_fraction × H` per second, H being the skeleton's standing height; the floor is the
//! lowest foot height of the take. Gaps shorter than `min_gap_s` are closed and contacts
//! shorter than `min_contact_s` dropped.
//!
//! **Rest.** The body is at rest on a frame when both feet are in contact and the pelvis's
//! ground speed (over ±0.1 s) is below `still_speed_fraction × H` per second; gaps shorter than
//! `min_gap_s` are closed. Rests of at least `min_rest_s` join walks to standing; those of at
//! least `min_stand_s` in which, besides, every joint moves slower than `stand_speed_cm`
//! (over ±0.1 s) and both arms hang (each hand below its elbow) are the take's *standing*
//! stretches: the whole body still and at ease, not a hand raise over planted feet nor a raised
//! hand held still.
//!
//! **Steps (our convention).** A heel strike is the first frame of a contact (contacts already
//! under way on frame 0 have no heel strike). A *left-stance* step runs from a left heel strike
//! to the next right heel strike (end exclusive), i.e. the left foot carries the body; a
//! right-stance step the other way round. These are `Cycle` steps; steps shorter than
//! `min_step_s` or longer than `max_step_s`, and steps across a rest, are dropped.
//! A `Start` step begins `lead_s` before a rest ends (or where the rest begins, when it is
//! shorter) and runs to the first strike after it:
//! one foot swings while the other (its stance side) stays planted. An `End` step runs from the
//! stance foot's last strike before a rest, while the other foot closes (its strike), to
//! `lead_s` into the rest (or its end); the rest may come at once (within `max_step_s`) or after a
//! settle of up to `max_settle_s` on both feet. It replaces the cycle step that would start
//! there. Both therefore begin or end at rest.

use glam::DVec3;

use super::Pose;
use super::names::{Side, find_foot, find_hand};
use super::skeleton::{Skeleton, Take};
use super::steps::{
    Interval, Step, StepDirection, StepParams, clean_intervals, intervals, rest_intervals,
    steps_from_contacts,
};
use super::units::UpAxis;

/// What the detector found in one take.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segmentation {
    pub fps: f64,
    pub left_foot: String,
    pub right_foot: String,
    pub left_contacts: Vec<Interval>,
    pub right_contacts: Vec<Interval>,
    pub steps: Vec<Step>,
    /// Standing stretches: at rest for at least `min_stand_s`.
    pub standing: Vec<Interval>,
    /// Per-frame foot speeds in file units per second (left, right), for inspection and tests.
    #[serde(skip)]
    pub speeds: [Vec<f64>; 2],
    /// The speed threshold used, in file units per second.
    pub speed_threshold: f64,
}

/// Why a take cannot be segmented.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SegmentError {
    #[error(
        "no {0} foot joint found by name (joints named like LeftFoot, Foot_L, L_Ankle); set left_foot / right_foot"
    )]
    NoFoot(&'static str),
    #[error("foot joint `{0}` does not exist in the skeleton")]
    UnknownJoint(String),
    #[error("the take has no usable frame rate")]
    NoFrameRate,
}

/// Per frame: whether every joint moves slower than `limit` (file units per second), each
/// speed taken over `±half` frames (a per-frame difference at 120 fps is mostly capture
/// jitter). `positions` is frame-major, `joints` per frame.
fn whole_body_still(
    positions: &[DVec3],
    joints: usize,
    fps: f64,
    half: usize,
    limit: f64,
) -> Vec<bool> {
    let n = positions.len() / joints.max(1);
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(half), (f + half).min(n.saturating_sub(1)));
            if b == a {
                return true;
            }
            let dt = (b - a) as f64 / fps;
            (0..joints)
                .all(|j| positions[b * joints + j].distance(positions[a * joints + j]) / dt < limit)
        })
        .collect()
}

/// Per frame: whether both arms hang, each hand (found by name) no higher than its elbow (the
/// hand's parent). A hand held up still is a gesture, not standing; a rig without hands
/// passes.
fn arms_hang(positions: &[DVec3], skeleton: &Skeleton) -> Vec<bool> {
    let joints = skeleton.num_joints().max(1);
    let up = skeleton.up.vector();
    let arms: Vec<(usize, usize)> = [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|side| {
            let hand = find_hand(skeleton, side)?;
            Some((hand, skeleton.joints[hand].parent?))
        })
        .collect();
    positions
        .chunks_exact(joints)
        .map(|pose| {
            arms.iter()
                .all(|&(hand, elbow)| pose[hand].dot(up) <= pose[elbow].dot(up))
        })
        .collect()
}

/// Finds contacts and steps in a take.
pub fn segment_steps(take: &Take, params: &StepParams) -> Result<Segmentation, SegmentError> {
    let sk = &take.skeleton;
    let foot = |side: Side, name: &Option<String>| -> Result<usize, SegmentError> {
        match name {
            Some(n) => sk
                .joint_index(n)
                .ok_or_else(|| SegmentError::UnknownJoint(n.clone())),
            None => find_foot(sk, side).ok_or(SegmentError::NoFoot(side.name())),
        }
    };
    let feet = [
        foot(Side::Left, &params.left_foot)?,
        foot(Side::Right, &params.right_foot)?,
    ];
    if take.frame_time <= 0.0 {
        return Err(SegmentError::NoFrameRate);
    }
    let fps = 1.0 / take.frame_time;
    let n = take.num_frames();
    let mut pose = Pose::new(sk);
    let mut tracks: [Vec<DVec3>; 2] = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let pelvis = pelvis(sk);
    let mut body = Vec::with_capacity(n);
    let mut all = Vec::with_capacity(n * sk.num_joints());
    for f in 0..n {
        pose.compute(take, f);
        tracks[0].push(pose.positions[feet[0]]);
        tracks[1].push(pose.positions[feet[1]]);
        body.push(pose.positions[pelvis]);
        all.extend_from_slice(&pose.positions);
    }
    let h = sk.height.max(f64::EPSILON);
    let found = foot_contacts(&tracks, fps, sk.up, sk.height, params);
    let mask = found.mask(n);
    let FootContacts {
        contacts,
        speeds,
        speed_threshold,
    } = found;
    let frames_of = |s: f64| (s * fps).round() as usize;
    let rests = rest_intervals(
        &mask,
        &ground_speeds(&body, sk.up, fps, frames_of(0.1).max(1)),
        params.still_speed_fraction * h,
        frames_of(params.min_gap_s),
        frames_of(params.min_rest_s).max(1),
    );
    let cm_per_unit = sk.units.cm_per_unit().unwrap_or(170.0 / h);
    let still = whole_body_still(
        &all,
        sk.num_joints(),
        fps,
        frames_of(0.1).max(1),
        params.stand_speed_cm / cm_per_unit,
    );
    let hanging = arms_hang(&all, sk);
    let standing: Vec<Interval> = rests
        .iter()
        .flat_map(|&(s, e)| {
            let inside: Vec<bool> = (s..e).map(|f| still[f] && hanging[f]).collect();
            intervals(&inside)
                .into_iter()
                .map(move |(a, b)| (s + a, s + b))
        })
        .filter(|(s, e)| e - s >= frames_of(params.min_stand_s))
        .collect();
    let mut steps = steps_from_contacts(&contacts, &rests, n, fps, params);
    for step in &mut steps {
        pose.compute(take, step.start);
        let facing = super::normalize::heading(
            sk,
            &pose.positions,
            take.rotations[step.start * sk.num_joints()],
        );
        let start = take.root_translation[step.start];
        let end = take.root_translation[(step.end - 1).max(step.start)];
        step.direction = StepDirection::of(end - start, facing, sk.up, 0.01 * h);
    }
    Ok(Segmentation {
        fps,
        left_foot: sk.joints[feet[0]].name.clone(),
        right_foot: sk.joints[feet[1]].name.clone(),
        left_contacts: contacts[0].clone(),
        right_contacts: contacts[1].clone(),
        steps,
        standing,
        speeds,
        speed_threshold,
    })
}

/// The pelvis: the nearest common ancestor of the two upper legs (the root when they are not
/// found). Its motion, not the root joint's, says whether the body is still: some rigs keep a
/// static root above the hips (Bandai's `joint_Root`).
fn pelvis(sk: &super::skeleton::Skeleton) -> usize {
    let chain = |mut j: usize| {
        let mut out = vec![j];
        while let Some(p) = sk.joints[j].parent {
            out.push(p);
            j = p;
        }
        out
    };
    match (
        super::names::find_upper_leg(sk, Side::Left),
        super::names::find_upper_leg(sk, Side::Right),
    ) {
        (Some(l), Some(r)) => {
            let right = chain(r);
            chain(l)
                .into_iter()
                .skip(1)
                .find(|j| right.contains(j))
                .unwrap_or(0)
        }
        _ => 0,
    }
}

/// Per-frame ground speed of a track (units per second), by differences over ±`half` frames
/// (one-sided at the ends).
fn ground_speeds(track: &[DVec3], up: UpAxis, fps: f64, half: usize) -> Vec<f64> {
    let n = track.len();
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(half), (f + half).min(n.saturating_sub(1)));
            if b > a {
                up.on_ground(track[b] - track[a]).length() * fps / (b - a) as f64
            } else {
                0.0
            }
        })
        .collect()
}

/// Both feet's contacts by the rule of the module docs, as [`segment_steps`] finds them.
#[derive(Clone, Debug, PartialEq)]
pub struct FootContacts {
    /// Left and right contact intervals, `start..end` in frames.
    pub contacts: [Vec<Interval>; 2],
    /// Per-frame foot speeds in file units per second (left, right).
    pub speeds: [Vec<f64>; 2],
    /// The speed threshold used, in file units per second.
    pub speed_threshold: f64,
}

impl FootContacts {
    /// Per frame, whether the left and the right foot are in contact (`frames` long).
    pub fn mask(&self, frames: usize) -> Vec<[bool; 2]> {
        let mut out = vec![[false; 2]; frames];
        for (side, intervals) in self.contacts.iter().enumerate() {
            for &(s, e) in intervals {
                for m in &mut out[s.min(frames)..e.min(frames)] {
                    m[side] = true;
                }
            }
        }
        out
    }
}

/// The contacts of two ankle tracks (left, right; world positions per frame) at `fps`: the
/// floor is the lowest ankle height of both, the thresholds scale with the standing `height`,
/// short gaps are closed and short contacts dropped. One copy of the rule: the segmenter and
/// the viewport's contact rings both call it.
pub fn foot_contacts(
    tracks: &[Vec<DVec3>; 2],
    fps: f64,
    up: UpAxis,
    height: f64,
    params: &StepParams,
) -> FootContacts {
    let up = up.vector();
    let floor = tracks
        .iter()
        .flatten()
        .map(|p| p.dot(up))
        .fold(f64::INFINITY, f64::min);
    let h = height.max(f64::EPSILON);
    let height_threshold = params.height_fraction * h;
    let speed_threshold = params.speed_fraction * h;
    let frames_of = |s: f64| (s * fps).round() as usize;
    let mut contacts: [Vec<Interval>; 2] = [Vec::new(), Vec::new()];
    let mut speeds: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for side in 0..2 {
        speeds[side] = track_speeds(&tracks[side], fps);
        let on = contact_frames(
            &tracks[side],
            &speeds[side],
            up,
            floor,
            height_threshold,
            speed_threshold,
        );
        contacts[side] = clean_intervals(
            &intervals(&on),
            frames_of(params.min_gap_s),
            frames_of(params.min_contact_s).max(1),
        );
    }
    FootContacts {
        contacts,
        speeds,
        speed_threshold,
    }
}

/// Per-frame speed of a joint track (central differences, one-sided at the ends), in units
/// per second.
pub fn track_speeds(track: &[DVec3], fps: f64) -> Vec<f64> {
    let n = track.len();
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
            if b > a {
                (track[b] - track[a]).length() * fps / (b - a) as f64
            } else {
                0.0
            }
        })
        .collect()
}

/// The contact rule, per frame: the foot is within `height_threshold` above `floor` and
/// slower than `speed_threshold` (before the gap closing and short-contact filtering of
/// [`foot_contacts`]).
fn contact_frames(
    track: &[DVec3],
    speeds: &[f64],
    up: DVec3,
    floor: f64,
    height_threshold: f64,
    speed_threshold: f64,
) -> Vec<bool> {
    track
        .iter()
        .zip(speeds)
        .map(|(p, &s)| p.dot(up) - floor < height_threshold && s < speed_threshold)
        .collect()
}
