//! A take's left–right mirror image: every joint's motion given to its partner on the other
//! side (`LeftUpLeg` ↔ `RightUpLeg`, `Foot_L` ↔ `Foot_R`, `LHipJoint` ↔ `RHipJoint`), and the
//! whole motion reflected in a vertical plane. Scarce clips (start and end steps) then count
//! for both stance sides; PFNN ships mirrored takes for the same reason.
//!
//! The joints' own frames need not be mirror images in the world's axes (the Bandai rig's zero
//! pose points the spine along x and its right arm's bones along −x). With `M` the reflection
//! of the world in the plane normal to its first ground axis, each joint `j` gets an improper
//! map `Sⱼ` of its own coordinates (a coordinate-plane reflection or the inversion −I) that
//! takes the bones below it onto its partner's (`Sⱼ b_c = b_partner(c)`, to 2 % of the standing
//! height; where several do, the one under which the mirrored world frames agree best with the
//! joint's own over the take). Its world rotation `Wⱼ` becomes `M W_partner(j) Sⱼ`, so its
//! local rotation becomes `S_parentᵀ L_partner(j) Sⱼ` (the root's `M L Sⱼ`) and the root
//! translation `t` becomes `M t`. Every bone's world vector is then the reflection of its
//! partner's, so the joint positions are reflected exactly.
//!
//! ```
//! use motion_atlas::{bvh::Bvh, motion::{Take, mirrored}};
//! let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT LeftUpLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n JOINT RightUpLeg\n {\n  OFFSET -10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n5 90 0 0 0 0 0 30 0 0 0 0\n";
//! let take = Take::from_bvh(&Bvh::parse(text.as_bytes()).unwrap()).unwrap();
//! let mirror = mirrored(&take).unwrap();
//! let (p, q) = (take.positions(0), mirror.positions(0));
//! // The root moves to x = −5; the right leg now makes the left leg's motion, reflected.
//! assert!((q[0].x + 5.0).abs() < 1e-9);
//! let tip = |take: &Take, j: usize| take.positions(0)[j];
//! assert!((tip(&mirror, 2) - glam::DVec3::new(-(p[1].x), p[1].y, p[1].z)).length() < 1e-9);
//! ```

use glam::{DMat3, DQuat, DVec3};

use super::fk::Pose;
use super::names::{Side, find_upper_leg, joint_side};
use super::skeleton::{Skeleton, Take, VaryingTranslation};

/// Why a take cannot be mirrored.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MirrorError {
    #[error("no left and right upper-leg joints found by name: left and right are unknown")]
    NoHips,
    #[error("joint `{0}` is on one side but no joint of the other side matches its name")]
    NoPartner(String),
    #[error(
        "the skeleton is not left–right symmetric at joint `{joint}` (the bones below it differ \
         from their partners' mirror images by {difference:.3} file units)"
    )]
    Asymmetric { joint: String, difference: f64 },
    #[error("joints `{0}` and `{1}` are partners but their parents are not")]
    Hierarchy(String, String),
}

/// The mirror image of `take` (same skeleton; see the module docs).
pub fn mirrored(take: &Take) -> Result<Take, MirrorError> {
    let sk = &take.skeleton;
    let partner = partners(sk)?;
    if find_upper_leg(sk, Side::Left).is_none() || find_upper_leg(sk, Side::Right).is_none() {
        return Err(MirrorError::NoHips);
    }
    let n = sk.up.ground_axes()[0];
    let m = DMat3::IDENTITY - 2.0 * DMat3::from_cols(n * n.x, n * n.y, n * n.z);
    let maps = joint_maps(take, &partner, m)?;
    let nj = sk.num_joints();
    let mut rotations = Vec::with_capacity(take.rotations.len());
    for frame in take.rotations.chunks_exact(nj) {
        rotations.extend((0..nj).map(|j| {
            let l = DMat3::from_quat(frame[partner[j]]);
            let left = sk.joints[j].parent.map_or(m, |p| maps[p].transpose());
            DQuat::from_mat3(&(left * l * maps[j])).normalize()
        }));
    }
    let varying = take
        .varying
        .iter()
        .map(|v| {
            // A bone b below parent p becomes S_p b.
            let p = sk.joints[partner[v.joint]].parent.unwrap_or(0);
            VaryingTranslation {
                joint: partner[v.joint],
                values: v.values.iter().map(|&t| maps[p] * t).collect(),
            }
        })
        .collect();
    Ok(Take {
        skeleton: sk.clone(),
        frame_time: take.frame_time,
        root_translation: take.root_translation.iter().map(|&t| m * t).collect(),
        rotations,
        varying,
    })
}

/// Each joint's map `Sⱼ` (module docs).
fn joint_maps(take: &Take, partner: &[usize], m: DMat3) -> Result<Vec<DMat3>, MirrorError> {
    let sk = &take.skeleton;
    let nj = sk.num_joints();
    let candidates = [
        DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0)),
        DMat3::from_diagonal(DVec3::new(1.0, -1.0, 1.0)),
        DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0)),
        -DMat3::IDENTITY,
    ];
    // The bones below each joint: (own, partner's), joints and End Sites.
    let mut below: Vec<Vec<(DVec3, DVec3)>> = vec![Vec::new(); nj];
    for (c, joint) in sk.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            below[p].push((joint.bone, sk.joints[partner[c]].bone));
        }
    }
    for site in &sk.end_sites {
        if let Some(other) = sk
            .end_sites
            .iter()
            .find(|e| e.parent == partner[site.parent])
        {
            below[site.parent].push((site.offset, other.offset));
        }
    }
    // World frames on up to 60 frames of the take, for the tie-break.
    let frames: Vec<usize> = (0..take.num_frames())
        .step_by((take.num_frames() / 60).max(1))
        .collect();
    let mut pose = Pose::new(sk);
    let world: Vec<Vec<DQuat>> = frames
        .iter()
        .map(|&f| {
            pose.compute(take, f);
            pose.rotations.clone()
        })
        .collect();
    let tol = 0.02 * sk.height.max(1e-12);
    let mut out = Vec::with_capacity(nj);
    for j in 0..nj {
        let error = |s: &DMat3| {
            below[j]
                .iter()
                .map(|(b, other)| (*s * *b - *other).length())
                .fold(0.0, f64::max)
        };
        let agreement = |s: &DMat3| {
            world
                .iter()
                .map(|w| {
                    let mirrored = DQuat::from_mat3(&(m * DMat3::from_quat(w[partner[j]]) * *s));
                    mirrored.normalize().dot(w[j]).abs()
                })
                .sum::<f64>()
        };
        let feasible: Vec<&DMat3> = candidates.iter().filter(|s| error(s) <= tol).collect();
        let best = feasible
            .into_iter()
            .max_by(|a, b| agreement(a).total_cmp(&agreement(b)))
            .ok_or_else(|| MirrorError::Asymmetric {
                joint: sk.joints[j].name.clone(),
                difference: candidates.iter().map(error).fold(f64::INFINITY, f64::min),
            })?;
        out.push(*best);
    }
    Ok(out)
}

/// Each joint's partner on the other side (itself on the centre line).
pub fn partners(sk: &Skeleton) -> Result<Vec<usize>, MirrorError> {
    let mut out: Vec<usize> = (0..sk.num_joints()).collect();
    for (j, joint) in sk.joints.iter().enumerate() {
        let Some(side) = joint_side(&joint.name) else {
            continue;
        };
        let found = swapped_names(&joint.name).into_iter().find_map(|name| {
            let k = sk.joint_index(&name)?;
            (joint_side(&name) == Some(side.other())).then_some(k)
        });
        out[j] = found.ok_or_else(|| MirrorError::NoPartner(joint.name.clone()))?;
    }
    for (j, &k) in out.iter().enumerate() {
        let (pj, pk) = (sk.joints[j].parent, sk.joints[k].parent);
        if pj.map(|p| out[p]) != pk {
            return Err(MirrorError::Hierarchy(
                sk.joints[j].name.clone(),
                sk.joints[k].name.clone(),
            ));
        }
    }
    Ok(out)
}

/// The name with its side marker swapped, for each way rigs write it: `Left`/`Right` anywhere,
/// `_L`/`_R`, `.L`/`.R`, `_l`/`_r`, `L_`/`R_`, and a leading `L`/`l` before a capital letter.
fn swapped_names(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (a, b) in [
        ("Left", "Right"),
        ("left", "right"),
        ("LEFT", "RIGHT"),
        ("_L", "_R"),
        (".L", ".R"),
        ("_l", "_r"),
        ("L_", "R_"),
    ] {
        for (from, to) in [(a, b), (b, a)] {
            if name.contains(from) {
                out.push(name.replace(from, to));
            }
        }
    }
    let mut chars = name.chars();
    if let (Some(first), Some(second)) = (chars.next(), chars.next())
        && second.is_uppercase()
    {
        let swapped = match first {
            'L' => Some('R'),
            'R' => Some('L'),
            'l' => Some('r'),
            'r' => Some('l'),
            _ => None,
        };
        if let Some(s) = swapped {
            out.push(format!("{s}{}", &name[1..]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn side_markers_swap_in_every_style() {
        let has = |name: &str, other: &str| swapped_names(name).iter().any(|n| n == other);
        assert!(has("LeftUpLeg", "RightUpLeg"));
        assert!(has("Foot_R", "Foot_L"));
        assert!(has("thigh.L", "thigh.R"));
        assert!(has("LHipJoint", "RHipJoint"));
        assert!(has("lFoot", "rFoot"));
        assert!(has("upperarm_l", "upperarm_r"));
        assert!(!has("Hips", "Hips"));
    }

    fn take_of(text: &str) -> Take {
        let bvh = crate::bvh::Bvh::parse(text.as_bytes()).unwrap();
        Take::from_bvh(&bvh).unwrap()
    }

    const LEGS: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT LeftUpLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n JOINT RightUpLeg\n {\n  OFFSET RIGHT 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n5 90 0 0 0 0 0 30 0 0 0 0\n";

    #[test]
    fn an_asymmetric_rig_or_a_missing_partner_is_a_clear_error() {
        let lopsided = take_of(&LEGS.replace("RIGHT", "-25"));
        let err = mirrored(&lopsided).unwrap_err();
        assert!(matches!(err, MirrorError::Asymmetric { .. }), "{err}");
        assert!(err.to_string().contains("Hips"), "{err}");
        let lone = take_of(
            &LEGS
                .replace("RIGHT", "-10")
                .replace("RightUpLeg", "RightThigh"),
        );
        let err = mirrored(&lone).unwrap_err();
        assert!(
            matches!(err, MirrorError::NoPartner(ref j) if j == "LeftUpLeg"),
            "{err}"
        );
        assert!(mirrored(&take_of(&LEGS.replace("RIGHT", "-10"))).is_ok());
    }
}
