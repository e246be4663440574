//! A take written onto a glTF character's own asset: the character's document and buffer as
//! they were (meshes, materials, textures, skin, any animations it had), with one animation
//! added: a rotation channel per joint the take moves and the top joint's translation.
//!
//! The take must be on the character's skeleton (what retargeting onto it gives): joint `j`
//! is the skin's tree node `j`, whose local rotation is the take's (the top joint's with the
//! armature's rotation taken off again, its translation brought back into the armature's
//! frame).

use glam::DQuat;
use serde_json::{Value, json};

use super::gltf::GltfError;
use crate::gltf_asset::{glb_container, pad4, push};
use crate::motion::Take;
use crate::motion::retarget::CharacterBody;

/// The name of the animation added to the character's asset.
pub const ANIMATION_NAME: &str = "motion-atlas";

/// The character's asset with `take` added as an animation, as `.glb` bytes.
pub fn character_glb_bytes(take: &Take, body: &CharacterBody) -> Result<Vec<u8>, GltfError> {
    let n = take.num_frames();
    if n == 0 {
        return Err(GltfError::NoFrames);
    }
    let rig = &body.rig;
    let sk = &take.skeleton;
    let same = sk.num_joints() == rig.nodes.len()
        && sk
            .joints
            .iter()
            .zip(&rig.nodes)
            .all(|(j, r)| j.name == r.name);
    if !same {
        return Err(GltfError::NotOnCharacter);
    }
    let metres = sk.units.cm_per_unit().ok_or(GltfError::UnknownUnits)? / 100.0;
    let finite = take.root_translation.iter().all(|t| t.is_finite())
        && take.rotations.iter().all(|q| q.is_finite());
    if !finite {
        return Err(GltfError::NonFinite);
    }
    let nj = sk.num_joints();
    let armature = rig.armature;
    // Node-local rotations, frame by frame, kept in one hemisphere from frame to frame.
    let local = |f: usize, j: usize| {
        let q = take.rotations[f * nj + j].normalize();
        if j == 0 {
            (armature.rotation.inverse() * q).normalize()
        } else {
            q
        }
    };
    let mut json = body.asset.json.clone();
    let mut bin = body.asset.bin.clone();
    let mut add = |json: &mut Value, floats: &[f32], kind: &str, width: usize, bounds: bool| {
        pad4(&mut bin);
        let view = push(
            json,
            "bufferViews",
            json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": floats.len() * 4}),
        );
        bin.extend(floats.iter().flat_map(|v| v.to_le_bytes()));
        let mut accessor = json!({
            "bufferView": view,
            "componentType": 5126,
            "count": floats.len() / width,
            "type": kind,
        });
        if bounds {
            let (lo, hi) = floats
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            accessor["min"] = json!([lo]);
            accessor["max"] = json!([hi]);
        }
        push(json, "accessors", accessor)
    };
    let times: Vec<f32> = (0..n)
        .map(|f| (f as f64 * take.frame_time) as f32)
        .collect();
    let input = add(&mut json, &times, "SCALAR", 1, true);
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    let mut channel = |output: usize, node: usize, path: &str| {
        samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
        channels
            .push(json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": path}}));
    };
    let translation: Vec<f32> = take
        .root_translation
        .iter()
        .flat_map(|p| armature.unapply(*p * metres).as_vec3().to_array())
        .collect();
    if !translation.iter().all(|v| v.is_finite()) {
        return Err(GltfError::NonFinite);
    }
    let output = add(&mut json, &translation, "VEC3", 3, false);
    channel(output, rig.nodes[0].node, "translation");
    for (j, node) in rig.nodes.iter().enumerate() {
        let rest = node.local.rotation;
        let moves = (0..n).any(|f| local(f, j).dot(rest).abs() < 1.0 - 1e-9);
        if !moves {
            continue;
        }
        let mut previous = DQuat::IDENTITY;
        let mut values = Vec::with_capacity(4 * n);
        for f in 0..n {
            let mut q = local(f, j);
            if f > 0 && q.dot(previous) < 0.0 {
                q = -q;
            }
            previous = q;
            values.extend(q.as_quat().to_array());
        }
        let output = add(&mut json, &values, "VEC4", 4, false);
        channel(output, node.node, "rotation");
    }
    push(
        &mut json,
        "animations",
        json!({"name": ANIMATION_NAME, "channels": channels, "samplers": samplers}),
    );
    pad4(&mut bin);
    json["buffers"] = json!([{"byteLength": bin.len()}]);
    Ok(glb_container(&serde_json::to_vec(&json)?, &bin))
}
