//! A [`Clip`]: a frame range of a take in the model representation, and the re-rooting that
//! makes takes with a static root (Bandai's `joint_Root`) usable.

use glam::{DQuat, DVec3};

use super::fk::forward_kinematics;
use super::normalize::Placement;
use super::skeleton::{Joint, Skeleton, Take, VaryingTranslation};

/// A cut of a take: root translation and joint rotations of frames `start..end`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Clip {
    pub name: String,
    /// The file it came from.
    pub source: String,
    pub start: usize,
    pub end: usize,
    pub root: Vec<DVec3>,
    /// Frame-major rotations, T × J.
    pub rotations: Vec<DQuat>,
    /// The transform root normalization removed (identity until normalized).
    pub placement: Placement,
}

impl Clip {
    /// Frames `start..end` of `take`. Joints with varying translations are modelled with their
    /// bone vector (see [`Take::promote_moving_child_root`] for the common case of a moving hip
    /// under a static root).
    pub fn from_take(take: &Take, start: usize, end: usize, name: String, source: String) -> Clip {
        let nj = take.skeleton.num_joints();
        Clip {
            name,
            source,
            start,
            end,
            root: take.root_translation[start..end].to_vec(),
            rotations: take.rotations[start * nj..end * nj].to_vec(),
            placement: Placement::identity(),
        }
    }

    pub fn num_frames(&self) -> usize {
        self.root.len()
    }

    /// World joint positions of every frame, T × J.
    pub fn positions(&self, skeleton: &Skeleton) -> Vec<DVec3> {
        let nj = skeleton.num_joints();
        let mut out = vec![DVec3::ZERO; self.num_frames() * nj];
        let mut world = vec![DQuat::IDENTITY; nj];
        for f in 0..self.num_frames() {
            forward_kinematics(
                skeleton,
                self.root[f],
                &self.rotations[f * nj..(f + 1) * nj],
                |_| None,
                &mut out[f * nj..(f + 1) * nj],
                &mut world,
            );
        }
        out
    }
}

impl Take {
    /// When the root has exactly one child joint and that child's translation varies (a static
    /// `joint_Root` above a moving `Hips`), returns the take re-rooted at the child: its
    /// translation and rotation absorb the root's, so every joint keeps its world position.
    pub fn promote_moving_child_root(&self) -> Option<Take> {
        let sk = &self.skeleton;
        let children: Vec<usize> = (1..sk.num_joints())
            .filter(|&j| sk.joints[j].parent == Some(0))
            .collect();
        let &[child] = children.as_slice() else {
            return None;
        };
        let moving = self.varying.iter().find(|v| v.joint == child)?;
        let nj = sk.num_joints();
        let frames = self.num_frames();
        let joints: Vec<Joint> = sk.joints[1..]
            .iter()
            .map(|j| Joint {
                name: j.name.clone(),
                parent: j
                    .parent
                    .and_then(|p| p.checked_sub(1))
                    .filter(|_| j.parent != Some(0)),
                bone: j.bone,
            })
            .collect();
        let mut root_translation = Vec::with_capacity(frames);
        let mut rotations = Vec::with_capacity(frames * (nj - 1));
        for f in 0..frames {
            let r = &self.rotations[f * nj..(f + 1) * nj];
            root_translation.push(self.root_translation[f] + r[0] * moving.values[f]);
            for j in 1..nj {
                rotations.push(if j == child { r[0] * r[j] } else { r[j] });
            }
        }
        let end_sites = sk
            .end_sites
            .iter()
            .filter(|e| e.parent != 0)
            .map(|e| super::EndSite {
                name: e.name.clone(),
                parent: e.parent - 1,
                offset: e.offset,
            })
            .collect();
        let varying = self
            .varying
            .iter()
            .filter(|v| v.joint != child)
            .map(|v| VaryingTranslation {
                joint: v.joint - 1,
                values: v.values.clone(),
            })
            .collect();
        Some(Take {
            skeleton: Skeleton {
                joints,
                end_sites,
                ..sk.clone()
            },
            frame_time: self.frame_time,
            root_translation,
            rotations,
            varying,
        })
    }
}
