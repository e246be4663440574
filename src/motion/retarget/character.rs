//! The animator's character: a rig read from a BVH file or from a glTF asset (the skin's
//! joints, kept with the asset's meshes so that the motion can be written back onto its body).

use std::path::Path;
use std::sync::Arc;

use glam::{DQuat, DVec3};

use super::rig::{BodyRig, RigError};
use crate::gltf_asset::{GltfAsset, GltfReadError, SkinRig, SkinnedMesh};
use crate::motion::skeleton::{EndSite, Joint, MotionError, Skeleton, Take};
use crate::motion::units::{Units, UpAxis};

/// Which pose of the character file is its rest pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RestPose {
    /// Every rotation zero (the hierarchy's offsets as they are); a glTF character's node
    /// transforms.
    #[default]
    Zero,
    /// A BVH file's first frame.
    FirstFrame,
}

/// The rig to retarget onto: a skeleton and its rest pose (local rotations).
#[derive(Clone, Debug, PartialEq)]
pub struct Character {
    pub skeleton: Skeleton,
    pub rest: Vec<DQuat>,
    /// The glTF asset the character came from (joint `j` of the skeleton is `rig.nodes[j]`),
    /// so that a take on the character can be written with the character's own body.
    pub body: Option<Arc<CharacterBody>>,
}

/// A glTF character's asset, the skeleton of its skin and the meshes bound to it.
#[derive(Clone, Debug, PartialEq)]
pub struct CharacterBody {
    pub asset: GltfAsset,
    pub rig: SkinRig,
    /// The skinned meshes for drawing (`None` where no mesh uses the skin).
    pub mesh: Option<Arc<SkinnedMesh>>,
}

/// Why a character file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CharacterError {
    #[error(transparent)]
    Bvh(#[from] crate::bvh::BvhError),
    #[error(transparent)]
    Gltf(#[from] GltfReadError),
    #[error("{path}: {source}")]
    Motion {
        path: String,
        #[source]
        source: MotionError,
    },
    #[error("{path}: the character: {source}")]
    Rig {
        path: String,
        #[source]
        source: RigError,
    },
    #[error(
        "{path}: the character's units are unknown (standing height {height:.3} file units); \
         give them with --units m|cm|mm|in|cmu"
    )]
    UnknownUnits { path: String, height: f64 },
}

impl Character {
    /// The character of a BVH file's take; its motion is ignored except for `FirstFrame`.
    pub fn from_take(take: &Take, rest: RestPose) -> Character {
        let nj = take.skeleton.num_joints();
        let rest = match rest {
            RestPose::FirstFrame if take.num_frames() > 0 => take.frame_rotations(0).to_vec(),
            _ => vec![DQuat::IDENTITY; nj],
        };
        Character {
            skeleton: take.skeleton.clone(),
            rest,
            body: None,
        }
    }

    /// The character of a glTF skin, in metres and Y-up as glTF is, with the armature's own
    /// transform applied: each joint's bone is its node's translation scaled by the scales
    /// above it, its rest rotation the node's rotation (the top joint's turned by the
    /// armature's). A leaf joint gets a tip along its local +Y (Blender's bone axis), half as
    /// long as its bone, so that its direction can be followed.
    pub fn from_gltf(asset: GltfAsset, rig: SkinRig, mesh: Option<SkinnedMesh>) -> Character {
        let world = rig.world();
        let mut joints = Vec::with_capacity(rig.nodes.len());
        let mut rest = Vec::with_capacity(rig.nodes.len());
        for n in &rig.nodes {
            let (bone, rotation) = match n.parent {
                Some(p) => (n.local.translation * world[p].scale, n.local.rotation),
                None => (DVec3::ZERO, rig.armature.rotation * n.local.rotation),
            };
            joints.push(Joint {
                name: n.name.clone(),
                parent: n.parent,
                bone,
            });
            rest.push(rotation.normalize());
        }
        let end_sites = (0..joints.len())
            .filter(|&j| !joints.iter().any(|c| c.parent == Some(j)))
            .filter(|&j| joints[j].bone.length() > 1e-9)
            .map(|j| EndSite {
                name: format!("{} tip", joints[j].name),
                parent: j,
                offset: DVec3::Y * joints[j].bone.length() * 0.5,
            })
            .collect();
        let mut skeleton = Skeleton {
            joints,
            end_sites,
            units: Units::Metres,
            up: UpAxis::Y,
            height: 0.0,
        };
        let take = Take {
            skeleton: skeleton.clone(),
            frame_time: 1.0 / 30.0,
            root_translation: vec![DVec3::ZERO],
            rotations: rest.clone(),
            varying: Vec::new(),
        };
        let mut pose = crate::motion::Pose::new(&take.skeleton);
        pose.compute(&take, 0);
        let ys = pose
            .positions
            .iter()
            .chain(&pose.end_site_positions(&skeleton))
            .map(|p| p.y)
            .collect::<Vec<_>>();
        let (lo, hi) = ys
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
                (a.min(y), b.max(y))
            });
        skeleton.height = (hi - lo).max(0.0);
        Character {
            skeleton,
            rest,
            body: Some(Arc::new(CharacterBody {
                asset,
                rig,
                mesh: mesh.map(Arc::new),
            })),
        }
    }

    /// Reads a character file (a BVH, or a glTF asset by its `.glb` / `.gltf` extension) and
    /// checks that it can be retargeted onto: its legs are found and its units are known
    /// (`units` overrides the guess, and glTF's metres). A BVH file's static `joint_Root` above
    /// moving hips is re-rooted.
    pub fn read(
        path: &Path,
        rest: RestPose,
        units: Option<Units>,
    ) -> Result<Character, CharacterError> {
        let shown = || path.display().to_string();
        let mut character = if is_gltf(path) {
            let asset = GltfAsset::read(path)?;
            let rig = asset.skin_rig()?;
            let mesh = asset.skinned_mesh(&rig)?;
            Character::from_gltf(asset, rig, mesh)
        } else {
            let bvh = crate::bvh::Bvh::from_path(path)?;
            let take = Take::from_bvh(&bvh).map_err(|source| CharacterError::Motion {
                path: shown(),
                source,
            })?;
            let take = take.promote_moving_child_root().unwrap_or(take);
            Character::from_take(&take, rest)
        };
        if let Some(u) = units {
            character.skeleton.units = u;
        }
        BodyRig::find(&character.skeleton).map_err(|source| CharacterError::Rig {
            path: shown(),
            source,
        })?;
        if character.skeleton.units.cm_per_unit().is_none() {
            return Err(CharacterError::UnknownUnits {
                path: shown(),
                height: character.skeleton.height,
            });
        }
        Ok(character)
    }

    /// What a user should know about how the character was read (glTF skins: several skins,
    /// inverse bind matrices that disagree with the nodes).
    pub fn notes(&self) -> &[String] {
        self.body.as_ref().map_or(&[], |b| b.rig.notes.as_slice())
    }
}

/// True for a `.glb` or `.gltf` path (any case).
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
}
