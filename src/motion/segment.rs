//! Automatic step segmentation of locomotion from foot contacts.
//!
//! **Contacts.** A foot (its ankle joint, found by name or given) is in contact on a frame when
//! its height above the floor is below `height_fraction × H` and its speed below
//! `speed_fraction × H` per second, H being the skeleton's standing height; the floor is the
//! lowest foot height of the take. Gaps shorter than `min_gap_s` are closed and contacts
//! shorter than `min_contact_s` dropped.
//!
//! **Steps (our convention).** A heel strike is the first frame of a contact (contacts already
//! under way on frame 0 have no heel strike). A *left-stance* step runs from a left heel strike
//! to the next right heel strike (end exclusive), i.e. the left foot carries the body; a
//! right-stance step the other way round. Steps shorter than `min_step_s` or longer than
//! `max_step_s` are dropped. A step is `Start` when it is the first of a chain and both feet were
//! in contact for at least 0.25 s during the 0.5 s before it, `End` when it is the last of a chain
//! and both feet are in contact for at least 0.25 s during the 0.5 s after it, else `Cycle`.

use glam::DVec3;

use super::Pose;
use super::names::{Side, find_foot};
use super::skeleton::Take;
use super::units::UpAxis;

/// Thresholds of the contact detector and the step filter.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepParams {
    pub height_fraction: f64,
    pub speed_fraction: f64,
    pub min_gap_s: f64,
    pub min_contact_s: f64,
    pub min_step_s: f64,
    pub max_step_s: f64,
    /// Override of the left foot joint name.
    pub left_foot: Option<String>,
    /// Override of the right foot joint name.
    pub right_foot: Option<String>,
}

impl Default for StepParams {
    fn default() -> Self {
        StepParams {
            height_fraction: 0.05,
            speed_fraction: 0.5,
            min_gap_s: 0.06,
            min_contact_s: 0.06,
            min_step_s: 0.3,
            max_step_s: 1.2,
            left_foot: None,
            right_foot: None,
        }
    }
}

/// Where a step stands in a walk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepKind {
    Start,
    Cycle,
    End,
}

/// Which way a step travels, from the root's ground travel over the step against the facing
/// (the hips' heading) at its start: within 45° of the facing `forward`, within 45° of its
/// back `backward`, else `left` / `right` (a step that barely travels counts as forward).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepDirection {
    Forward,
    Backward,
    Left,
    Right,
}

impl StepDirection {
    /// Every direction.
    pub const ALL: [StepDirection; 4] = [
        StepDirection::Forward,
        StepDirection::Backward,
        StepDirection::Left,
        StepDirection::Right,
    ];

    /// The direction of a ground travel `travel` for a body facing `facing` (`up` the up axis).
    pub fn of(travel: DVec3, facing: DVec3, up: UpAxis, min_travel: f64) -> StepDirection {
        let (t, f) = (up.on_ground(travel), up.on_ground(facing));
        let up = up.vector();
        if t.length() < min_travel || f.length() < 1e-12 {
            return StepDirection::Forward;
        }
        // Signed angle from the facing to the travel about `up`: positive is to the left.
        let angle = f.cross(t).dot(up).atan2(f.dot(t)).to_degrees();
        match angle {
            a if a.abs() <= 45.0 => StepDirection::Forward,
            a if a.abs() >= 135.0 => StepDirection::Backward,
            a if a > 0.0 => StepDirection::Left,
            _ => StepDirection::Right,
        }
    }
}

/// One stance step: frames `start..end` (end exclusive), `side` = the stance foot.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Step {
    pub side: Side,
    pub start: usize,
    pub end: usize,
    pub kind: StepKind,
    pub direction: StepDirection,
}

/// A contact interval `start..end` (end exclusive).
pub type Interval = (usize, usize);

/// What the detector found in one take.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segmentation {
    pub fps: f64,
    pub left_foot: String,
    pub right_foot: String,
    pub left_contacts: Vec<Interval>,
    pub right_contacts: Vec<Interval>,
    pub steps: Vec<Step>,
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
    for f in 0..n {
        pose.compute(take, f);
        tracks[0].push(pose.positions[feet[0]]);
        tracks[1].push(pose.positions[feet[1]]);
    }
    let h = sk.height.max(f64::EPSILON);
    let FootContacts {
        contacts,
        speeds,
        speed_threshold,
    } = foot_contacts(&tracks, fps, sk.up, sk.height, params);
    let mut steps = steps_from_contacts(&contacts, n, fps, params);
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
        speeds,
        speed_threshold,
    })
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

/// Runs of `true`, `start..end`.
pub(crate) fn intervals(on: &[bool]) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &v) in on.iter().enumerate() {
        match (v, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, on.len()));
    }
    out
}

/// Closes gaps shorter than `min_gap` frames, then drops intervals shorter than `min_len`.
fn clean_intervals(raw: &[Interval], min_gap: usize, min_len: usize) -> Vec<Interval> {
    let mut merged: Vec<Interval> = Vec::new();
    for &(s, e) in raw {
        match merged.last_mut() {
            Some(last) if s - last.1 < min_gap => last.1 = e,
            _ => merged.push((s, e)),
        }
    }
    merged.retain(|(s, e)| e - s >= min_len);
    merged
}

fn steps_from_contacts(
    contacts: &[Vec<Interval>; 2],
    n: usize,
    fps: f64,
    params: &StepParams,
) -> Vec<Step> {
    let sides = [Side::Left, Side::Right];
    // Heel strikes, in time order; consecutive strikes of one foot keep the first.
    let mut strikes: Vec<(usize, Side)> = Vec::new();
    for (k, side) in sides.iter().enumerate() {
        strikes.extend(
            contacts[k]
                .iter()
                .filter(|(s, _)| *s > 0)
                .map(|(s, _)| (*s, *side)),
        );
    }
    strikes.sort_by_key(|&(f, s)| (f, s == Side::Right));
    strikes.dedup_by(|b, a| a.1 == b.1);
    let in_contact = |k: usize, f: usize| contacts[k].iter().any(|&(s, e)| s <= f && f < e);
    let double_support = |from: usize, to: usize| -> usize {
        (from..to.min(n))
            .filter(|&f| in_contact(0, f) && in_contact(1, f))
            .count()
    };
    let window = (0.5 * fps).round() as usize;
    let needed = (0.25 * fps).round() as usize;
    let mut steps: Vec<Step> = strikes
        .windows(2)
        .filter_map(|w| {
            let ((start, side), (end, _)) = (w[0], w[1]);
            let duration = (end - start) as f64 / fps;
            (duration >= params.min_step_s && duration <= params.max_step_s).then_some(Step {
                side,
                start,
                end,
                kind: StepKind::Cycle,
                direction: StepDirection::Forward,
            })
        })
        .collect();
    for i in 0..steps.len() {
        let first = i == 0 || steps[i - 1].end != steps[i].start;
        let last = i + 1 == steps.len() || steps[i + 1].start != steps[i].end;
        let (s, e) = (steps[i].start, steps[i].end);
        if first && double_support(s.saturating_sub(window), s) >= needed {
            steps[i].kind = StepKind::Start;
        } else if last && double_support(e, e + window) >= needed {
            steps[i].kind = StepKind::End;
        }
    }
    steps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_close_and_blips_drop() {
        let raw = [(0, 5), (6, 10), (20, 21), (30, 40)];
        assert_eq!(clean_intervals(&raw, 2, 3), vec![(0, 10), (30, 40)]);
    }

    #[test]
    fn steps_alternate_from_strikes() {
        let left = vec![(10, 25), (40, 55), (70, 85)];
        let right = vec![(0, 12), (25, 40), (55, 70)];
        let params = StepParams::default();
        let steps = steps_from_contacts(&[left, right], 100, 30.0, &params);
        let got: Vec<(Side, usize, usize)> =
            steps.iter().map(|s| (s.side, s.start, s.end)).collect();
        assert_eq!(
            got,
            vec![
                (Side::Left, 10, 25),
                (Side::Right, 25, 40),
                (Side::Left, 40, 55),
                (Side::Right, 55, 70),
            ]
        );
    }
}
