//! How each joint of the character follows the source, decided once per pair of rigs, and the
//! per-frame solve that applies it.
//!
//! The rigs' landmarks are joined by *chains* (hips → chest → head, hips → thigh → knee →
//! ankle → toe, chest → clavicle → upper arm → elbow → wrist). A chain may have other joints
//! in between on either rig (a CMU `LHipJoint`, three spine joints against two); every
//! character joint on a chain is placed by arc length along its chain, and its bone is turned
//! onto the source's bone direction at the same place of the source chain. Only directions are
//! taken from the source: both rigs' rest poses (T-pose, A-pose, or the Bandai rig's bones all
//! along local X) drop out, and a bone's twist about itself stays its parent's (the smallest
//! rotation). The hips and the chest, where chains branch, take a whole frame from two
//! directions (up the spine, and left minus right). Joints on no chain keep their rest rotation.

use std::collections::BTreeMap;

use glam::{DMat3, DQuat, DVec3};

use super::rig::{BodyRig, Landmark, path_down};
use crate::motion::names::Side;
use crate::motion::skeleton::Skeleton;

/// A point of the source body: between joints `a` and `b` at fraction `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SourcePoint {
    a: usize,
    b: usize,
    t: f64,
}

impl SourcePoint {
    /// The point at joint `j`.
    fn joint(j: usize) -> SourcePoint {
        SourcePoint { a: j, b: j, t: 0.0 }
    }

    fn at(self, positions: &[DVec3]) -> DVec3 {
        positions[self.a].lerp(positions[self.b], self.t)
    }
}

/// What one character joint does.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Rule {
    /// Its rest rotation, local to the parent.
    Keep,
    /// A whole frame from two directions, each from one landmark to another (the source's,
    /// and the character's at rest).
    Frame {
        primary: [(usize, usize); 2],
        secondary: [(usize, usize); 2],
    },
    /// The world rotation, since rest, of the frame joint `0`.
    Follow(usize),
    /// The joint's `bone` (a vector in its frame: to its child on the chain, or to its tip
    /// where the chain ends at it) turned onto the source direction `from` → `to`.
    Direction {
        bone: DVec3,
        from: SourcePoint,
        to: SourcePoint,
    },
    /// A joint above the hips (a ground-level root bone): its bone to `child` turned upright,
    /// so it stays under the hips whatever the rig's zero pose.
    Upright { child: usize },
}

/// The per-joint rules of one source rig onto one character.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Plan {
    pub rules: Vec<Rule>,
    /// (source joint, character joint) of each landmark both rigs have, and each user pair.
    pub pairs: Vec<(usize, usize)>,
    /// Source joints that some character joint follows (landmarks and chain joints).
    pub source_used: Vec<bool>,
}

/// The character at rest: local and world rotations and positions (root at the origin).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Rest {
    pub local: Vec<DQuat>,
    pub world: Vec<DQuat>,
    pub positions: Vec<DVec3>,
}

impl Rest {
    pub fn new(sk: &Skeleton, local: Vec<DQuat>) -> Rest {
        let n = sk.num_joints();
        let (mut positions, mut world) = (vec![DVec3::ZERO; n], vec![DQuat::IDENTITY; n]);
        crate::motion::forward_kinematics(
            sk,
            DVec3::ZERO,
            &local,
            |_| None,
            &mut positions,
            &mut world,
        );
        Rest {
            local,
            world,
            positions,
        }
    }
}

/// The chains joining landmarks that both rigs have.
fn chains(source: &BodyRig, target: &BodyRig) -> Vec<(Landmark, Landmark)> {
    let both = |l: Landmark| source.get(l).is_some() && target.get(l).is_some();
    let mut out = Vec::new();
    let top = if both(Landmark::Chest) {
        Some(Landmark::Chest)
    } else if both(Landmark::Head) {
        Some(Landmark::Head)
    } else {
        None
    };
    if let Some(top) = top {
        out.push((Landmark::Hips, top));
    }
    if both(Landmark::Chest) && both(Landmark::Head) {
        out.push((Landmark::Chest, Landmark::Head));
    }
    for s in [Side::Left, Side::Right] {
        out.push((Landmark::Hips, Landmark::Thigh(s)));
        out.push((Landmark::Thigh(s), Landmark::Knee(s)));
        out.push((Landmark::Knee(s), Landmark::Ankle(s)));
        if source.get(Landmark::Toe(s)).is_some() {
            out.push((Landmark::Ankle(s), Landmark::Toe(s)));
        }
        if both(Landmark::Chest) && both(Landmark::UpperArm(s)) {
            if both(Landmark::Clavicle(s)) {
                out.push((Landmark::Chest, Landmark::Clavicle(s)));
                out.push((Landmark::Clavicle(s), Landmark::UpperArm(s)));
            } else {
                out.push((Landmark::Chest, Landmark::UpperArm(s)));
            }
            out.push((Landmark::UpperArm(s), Landmark::Elbow(s)));
            out.push((Landmark::Elbow(s), Landmark::Wrist(s)));
        }
    }
    out
}

/// Cumulative arc-length fractions along a path of points (index fractions when it has no
/// length).
fn fractions(points: &[DVec3]) -> Vec<f64> {
    let mut acc = vec![0.0];
    for w in points.windows(2) {
        acc.push(acc.last().copied().unwrap_or(0.0) + w[0].distance(w[1]));
    }
    let total = acc.last().copied().unwrap_or(0.0);
    if total > 1e-9 {
        acc.iter().map(|a| a / total).collect()
    } else {
        let n = (points.len().max(2) - 1) as f64;
        (0..points.len()).map(|i| i as f64 / n).collect()
    }
}

/// The point at arc fraction `t` of a source path with fractions `fr`.
fn point_at(path: &[usize], fr: &[f64], t: f64) -> SourcePoint {
    let i = fr
        .partition_point(|&f| f <= t)
        .clamp(1, fr.len().max(2) - 1);
    let span = (fr[i] - fr[i - 1]).max(1e-12);
    SourcePoint {
        a: path[i - 1],
        b: path[i],
        t: ((t - fr[i - 1]) / span).clamp(0.0, 1.0),
    }
}

impl Plan {
    /// The rules for `target` (at rest `rest`) following `source` (positions at rest
    /// `source_rest`, for the source chains' arc lengths). `direct` are user pairs (source
    /// joint, character joint) that are no landmark of either rig.
    pub fn new(
        source: (&Skeleton, &BodyRig, &[DVec3]),
        target: (&Skeleton, &BodyRig, &Rest),
        direct: &[(usize, usize)],
    ) -> Plan {
        let (ssk, srig, spos) = source;
        let (tsk, trig, rest) = target;
        // Per character joint: the bones it turns (child joint, or none for a tip) and where.
        type Aim = (Option<usize>, DVec3, SourcePoint, SourcePoint);
        let mut children: BTreeMap<usize, Vec<Aim>> = BTreeMap::new();
        let mut source_used = vec![false; ssk.num_joints()];
        for (a, b) in chains(srig, trig) {
            let (Some(sa), Some(sb), Some(ta)) = (srig.get(a), srig.get(b), trig.get(a)) else {
                continue;
            };
            let Some(tb) = trig.get(b) else {
                // A chain that ends early on the character (an arm without a hand, a leg
                // without a toe): its last joint's tip follows the source's bone.
                if let (Some(tip), Some(sp)) = (leaf_tip(tsk, ta), path_down(ssk, sa, sb)) {
                    sp.iter().for_each(|&j| source_used[j] = true);
                    let (from, to) = (SourcePoint::joint(sa), SourcePoint::joint(sb));
                    children.entry(ta).or_default().push((None, tip, from, to));
                }
                continue;
            };
            let (Some(sp), Some(tp)) = (path_down(ssk, sa, sb), path_down(tsk, ta, tb)) else {
                continue;
            };
            sp.iter().for_each(|&j| source_used[j] = true);
            let sf = fractions(&sp.iter().map(|&j| spos[j]).collect::<Vec<_>>());
            let tf = fractions(&tp.iter().map(|&j| rest.positions[j]).collect::<Vec<_>>());
            for i in 0..tp.len() - 1 {
                let entry = (
                    Some(tp[i + 1]),
                    tsk.joints[tp[i + 1]].bone,
                    point_at(&sp, &sf, tf[i]),
                    point_at(&sp, &sf, tf[i + 1]),
                );
                let list = children.entry(tp[i]).or_default();
                if !list.iter().any(|c| c.0 == entry.0) {
                    list.push(entry);
                }
            }
        }
        let mut rules = vec![Rule::Keep; tsk.num_joints()];
        for (j, list) in &children {
            if let [(_, bone, from, to)] = list.as_slice() {
                rules[*j] = Rule::Direction {
                    bone: *bone,
                    from: *from,
                    to: *to,
                };
            }
        }
        let pair = |a: Landmark, b: Landmark| -> Option<[(usize, usize); 2]> {
            Some([(srig.get(a)?, srig.get(b)?), (trig.get(a)?, trig.get(b)?)])
        };
        let mut frames = Vec::new();
        let hips_up =
            pair(Landmark::Hips, Landmark::Chest).or(pair(Landmark::Hips, Landmark::Head));
        let hips_side = pair(Landmark::Thigh(Side::Left), Landmark::Thigh(Side::Right));
        if let (Some(primary), Some(secondary), Some(h)) =
            (hips_up, hips_side, trig.get(Landmark::Hips))
        {
            rules[h] = Rule::Frame { primary, secondary };
            frames.push(h);
        }
        let chest_up =
            pair(Landmark::Chest, Landmark::Head).or(pair(Landmark::Hips, Landmark::Chest));
        let chest_side = pair(
            Landmark::UpperArm(Side::Left),
            Landmark::UpperArm(Side::Right),
        );
        if let (Some(primary), Some(secondary), Some(c)) =
            (chest_up, chest_side, trig.get(Landmark::Chest))
        {
            rules[c] = Rule::Frame { primary, secondary };
            frames.push(c);
        }
        // Joints where chains branch, other than the frame joints: they turn with the nearest
        // frame joint above them.
        for (j, list) in &children {
            if list.len() > 1 && !frames.contains(j) {
                let mut a = tsk.joints[*j].parent;
                while let Some(p) = a {
                    if frames.contains(&p) {
                        break;
                    }
                    a = tsk.joints[p].parent;
                }
                rules[*j] = a.map_or(Rule::Keep, Rule::Follow);
            }
        }
        // Joints above the hips (iClone's `RL_BoneRoot`, a game rig's `root`) stand upright.
        if let Some(h) = trig.get(Landmark::Hips) {
            let mut child = h;
            while let Some(p) = tsk.joints[child].parent {
                if matches!(rules[p], Rule::Keep) {
                    rules[p] = Rule::Upright { child };
                }
                child = p;
            }
        }
        for &(s, t) in direct {
            let first_child = |sk: &Skeleton, j: usize| {
                (0..sk.num_joints())
                    .find(|&c| sk.joints[c].parent == Some(j) && sk.joints[c].bone.length() > 1e-9)
            };
            if let (Some(sc), Some(tc)) = (first_child(ssk, s), first_child(tsk, t)) {
                rules[t] = Rule::Direction {
                    bone: tsk.joints[tc].bone,
                    from: SourcePoint::joint(s),
                    to: SourcePoint::joint(sc),
                };
                source_used[s] = true;
            }
        }
        let mut pairs: Vec<(usize, usize)> = srig
            .landmarks
            .iter()
            .filter_map(|(l, &s)| Some((s, trig.get(*l)?)))
            .collect();
        pairs.extend_from_slice(direct);
        for &(s, _) in &pairs {
            source_used[s] = true;
        }
        Plan {
            rules,
            pairs,
            source_used,
        }
    }

    /// The character's local rotations for one frame of source positions (already in the
    /// character's axes; their scale does not matter). `world` is scratch, one per joint.
    pub fn solve(
        &self,
        tsk: &Skeleton,
        rest: &Rest,
        source: &[DVec3],
        local: &mut [DQuat],
        world: &mut [DQuat],
    ) {
        for (j, joint) in tsk.joints.iter().enumerate() {
            let parent = joint.parent.map_or(DQuat::IDENTITY, |p| world[p]);
            let candidate = parent * rest.local[j];
            let g = match &self.rules[j] {
                Rule::Keep => candidate,
                Rule::Follow(f) => world[*f] * rest.world[*f].inverse() * rest.world[j],
                Rule::Frame { primary, secondary } => {
                    let dir = |(a, b): (usize, usize), p: &[DVec3]| p[b] - p[a];
                    let now = basis(dir(primary[0], source), dir(secondary[0], source));
                    let then = basis(
                        dir(primary[1], &rest.positions),
                        dir(secondary[1], &rest.positions),
                    );
                    match (now, then) {
                        (Some(n), Some(t)) => {
                            DQuat::from_mat3(&(n * t.transpose())).normalize() * rest.world[j]
                        }
                        _ => candidate,
                    }
                }
                Rule::Direction { bone, from, to } => {
                    turned(candidate, *bone, to.at(source) - from.at(source))
                }
                Rule::Upright { child } => {
                    turned(candidate, tsk.joints[*child].bone, tsk.up.vector())
                }
            };
            world[j] = g.normalize();
            local[j] = (parent.inverse() * world[j]).normalize();
        }
    }
}

/// The tip of a joint with no child joint: its End Site (the longest where it has several).
fn leaf_tip(sk: &Skeleton, j: usize) -> Option<DVec3> {
    if sk.joints.iter().any(|c| c.parent == Some(j)) {
        return None;
    }
    sk.end_sites
        .iter()
        .filter(|e| e.parent == j && e.offset.length() > 1e-9)
        .map(|e| e.offset)
        .max_by(|a, b| a.length().total_cmp(&b.length()))
}

/// `rotation` turned by the smallest rotation that takes `bone` (in its frame) onto `wanted`
/// (a world direction); unchanged where either is degenerate.
fn turned(rotation: DQuat, bone: DVec3, wanted: DVec3) -> DQuat {
    let current = rotation * bone;
    match (current.try_normalize(), wanted.try_normalize()) {
        (Some(c), Some(w)) => DQuat::from_rotation_arc(c, w) * rotation,
        _ => rotation,
    }
}

/// An orthonormal basis (columns) from a primary direction and a secondary one made
/// orthogonal to it; `None` when either is degenerate.
fn basis(primary: DVec3, secondary: DVec3) -> Option<DMat3> {
    let e1 = primary.try_normalize()?;
    let e2 = (secondary - e1 * secondary.dot(e1)).try_normalize()?;
    Some(DMat3::from_cols(e1, e2, e1.cross(e2)))
}
