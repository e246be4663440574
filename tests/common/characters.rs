//! glTF characters made in code as an animator's tool would write them: nodes whose local +Y
//! runs along the bone (as Blender's), an armature node above the skeleton (with its own scale
//! and turn where asked), a skin with inverse bind matrices, and a skinned box per bone.

use std::path::Path;

use glam::{DMat4, DQuat, DVec3};
use motion_atlas::gltf_asset::{glb_container, pad4};
use serde_json::{Value, json};

/// A bone of a test rig: its name, parent (index) and head at rest (metres, Y-up, facing +Z,
/// the character's left at +X).
pub struct Bone {
    pub name: String,
    pub parent: Option<usize>,
    pub head: DVec3,
}

/// How a rig family names the body: hips, spine joints, neck, head, and per side (`{s}`:
/// the side as the family writes it) clavicle, upper arm, forearm, hand, thigh, shin, foot, toe.
pub struct Names {
    pub hips: &'static str,
    pub spine: &'static [&'static str],
    pub neck: Option<&'static str>,
    pub head: Option<&'static str>,
    pub sided: [&'static str; 8],
    pub sides: [&'static str; 2],
}

/// What a test rig has beside its body.
pub struct Build {
    pub names: Names,
    pub hands: bool,
    /// Toe bones below the feet.
    pub toes: bool,
    /// Finger bones under each hand, face bones under the head, helpers on the spine.
    pub extras: bool,
    /// Arms lowered by this many degrees from the T-pose.
    pub a_pose_deg: f64,
    /// The armature node's transform: uniform scale and rotation (the heads are written in
    /// its frame).
    pub armature_scale: f64,
    pub armature_rotation: DQuat,
}

pub fn bones(b: &Build) -> Vec<Bone> {
    let mut out: Vec<Bone> = Vec::new();
    let mut add = |name: String, parent: Option<usize>, head: DVec3| {
        out.push(Bone { name, parent, head });
        out.len() - 1
    };
    let n = &b.names;
    let hips = add(n.hips.into(), None, DVec3::new(0.0, 0.95, 0.0));
    let mut top = hips;
    let steps = n.spine.len() as f64;
    for (i, s) in n.spine.iter().enumerate() {
        let y = 1.02 + 0.43 * (i as f64) / steps;
        top = add(s.to_string(), Some(top), DVec3::new(0.0, y, 0.0));
    }
    let chest = top;
    let mut head_parent = chest;
    if let Some(neck) = n.neck {
        head_parent = add(neck.into(), Some(chest), DVec3::new(0.0, 1.50, 0.0));
    }
    if let Some(head) = n.head {
        let h = add(head.into(), Some(head_parent), DVec3::new(0.0, 1.60, 0.0));
        if b.extras {
            let face = add("face".into(), Some(h), DVec3::new(0.0, 1.65, 0.06));
            add("eye.L".into(), Some(face), DVec3::new(0.03, 1.68, 0.09));
            add("eye.R".into(), Some(face), DVec3::new(-0.03, 1.68, 0.09));
            add("jaw".into(), Some(face), DVec3::new(0.0, 1.60, 0.05));
        }
    }
    if b.extras {
        add("pelvis.L".into(), Some(hips), DVec3::new(0.06, 0.97, 0.02));
        add("breast.L".into(), Some(chest), DVec3::new(0.08, 1.32, 0.08));
    }
    for (side, x) in [(0, 1.0), (1, -1.0)] {
        let name = |part: usize| n.sided[part].replace("{s}", n.sides[side]);
        // The arm, lowered about the shoulder joint for an A-pose.
        let shoulder = DVec3::new(0.17 * x, 1.45, 0.0);
        let lower = DQuat::from_rotation_z(-x * b.a_pose_deg.to_radians());
        let arm = |reach: f64| shoulder + lower * DVec3::new(reach * x, 0.0, 0.0);
        let clavicle = add(name(0), Some(chest), DVec3::new(0.03 * x, 1.45, 0.0));
        let upper = add(name(1), Some(clavicle), arm(0.0));
        let fore = add(name(2), Some(upper), arm(0.28));
        if b.hands {
            let hand = add(name(3), Some(fore), arm(0.53));
            if b.extras {
                for (f, z) in [("f_index", 0.03), ("f_middle", 0.0), ("f_ring", -0.03)] {
                    let mut p = hand;
                    for k in 1..=3 {
                        let at = arm(0.60 + 0.025 * k as f64) + DVec3::Z * z;
                        p = add(format!("{f}.0{k}.{}", n.sides[side]), Some(p), at);
                    }
                }
                let at = arm(0.56) + DVec3::Z * 0.05;
                add(format!("thumb.01.{}", n.sides[side]), Some(hand), at);
            }
        }
        let thigh = add(name(4), Some(hips), DVec3::new(0.09 * x, 0.92, 0.0));
        let shin = add(name(5), Some(thigh), DVec3::new(0.09 * x, 0.50, 0.01));
        let foot = add(name(6), Some(shin), DVec3::new(0.09 * x, 0.08, -0.02));
        // The foot as long for the leg as a person's (the Bandai captures': 0.15 of the leg),
        // so that the toes' accelerations compare with the source's by the size ratio alone.
        if b.toes {
            add(name(7), Some(foot), DVec3::new(0.09 * x, 0.03, 0.10));
        }
        if b.extras {
            add(
                format!("heel.02.{}", n.sides[side]),
                Some(foot),
                DVec3::new(0.09 * x, 0.0, -0.05),
            );
        }
    }
    out
}

/// A GLB of `bones` with a skin, a box per bone skinned to it, and the armature node above
/// (`external`: a `.gltf` with its buffer in `NAME.bin` instead).
pub fn write_rig(b: &Build, path: &Path, external: bool) -> usize {
    let bones = bones(b);
    let nb = bones.len();
    // World frames: each bone's +Y along its first child (a leaf continues its parent).
    let mut rot = vec![DQuat::IDENTITY; nb];
    for i in 0..nb {
        let child = (0..nb).find(|&c| bones[c].parent == Some(i));
        let dir = match (child, bones[i].parent) {
            (Some(c), _) => bones[c].head - bones[i].head,
            (None, Some(p)) => bones[i].head - bones[p].head,
            (None, None) => DVec3::Y,
        };
        rot[i] = DQuat::from_rotation_arc(DVec3::Y, dir.normalize());
    }
    let s = b.armature_scale;
    let world =
        |i: usize| DMat4::from_scale_rotation_translation(DVec3::splat(s), rot[i], bones[i].head);
    let armature =
        DMat4::from_scale_rotation_translation(DVec3::splat(s), b.armature_rotation, DVec3::ZERO);
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut add = |bytes: Vec<u8>, accessor: Value| {
        pad4(&mut bin);
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let mut nodes: Vec<Value> = Vec::new();
    for i in 0..nb {
        let parent = bones[i].parent.map_or(armature, world);
        let local = parent.inverse() * world(i);
        let (scale, r, t) = local.to_scale_rotation_translation();
        let mut node = json!({
            "name": bones[i].name,
            "translation": t.as_vec3().to_array(),
            "rotation": r.normalize().as_quat().to_array(),
        });
        if (scale - DVec3::ONE).length() > 1e-9 {
            node["scale"] = json!(scale.as_vec3().to_array());
        }
        let children: Vec<usize> = (0..nb).filter(|&c| bones[c].parent == Some(i)).collect();
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        nodes.push(node);
    }
    let ibm: Vec<f32> = (0..nb)
        .flat_map(|i| world(i).inverse().as_mat4().to_cols_array())
        .collect();
    let ibm = add(
        floats(&ibm),
        json!({"componentType": 5126, "count": nb, "type": "MAT4"}),
    );
    // A box around each bone, all its weight on the bone.
    let (mut pos, mut joints, mut weights, mut index) = (vec![], vec![], vec![], vec![]);
    for i in 0..nb {
        let Some(p) = bones[i].parent else { continue };
        let (a, c) = (bones[p].head, bones[i].head);
        let axis = (c - a).normalize_or(DVec3::Y);
        let u = axis.any_orthonormal_vector() * 0.02;
        let v = axis.cross(u);
        let base = (pos.len() / 3) as u16;
        for end in [a, c] {
            for (du, dv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                pos.extend((end + u * du + v * dv).as_vec3().to_array());
                joints.extend([p as u16, 0, 0, 0]);
                weights.extend([1.0f32, 0.0, 0.0, 0.0]);
            }
        }
        for [x, y, z] in [
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
        ] {
            index.extend([base + x, base + y, base + z]);
        }
    }
    let vertices = pos.len() / 3;
    let (lo, hi) = pos
        .chunks(3)
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(l, h), p| {
            (
                [l[0].min(p[0]), l[1].min(p[1]), l[2].min(p[2])],
                [h[0].max(p[0]), h[1].max(p[1]), h[2].max(p[2])],
            )
        });
    let position = add(
        floats(&pos),
        json!({"componentType": 5126, "count": vertices, "type": "VEC3", "min": lo, "max": hi}),
    );
    let joints_acc = add(
        joints.iter().flat_map(|x| x.to_le_bytes()).collect(),
        json!({"componentType": 5123, "count": vertices, "type": "VEC4"}),
    );
    let weights_acc = add(
        floats(&weights),
        json!({"componentType": 5126, "count": vertices, "type": "VEC4"}),
    );
    let indices = add(
        index.iter().flat_map(|x| x.to_le_bytes()).collect(),
        json!({"componentType": 5123, "count": index.len(), "type": "SCALAR"}),
    );
    pad4(&mut bin);
    let (arm_scale, arm_rot, _) = armature.to_scale_rotation_translation();
    let armature_node = nb;
    let mesh_node = nb + 1;
    nodes.push(json!({
        "name": "Armature",
        "children": [0],
        "rotation": arm_rot.as_quat().to_array(),
        "scale": arm_scale.as_vec3().to_array(),
    }));
    nodes.push(json!({"name": "Body", "mesh": 0, "skin": 0}));
    let buffer = if external {
        let name = format!("{}.bin", path.file_stem().unwrap().to_str().unwrap());
        std::fs::write(path.with_file_name(&name), &bin).unwrap();
        json!({"byteLength": bin.len(), "uri": name})
    } else {
        json!({"byteLength": bin.len()})
    };
    let doc = json!({
        "asset": {"version": "2.0", "generator": "motion-atlas tests"},
        "scene": 0,
        "scenes": [{"nodes": [armature_node, mesh_node]}],
        "nodes": nodes,
        "skins": [{"name": "Armature", "joints": (0..nb).collect::<Vec<_>>(), "inverseBindMatrices": ibm, "skeleton": 0}],
        "meshes": [{"name": "Body", "primitives": [{
            "attributes": {"POSITION": position, "JOINTS_0": joints_acc, "WEIGHTS_0": weights_acc},
            "indices": indices, "material": 0}]}],
        "materials": [{"name": "skin", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.5, 1.0]}}],
        "buffers": [buffer],
        "bufferViews": views,
        "accessors": accessors,
    });
    let text = serde_json::to_vec(&doc).unwrap();
    if external {
        std::fs::write(path, text).unwrap();
    } else {
        std::fs::write(path, glb_container(&text, &bin)).unwrap();
    }
    vertices
}

pub const RIGIFY: Names = Names {
    hips: "spine",
    spine: &["spine.001", "spine.002", "spine.003"],
    neck: Some("spine.004"),
    head: Some("spine.006"),
    sided: [
        "shoulder.{s}",
        "upper_arm.{s}",
        "forearm.{s}",
        "hand.{s}",
        "thigh.{s}",
        "shin.{s}",
        "foot.{s}",
        "toe.{s}",
    ],
    sides: ["L", "R"],
};

pub const VRM: Names = Names {
    hips: "J_Bip_C_Hips",
    spine: &["J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_UpperChest"],
    neck: Some("J_Bip_C_Neck"),
    head: Some("J_Bip_C_Head"),
    sided: [
        "J_Bip_{s}_Shoulder",
        "J_Bip_{s}_UpperArm",
        "J_Bip_{s}_LowerArm",
        "J_Bip_{s}_Hand",
        "J_Bip_{s}_UpperLeg",
        "J_Bip_{s}_LowerLeg",
        "J_Bip_{s}_Foot",
        "J_Bip_{s}_ToeBase",
    ],
    sides: ["L", "R"],
};

pub const UNITY: Names = Names {
    hips: "Hips",
    spine: &["Spine", "Chest"],
    neck: None,
    head: Some("Head"),
    sided: [
        "{s}Shoulder",
        "{s}UpperArm",
        "{s}LowerArm",
        "{s}Hand",
        "{s}UpperLeg",
        "{s}LowerLeg",
        "{s}Foot",
        "{s}Toes",
    ],
    sides: ["Left", "Right"],
};

/// Unity names with a spine of one bone and no neck.
pub const SHORT_SPINE: Names = Names {
    hips: "Hips",
    spine: &["Chest"],
    neck: None,
    head: Some("Head"),
    sided: UNITY.sided,
    sides: UNITY.sides,
};

/// The test characters: (file stem, how it is built).
pub fn characters() -> Vec<(&'static str, Build)> {
    vec![
        (
            "rigify",
            Build {
                names: RIGIFY,
                hands: true,
                toes: true,
                extras: true,
                a_pose_deg: 0.0,
                armature_scale: 1.0,
                armature_rotation: DQuat::IDENTITY,
            },
        ),
        (
            "no-hands",
            Build {
                names: RIGIFY,
                hands: false,
                toes: true,
                extras: false,
                a_pose_deg: 0.0,
                armature_scale: 1.0,
                armature_rotation: DQuat::IDENTITY,
            },
        ),
        (
            "vrm",
            Build {
                names: VRM,
                hands: true,
                toes: true,
                extras: false,
                a_pose_deg: 0.0,
                armature_scale: 1.0,
                armature_rotation: DQuat::IDENTITY,
            },
        ),
        (
            "unity-a-pose",
            Build {
                names: UNITY,
                hands: true,
                toes: true,
                extras: false,
                a_pose_deg: 45.0,
                // Authored in centimetres, Z-up: the armature scales and turns it.
                armature_scale: 0.01,
                armature_rotation: DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
            },
        ),
        (
            "short-spine-no-toes",
            Build {
                names: SHORT_SPINE,
                hands: true,
                toes: false,
                extras: false,
                a_pose_deg: 0.0,
                armature_scale: 1.0,
                armature_rotation: DQuat::IDENTITY,
            },
        ),
    ]
}
