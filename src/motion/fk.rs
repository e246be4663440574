//! Forward kinematics: world positions and rotations of every joint (and End Site).

use glam::{DQuat, DVec3};

use super::skeleton::{Skeleton, Take};

/// Reusable buffers for the world pose of one frame.
#[derive(Clone, Debug, Default)]
pub struct Pose {
    pub positions: Vec<DVec3>,
    pub rotations: Vec<DQuat>,
}

impl Pose {
    pub fn new(skeleton: &Skeleton) -> Pose {
        let n = skeleton.num_joints();
        Pose {
            positions: vec![DVec3::ZERO; n],
            rotations: vec![DQuat::IDENTITY; n],
        }
    }

    /// Computes frame `f` of `take` into the buffers.
    pub fn compute(&mut self, take: &Take, f: usize) {
        let nj = take.skeleton.num_joints();
        self.positions.resize(nj, DVec3::ZERO);
        self.rotations.resize(nj, DQuat::IDENTITY);
        forward_kinematics(
            &take.skeleton,
            take.root_translation[f],
            take.frame_rotations(f),
            |j| {
                take.varying
                    .iter()
                    .find(|v| v.joint == j)
                    .map(|v| v.values[f])
            },
            &mut self.positions,
            &mut self.rotations,
        );
    }

    /// World positions of the End Sites for the pose in the buffers.
    pub fn end_site_positions(&self, skeleton: &Skeleton) -> Vec<DVec3> {
        skeleton
            .end_sites
            .iter()
            .map(|e| self.positions[e.parent] + self.rotations[e.parent] * e.offset)
            .collect()
    }
}

/// World positions and rotations from a root translation and local joint rotations.
///
/// `translation_override(j)` may replace joint `j`'s bone vector (varying translation channels).
/// Rotations need not be normalized: each is normalized first.
pub fn forward_kinematics(
    skeleton: &Skeleton,
    root_translation: DVec3,
    local: &[DQuat],
    translation_override: impl Fn(usize) -> Option<DVec3>,
    positions: &mut [DVec3],
    rotations: &mut [DQuat],
) {
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let q = local[j].normalize();
        match joint.parent {
            None => {
                positions[j] = root_translation;
                rotations[j] = q;
            }
            Some(p) => {
                let bone = translation_override(j).unwrap_or(joint.bone);
                positions[j] = positions[p] + rotations[p] * bone;
                rotations[j] = rotations[p] * q;
            }
        }
    }
}

impl Take {
    /// World positions of all joints at frame `f` (End Sites excluded).
    pub fn positions(&self, f: usize) -> Vec<DVec3> {
        let mut pose = Pose::new(&self.skeleton);
        pose.compute(self, f);
        pose.positions
    }
}
