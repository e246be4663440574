//! Finding body parts by joint name across rigs (`LeftFoot`, `Foot_L`, `CC_Base_L_Foot`,
//! `lFoot`, `J_L_Ankle`, `LeftUpLeg`, `UpperLeg_L`, `CC_Base_L_Thigh`, ...).

use super::skeleton::Skeleton;

/// Left or right side of the body.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// Splits a joint name into lowercase words at separators, digits and camelCase boundaries:
/// `CC_Base_L_Foot` → `cc base l foot`, `LeftUpLeg` → `left up leg`, `LFoot` → `l foot`.
pub fn words(name: &str) -> Vec<String> {
    let chars: Vec<char> = name.chars().collect();
    let mut out = Vec::new();
    let mut cur = String::new();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphabetic() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        }
        let boundary = !cur.is_empty()
            && c.is_uppercase()
            && (chars[i - 1].is_lowercase() || chars.get(i + 1).is_some_and(|n| n.is_lowercase()));
        if boundary {
            out.push(std::mem::take(&mut cur));
        }
        cur.extend(c.to_lowercase());
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn side_of(words: &[String]) -> Option<Side> {
    if words.iter().any(|w| w == "left" || w == "l") {
        Some(Side::Left)
    } else if words.iter().any(|w| w == "right" || w == "r") {
        Some(Side::Right)
    } else {
        None
    }
}

/// The foot (ankle) joint of one side: the first joint whose words include `foot` or `ankle`.
pub fn find_foot(skeleton: &Skeleton, side: Side) -> Option<usize> {
    find(skeleton, side, &[&["foot"], &["ankle"]])
}

/// The side a joint is on, from its name (`LeftArm`, `Foot_R`, `lHand`); `None` for the
/// centre line (spine, neck, head).
pub fn joint_side(name: &str) -> Option<Side> {
    side_of(&words(name))
}

/// The hand (wrist) joint of one side.
pub fn find_hand(skeleton: &Skeleton, side: Side) -> Option<usize> {
    find(skeleton, side, &[&["hand"], &["wrist"]])
}

/// The forearm (elbow) joint of one side, for arms that end without a hand.
pub fn find_forearm(skeleton: &Skeleton, side: Side) -> Option<usize> {
    find(
        skeleton,
        side,
        &[
            &["forearm"],
            &["fore", "arm"],
            &["lower", "arm"],
            &["lowerarm"],
            &["elbow"],
        ],
    )
}

/// The upper-leg joint of one side (thigh, up leg, upper leg, then hip).
pub fn find_upper_leg(skeleton: &Skeleton, side: Side) -> Option<usize> {
    find(
        skeleton,
        side,
        &[&["thigh"], &["up", "leg"], &["upper", "leg"], &["hip"]],
    )
}

/// The first joint of `side` matching the earliest pattern (all words of a pattern present).
fn find(skeleton: &Skeleton, side: Side, patterns: &[&[&str]]) -> Option<usize> {
    let all: Vec<Vec<String>> = skeleton.joints.iter().map(|j| words(&j.name)).collect();
    patterns.iter().find_map(|pattern| {
        all.iter().position(|w| {
            side_of(w) == Some(side) && pattern.iter().all(|p| w.iter().any(|x| x == p))
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_split_rig_names() {
        assert_eq!(words("CC_Base_L_Foot"), ["cc", "base", "l", "foot"]);
        assert_eq!(words("LeftUpLeg"), ["left", "up", "leg"]);
        assert_eq!(words("LFoot"), ["l", "foot"]);
        assert_eq!(words("Foot_L"), ["foot", "l"]);
        assert_eq!(words("RHipJoint"), ["r", "hip", "joint"]);
    }
}
