//! A glTF character's skinned meshes as one vertex list for drawing: positions and normals in
//! the bind pose, up to four joints per vertex (indices into the skin's tree, [`SkinRig`]) with
//! their weights, the material's base colour per vertex, and triangle indices; and per tree
//! node the inverse bind matrix that linear blend skinning multiplies by.

use glam::{DMat4, Vec3};

use super::{GltfAsset, GltfReadError, SkinRig};

/// The meshes bound to one skin, merged (f32: for rendering).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinnedMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    /// Per vertex, four indices into [`SkinRig::nodes`].
    pub joints: Vec<[u16; 4]>,
    /// Per vertex, the four weights (summing to 1).
    pub weights: Vec<[f32; 4]>,
    /// Per vertex, the material's base colour (gamma-space RGBA; a neutral grey without one).
    pub colors: Vec<[f32; 4]>,
    pub indices: Vec<u32>,
    /// Per tree node, its inverse bind matrix (the identity for a node that is not a joint).
    pub inverse_bind: Vec<DMat4>,
}

/// The colour of a mesh without a material.
const NEUTRAL: [f32; 4] = [0.72, 0.72, 0.74, 1.0];

impl GltfAsset {
    /// The triangle meshes bound to `rig`'s skin; `None` where no mesh uses that skin.
    pub fn skinned_mesh(&self, rig: &SkinRig) -> Result<Option<SkinnedMesh>, GltfReadError> {
        let doc = &self.document;
        let skin = doc
            .skins()
            .nth(rig.skin)
            .ok_or_else(|| self.content("the skin", "it is missing"))?;
        let of_node = |n: usize| rig.nodes.iter().position(|r| r.node == n);
        let skin_joints: Vec<Option<usize>> = skin.joints().map(|j| of_node(j.index())).collect();
        let mut out = SkinnedMesh {
            inverse_bind: vec![DMat4::IDENTITY; rig.nodes.len()],
            ..SkinnedMesh::default()
        };
        let bin = |_: gltf::Buffer| Some(self.bin.as_slice());
        if let Some(ibms) = skin.reader(bin).read_inverse_bind_matrices() {
            for (k, m) in ibms.enumerate() {
                if let Some(Some(i)) = skin_joints.get(k) {
                    out.inverse_bind[*i] = DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from)));
                }
            }
        }
        let bound = doc
            .nodes()
            .filter(|n| n.skin().is_some_and(|s| s.index() == rig.skin));
        for node in bound {
            let Some(mesh) = node.mesh() else { continue };
            for primitive in mesh.primitives() {
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let reader = primitive.reader(bin);
                let Some(positions) = reader.read_positions() else {
                    continue;
                };
                let base = out.positions.len();
                out.positions.extend(positions);
                let count = out.positions.len() - base;
                let what = || format!("mesh `{}`", mesh.name().unwrap_or("unnamed"));
                let joints: Vec<[u16; 4]> =
                    reader
                        .read_joints(0)
                        .map(|j| j.into_u16().collect())
                        .ok_or_else(|| self.content(what(), "a skinned mesh without JOINTS_0"))?;
                let weights: Vec<[f32; 4]> = reader
                    .read_weights(0)
                    .map(|w| w.into_f32().collect())
                    .ok_or_else(|| self.content(what(), "a skinned mesh without WEIGHTS_0"))?;
                if joints.len() != count || weights.len() != count {
                    return Err(self.content(what(), "JOINTS_0 or WEIGHTS_0 of the wrong length"));
                }
                for (j, w) in joints.iter().zip(&weights) {
                    // A weighted slot must name a joint of the skin; an unweighted one is padding.
                    let mut mapped = [0u16; 4];
                    for ((m, &k), &weight) in mapped.iter_mut().zip(j).zip(w) {
                        match skin_joints.get(k as usize).copied().flatten() {
                            Some(i) => *m = i as u16,
                            None if weight > 0.0 => {
                                return Err(self.content(
                                    what(),
                                    format!("vertex weight on joint {k}, which the skin lacks"),
                                ));
                            }
                            None => {}
                        }
                    }
                    let sum: f32 = w.iter().sum();
                    let w = if sum > 1e-6 {
                        w.map(|x| x / sum)
                    } else {
                        [1.0, 0.0, 0.0, 0.0]
                    };
                    out.joints.push(mapped);
                    out.weights.push(w);
                }
                let indices: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..count as u32).collect(),
                };
                if indices.iter().any(|&i| i as usize >= count) {
                    return Err(self.content(what(), "an index past its vertices"));
                }
                out.indices.extend(indices.iter().map(|i| i + base as u32));
                match reader.read_normals() {
                    Some(n) => out.normals.extend(n),
                    None => out
                        .normals
                        .extend(smooth_normals(&out.positions[base..], &indices)),
                }
                let color = primitive
                    .material()
                    .pbr_metallic_roughness()
                    .base_color_factor();
                // glTF's factor is linear; the viewport's colours are gamma-space.
                let color = if primitive.material().index().is_some() {
                    let [r, g, b, a] = color.map(|c| c.clamp(0.0, 1.0));
                    [r.powf(1.0 / 2.2), g.powf(1.0 / 2.2), b.powf(1.0 / 2.2), a]
                } else {
                    NEUTRAL
                };
                out.colors.extend(std::iter::repeat_n(color, count));
            }
        }
        Ok((!out.positions.is_empty()).then_some(out))
    }
}

/// Per-vertex normals of a triangle list: the area-weighted sum of the faces around each vertex.
fn smooth_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| Vec3::from_array(positions[i as usize]));
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals
        .into_iter()
        .map(|n| n.normalize_or(Vec3::Y).to_array())
        .collect()
}
