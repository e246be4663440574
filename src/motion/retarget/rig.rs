//! The body landmarks of a rig (hips, chest, head; per side thigh, knee, ankle, toe, clavicle,
//! upper arm, elbow, wrist), found from the end effectors up, so that an ambiguous name
//! (`LeftShoulder` is the clavicle in Mixamo and the upper arm in the CMU ASF names) is read by
//! its place in the limb, not by the name alone.
//!
//! ```
//! use motion_atlas::motion::retarget::{BodyRig, Landmark};
//! use motion_atlas::motion::{Joint, Side, Skeleton, Units, UpAxis};
//! use glam::DVec3;
//! let names = [("Hips", None), ("LeftHip", Some(0)), ("LeftKnee", Some(1)), ("LeftAnkle", Some(2)),
//!              ("RightHip", Some(0)), ("RightKnee", Some(4)), ("RightAnkle", Some(5))];
//! let joints = names.iter().map(|&(n, p)| Joint { name: n.into(), parent: p, bone: DVec3::NEG_Y * 40.0 }).collect();
//! let sk = Skeleton { joints, end_sites: vec![], units: Units::Centimetres, up: UpAxis::Y, height: 120.0 };
//! let rig = BodyRig::find(&sk).unwrap();
//! assert_eq!(rig.get(Landmark::Knee(Side::Left)), Some(2));
//! assert_eq!(rig.get(Landmark::Hips), Some(0));
//! ```

use std::collections::BTreeMap;

use crate::motion::names::{Side, find_foot, find_forearm, find_hand, joint_side, words};
use crate::motion::skeleton::Skeleton;

/// A body landmark: a joint whose place in the body both rigs share.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Landmark {
    /// The body root: where the legs and the spine meet.
    Hips,
    /// Where the arms meet the spine.
    Chest,
    Head,
    Thigh(Side),
    Knee(Side),
    Ankle(Side),
    Toe(Side),
    Clavicle(Side),
    UpperArm(Side),
    Elbow(Side),
    Wrist(Side),
}

impl Landmark {
    /// A short readable name (`left knee`).
    pub fn describe(self) -> String {
        let sided = |s: Side, part: &str| format!("{} {part}", s.name());
        match self {
            Landmark::Hips => "hips".into(),
            Landmark::Chest => "chest".into(),
            Landmark::Head => "head".into(),
            Landmark::Thigh(s) => sided(s, "thigh"),
            Landmark::Knee(s) => sided(s, "knee"),
            Landmark::Ankle(s) => sided(s, "ankle"),
            Landmark::Toe(s) => sided(s, "toe"),
            Landmark::Clavicle(s) => sided(s, "clavicle"),
            Landmark::UpperArm(s) => sided(s, "upper arm"),
            Landmark::Elbow(s) => sided(s, "elbow"),
            Landmark::Wrist(s) => sided(s, "wrist"),
        }
    }
}

/// Why a rig's body cannot be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RigError {
    #[error(
        "no {side} leg: looked for a joint named with `foot` or `ankle` and a side (LeftFoot, \
         foot.L, Foot_L, foot_l, Bip01 L Foot, CC_Base_L_Foot, LeftAnkle) with a knee and a hip \
         above it{found}"
    )]
    NoLeg { side: &'static str, found: String },
}

/// The landmarks found on one rig (joint indices).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodyRig {
    pub landmarks: BTreeMap<Landmark, usize>,
}

impl BodyRig {
    /// Finds the landmarks of a skeleton. Legs are required; arms, chest, head and toes are
    /// used where found.
    pub fn find(sk: &Skeleton) -> Result<BodyRig, RigError> {
        let mut landmarks = BTreeMap::new();
        let mut thighs = Vec::new();
        for side in [Side::Left, Side::Right] {
            let leg = find_foot(sk, side).and_then(|ankle| {
                let knee = limb_parent(sk, ankle)?;
                let thigh = limb_parent(sk, knee)?;
                sk.joints[thigh].parent?;
                Some((thigh, knee, ankle))
            });
            let Some((thigh, knee, ankle)) = leg else {
                let sided: Vec<&str> = sk
                    .joints
                    .iter()
                    .filter(|j| joint_side(&j.name) == Some(side))
                    .map(|j| j.name.as_str())
                    .take(8)
                    .collect();
                let found = if sided.is_empty() {
                    String::from("; the rig has no joint named for that side")
                } else {
                    format!("; joints of that side: {}", sided.join(", "))
                };
                return Err(RigError::NoLeg {
                    side: side.name(),
                    found,
                });
            };
            landmarks.insert(Landmark::Thigh(side), thigh);
            landmarks.insert(Landmark::Knee(side), knee);
            landmarks.insert(Landmark::Ankle(side), ankle);
            if let Some(toe) = main_child(sk, ankle, &["toe", "toes", "ball"]) {
                landmarks.insert(Landmark::Toe(side), toe);
            }
            thighs.push(thigh);
        }
        let mut uppers = Vec::new();
        for side in [Side::Left, Side::Right] {
            // From the hand up; an arm that ends at the forearm from there.
            let arm = find_hand(sk, side)
                .and_then(|wrist| {
                    let elbow = limb_parent(sk, wrist)?;
                    let upper = limb_parent(sk, elbow)?;
                    Some((upper, elbow, Some(wrist)))
                })
                .or_else(|| {
                    let elbow = find_forearm(sk, side)?;
                    let upper = limb_parent(sk, elbow)?;
                    Some((upper, elbow, None))
                });
            if let Some((upper, elbow, wrist)) = arm {
                landmarks.insert(Landmark::UpperArm(side), upper);
                landmarks.insert(Landmark::Elbow(side), elbow);
                if let Some(wrist) = wrist {
                    landmarks.insert(Landmark::Wrist(side), wrist);
                }
                if let Some(clavicle) =
                    limb_parent(sk, upper).filter(|&c| joint_side(&sk.joints[c].name) == Some(side))
                {
                    landmarks.insert(Landmark::Clavicle(side), clavicle);
                }
                uppers.push(upper);
            }
        }
        let chest = (uppers.len() == 2)
            .then(|| common_ancestor(sk, &uppers))
            .flatten();
        let mut body = thighs.clone();
        body.extend(chest);
        let hips = common_ancestor(sk, &body).unwrap_or(0);
        landmarks.insert(Landmark::Hips, hips);
        if let Some(chest) = chest.filter(|&c| c != hips) {
            landmarks.insert(Landmark::Chest, chest);
        }
        let above = landmarks.get(&Landmark::Chest).copied().unwrap_or(hips);
        let head = sk.joints.iter().enumerate().position(|(j, joint)| {
            let w = words(&joint.name);
            j != above
                && w.iter().any(|x| x == "head")
                && joint_side(&joint.name).is_none()
                && is_ancestor(sk, above, j)
        });
        // Rigify names the head as the spine's last segment (`spine.006` above the chest
        // `spine.003`): the deepest joint below the chest named as the chest is.
        let head = head.or_else(|| {
            let chest = landmarks.get(&Landmark::Chest).copied()?;
            let base = words(&sk.joints[chest].name);
            (chest + 1..sk.num_joints())
                .filter(|&j| words(&sk.joints[j].name) == base && is_ancestor(sk, chest, j))
                .max_by_key(|&j| depth(sk, j))
        });
        if let Some(head) = head {
            landmarks.insert(Landmark::Head, head);
        }
        Ok(BodyRig { landmarks })
    }

    pub fn get(&self, l: Landmark) -> Option<usize> {
        self.landmarks.get(&l).copied()
    }
}

/// Words of helper bones that sit beside a limb, not in it.
fn is_helper(name: &str) -> bool {
    words(name)
        .iter()
        .any(|w| matches!(w.as_str(), "twist" | "roll" | "share" | "helper"))
}

/// The parent of a limb joint, skipping helper bones (twist, roll, share bones) and going to
/// the first segment of a bone split in several (Rigify's `forearm.L`, `forearm.L.001`).
fn limb_parent(sk: &Skeleton, j: usize) -> Option<usize> {
    let mut p = sk.joints[j].parent?;
    while is_helper(&sk.joints[p].name) {
        p = sk.joints[p].parent?;
    }
    while let Some(q) = sk.joints[p].parent
        && words(&sk.joints[q].name) == words(&sk.joints[p].name)
    {
        p = q;
    }
    Some(p)
}

/// The child of `j` that carries the limb on: one named with one of `prefer`, else the one
/// with the longest bone; helper bones and zero-length bones are skipped.
fn main_child(sk: &Skeleton, j: usize, prefer: &[&str]) -> Option<usize> {
    let children: Vec<usize> = (0..sk.num_joints())
        .filter(|&c| sk.joints[c].parent == Some(j) && !is_helper(&sk.joints[c].name))
        .filter(|&c| sk.joints[c].bone.length() > 1e-9)
        .collect();
    children
        .iter()
        .copied()
        .find(|&c| {
            words(&sk.joints[c].name)
                .iter()
                .any(|w| prefer.contains(&w.as_str()))
        })
        .or_else(|| {
            children.iter().copied().max_by(|&a, &b| {
                sk.joints[a]
                    .bone
                    .length()
                    .total_cmp(&sk.joints[b].bone.length())
            })
        })
}

/// True when `a` is `b` or one of its ancestors.
pub(crate) fn is_ancestor(sk: &Skeleton, a: usize, b: usize) -> bool {
    let mut j = Some(b);
    while let Some(x) = j {
        if x == a {
            return true;
        }
        j = sk.joints[x].parent;
    }
    false
}

/// The number of joints above `j`.
fn depth(sk: &Skeleton, j: usize) -> usize {
    std::iter::successors(sk.joints[j].parent, |&p| sk.joints[p].parent).count()
}

/// The deepest joint that is an ancestor of (or equal to) every joint of `joints`.
fn common_ancestor(sk: &Skeleton, joints: &[usize]) -> Option<usize> {
    let first = *joints.first()?;
    let mut candidate = Some(first);
    while let Some(c) = candidate {
        if joints.iter().all(|&j| is_ancestor(sk, c, j)) {
            return Some(c);
        }
        candidate = sk.joints[c].parent;
    }
    None
}

/// The joints from `a` down to `b` (both included), when `a` is an ancestor of `b`.
pub(crate) fn path_down(sk: &Skeleton, a: usize, b: usize) -> Option<Vec<usize>> {
    let mut path = vec![b];
    let mut j = b;
    while j != a {
        j = sk.joints[j].parent?;
        path.push(j);
    }
    path.reverse();
    Some(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Joint, Units, UpAxis};
    use glam::DVec3;

    /// A rig from (name, parent name, bone) rows.
    fn rig(rows: &[(&str, &str, [f64; 3])]) -> Skeleton {
        let mut joints: Vec<Joint> = Vec::new();
        for (name, parent, bone) in rows {
            let parent = joints.iter().position(|j| j.name == *parent);
            joints.push(Joint {
                name: name.to_string(),
                parent,
                bone: DVec3::from_array(*bone),
            });
        }
        Skeleton {
            joints,
            end_sites: Vec::new(),
            units: Units::Centimetres,
            up: UpAxis::Y,
            height: 170.0,
        }
    }

    /// Hips, spine, chest, head, and per side clavicle, upper arm, forearm, hand, thigh, shin,
    /// foot, toe, named by `name(part, side)`.
    fn body(name: impl Fn(&str, &str) -> String, extra: &[(&str, &str)]) -> Skeleton {
        let mut rows: Vec<(String, String, [f64; 3])> = vec![
            (name("hips", ""), String::new(), [0.0, 95.0, 0.0]),
            (name("spine", ""), name("hips", ""), [0.0, 12.0, 0.0]),
            (name("chest", ""), name("spine", ""), [0.0, 20.0, 0.0]),
            (name("head", ""), name("chest", ""), [0.0, 25.0, 0.0]),
        ];
        for (s, x) in [("L", 1.0), ("R", -1.0)] {
            let limb = [
                ("clavicle", "chest", [5.0 * x, 18.0, 0.0]),
                ("upperarm", "clavicle", [12.0 * x, 0.0, 0.0]),
                ("forearm", "upperarm", [28.0 * x, 0.0, 0.0]),
                ("hand", "forearm", [25.0 * x, 0.0, 0.0]),
                ("thigh", "hips", [9.0 * x, 0.0, 0.0]),
                ("shin", "thigh", [0.0, -45.0, 0.0]),
                ("foot", "shin", [0.0, -42.0, 0.0]),
                ("toe", "foot", [0.0, -6.0, 12.0]),
            ];
            for (part, parent, bone) in limb {
                let parent_side = if matches!(parent, "hips" | "chest") {
                    ""
                } else {
                    s
                };
                rows.push((name(part, s), name(parent, parent_side), bone));
            }
        }
        for (joint, parent) in extra {
            rows.push((joint.to_string(), parent.to_string(), [1.0, 0.0, 0.0]));
        }
        let rows: Vec<(&str, &str, [f64; 3])> = rows
            .iter()
            .map(|(a, b, c)| (a.as_str(), b.as_str(), *c))
            .collect();
        rig(&rows)
    }

    /// The body parts of [`body`], in the order of [`Family::bases`].
    const PARTS: [&str; 12] = [
        "hips", "spine", "chest", "head", "clavicle", "upperarm", "forearm", "hand", "thigh",
        "shin", "foot", "toe",
    ];

    /// A rig family's joint names: each part's base name, and how a name is written on a side
    /// (`{n}` the base, `{Side}` Left / Right, `{s}` L / R, `{sl}` l / r) and on the midline.
    struct Family {
        family: &'static str,
        bases: [&'static str; 12],
        sided: &'static str,
        midline: &'static str,
    }

    impl Family {
        /// The name of `part` on `side` (`""`, `"L"`, `"R"`).
        fn name(&self, part: &str, side: &str) -> String {
            let i = PARTS.iter().position(|p| *p == part).unwrap();
            if side.is_empty() {
                return self.midline.replace("{n}", self.bases[i]);
            }
            let long = if side == "L" { "Left" } else { "Right" };
            self.sided
                .replace("{n}", self.bases[i])
                .replace("{Side}", long)
                .replace("{sl}", &side.to_lowercase())
                .replace("{s}", side)
        }
    }

    fn named(sk: &Skeleton, rig: &BodyRig, l: Landmark) -> Option<String> {
        rig.get(l).map(|j| sk.joints[j].name.clone())
    }

    #[test]
    fn landmarks_of_the_common_rig_families() {
        let families = [
            Family {
                family: "mixamo",
                bases: [
                    "Hips", "Spine", "Spine1", "Head", "Shoulder", "Arm", "ForeArm", "Hand",
                    "UpLeg", "Leg", "Foot", "ToeBase",
                ],
                sided: "mixamorig:{Side}{n}",
                midline: "mixamorig:{n}",
            },
            Family {
                family: "cmu-asf",
                bases: [
                    "Hips",
                    "lowerback",
                    "Chest",
                    "Head",
                    "Collar",
                    "Shoulder",
                    "Elbow",
                    "Wrist",
                    "Hip",
                    "Knee",
                    "Ankle",
                    "Toe",
                ],
                sided: "{Side}{n}",
                midline: "{n}",
            },
            Family {
                family: "rigify",
                bases: [
                    "spine",
                    "spine.001",
                    "spine.003",
                    "head",
                    "shoulder",
                    "upper_arm",
                    "forearm",
                    "hand",
                    "thigh",
                    "shin",
                    "foot",
                    "toe",
                ],
                sided: "DEF-{n}.{s}",
                midline: "{n}",
            },
            Family {
                family: "biped",
                bases: [
                    "Pelvis", "Spine", "Spine1", "Head", "Clavicle", "UpperArm", "Forearm", "Hand",
                    "Thigh", "Calf", "Foot", "Toe0",
                ],
                sided: "Bip01 {s} {n}",
                midline: "Bip01 {n}",
            },
            Family {
                family: "unreal",
                bases: [
                    "pelvis", "spine_01", "spine_03", "head", "clavicle", "upperarm", "lowerarm",
                    "hand", "thigh", "calf", "foot", "ball",
                ],
                sided: "{n}_{sl}",
                midline: "{n}",
            },
            Family {
                family: "vrm",
                bases: [
                    "Hips",
                    "Spine",
                    "UpperChest",
                    "Head",
                    "Shoulder",
                    "UpperArm",
                    "LowerArm",
                    "Hand",
                    "UpperLeg",
                    "LowerLeg",
                    "Foot",
                    "ToeBase",
                ],
                sided: "J_Bip_{s}_{n}",
                midline: "J_Bip_C_{n}",
            },
            Family {
                family: "unity",
                bases: [
                    "Hips", "Spine", "Chest", "Head", "Shoulder", "UpperArm", "LowerArm", "Hand",
                    "UpperLeg", "LowerLeg", "Foot", "Toes",
                ],
                sided: "{Side}{n}",
                midline: "{n}",
            },
            Family {
                family: "anatomical",
                bases: [
                    "Pelvis", "Spine", "Chest", "Head", "Clavicle", "Shoulder", "Elbow", "Wrist",
                    "Hip", "Knee", "Ankle", "Toe",
                ],
                sided: "{Side}{n}",
                midline: "{n}",
            },
        ];
        for names in &families {
            let (family, name) = (names.family, |p: &str, s: &str| names.name(p, s));
            // Twist bones beside the limbs, and (Rigify) a forearm in two segments.
            let extra: Vec<(String, String)> = vec![(
                format!("{}_twist", name("upperarm", "L")),
                name("upperarm", "L"),
            )];
            let extra: Vec<(&str, &str)> = extra
                .iter()
                .map(|(a, b)| (a.as_str(), b.as_str()))
                .collect();
            let sk = body(name, &extra);
            let rig = BodyRig::find(&sk).unwrap_or_else(|e| panic!("{family}: {e}"));
            for (l, part, side) in [
                (Landmark::Hips, "hips", ""),
                (Landmark::Chest, "chest", ""),
                (Landmark::Head, "head", ""),
                (Landmark::Clavicle(Side::Left), "clavicle", "L"),
                (Landmark::UpperArm(Side::Left), "upperarm", "L"),
                (Landmark::Elbow(Side::Right), "forearm", "R"),
                (Landmark::Wrist(Side::Right), "hand", "R"),
                (Landmark::Thigh(Side::Left), "thigh", "L"),
                (Landmark::Knee(Side::Right), "shin", "R"),
                (Landmark::Ankle(Side::Left), "foot", "L"),
                (Landmark::Toe(Side::Right), "toe", "R"),
            ] {
                assert_eq!(
                    named(&sk, &rig, l),
                    Some(name(part, side)),
                    "{family}: {l:?}"
                );
            }
        }
    }

    #[test]
    fn a_bone_in_segments_is_read_from_its_first_segment() {
        let sk = rig(&[
            ("spine", "", [0.0, 95.0, 0.0]),
            ("thigh.L", "spine", [9.0, 0.0, 0.0]),
            ("shin.L", "thigh.L", [0.0, -45.0, 0.0]),
            ("foot.L", "shin.L", [0.0, -42.0, 0.0]),
            ("thigh.R", "spine", [-9.0, 0.0, 0.0]),
            ("shin.R", "thigh.R", [0.0, -22.0, 0.0]),
            ("shin.R.001", "shin.R", [0.0, -23.0, 0.0]),
            ("foot.R", "shin.R.001", [0.0, -42.0, 0.0]),
        ]);
        let rig = BodyRig::find(&sk).unwrap();
        assert_eq!(
            named(&sk, &rig, Landmark::Knee(Side::Right)).as_deref(),
            Some("shin.R")
        );
        assert_eq!(
            named(&sk, &rig, Landmark::Thigh(Side::Right)).as_deref(),
            Some("thigh.R")
        );
        let legless = rig_without_legs();
        let e = BodyRig::find(&legless).unwrap_err().to_string();
        assert!(e.contains("no left leg") && e.contains("LeftArm"), "{e}");
    }

    #[test]
    fn an_arm_without_a_hand_is_found_from_its_forearm() {
        let name = |part: &str, side: &str| {
            let base = match part {
                "hips" => "spine",
                "spine" => "spine.001",
                "chest" => "spine.003",
                "head" => "spine.006",
                "clavicle" => "shoulder",
                "upperarm" => "upper_arm",
                "forearm" => "forearm",
                "hand" => "hand",
                "thigh" => "thigh",
                "shin" => "shin",
                "foot" => "foot",
                _ => "toe",
            };
            if side.is_empty() {
                base.to_string()
            } else {
                format!("{base}.{side}")
            }
        };
        let mut sk = body(name, &[]);
        // Drop the hands (leaves of the arms).
        for side in ["L", "R"] {
            let hand = sk.joint_index(&format!("hand.{side}")).unwrap();
            sk.joints.remove(hand);
            for j in &mut sk.joints {
                j.parent = j.parent.map(|p| if p > hand { p - 1 } else { p });
            }
        }
        let rig = BodyRig::find(&sk).unwrap();
        for side in [Side::Left, Side::Right] {
            let s = if side == Side::Left { "L" } else { "R" };
            assert_eq!(
                named(&sk, &rig, Landmark::Elbow(side)),
                Some(format!("forearm.{s}"))
            );
            assert_eq!(
                named(&sk, &rig, Landmark::UpperArm(side)),
                Some(format!("upper_arm.{s}"))
            );
            assert_eq!(rig.get(Landmark::Wrist(side)), None);
        }
        // The chest still found (where the arms meet), and Rigify's head by the spine's name.
        assert_eq!(
            named(&sk, &rig, Landmark::Chest).as_deref(),
            Some("spine.003")
        );
        assert_eq!(
            named(&sk, &rig, Landmark::Head).as_deref(),
            Some("spine.006")
        );
    }

    fn rig_without_legs() -> Skeleton {
        rig(&[
            ("Chest", "", [0.0, 0.0, 0.0]),
            ("LeftArm", "Chest", [15.0, 0.0, 0.0]),
        ])
    }
}
