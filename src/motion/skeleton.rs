//! [`Skeleton`] and [`Take`]: a BVH file turned into bones plus per-frame root translation and
//! joint quaternions.

use glam::{DQuat, DVec3};

use super::units::{Units, UnitsError, UpAxis};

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
    pub fn num_frames(&self) -> usize {
        self.root_translation.len()
    }

    /// The joint rotations of frame `f`.
    pub fn frame_rotations(&self, f: usize) -> &[DQuat] {
        let nj = self.skeleton.num_joints();
        &self.rotations[f * nj..(f + 1) * nj]
    }

    /// Names of joints whose translation channels vary (reported by `info`).
    pub fn varying_joint_names(&self) -> Vec<&str> {
        self.varying
            .iter()
            .map(|v| self.skeleton.joints[v.joint].name.as_str())
            .collect()
    }
}

impl Take {
    /// Rescales every length of the take (bones, End Sites, root and varying translations,
    /// height) from its units to `to`. Both units must be known: files in unknown units are
    /// never mixed with others unconverted.
    ///
    /// ```
    /// use motion_atlas::{bvh::Bvh, motion::{Take, Units}};
    /// let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0.9 0\n";
    /// let mut take = Take::from_bvh(&Bvh::parse(text.as_bytes()).unwrap()).unwrap();
    /// take.skeleton.units = Units::Metres;
    /// take.convert_units(Units::Centimetres).unwrap();
    /// assert!((take.root_translation[0].y - 90.0).abs() < 1e-9);
    /// ```
    pub fn convert_units(&mut self, to: Units) -> Result<(), UnitsError> {
        let from = self.skeleton.units;
        if from == to {
            return Ok(());
        }
        let (Some(a), Some(b)) = (from.cm_per_unit(), to.cm_per_unit()) else {
            return Err(UnitsError::Unknown { from, to });
        };
        let s = a / b;
        let sk = &mut self.skeleton;
        sk.joints.iter_mut().for_each(|j| j.bone *= s);
        sk.end_sites.iter_mut().for_each(|e| e.offset *= s);
        sk.height *= s;
        sk.units = to;
        self.root_translation.iter_mut().for_each(|t| *t *= s);
        for v in &mut self.varying {
            v.values.iter_mut().for_each(|t| *t *= s);
        }
        Ok(())
    }
}
