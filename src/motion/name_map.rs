//! Joint-name mapping: captures with the same topology but other joint names (a Mixamo export
//! with `mixamorig:` prefixes, an iClone `CC_Base_` rig, the CMU ASF names `LeftHip` /
//! `lowerneck`, Bandai's `UpperLeg_L`) get the same canonical names, so they can share a
//! primitive. Canonical names are the Mixamo / CMU-BVH ones (`LeftUpLeg`, `LeftLeg`,
//! `LeftFoot`, `Spine1`, `LeftArm`, …); names a family does not know stay as they are.
//!
//! ```
//! use motion_atlas::motion::NameMap;
//! let map = NameMap::default();
//! assert_eq!(map.canonical(&["mixamorig:Hips", "mixamorig:LeftUpLeg"]), ["Hips", "LeftUpLeg"]);
//! assert_eq!(map.canonical(&["joint_Root", "Hips", "UpperLeg_L"]), ["joint_Root", "Hips", "LeftUpLeg"]);
//! ```

use std::collections::BTreeMap;

use super::skeleton::Skeleton;

/// A naming convention recognized from a skeleton's joint names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NameFamily {
    /// `mixamorig:Hips`, `mixamorig:LeftUpLeg` (the prefix is dropped).
    Mixamo,
    /// Reallusion iClone / Character Creator: `CC_Base_L_Thigh`, `CC_Base_Spine01`.
    IClone,
    /// The CMU ASF names of the original BVH conversion: `LeftHip`, `LeftKnee`, `lowerneck`,
    /// `LeftCollar`.
    CmuAsf,
    /// Bandai Namco Research: `UpperLeg_L`, `LowerArm_R`, `Chest`.
    Bandai,
    /// Mixamo-like names already (CMU BVH, PFNN, Xia): `LeftUpLeg`, `LeftFingerBase`.
    Canonical,
}

impl NameFamily {
    /// The family of a list of joint names.
    pub fn detect<S: AsRef<str>>(names: &[S]) -> NameFamily {
        let has = |f: &dyn Fn(&str) -> bool| names.iter().any(|n| f(n.as_ref()));
        if has(&|n| n.starts_with("mixamorig")) {
            NameFamily::Mixamo
        } else if has(&|n| n.starts_with("CC_Base_")) {
            NameFamily::IClone
        } else if has(&|n| n == "LeftCollar" || n == "lowerneck" || n == "LeftHip") {
            NameFamily::CmuAsf
        } else if has(&|n| n == "UpperLeg_L" || n == "joint_Root") {
            NameFamily::Bandai
        } else {
            NameFamily::Canonical
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            NameFamily::Mixamo => "mixamo",
            NameFamily::IClone => "iclone",
            NameFamily::CmuAsf => "cmu-asf",
            NameFamily::Bandai => "bandai",
            NameFamily::Canonical => "canonical",
        }
    }

    /// The canonical name of one joint of this family (a Mixamo name is read, once its prefix
    /// is dropped, as its names are: canonical, or Bandai-like, …).
    pub fn canonical(self, name: &str) -> String {
        match self {
            NameFamily::Mixamo => common(strip_mixamo(name)),
            NameFamily::IClone => iclone(name),
            NameFamily::CmuAsf => cmu_asf(name),
            NameFamily::Bandai => bandai(name),
            NameFamily::Canonical => common(name),
        }
    }
}

/// `mixamorig:Hips`, `mixamorig1:Hips`, `mixamorig_Hips` → `Hips`.
fn strip_mixamo(name: &str) -> &str {
    name.strip_prefix("mixamorig")
        .map(|r| r.trim_start_matches(|c: char| c.is_ascii_digit()))
        .and_then(|r| r.strip_prefix(':').or_else(|| r.strip_prefix('_')))
        .unwrap_or(name)
}

/// Synonyms every family shares (the CMU BVH `LFingers` is PFNN's `LeftHandIndex1`).
fn common(name: &str) -> String {
    match name {
        "LFingers" => "LeftHandIndex1",
        "RFingers" => "RightHandIndex1",
        other => other,
    }
    .to_string()
}

fn sided(side: &str, rest: &str) -> String {
    let side = if side == "L" { "Left" } else { "Right" };
    format!("{side}{rest}")
}

fn iclone(name: &str) -> String {
    let Some(rest) = name.strip_prefix("CC_Base_") else {
        return name.to_string();
    };
    let (side, part) = match rest.split_once('_') {
        Some((s @ ("L" | "R"), part)) => (Some(s), part),
        _ => (None, rest),
    };
    match (side, part) {
        (None, "Hip") => "Hips".into(),
        (None, "Waist") => "Spine".into(),
        (None, "Spine01") => "Spine1".into(),
        (None, "Spine02") => "Spine2".into(),
        (None, "NeckTwist01") => "Neck".into(),
        (None, "NeckTwist02") => "Neck1".into(),
        (Some(s), "Thigh") => sided(s, "UpLeg"),
        (Some(s), "Calf") => sided(s, "Leg"),
        (Some(s), "Clavicle") => sided(s, "Shoulder"),
        (Some(s), "Upperarm") => sided(s, "Arm"),
        (Some(s), "Forearm") => sided(s, "ForeArm"),
        (Some(s), p) => sided(s, p),
        (None, p) => p.to_string(),
    }
}

fn cmu_asf(name: &str) -> String {
    let (side, part) = if let Some(p) = name.strip_prefix("Left") {
        (Some("L"), p)
    } else if let Some(p) = name.strip_prefix("Right") {
        (Some("R"), p)
    } else {
        (None, name)
    };
    match (side, part) {
        (None, "lowerback") => "LowerBack".into(),
        (None, "Chest") => "Spine".into(),
        (None, "Chest2") => "Spine1".into(),
        (None, "lowerneck") => "Neck".into(),
        (None, "Neck") => "Neck1".into(),
        (None, "lhand") => "LeftFingerBase".into(),
        (None, "rhand") => "RightFingerBase".into(),
        (Some(s), "Hip") => sided(s, "UpLeg"),
        (Some(s), "Knee") => sided(s, "Leg"),
        (Some(s), "Ankle") => sided(s, "Foot"),
        (Some(s), "Toe") => sided(s, "ToeBase"),
        (Some(s), "Collar") => sided(s, "Shoulder"),
        (Some(s), "Shoulder") => sided(s, "Arm"),
        (Some(s), "Elbow") => sided(s, "ForeArm"),
        (Some(s), "Wrist") => sided(s, "Hand"),
        _ => common(name),
    }
}

fn bandai(name: &str) -> String {
    let (part, side) = match name.rsplit_once('_') {
        Some((part, s @ ("L" | "R"))) => (part, Some(s)),
        _ => (name, None),
    };
    match (side, part) {
        (None, "Chest") => "Spine1".into(),
        (Some(s), "UpperLeg") => sided(s, "UpLeg"),
        (Some(s), "LowerLeg") => sided(s, "Leg"),
        (Some(s), "Toes") => sided(s, "ToeBase"),
        (Some(s), "UpperArm") => sided(s, "Arm"),
        (Some(s), "LowerArm") => sided(s, "ForeArm"),
        (Some(s), p) => sided(s, p),
        (None, p) => p.to_string(),
    }
}

/// The built-in families plus a user table (`[joint_names]` in a database description),
/// which is applied first and wins.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NameMap {
    /// Exact joint name → canonical name.
    pub user: BTreeMap<String, String>,
}

impl NameMap {
    pub fn new(user: BTreeMap<String, String>) -> NameMap {
        NameMap { user }
    }

    /// The canonical names of a skeleton's joints, in order. A Mixamo prefix is dropped
    /// first; the family is then recognized from the names the user table leaves alone.
    pub fn canonical<S: AsRef<str>>(&self, names: &[S]) -> Vec<String> {
        let stripped: Vec<&str> = names
            .iter()
            .map(|n| {
                let n = n.as_ref();
                if self.user.contains_key(n) {
                    n
                } else {
                    strip_mixamo(n)
                }
            })
            .collect();
        let unmapped: Vec<&str> = names
            .iter()
            .zip(&stripped)
            .filter(|(n, _)| !self.user.contains_key(n.as_ref()))
            .map(|(_, s)| *s)
            .collect();
        let family = NameFamily::detect(&unmapped);
        names
            .iter()
            .zip(&stripped)
            .map(|(n, s)| {
                self.user
                    .get(n.as_ref())
                    .cloned()
                    .unwrap_or_else(|| family.canonical(s))
            })
            .collect()
    }

    /// The canonical names of a skeleton's joints.
    pub fn skeleton_names(&self, skeleton: &Skeleton) -> Vec<String> {
        let names: Vec<&str> = skeleton.joints.iter().map(|j| j.name.as_str()).collect();
        self.canonical(&names)
    }

    /// Why two skeletons cannot share a primitive under this mapping (joint count, canonical
    /// names, hierarchy), if they cannot.
    pub fn topology_difference(&self, a: &Skeleton, b: &Skeleton) -> Option<String> {
        if a.num_joints() != b.num_joints() {
            return Some(format!("{} joints vs {}", b.num_joints(), a.num_joints()));
        }
        let (na, nb) = (self.skeleton_names(a), self.skeleton_names(b));
        for ((x, y), (cx, cy)) in a.joints.iter().zip(&b.joints).zip(na.iter().zip(&nb)) {
            if cx != cy {
                return Some(if y.name == *cy && x.name == *cx {
                    format!("joint `{}` where `{}` was expected", y.name, x.name)
                } else {
                    format!(
                        "joint `{}` (read as `{cy}`) where `{}` (read as `{cx}`) was expected",
                        y.name, x.name
                    )
                });
            }
            if x.parent != y.parent {
                return Some(format!("joint `{}` has another parent", y.name));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_map_to_one_vocabulary() {
        let map = NameMap::default();
        assert_eq!(
            map.canonical(&[
                "CC_Base_Hip",
                "CC_Base_L_Thigh",
                "CC_Base_Spine01",
                "CC_Base_R_Hand"
            ]),
            ["Hips", "LeftUpLeg", "Spine1", "RightHand"]
        );
        assert_eq!(
            map.canonical(&[
                "Hips",
                "LHipJoint",
                "LeftHip",
                "LeftKnee",
                "lowerneck",
                "Neck"
            ]),
            ["Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "Neck", "Neck1"]
        );
        // Without the CMU ASF markers, `Neck` stays `Neck`.
        assert_eq!(
            map.canonical(&["Hips", "LeftUpLeg", "Neck", "LFingers"]),
            ["Hips", "LeftUpLeg", "Neck", "LeftHandIndex1"]
        );
        assert_eq!(
            map.canonical(&["mixamorig1:Hips", "mixamorig_LeftFoot"]),
            ["Hips", "LeftFoot"]
        );
        assert_eq!(
            map.canonical(&["mixamorig:Hips", "mixamorig:UpperLeg_L", "mixamorig:Chest"]),
            ["Hips", "LeftUpLeg", "Spine1"],
            "a Bandai rig exported with Mixamo prefixes"
        );
        assert_eq!(
            map.canonical(&["Hips", "Chest", "LowerArm_R", "Toes_L"]),
            ["Hips", "Chest", "LowerArm_R", "Toes_L"],
            "no Bandai marker: names stay"
        );
        assert_eq!(
            map.canonical(&["Hips", "UpperLeg_L", "Chest", "LowerArm_R", "Toes_L"]),
            ["Hips", "LeftUpLeg", "Spine1", "RightForeArm", "LeftToeBase"]
        );
    }

    #[test]
    fn the_user_table_wins() {
        let map = NameMap::new(BTreeMap::from([("pelvis".to_string(), "Hips".to_string())]));
        assert_eq!(map.canonical(&["pelvis", "thigh_l"]), ["Hips", "thigh_l"]);
    }
}
