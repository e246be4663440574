//! [`Skeleton`] and [`Take`]: a BVH file turned into bones plus per-frame root translation and
//! joint quaternions.

use glam::{DQuat, DVec3};

use super::units::{Units, UpAxis, detect_up_axis_and_height};
use crate::bvh::{Bvh, NodeKind};

/// A ROOT or JOINT node.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Joint {
    pub name: String,
    /// Parent joint index; `None` for the root.
    pub parent: Option<usize>,
    /// The effective bone vector in the parent's frame: the OFFSET, or the values of constant
    /// translation channels where the joint has them.
    pub bone: DVec3,
}

/// An End Site: a fixed tip below a joint.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EndSite {
    pub name: String,
    pub parent: usize,
    pub offset: DVec3,
}

/// A skeleton: joints in file order (a parent precedes its children), End Sites, and the
/// detected (or overridden) units and up axis.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
    pub end_sites: Vec<EndSite>,
    pub units: Units,
    pub up: UpAxis,
    /// Standing height in file units along `up` (joints and End Sites), used for tolerances.
    pub height: f64,
}

impl Skeleton {
    pub fn num_joints(&self) -> usize {
        self.joints.len()
    }

    /// Index of the joint with this name (exact match).
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Parent index of each joint, `-1` for the root (the npz convention).
    pub fn parents_i64(&self) -> Vec<i64> {
        self.joints
            .iter()
            .map(|j| j.parent.map_or(-1, |p| p as i64))
            .collect()
    }

    /// True when both skeletons have the same joints, hierarchy and bones (to `tol`).
    pub fn same_structure(&self, other: &Skeleton, tol: f64) -> bool {
        self.structure_difference(other, tol).is_none()
    }

    /// What differs between two skeletons' joints, hierarchy and bones (to `tol`), if anything.
    pub fn structure_difference(&self, other: &Skeleton, tol: f64) -> Option<String> {
        if self.joints.len() != other.joints.len() {
            return Some(format!(
                "{} joints vs {}",
                self.joints.len(),
                other.joints.len()
            ));
        }
        self.joints.iter().zip(&other.joints).find_map(|(a, b)| {
            if a.name != b.name {
                Some(format!("joint `{}` where `{}` is", a.name, b.name))
            } else if a.parent != b.parent {
                Some(format!("joint `{}` has another parent", a.name))
            } else if (a.bone - b.bone).length() > tol {
                Some(format!("joint `{}` has another bone vector", a.name))
            } else {
                None
            }
        })
    }
}

/// Per-frame translations of a non-root joint whose position channels vary over the take.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VaryingTranslation {
    pub joint: usize,
    /// One local translation per frame.
    pub values: Vec<DVec3>,
}

/// Why a BVH file cannot become a [`Take`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("the file has {0} ROOTs; one skeleton per file is supported")]
    MultipleRoots(usize),
    #[error("the file has no joints")]
    NoJoints,
}

/// A skeleton and its motion: root translation and one unit quaternion per joint per frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Take {
    pub skeleton: Skeleton,
    pub frame_time: f64,
    /// Root translation of each frame.
    pub root_translation: Vec<DVec3>,
    /// Frame-major joint rotations: `rotations[f * J + j]`, local to the parent.
    pub rotations: Vec<DQuat>,
    /// Joints whose translation channels vary; kept so FK stays exact.
    pub varying: Vec<VaryingTranslation>,
}

impl Take {
    /// Converts a parsed file. Rotations honour each joint's own channel order.
    pub fn from_bvh(bvh: &Bvh) -> Result<Take, MotionError> {
        let roots = bvh
            .nodes
            .iter()
            .filter(|n| n.kind == NodeKind::Root)
            .count();
        if roots == 0 {
            return Err(MotionError::NoJoints);
        }
        if roots > 1 {
            return Err(MotionError::MultipleRoots(roots));
        }
        // Map node index → joint index.
        let mut joint_of_node = vec![usize::MAX; bvh.nodes.len()];
        let mut joints = Vec::new();
        let mut end_sites = Vec::new();
        let mut channel_nodes = Vec::new();
        for (i, node) in bvh.nodes.iter().enumerate() {
            let offset = DVec3::from_array(node.offset);
            match node.kind {
                NodeKind::EndSite => {
                    let parent = joint_of_node[node.parent.expect("End Sites have parents")];
                    end_sites.push(EndSite {
                        name: node.name.clone(),
                        parent,
                        offset,
                    });
                }
                _ => {
                    joint_of_node[i] = joints.len();
                    channel_nodes.push(i);
                    joints.push(Joint {
                        name: node.name.clone(),
                        parent: node.parent.map(|p| joint_of_node[p]),
                        bone: offset,
                    });
                }
            }
        }
        let nj = joints.len();
        let frames = bvh.num_frames();
        let mut root_translation = Vec::with_capacity(frames);
        let mut rotations = Vec::with_capacity(frames * nj);
        let mut translations: Vec<Vec<DVec3>> = vec![Vec::new(); nj];
        for f in 0..frames {
            let values = bvh.frame(f);
            for (j, &ni) in channel_nodes.iter().enumerate() {
                let node = &bvh.nodes[ni];
                let chans = &values[node.first_channel..node.first_channel + node.channels.len()];
                let pairs = node.channels.iter().copied().zip(chans.iter().copied());
                rotations.push(super::rotation::euler_to_quat(pairs.clone()));
                let has_position = node.channels.iter().any(|c| !c.is_rotation());
                if j == 0 || has_position {
                    let mut t = joints[j].bone;
                    for (c, v) in pairs.filter(|(c, _)| !c.is_rotation()) {
                        t[c.axis()] = v;
                    }
                    if j == 0 {
                        root_translation.push(t);
                    } else {
                        translations[j].push(t);
                    }
                }
            }
        }
        // Constant translation channels become bone vectors; varying ones are kept.
        let mut varying = Vec::new();
        for (j, values) in translations.into_iter().enumerate() {
            let Some(&first) = values.first() else {
                continue;
            };
            let scale = first.abs().max_element().max(1.0);
            let constant = values
                .iter()
                .all(|v| (*v - first).abs().max_element() <= 1e-9 * scale);
            if constant {
                joints[j].bone = first;
            } else {
                varying.push(VaryingTranslation { joint: j, values });
            }
        }
        if frames == 0 {
            // Without frames, a joint's position channels have no value: keep the OFFSETs.
            root_translation.clear();
        }
        let mut take = Take {
            skeleton: Skeleton {
                joints,
                end_sites,
                units: Units::Unknown,
                up: UpAxis::Y,
                height: 0.0,
            },
            frame_time: bvh.frame_time,
            root_translation,
            rotations,
            varying,
        };
        let (up, height) = detect_up_axis_and_height(&take);
        take.skeleton.up = up;
        take.skeleton.height = height;
        take.skeleton.units = Units::guess_from_height(height);
        Ok(take)
    }

    pub fn num_frames(&self) -> usize {
        self.root_translation.len()
    }

    /// The joint rotations of frame `f`.
    pub fn frame_rotations(&self, f: usize) -> &[DQuat] {
        let nj = self.skeleton.num_joints();
        &self.rotations[f * nj..(f + 1) * nj]
    }

    /// World positions of all joints at frame `f` (End Sites excluded).
    pub fn positions(&self, f: usize) -> Vec<DVec3> {
        let mut pose = super::Pose::new(&self.skeleton);
        pose.compute(self, f);
        pose.positions
    }

    /// Names of joints whose translation channels vary (reported by `info`).
    pub fn varying_joint_names(&self) -> Vec<&str> {
        self.varying
            .iter()
            .map(|v| self.skeleton.joints[v.joint].name.as_str())
            .collect()
    }
}
