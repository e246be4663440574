//! The demo character: a 21-joint human in centimetres, Y up, facing +Z, left = +X.

use glam::DVec3;

use crate::motion::{EndSite, Joint, Skeleton, Units, UpAxis};

/// Thigh and shin length (cm).
pub const LEG: f64 = 45.0;
/// Upper arm and forearm length (cm).
pub const UPPER_ARM: f64 = 28.0;
pub const FOREARM: f64 = 25.0;
/// Ankle height above the ground in the rest pose (cm).
pub const ANKLE_HEIGHT: f64 = 8.0;
/// Standing hip height (cm).
pub const HIP_HEIGHT: f64 = 2.0 * LEG + ANKLE_HEIGHT;

/// Joint indices of the demo skeleton.
pub mod joint {
    pub const HIPS: usize = 0;
    pub const SPINE: usize = 1;
    pub const CHEST: usize = 2;
    pub const NECK: usize = 3;
    pub const HEAD: usize = 4;
    /// Shoulder, upper arm, forearm, hand: left from 5, right from 9.
    pub const ARM_L: usize = 5;
    pub const ARM_R: usize = 9;
    /// Upper leg, lower leg, foot, toes: left from 13, right from 17.
    pub const LEG_L: usize = 13;
    pub const LEG_R: usize = 17;
}

/// The demo skeleton.
pub fn demo_skeleton() -> Skeleton {
    let mut joints = Vec::new();
    let mut add = |name: &str, parent: Option<usize>, bone: [f64; 3]| {
        joints.push(Joint {
            name: name.to_string(),
            parent,
            bone: DVec3::from_array(bone),
        });
        joints.len() - 1
    };
    let hips = add("Hips", None, [0.0, 0.0, 0.0]);
    let spine = add("Spine", Some(hips), [0.0, 10.0, 0.0]);
    let chest = add("Chest", Some(spine), [0.0, 16.0, 0.0]);
    let neck = add("Neck", Some(chest), [0.0, 22.0, 0.0]);
    add("Head", Some(neck), [0.0, 10.0, 2.0]);
    for (side, x) in [("L", 1.0), ("R", -1.0)] {
        let s = add(
            &format!("Shoulder_{side}"),
            Some(chest),
            [4.0 * x, 18.0, 0.0],
        );
        let u = add(&format!("UpperArm_{side}"), Some(s), [14.0 * x, 0.0, 0.0]);
        let l = add(&format!("LowerArm_{side}"), Some(u), [0.0, -UPPER_ARM, 0.0]);
        add(&format!("Hand_{side}"), Some(l), [0.0, -FOREARM, 0.0]);
    }
    for (side, x) in [("L", 1.0), ("R", -1.0)] {
        let u = add(&format!("UpperLeg_{side}"), Some(hips), [9.0 * x, 0.0, 0.0]);
        let l = add(&format!("LowerLeg_{side}"), Some(u), [0.0, -LEG, 0.0]);
        let f = add(&format!("Foot_{side}"), Some(l), [0.0, -LEG, 0.0]);
        add(
            &format!("Toes_{side}"),
            Some(f),
            [0.0, -ANKLE_HEIGHT + 2.0, 12.0],
        );
    }
    let end_sites = [
        (joint::HEAD, [0.0, 14.0, 0.0]),
        (joint::ARM_L + 3, [0.0, -16.0, 0.0]),
        (joint::ARM_R + 3, [0.0, -16.0, 0.0]),
        (joint::LEG_L + 3, [0.0, 0.0, 7.0]),
        (joint::LEG_R + 3, [0.0, 0.0, 7.0]),
    ]
    .into_iter()
    .map(|(parent, offset)| EndSite {
        name: format!("{}_End", joints[parent].name),
        parent,
        offset: DVec3::from_array(offset),
    })
    .collect();
    Skeleton {
        joints,
        end_sites,
        units: Units::Centimetres,
        up: UpAxis::Y,
        height: HIP_HEIGHT + 10.0 + 16.0 + 22.0 + 10.0 + 14.0,
    }
}
