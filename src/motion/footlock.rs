//! Foot locking: a foot in contact is pinned to one ground position with two-bone IK
//! (hip–knee–ankle, the knee's bend plane kept), blended in and out; the root never moves.
//!
//! Which frames are locked, per foot: the frames the segmenter's contact rule finds on the
//! motion itself ([`super::segment_steps`]), plus the frames where the caller says the foot
//! carries the body (the stance foot of a step) and the ankle is within the contact height
//! band above the floor (the 2nd percentile of the ankle heights). Each run of locked frames is pinned to the mean ground position of the ankle over the
//! run; its vertical motion is kept, except where the caller says both feet carry the body
//! (standing, reaching): there the ankle's height is pinned too (to its mean over the stretch,
//! blended in and out like the lock). The toes are kept above the floor (the lowest toe height
//! of the unlocked motion).

use glam::{DQuat, DVec3};

use super::fk::Pose;
use super::names::{Side, find_foot};
use super::segment::segment_steps;
use super::skeleton::{Skeleton, Take};
use super::steps::{StepParams, intervals};

/// Foot-lock settings.
#[derive(Clone, Debug, PartialEq)]
pub struct FootLockParams {
    /// The contact rule (height band and speed as fractions of the standing height).
    pub contacts: StepParams,
    /// Seconds over which a lock is blended in before a contact and out after it.
    pub blend_seconds: f64,
}

impl Default for FootLockParams {
    fn default() -> FootLockParams {
        FootLockParams {
            contacts: StepParams::default(),
            blend_seconds: 0.12,
        }
    }
}

/// The joints of one leg.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Leg {
    pub hip: usize,
    pub knee: usize,
    pub ankle: usize,
    /// The ankle's first child (the toes), if any.
    pub toe: Option<usize>,
}

/// The leg of one side: the foot (ankle) found by name, its parent (knee) and grandparent
/// (hip).
pub fn find_leg(skeleton: &Skeleton, side: Side) -> Option<Leg> {
    let ankle = find_foot(skeleton, side)?;
    let knee = skeleton.joints[ankle].parent?;
    let hip = skeleton.joints[knee].parent?;
    skeleton.joints[hip].parent?;
    let toe = skeleton.joints.iter().position(|j| j.parent == Some(ankle));
    Some(Leg {
        hip,
        knee,
        ankle,
        toe,
    })
}

/// What a lock did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FootLockReport {
    /// Locked frame runs per foot (left, right), `start..end`.
    pub locked: [Vec<(usize, usize)>; 2],
    /// Largest distance between an IK target and the ankle reached (file units; > 0 only where
    /// the leg cannot reach).
    pub max_residual: f64,
}

/// Locks the feet of `take` in place. `stance[f]` says which foot carries the body on frame
/// `f` (`None`: no prior knowledge, only detected contacts are locked).
pub fn lock_feet(
    take: &mut Take,
    stance: &[Option<Side>],
    params: &FootLockParams,
) -> FootLockReport {
    let planted: Vec<[bool; 2]> = stance
        .iter()
        .map(|s| [*s == Some(Side::Left), *s == Some(Side::Right)])
        .collect();
    lock_planted_feet(take, &planted, params)
}

/// Locks the feet of `take` in place. `planted[f]` says which feet (`[left, right]`) carry the
/// body on frame `f`: both while standing or reaching, the stance foot during a step.
pub fn lock_planted_feet(
    take: &mut Take,
    planted: &[[bool; 2]],
    params: &FootLockParams,
) -> FootLockReport {
    let n = take.num_frames();
    let sk = take.skeleton.clone();
    let legs = [find_leg(&sk, Side::Left), find_leg(&sk, Side::Right)];
    let mut report = FootLockReport::default();
    if n < 2 || legs.iter().any(Option::is_none) || take.frame_time <= 0.0 {
        return report;
    }
    let legs = legs.map(|l| l.expect("checked"));
    let up = sk.up.vector();
    let flat = |v: DVec3| sk.up.on_ground(v);
    // World ankle and toe tracks of the unlocked motion.
    let mut pose = Pose::new(&sk);
    let mut ankles = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut floor_toe = f64::INFINITY;
    for f in 0..n {
        pose.compute(take, f);
        for (side, leg) in legs.iter().enumerate() {
            ankles[side].push(pose.positions[leg.ankle]);
            let toe = leg
                .toe
                .map_or(pose.positions[leg.ankle], |t| pose.positions[t]);
            floor_toe = floor_toe.min(toe.dot(up));
        }
    }
    // The floor: a low percentile of the ankle heights, not their minimum, so that one clip
    // dipping below the others does not lift the contact band off every other foot.
    let mut heights: Vec<f64> = ankles.iter().flatten().map(|p| p.dot(up)).collect();
    heights.sort_by(f64::total_cmp);
    let floor = heights[heights.len() * FLOOR_PERCENT / 100];
    let band = params.contacts.height_fraction * sk.height.max(f64::EPSILON);
    let detected = segment_steps(take, &params.contacts).ok();
    let fps = 1.0 / take.frame_time;
    let blend = ((params.blend_seconds * fps).round() as usize).max(1);
    // Per foot and frame: (weight, pinned ground position).
    let mut targets: [Vec<(f64, DVec3)>; 2] =
        [vec![(0.0, DVec3::ZERO); n], vec![(0.0, DVec3::ZERO); n]];
    // Per foot and frame: (weight, pinned height) where both feet carry the body.
    let mut heights: [Vec<(f64, f64)>; 2] = [vec![(0.0, 0.0); n], vec![(0.0, 0.0); n]];
    let weight_near = |f: usize, a: usize, b: usize| blend_weight(f, (a, b), blend);
    for side in 0..2 {
        let mut on = vec![false; n];
        if let Some(seg) = &detected {
            let contacts = if side == 0 {
                &seg.left_contacts
            } else {
                &seg.right_contacts
            };
            for &(a, b) in contacts {
                on[a..b.min(n)].iter_mut().for_each(|v| *v = true);
            }
        }
        for f in 0..n {
            if planted.get(f).is_some_and(|p| p[side]) && ankles[side][f].dot(up) - floor < band {
                on[f] = true;
            }
        }
        let runs = intervals(&on);
        for &(a, b) in &runs {
            let pin = ankles[side][a..b].iter().map(|p| flat(*p)).sum::<DVec3>() / (b - a) as f64;
            for (f, target) in targets[side].iter_mut().enumerate() {
                let w = weight_near(f, a, b);
                if w > target.0 {
                    *target = (w, pin);
                }
            }
        }
        let both: Vec<bool> = (0..n)
            .map(|f| on[f] && planted.get(f).is_some_and(|p| p[0] && p[1]))
            .collect();
        for (a, b) in intervals(&both) {
            let h = ankles[side][a..b].iter().map(|p| p.dot(up)).sum::<f64>() / (b - a) as f64;
            for (f, height) in heights[side].iter_mut().enumerate() {
                let w = weight_near(f, a, b);
                if w > height.0 {
                    *height = (w, h);
                }
            }
        }
        report.locked[side] = runs;
    }
    let nj = sk.num_joints();
    let mut last_normal = [None, None];
    for f in 0..n {
        for side in 0..2 {
            let (w, pin) = targets[side][f];
            if w <= 0.0 {
                continue;
            }
            let leg = legs[side];
            let a = ankles[side][f];
            let (wh, h) = heights[side][f];
            let mut goal = a + (pin - flat(a)) * w + up * ((h - a.dot(up)) * wh);
            for _ in 0..2 {
                pose.compute(take, f);
                let rotations = &mut take.rotations[f * nj..(f + 1) * nj];
                let normal = two_bone_ik(&sk, leg, &pose, goal, rotations, last_normal[side]);
                last_normal[side] = Some(normal);
                // Toes above the floor: raise the ankle by what the toes lack, once.
                pose.compute(take, f);
                let reached = pose.positions[leg.ankle];
                report.max_residual = report.max_residual.max(reached.distance(goal));
                let toe = leg.toe.map_or(reached, |t| pose.positions[t]).dot(up);
                if toe >= floor_toe - 1e-9 {
                    break;
                }
                goal += up * (floor_toe - toe);
            }
        }
    }
    report
}

/// The percentile of the ankle heights taken as the floor.
const FLOOR_PERCENT: usize = 2;

/// The weight of a lock over `a..b` on frame `f`: 1 inside, easing to 0 over `blend` frames
/// before and after.
pub(crate) fn blend_weight(f: usize, (a, b): (usize, usize), blend: usize) -> f64 {
    if f >= a && f < b {
        1.0
    } else if f < a && a - f <= blend {
        smoothstep(1.0 - (a - f) as f64 / (blend + 1) as f64)
    } else if f >= b && f + 1 - b <= blend {
        smoothstep(1.0 - (f + 1 - b) as f64 / (blend + 1) as f64)
    } else {
        0.0
    }
}

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Two-bone IK on one frame: bends the knee in its current plane so the hip–ankle distance
/// is the goal's, swings the hip onto the goal, and keeps the ankle's world orientation.
/// Updates the local rotations of hip, knee and ankle; returns the bend-plane normal used, in
/// the thigh's frame, for the next frame.
///
/// Near a straight leg the plane of hip, knee and ankle is ill-defined: its normal turns
/// quickly and can flip, and a flipped normal bends the knee backwards for a frame (a pop of
/// the knee at heel strike). Within [`STRAIGHT_KNEE_DEGREES`] of straight the previous frame's
/// normal, carried in the thigh's frame, is kept, from twice that the pose's own is taken
/// (blended smoothly between), and the knee's angle is measured about it (signed), so the leg
/// passes through straight without a jump.
pub(crate) fn two_bone_ik(
    sk: &Skeleton,
    leg: Leg,
    pose: &Pose,
    goal: DVec3,
    local: &mut [DQuat],
    previous_normal: Option<DVec3>,
) -> DVec3 {
    let (h, k, a) = (
        pose.positions[leg.hip],
        pose.positions[leg.knee],
        pose.positions[leg.ankle],
    );
    let (wh, wk, wa) = (
        pose.rotations[leg.hip],
        pose.rotations[leg.knee],
        pose.rotations[leg.ankle],
    );
    let parent = sk.joints[leg.hip]
        .parent
        .map_or(DQuat::IDENTITY, |p| pose.rotations[p]);
    let (l1, l2) = ((k - h).length(), (a - k).length());
    let reach = (goal - h).length();
    let fallback = previous_normal.unwrap_or(DVec3::X);
    // A leg with a zero-length bone, or a non-finite pose, cannot be solved: leave it.
    if !(l1 > 0.0 && l2 > 0.0 && l1.is_finite() && l2.is_finite() && reach.is_finite()) {
        return fallback;
    }
    let c = soft_reach(reach, l1 + l2)
        .max((l1 - l2).abs() + 1e-6 * (l1 + l2))
        .min((l1 + l2) * (1.0 - 1e-6));
    let beta = ((l1 * l1 + l2 * l2 - c * c) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    let (thigh, shin) = (h - k, a - k);
    let cross = thigh.cross(shin);
    let carried = previous_normal
        .map(|n| wh * n)
        .map(|n| (n - thigh * (n.dot(thigh) / (l1 * l1))).normalize_or_zero())
        .filter(|n| *n != DVec3::ZERO);
    let current = if cross.length() >= 1e-6 * l1 * l2 {
        Some(cross.normalize())
    } else {
        None
    };
    // How much the pose's own plane is trusted: nothing within STRAIGHT_KNEE_DEGREES of
    // straight, fully from twice that, smoothly between (a hard switch would alternate between
    // the two planes on frames either side of the threshold and swing the knee across).
    let sin_bend = cross.length() / (l1 * l2);
    let (lo, hi) = (
        STRAIGHT_KNEE_DEGREES.to_radians().sin(),
        (2.0 * STRAIGHT_KNEE_DEGREES).to_radians().sin(),
    );
    let trust = smoothstep((sin_bend - lo) / (hi - lo));
    let normal = match (carried, current) {
        (Some(n), Some(c)) => (n * (1.0 - trust) + c * trust).try_normalize().unwrap_or(c),
        (Some(n), None) => n,
        (None, Some(c)) => c,
        // A straight leg with no history: the hips' left-right axis.
        (None, None) => (wh * DVec3::X).normalize(),
    };
    // The knee's angle about the normal, in [0, 2π): above π the leg is bent the other way.
    let beta0 = cross
        .dot(normal)
        .atan2(thigh.dot(shin))
        .rem_euclid(std::f64::consts::TAU);
    let bend = DQuat::from_axis_angle(normal, beta - beta0);
    let wk1 = bend * wk;
    let a1 = k + bend * (a - k);
    let (from, to) = ((a1 - h).normalize_or_zero(), (goal - h).normalize_or_zero());
    let swing = if from == DVec3::ZERO || to == DVec3::ZERO {
        DQuat::IDENTITY
    } else {
        DQuat::from_rotation_arc(from, to)
    };
    let wh2 = swing * wh;
    let wk2 = swing * wk1;
    local[leg.hip] = (parent.inverse() * wh2).normalize();
    local[leg.knee] = (wh2.inverse() * wk2).normalize();
    local[leg.ankle] = (wk2.inverse() * wa).normalize();
    // In the thigh's frame: the swing turns the plane with the thigh.
    wh.inverse() * normal
}

/// [`two_bone_ik`] towards `goal`, taking the leg only the share `w` of the way: the hip, knee
/// and ankle rotations are interpolated between the pose's and the solved ones. Blending the
/// rotations, not the goal, makes a lock fade in and out continuously: the solver is not the
/// identity even for a goal at the ankle (a straight knee is softened, its bend plane may be
/// carried from the frame before), so a solve at a goal blended near zero still jumps.
pub(crate) fn two_bone_ik_share(
    sk: &Skeleton,
    leg: Leg,
    pose: &Pose,
    goal: DVec3,
    local: &mut [DQuat],
    previous_normal: Option<DVec3>,
    w: f64,
) -> DVec3 {
    let joints = [leg.hip, leg.knee, leg.ankle];
    let before = joints.map(|j| local[j]);
    let normal = two_bone_ik(sk, leg, pose, goal, local, previous_normal);
    if w < 1.0 {
        for (j, q) in joints.into_iter().zip(before) {
            let q = if q.dot(local[j]) < 0.0 { -q } else { q };
            local[j] = q.slerp(local[j], w.max(0.0)).normalize();
        }
    }
    normal
}

/// Within this many degrees of a straight leg the knee keeps the previous frame's bend plane;
/// from twice as many on it takes the pose's own, blended smoothly between.
const STRAIGHT_KNEE_DEGREES: f64 = 10.0;

/// The share of the leg's length over which a reach towards full extension is softened.
pub(crate) const SOFT_REACH_FRACTION: f64 = 0.01;

/// Soft IK: the hip–ankle distance the leg is given for a goal `reach` away. Up to
/// `(1 − SOFT_REACH_FRACTION) · length` it is the reach itself; beyond, it approaches the full
/// length exponentially (value and slope continuous), so a goal moving past the leg's reach
/// never snaps the knee straight. Near full extension the knee angle changes as the square
/// root of the distance still to go, so a hard clamp makes the knee jump in the frames around
/// a heel strike.
pub(crate) fn soft_reach(reach: f64, length: f64) -> f64 {
    let soft = SOFT_REACH_FRACTION * length;
    let start = length - soft;
    if reach <= start || soft <= 0.0 {
        reach
    } else {
        start + soft * (1.0 - (-(reach - start) / soft).exp())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Joint, Units, UpAxis};

    fn leg_skeleton() -> Skeleton {
        let j = |name: &str, parent: Option<usize>, bone: DVec3| Joint {
            name: name.into(),
            parent,
            bone,
        };
        Skeleton {
            joints: vec![
                j("Hips", None, DVec3::ZERO),
                j("LeftUpLeg", Some(0), DVec3::new(10.0, 0.0, 0.0)),
                j("LeftLeg", Some(1), DVec3::new(0.0, -45.0, 8.0)),
                j("LeftFoot", Some(2), DVec3::new(0.0, -45.0, -8.0)),
                j("LeftToe", Some(3), DVec3::new(0.0, -5.0, 12.0)),
                j("RightUpLeg", Some(0), DVec3::new(-10.0, 0.0, 0.0)),
                j("RightLeg", Some(5), DVec3::new(0.0, -45.0, 8.0)),
                j("RightFoot", Some(6), DVec3::new(0.0, -45.0, -8.0)),
                j("RightToe", Some(7), DVec3::new(0.0, -5.0, 12.0)),
            ],
            end_sites: Vec::new(),
            units: Units::Centimetres,
            up: UpAxis::Y,
            height: 170.0,
        }
    }

    #[test]
    fn ik_reaches_a_goal_and_keeps_the_foot_orientation() {
        let sk = leg_skeleton();
        let leg = find_leg(&sk, Side::Left).unwrap();
        assert_eq!((leg.hip, leg.knee, leg.ankle, leg.toe), (1, 2, 3, Some(4)));
        let mut take = Take {
            skeleton: sk.clone(),
            frame_time: 1.0 / 30.0,
            root_translation: vec![DVec3::new(0.0, 95.0, 0.0)],
            rotations: vec![DQuat::IDENTITY; 9],
            varying: Vec::new(),
        };
        let mut pose = Pose::new(&sk);
        pose.compute(&take, 0);
        let foot = pose.rotations[leg.ankle];
        let goal = pose.positions[leg.ankle] + DVec3::new(3.0, 8.0, 12.0);
        let root = take.root_translation[0];
        two_bone_ik(&sk, leg, &pose, goal, &mut take.rotations, None);
        pose.compute(&take, 0);
        assert!(pose.positions[leg.ankle].distance(goal) < 1e-9);
        assert!(pose.rotations[leg.ankle].dot(foot).abs() > 1.0 - 1e-12);
        assert_eq!(take.root_translation[0], root);
        // Bone lengths are rotations only: unchanged.
        let thigh = pose.positions[leg.knee].distance(pose.positions[leg.hip]);
        assert!((thigh - (45.0f64 * 45.0 + 64.0).sqrt()).abs() < 1e-9);
    }

    /// A goal passing beyond the leg's reach and back, half a centimetre per frame: the knee
    /// moves smoothly (soft reach, the bend plane kept through straight), never jumps.
    #[test]
    fn the_knee_passes_through_a_straight_leg_without_a_jump() {
        let sk = leg_skeleton();
        let leg = find_leg(&sk, Side::Left).unwrap();
        let take = Take {
            skeleton: sk.clone(),
            frame_time: 1.0 / 30.0,
            root_translation: vec![DVec3::new(0.0, 95.0, 0.0)],
            rotations: vec![DQuat::IDENTITY; 9],
            varying: Vec::new(),
        };
        let mut pose = Pose::new(&sk);
        pose.compute(&take, 0);
        let hip = pose.positions[leg.hip];
        let mut knees = Vec::new();
        let mut normal = None;
        for f in 0..120 {
            // Along the floor under the hip, from 40 cm behind to 40 cm ahead (beyond reach
            // at both ends: the leg is 91.4 cm, the hip 90 cm up).
            let z = -40.0 + 80.0 * (f as f64 / 119.0);
            let goal = DVec3::new(hip.x, hip.y - 90.0, z);
            let mut rotations = take.rotations.clone();
            normal = Some(two_bone_ik(&sk, leg, &pose, goal, &mut rotations, normal));
            let solved = Take {
                rotations,
                ..take.clone()
            };
            let mut p = Pose::new(&sk);
            p.compute(&solved, 0);
            knees.push(p.positions[leg.knee]);
            let reached = p.positions[leg.ankle].distance(goal);
            let short = (goal - hip).length() - p.positions[leg.ankle].distance(hip);
            assert!(reached < 1e-6 || short > 0.0, "frame {f}: off by {reached}");
        }
        let jump = knees
            .windows(3)
            .map(|k| (k[2] - 2.0 * k[1] + k[0]).length())
            .fold(0.0, f64::max);
        assert!(jump < 0.2, "the knee jumps {jump} cm per frame²");
        assert!(soft_reach(80.0, 91.0) == 80.0 && soft_reach(95.0, 91.0) < 91.0);
    }

    #[test]
    fn a_sliding_stance_foot_is_pinned_and_the_root_stays() {
        let sk = leg_skeleton();
        let n = 20;
        // The body moves forward 1 cm per frame with the knees bent: both feet slide.
        let bent: Vec<DQuat> = (0..9)
            .map(|j| match j {
                2 | 6 => DQuat::from_rotation_x(0.5),
                _ => DQuat::IDENTITY,
            })
            .collect();
        let mut take = Take {
            skeleton: sk.clone(),
            frame_time: 1.0 / 30.0,
            root_translation: (0..n).map(|f| DVec3::new(0.0, 95.0, f as f64)).collect(),
            rotations: bent.repeat(n),
            varying: Vec::new(),
        };
        let root = take.root_translation.clone();
        let stance = vec![Some(Side::Left); n];
        let report = lock_feet(&mut take, &stance, &FootLockParams::default());
        assert_eq!(report.locked[0], vec![(0, n)]);
        assert_eq!(take.root_translation, root);
        let leg = find_leg(&sk, Side::Left).unwrap();
        let mut pose = Pose::new(&sk);
        let mut zs = Vec::new();
        for f in 0..n {
            pose.compute(&take, f);
            zs.push(pose.positions[leg.ankle].z);
        }
        let spread = zs.iter().fold(0.0f64, |m, z| m.max((z - zs[0]).abs()));
        assert!(spread < 1e-6, "the pinned ankle moved {spread} cm: {zs:?}");
    }
}
