//! Binary glTF 2.0 (`.glb`) out: the joints as nodes with a skin (inverse bind matrices of the
//! zero pose), one animation with a rotation channel per joint and translation channels for
//! the root (and any joint whose translation varies), in metres and Y-up; optionally a simple
//! skinned capsule per bone so that an engine shows a figure. The structures are `gltf-json`'s;
//! only the binary buffer and the GLB container are written here.
//!
//! ```
//! use motion_atlas::bvh::Bvh;
//! use motion_atlas::export::{GlbOptions, glb_bytes};
//! use motion_atlas::motion::Take;
//! let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Head\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n0 91 0 0 0 0 0 0 10\n";
//! let take = Take::from_bvh(&Bvh::parse(text.as_bytes()).unwrap()).unwrap();
//! let bytes = glb_bytes(&take, &GlbOptions::default()).unwrap();
//! assert_eq!(&bytes[..4], b"glTF");
//! ```

use glam::{DMat4, DQuat, DVec3, Vec3};
use gltf_json as json;
use json::validation::{Checked, USize64};

use crate::motion::{Pose, Take};

/// What goes into a `.glb` besides the skeleton and its animation.
#[derive(Clone, Debug, PartialEq)]
pub struct GlbOptions {
    /// A skinned capsule per bone.
    pub mesh: bool,
}

impl Default for GlbOptions {
    fn default() -> GlbOptions {
        GlbOptions { mesh: true }
    }
}

/// Why a take cannot be written as glTF.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    #[error("the take's units are unknown: glTF is in metres (set the units first)")]
    UnknownUnits,
    #[error("the motion has non-finite values; nothing was written")]
    NonFinite,
    #[error("the take has no frames")]
    NoFrames,
    #[error("the take is not on the character's skeleton (retarget it onto the character first)")]
    NotOnCharacter,
    #[error("glTF JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// The binary buffer being filled, and the accessors into it.
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
    buffer: json::Index<json::Buffer>,
}

impl Builder {
    fn new() -> Builder {
        let mut root = json::Root {
            asset: json::Asset {
                generator: Some(format!("motion-atlas {}", env!("CARGO_PKG_VERSION"))),
                ..Default::default()
            },
            ..Default::default()
        };
        let buffer = root.push(json::Buffer {
            byte_length: USize64(0),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        Builder {
            root,
            bin: Vec::new(),
            buffer,
        }
    }

    /// Appends `bytes` as a buffer view (4-byte aligned) and returns one accessor on it.
    fn accessor(
        &mut self,
        bytes: &[u8],
        count: usize,
        component: json::accessor::ComponentType,
        type_: json::accessor::Type,
        target: Option<json::buffer::Target>,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
    ) -> json::Index<json::Accessor> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let view = self.root.push(json::buffer::View {
            buffer: self.buffer,
            byte_length: USize64(bytes.len() as u64),
            byte_offset: Some(USize64(offset as u64)),
            byte_stride: None,
            name: None,
            target: target.map(Checked::Valid),
            extensions: None,
            extras: Default::default(),
        });
        let (min, max) = match bounds {
            Some((lo, hi)) => (Some(serde_json::json!(lo)), Some(serde_json::json!(hi))),
            None => (None, None),
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: Some(USize64(0)),
            count: USize64(count as u64),
            component_type: Checked::Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Checked::Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn floats(
        &mut self,
        values: &[f32],
        type_: json::accessor::Type,
        width: usize,
        target: Option<json::buffer::Target>,
        bounds: bool,
    ) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let bounds = bounds.then(|| {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for chunk in values.chunks_exact(width) {
                for (i, v) in chunk.iter().enumerate() {
                    lo[i] = lo[i].min(*v);
                    hi[i] = hi[i].max(*v);
                }
            }
            (lo, hi)
        });
        self.accessor(
            &bytes,
            values.len() / width,
            json::accessor::ComponentType::F32,
            type_,
            target,
            bounds,
        )
    }

    /// The GLB container of the document and its buffer.
    fn finish(mut self) -> Result<Vec<u8>, GltfError> {
        crate::gltf_asset::pad4(&mut self.bin);
        self.root.buffers[self.buffer.value()].byte_length = USize64(self.bin.len() as u64);
        Ok(crate::gltf_asset::glb_container(
            &self.root.to_vec()?,
            &self.bin,
        ))
    }
}

/// A take as a `.glb` file's bytes.
pub fn glb_bytes(take: &Take, options: &GlbOptions) -> Result<Vec<u8>, GltfError> {
    let n = take.num_frames();
    if n == 0 {
        return Err(GltfError::NoFrames);
    }
    let frame = GltfFrame {
        metres: take
            .skeleton
            .units
            .cm_per_unit()
            .ok_or(GltfError::UnknownUnits)?
            / 100.0,
        axes: DQuat::from_rotation_arc(take.skeleton.up.vector(), DVec3::Y),
    };
    let finite = take.root_translation.iter().all(|t| t.is_finite())
        && take.rotations.iter().all(|q| q.is_finite())
        && take.skeleton.joints.iter().all(|j| j.bone.is_finite());
    if !finite {
        return Err(GltfError::NonFinite);
    }
    let sk = &take.skeleton;
    let mut b = Builder::new();
    let joint_nodes = joint_nodes(&mut b, sk, frame.point(take.root_translation[0]), &frame);
    let bind_positions = bind_positions(take, &frame);
    let skin = skin(&mut b, &joint_nodes, &bind_positions);
    let mut scene_nodes = vec![joint_nodes[0]];
    if options.mesh
        && let Some(mesh) = capsule_mesh(&mut b, sk, &bind_positions)
    {
        scene_nodes.push(b.root.push(json::Node {
            name: Some("figure".into()),
            mesh: Some(mesh),
            skin: Some(skin),
            ..Default::default()
        }));
    }
    let scene = b.root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: scene_nodes,
    });
    b.root.scene = Some(scene);
    animation(&mut b, take, &joint_nodes, &frame);
    b.finish()
}

/// glTF's frame: metres, Y up. Every vector is turned by `axes`, every rotation conjugated
/// by it.
struct GltfFrame {
    metres: f64,
    axes: DQuat,
}

impl GltfFrame {
    fn point(&self, v: DVec3) -> DVec3 {
        self.axes * v * self.metres
    }

    fn turn(&self, q: DQuat) -> DQuat {
        (self.axes * q * self.axes.inverse()).normalize()
    }
}

/// One node per joint, at the zero pose with the root at `root`.
fn joint_nodes(
    b: &mut Builder,
    sk: &crate::motion::Skeleton,
    root: DVec3,
    frame: &GltfFrame,
) -> Vec<json::Index<json::Node>> {
    let mut nodes: Vec<json::Node> = sk
        .joints
        .iter()
        .map(|j| json::Node {
            name: Some(j.name.clone()),
            translation: Some(frame.point(j.bone).as_vec3().to_array()),
            ..Default::default()
        })
        .collect();
    nodes[0].translation = Some(root.as_vec3().to_array());
    for (j, joint) in sk.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            nodes[p]
                .children
                .get_or_insert_with(Vec::new)
                .push(json::Index::new(j as u32));
        }
    }
    nodes.into_iter().map(|node| b.root.push(node)).collect()
}

/// The joints' world positions in the bind pose (zero rotations, the root where it is on
/// frame 0), in glTF's frame.
fn bind_positions(take: &Take, frame: &GltfFrame) -> Vec<Vec3> {
    let bind = Take {
        root_translation: vec![take.root_translation[0]],
        rotations: vec![DQuat::IDENTITY; take.skeleton.num_joints()],
        varying: Vec::new(),
        ..take.clone()
    };
    let mut pose = Pose::new(&take.skeleton);
    pose.compute(&bind, 0);
    pose.positions
        .iter()
        .map(|p| frame.point(*p).as_vec3())
        .collect()
}

/// The skin: in the bind pose each joint's world transform is a translation, so each inverse
/// bind matrix is the opposite translation.
fn skin(
    b: &mut Builder,
    joint_nodes: &[json::Index<json::Node>],
    bind_positions: &[Vec3],
) -> json::Index<json::Skin> {
    let inverse_bind: Vec<f32> = bind_positions
        .iter()
        .flat_map(|p| {
            DMat4::from_translation(-p.as_dvec3())
                .as_mat4()
                .to_cols_array()
        })
        .collect();
    let ibm = b.floats(&inverse_bind, json::accessor::Type::Mat4, 16, None, false);
    b.root.push(json::Skin {
        extensions: None,
        extras: Default::default(),
        inverse_bind_matrices: Some(ibm),
        joints: joint_nodes.to_vec(),
        name: Some("skeleton".into()),
        skeleton: Some(joint_nodes[0]),
    })
}

/// The animation `take`: one time accessor shared by every sampler, the root's (and every
/// varying joint's) translation, a rotation per joint kept in one hemisphere.
fn animation(
    b: &mut Builder,
    take: &Take,
    joint_nodes: &[json::Index<json::Node>],
    frame: &GltfFrame,
) {
    let (n, nj) = (take.num_frames(), take.skeleton.num_joints());
    let times: Vec<f32> = (0..n)
        .map(|f| (f as f64 * take.frame_time) as f32)
        .collect();
    let input = b.floats(&times, json::accessor::Type::Scalar, 1, None, true);
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    let mut add = |b: &mut Builder, node: usize, values: Vec<f32>, rotation: bool| {
        let (type_, width, path) = if rotation {
            (
                json::accessor::Type::Vec4,
                4,
                json::animation::Property::Rotation,
            )
        } else {
            (
                json::accessor::Type::Vec3,
                3,
                json::animation::Property::Translation,
            )
        };
        let output = b.floats(&values, type_, width, None, false);
        let sampler = json::Index::push(
            &mut samplers,
            json::animation::Sampler {
                extensions: None,
                extras: Default::default(),
                input,
                interpolation: Checked::Valid(json::animation::Interpolation::Linear),
                output,
            },
        );
        channels.push(json::animation::Channel {
            sampler,
            target: json::animation::Target {
                extensions: None,
                extras: Default::default(),
                node: joint_nodes[node],
                path: Checked::Valid(path),
            },
            extensions: None,
            extras: Default::default(),
        });
    };
    let track = |values: &[DVec3]| -> Vec<f32> {
        values
            .iter()
            .flat_map(|t| frame.point(*t).as_vec3().to_array())
            .collect()
    };
    add(b, 0, track(&take.root_translation), false);
    for v in &take.varying {
        add(b, v.joint, track(&v.values), false);
    }
    for j in 0..nj {
        let mut last = DQuat::IDENTITY;
        let mut rotations = Vec::with_capacity(n * 4);
        for f in 0..n {
            let mut q = frame.turn(take.rotations[f * nj + j]);
            // Linear interpolation between q and -q goes the long way: keep one hemisphere.
            if q.dot(last) < 0.0 {
                q = -q;
            }
            last = q;
            rotations.extend(q.as_quat().normalize().to_array());
        }
        add(b, j, rotations, true);
    }
    b.root.push(json::Animation {
        extensions: None,
        extras: Default::default(),
        channels,
        name: Some("take".into()),
        samplers,
    });
}

/// A skinned capsule (an eight-sided tube with pointed ends) along every bone, weighted to
/// the bone's parent joint; `None` for a rig with no bone longer than a millimetre.
fn capsule_mesh(
    b: &mut Builder,
    sk: &crate::motion::Skeleton,
    bind: &[Vec3],
) -> Option<json::Index<json::Mesh>> {
    const SIDES: usize = 8;
    let mut positions: Vec<f32> = Vec::new();
    let mut normals: Vec<f32> = Vec::new();
    let mut joints: Vec<u16> = Vec::new();
    let mut weights: Vec<f32> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    for (j, joint) in sk.joints.iter().enumerate() {
        let Some(p) = joint.parent else { continue };
        let (a, c) = (bind[p], bind[j]);
        let length = a.distance(c);
        if length < 1e-3 {
            continue;
        }
        let axis = (c - a) / length;
        let radius = (0.12 * length).clamp(0.008, 0.04);
        let (u, v) = axis.any_orthonormal_pair();
        let base = (positions.len() / 3) as u32;
        let mut vertex = |pos: Vec3, normal: Vec3| {
            positions.extend(pos.to_array());
            normals.extend(normal.to_array());
            joints.extend([p as u16, 0, 0, 0]);
            weights.extend([1.0, 0.0, 0.0, 0.0]);
        };
        vertex(a, -axis);
        for ring in [0.2f32, 0.8] {
            for s in 0..SIDES {
                let angle = s as f32 / SIDES as f32 * std::f32::consts::TAU;
                let radial = u * angle.cos() + v * angle.sin();
                vertex(a + (c - a) * ring + radial * radius, radial);
            }
        }
        vertex(c, axis);
        let ring = |r: u32, s: usize| base + 1 + r * SIDES as u32 + (s % SIDES) as u32;
        let tip = base + 1 + 2 * SIDES as u32;
        for s in 0..SIDES {
            indices.extend([base, ring(0, s + 1), ring(0, s)]);
            indices.extend([ring(0, s), ring(0, s + 1), ring(1, s + 1)]);
            indices.extend([ring(0, s), ring(1, s + 1), ring(1, s)]);
            indices.extend([ring(1, s), ring(1, s + 1), tip]);
        }
    }
    if positions.is_empty() {
        return None;
    }
    use json::accessor::{ComponentType, Type};
    use json::buffer::Target;
    let array = Some(Target::ArrayBuffer);
    let position = b.floats(&positions, Type::Vec3, 3, array, true);
    let normal = b.floats(&normals, Type::Vec3, 3, array, false);
    let joint_bytes: Vec<u8> = joints.iter().flat_map(|v| v.to_le_bytes()).collect();
    let joint = b.accessor(
        &joint_bytes,
        joints.len() / 4,
        ComponentType::U16,
        Type::Vec4,
        array,
        None,
    );
    let weight = b.floats(&weights, Type::Vec4, 4, array, false);
    let index_bytes: Vec<u8> = indices.iter().flat_map(|v| v.to_le_bytes()).collect();
    let index = b.accessor(
        &index_bytes,
        indices.len(),
        ComponentType::U32,
        Type::Scalar,
        Some(Target::ElementArrayBuffer),
        None,
    );
    let attributes = [
        (json::mesh::Semantic::Positions, position),
        (json::mesh::Semantic::Normals, normal),
        (json::mesh::Semantic::Joints(0), joint),
        (json::mesh::Semantic::Weights(0), weight),
    ]
    .into_iter()
    .map(|(s, a)| (Checked::Valid(s), a))
    .collect();
    Some(b.root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some("bones".into()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(index),
            material: None,
            mode: Checked::Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    }))
}
