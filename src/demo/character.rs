//! A built-in glTF character on the demo skeleton: a skinned tube around every bone, as finely
//! divided as asked, each vertex weighted between the bone's joint and the next one near the
//! bone's end (so that an elbow bends the skin, not a seam), one material. It exercises
//! everything a real character does (a skin, inverse bind matrices, a mesh to draw and to
//! write back) with a known vertex count: `bench gui` times the viewport on it.
//!
//! ```
//! let bytes = motion_atlas::demo::demo_character_glb(2_000);
//! assert_eq!(&bytes[..4], b"glTF");
//! ```

use glam::{DVec3, Vec3};
use serde_json::{Value, json};

use super::skeleton::demo_skeleton;
use crate::gltf_asset::{glb_container, pad4};

/// Sides of every tube.
const SIDES: usize = 16;

/// The demo character as `.glb` bytes, with at least `vertices` mesh vertices (metres, Y-up;
/// the demo skeleton's zero pose as the rest pose).
pub fn demo_character_glb(vertices: usize) -> Vec<u8> {
    let sk = demo_skeleton();
    let metres = sk.units.cm_per_unit().unwrap_or(1.0) / 100.0;
    let nj = sk.num_joints();
    // Rest positions of the zero pose (Y-up: the demo skeleton is).
    let mut rest = vec![DVec3::ZERO; nj];
    for (j, joint) in sk.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            rest[j] = rest[p] + joint.bone * metres;
        }
    }
    let bones: Vec<usize> = (0..nj)
        .filter(|&j| sk.joints[j].parent.is_some() && sk.joints[j].bone.length() > 1e-9)
        .collect();
    let rings = vertices.div_ceil(bones.len().max(1) * SIDES).max(2);
    let (mut pos, mut normals, mut joints, mut weights, mut index) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::<u32>::new(),
    );
    for &j in &bones {
        let p = sk.joints[j].parent.unwrap_or(0);
        let (a, c) = (rest[p], rest[j]);
        let axis = (c - a).normalize();
        let radius = (0.12 * a.distance(c)).clamp(0.012, 0.06);
        let (u, v) = axis.any_orthonormal_pair();
        let base = (pos.len() / 3) as u32;
        for r in 0..rings {
            let t = r as f64 / (rings - 1) as f64;
            // The last quarter of the bone leans towards the next joint.
            let w = ((t - 0.75) / 0.25).clamp(0.0, 1.0) * 0.5;
            for s in 0..SIDES {
                let angle = s as f64 / SIDES as f64 * std::f64::consts::TAU;
                let radial = u * angle.cos() + v * angle.sin();
                pos.extend((a + (c - a) * t + radial * radius).as_vec3().to_array());
                normals.extend(radial.as_vec3().to_array());
                joints.extend([p as u16, j as u16, 0, 0]);
                weights.extend([1.0 - w as f32, w as f32, 0.0, 0.0]);
            }
        }
        for r in 0..rings as u32 - 1 {
            for s in 0..SIDES as u32 {
                let at = |r: u32, s: u32| base + r * SIDES as u32 + s % SIDES as u32;
                let (p0, p1, q0, q1) = (at(r, s), at(r, s + 1), at(r + 1, s), at(r + 1, s + 1));
                index.extend([p0, q0, p1, p1, q0, q1]);
            }
        }
    }
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut add = |bytes: Vec<u8>, mut accessor: Value| {
        pad4(&mut bin);
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend(bytes);
        accessor["bufferView"] = json!(views.len() - 1);
        accessors.push(accessor);
        accessors.len() - 1
    };
    let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let count = pos.len() / 3;
    let (lo, hi) = pos.chunks(3).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| {
            let p = Vec3::from_slice(p);
            (l.min(p), h.max(p))
        },
    );
    let ibm: Vec<f32> = rest
        .iter()
        .flat_map(|p| glam::Mat4::from_translation(-p.as_vec3()).to_cols_array())
        .collect();
    let ibm = add(
        floats(&ibm),
        json!({"componentType": 5126, "count": nj, "type": "MAT4"}),
    );
    let position = add(
        floats(&pos),
        json!({"componentType": 5126, "count": count, "type": "VEC3",
               "min": lo.to_array(), "max": hi.to_array()}),
    );
    let normal = add(
        floats(&normals),
        json!({"componentType": 5126, "count": count, "type": "VEC3"}),
    );
    let joint = add(
        joints.iter().flat_map(|x| x.to_le_bytes()).collect(),
        json!({"componentType": 5123, "count": count, "type": "VEC4"}),
    );
    let weight = add(
        floats(&weights),
        json!({"componentType": 5126, "count": count, "type": "VEC4"}),
    );
    let indices = add(
        index.iter().flat_map(|x| x.to_le_bytes()).collect(),
        json!({"componentType": 5125, "count": index.len(), "type": "SCALAR"}),
    );
    pad4(&mut bin);
    let mut nodes: Vec<Value> = sk
        .joints
        .iter()
        .map(|j| json!({"name": j.name, "translation": (j.bone * metres).as_vec3().to_array()}))
        .collect();
    nodes[0]["translation"] = json!([0.0, 0.0, 0.0]);
    for (j, joint) in sk.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            let children = nodes[p]
                .as_object_mut()
                .map(|o| o.entry("children").or_insert_with(|| json!([])));
            if let Some(Value::Array(c)) = children {
                c.push(json!(j));
            }
        }
    }
    nodes.push(json!({"name": "Body", "mesh": 0, "skin": 0}));
    let doc = json!({
        "asset": {"version": "2.0", "generator": format!("motion-atlas {} demo character", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": [0, nj]}],
        "nodes": nodes,
        "skins": [{"name": "demo", "joints": (0..nj).collect::<Vec<_>>(), "inverseBindMatrices": ibm, "skeleton": 0}],
        "meshes": [{"name": "Body", "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "JOINTS_0": joint, "WEIGHTS_0": weight},
            "indices": indices, "material": 0}]}],
        "materials": [{"name": "clay", "pbrMetallicRoughness": {"baseColorFactor": [0.55, 0.42, 0.35, 1.0], "metallicFactor": 0.0}}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    let text = serde_json::to_vec(&doc).unwrap_or_default();
    glb_container(&text, &bin)
}
