//! A user's joint table (`--map MAP.toml`): source joint = character joint, overriding what
//! the names and the limbs' structure say.
//!
//! ```toml
//! [joints]
//! UpperLeg_L = "thigh.L"    # source joint = character joint
//! "Bip01 Spine" = "spine"
//! ```
//!
//! ```
//! use motion_atlas::motion::retarget::parse_joint_map;
//! let pairs = parse_joint_map("[joints]\nUpperLeg_L = \"thigh.L\"\n").unwrap();
//! assert_eq!(pairs, [("UpperLeg_L".to_string(), "thigh.L".to_string(), 2)]);
//! ```

use std::collections::BTreeMap;

use toml::Spanned;

use super::RetargetError;
use super::rig::BodyRig;
use crate::motion::skeleton::Skeleton;

/// Why a joint table cannot be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum JointMapError {
    #[error("line {line}: {message}")]
    Invalid { line: usize, message: String },
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    joints: Option<BTreeMap<String, Spanned<String>>>,
}

/// The pairs (source joint, character joint, line) of a joint table.
pub fn parse_joint_map(text: &str) -> Result<Vec<(String, String, usize)>, JointMapError> {
    let line_of = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
    let raw: RawMap = toml::from_str(text).map_err(|e| JointMapError::Invalid {
        line: e.span().map_or(1, |s| line_of(s.start)),
        message: format!(
            "{} (expected a [joints] table of source joint = \"character joint\")",
            e.message()
        ),
    })?;
    let Some(joints) = raw.joints else {
        return Err(JointMapError::Invalid {
            line: 1,
            message: "no [joints] table (expected source joint = \"character joint\" lines)".into(),
        });
    };
    let mut pairs: Vec<(String, String, usize)> = joints
        .into_iter()
        .map(|(s, t)| {
            let line = line_of(t.span().start);
            (s, t.into_inner(), line)
        })
        .collect();
    pairs.sort_by_key(|p| p.2);
    Ok(pairs)
}

/// Applies user pairs: a pair whose source joint is a landmark of the source makes the
/// character joint that landmark (and the other way round); any other pair is returned as a
/// direct pair of joint indices (the character bone follows the source bone).
pub(crate) fn apply_user_pairs(
    map: &[(String, String, usize)],
    source: (&Skeleton, &mut BodyRig),
    target: (&Skeleton, &mut BodyRig),
) -> Result<Vec<(usize, usize)>, RetargetError> {
    let (ssk, srig) = source;
    let (tsk, trig) = target;
    let mut direct = Vec::new();
    for (s, t, line) in map {
        let find = |sk: &Skeleton, name: &str, which| {
            sk.joint_index(name)
                .ok_or_else(|| RetargetError::UnknownJoint {
                    line: *line,
                    which,
                    name: name.to_string(),
                })
        };
        let (sj, tj) = (find(ssk, s, "source")?, find(tsk, t, "character")?);
        let landmark_of = |rig: &BodyRig, j| {
            rig.landmarks
                .iter()
                .find(|(_, v)| **v == j)
                .map(|(l, _)| *l)
        };
        if let Some(l) = landmark_of(srig, sj) {
            trig.landmarks.retain(|_, v| *v != tj);
            trig.landmarks.insert(l, tj);
        } else if let Some(l) = landmark_of(trig, tj) {
            srig.landmarks.insert(l, sj);
        } else {
            direct.push((sj, tj));
        }
    }
    Ok(direct)
}
