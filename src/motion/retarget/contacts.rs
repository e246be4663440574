//! The source's foot contacts kept on the character: on every contact frame of the source, the
//! character's ankle is moved, with the foot lock's two-bone IK, onto the source's ankle track
//! (scaled) plus one ground offset per contact (the mean over the contact of the character's
//! ankle from the source's), at the height that puts its foot's lowest point where the
//! source's is (scaled); blended in and out around each contact.
//!
//! Following the source's track, not one fixed point, keeps what the source's foot does in a
//! contact (the heel rising, the foot rolling over the toes) and removes only what the rigs'
//! proportions add; a fixed point held the ankle back through the roll and let it go at the
//! contact's end, a jerk of the toes.

use glam::DVec3;

use crate::motion::fk::Pose;
use crate::motion::footlock::{Leg, blend_weight, two_bone_ik_share};
use crate::motion::skeleton::{Skeleton, Take};
use crate::motion::steps::Interval;

/// The lowest point of a foot (its ankle, every joint below it and their End Sites) along
/// `up`, for the pose in `pose`.
pub(crate) fn foot_lowest(sk: &Skeleton, pose: &Pose, below: &[usize]) -> f64 {
    let up = sk.up.vector();
    let joints = below.iter().map(|&j| pose.positions[j].dot(up));
    let tips = sk
        .end_sites
        .iter()
        .filter(|e| below.contains(&e.parent))
        .map(|e| (pose.positions[e.parent] + pose.rotations[e.parent] * e.offset).dot(up));
    joints.chain(tips).fold(f64::INFINITY, f64::min)
}

/// The ankle and every joint below it.
pub(crate) fn foot_joints(sk: &Skeleton, ankle: usize) -> Vec<usize> {
    let mut out = vec![ankle];
    for (j, joint) in sk.joints.iter().enumerate() {
        if joint.parent.is_some_and(|p| out.contains(&p)) {
            out.push(j);
        }
    }
    out
}

/// Pins the character's feet on the source's contacts. `source_ankles[side][f]` is the
/// source's ankle on frame `f` and `lowest[side][f]` the height the foot's lowest point should
/// have (both the source's, scaled, in the character's axes). Returns the largest distance
/// between an IK goal and the ankle reached.
pub(crate) fn pin_contacts(
    take: &mut Take,
    legs: [Leg; 2],
    contacts: &[Vec<Interval>; 2],
    source_ankles: &[Vec<DVec3>; 2],
    lowest: &[Vec<f64>; 2],
    blend: usize,
) -> f64 {
    let sk = take.skeleton.clone();
    let n = take.num_frames();
    let up = sk.up.vector();
    let feet = legs.map(|l| foot_joints(&sk, l.ankle));
    let mut pose = Pose::new(&sk);
    // The unpinned ankle tracks and foot heights.
    let mut ankles = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut soles = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for f in 0..n {
        pose.compute(take, f);
        for side in 0..2 {
            ankles[side].push(pose.positions[legs[side].ankle]);
            soles[side].push(foot_lowest(&sk, &pose, &feet[side]));
        }
    }
    let weight = |f: usize, run: Interval| blend_weight(f, run, blend);
    let flat = |v: DVec3| sk.up.on_ground(v);
    let nj = sk.num_joints();
    let mut residual: f64 = 0.0;
    for side in 0..2 {
        // Per frame: (weight, ground offset from the source's ankle, height change of the sole).
        let mut goals = vec![(0.0, DVec3::ZERO, 0.0); n];
        for &(a, b) in &contacts[side] {
            let (a, b) = (a.min(n), b.min(n));
            if a >= b {
                continue;
            }
            let offset = (a..b)
                .map(|f| flat(ankles[side][f] - source_ankles[side][f]))
                .sum::<DVec3>()
                / (b - a) as f64;
            // Outside the contact the height change is the nearest contact frame's.
            for (f, goal) in goals.iter_mut().enumerate() {
                let w = weight(f, (a, b));
                if w > goal.0 {
                    let g = f.clamp(a, b - 1);
                    *goal = (w, offset, lowest[side][g] - soles[side][g]);
                }
            }
        }
        let mut normal = None;
        for (f, &(w, offset, lift)) in goals.iter().enumerate() {
            if w <= 0.0 {
                // The knee's bend plane is carried from frame to frame within a pin only: one
                // from the last contact would swing a straight knee into a stale plane.
                normal = None;
                continue;
            }
            let ankle = ankles[side][f];
            let pin = flat(source_ankles[side][f]) + offset;
            let goal = ankle + (pin - flat(ankle)) + up * lift;
            pose.compute(take, f);
            let rotations = &mut take.rotations[f * nj..(f + 1) * nj];
            normal = Some(two_bone_ik_share(
                &sk, legs[side], &pose, goal, rotations, normal, w,
            ));
            if w >= 1.0 {
                pose.compute(take, f);
                residual = residual.max(pose.positions[legs[side].ankle].distance(goal));
            }
        }
    }
    residual
}
