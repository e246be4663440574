//! The skeleton of a glTF skin: its joints as a tree of nodes (with any node between two
//! joints), each node's own transform, and the transform of the nodes above the tree (the
//! armature object's: often a scale of 0.01 or a turn to Y-up).

use std::collections::BTreeSet;

use glam::{DMat4, DQuat, DVec3};

use super::{GltfAsset, GltfReadError};

/// A transform with one scale factor: what a skeleton's bones can carry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    pub translation: DVec3,
    pub rotation: DQuat,
    pub scale: f64,
}

impl Similarity {
    pub const IDENTITY: Similarity = Similarity {
        translation: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
        scale: 1.0,
    };

    /// `self` followed by `inner` (a child's transform in `self`'s frame).
    pub fn then(&self, inner: &Similarity) -> Similarity {
        Similarity {
            translation: self.apply(inner.translation),
            rotation: (self.rotation * inner.rotation).normalize(),
            scale: self.scale * inner.scale,
        }
    }

    /// A point of the inner frame in the outer frame.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.translation + self.rotation * (p * self.scale)
    }

    /// A point of the outer frame in the inner frame.
    pub fn unapply(&self, p: DVec3) -> DVec3 {
        self.rotation.inverse() * (p - self.translation) / self.scale
    }

    pub fn to_mat4(self) -> DMat4 {
        DMat4::from_scale_rotation_translation(
            DVec3::splat(self.scale),
            self.rotation,
            self.translation,
        )
    }
}

/// One node of a skin's tree.
#[derive(Clone, Debug, PartialEq)]
pub struct RigNode {
    /// The glTF node index.
    pub node: usize,
    /// The node's name (`node12` when it has none; made unique with `#index` where two share one).
    pub name: String,
    /// The parent, an index into [`SkinRig::nodes`]; `None` for the top joint.
    pub parent: Option<usize>,
    /// The node's own transform (translation, rotation, scale).
    pub local: Similarity,
    /// True for the skin's joints; false for a node between two joints.
    pub joint: bool,
}

/// The skeleton of the skin with the most joints.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinRig {
    /// The skin's index and name.
    pub skin: usize,
    pub name: String,
    /// The tree's nodes, each after its parent.
    pub nodes: Vec<RigNode>,
    /// The world transform of the top joint's parent (identity when it is a scene root).
    pub armature: Similarity,
    /// What a user should know about how the skeleton was read (several skins; a rest pose
    /// that the inverse bind matrices disagree with).
    pub notes: Vec<String>,
}

impl SkinRig {
    /// Each node's world transform at rest.
    pub fn world(&self) -> Vec<Similarity> {
        let mut out: Vec<Similarity> = Vec::with_capacity(self.nodes.len());
        for n in &self.nodes {
            let above = n.parent.map_or(self.armature, |p| out[p]);
            out.push(above.then(&n.local));
        }
        out
    }
}

/// A node's transform, refused where its scale is not uniform.
fn similarity(asset: &GltfAsset, node: &gltf::Node) -> Result<Similarity, GltfReadError> {
    let (t, r, s) = node.transform().decomposed();
    let s = DVec3::from_array(s.map(f64::from));
    let largest = s.abs().max_element();
    if !(s.is_finite() && largest > 1e-9) {
        return Err(asset.content(
            format!("node `{}`", node_name(node)),
            format!(
                "a scale of ({}, {}, {}): a skeleton needs a positive one",
                s.x, s.y, s.z
            ),
        ));
    }
    if (s.x - s.y).abs() > 1e-4 * largest || (s.y - s.z).abs() > 1e-4 * largest {
        return Err(asset.content(
            format!("node `{}`", node_name(node)),
            format!(
                "a non-uniform scale ({:.4}, {:.4}, {:.4}), which a skeleton's bones cannot carry; \
                 apply the scale in the modelling tool first",
                s.x, s.y, s.z
            ),
        ));
    }
    Ok(Similarity {
        translation: DVec3::from_array(t.map(f64::from)),
        rotation: DQuat::from_array(r.map(f64::from)).normalize(),
        scale: s.x,
    })
}

fn node_name(node: &gltf::Node) -> String {
    node.name()
        .map_or_else(|| format!("node{}", node.index()), str::to_string)
}

impl GltfAsset {
    /// The skeleton of the skin with the most joints (a note says so where there are several).
    pub fn skin_rig(&self) -> Result<SkinRig, GltfReadError> {
        let doc = &self.document;
        let skins: Vec<gltf::Skin> = doc.skins().collect();
        let skin = skins
            .iter()
            .max_by_key(|s| (s.joints().count(), std::cmp::Reverse(s.index())))
            .ok_or_else(|| GltfReadError::NoSkin {
                path: self.path.clone(),
            })?;
        let skin_name = skin
            .name()
            .map_or_else(|| format!("skin{}", skin.index()), str::to_string);
        let bad = |detail: String| GltfReadError::Skin {
            path: self.path.clone(),
            skin: skin_name.clone(),
            detail,
        };
        let mut notes = Vec::new();
        if skins.len() > 1 {
            notes.push(format!(
                "the file has {} skins; the one with the most joints (`{skin_name}`, {} joints) is \
                 used",
                skins.len(),
                skin.joints().count()
            ));
        }
        let nodes: Vec<gltf::Node> = doc.nodes().collect();
        let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
        for n in &nodes {
            for c in n.children() {
                if parent[c.index()].is_some_and(|p| p != n.index()) {
                    return Err(bad(format!(
                        "node `{}` has two parents, so the nodes are not a tree",
                        node_name(&c)
                    )));
                }
                parent[c.index()] = Some(n.index());
            }
        }
        let joints: BTreeSet<usize> = skin.joints().map(|j| j.index()).collect();
        if joints.is_empty() {
            return Err(bad("it has no joints".into()));
        }
        // Each joint's nearest joint above it, and the nodes on the way there.
        let mut kept = joints.clone();
        let mut tops = Vec::new();
        for &j in &joints {
            let mut path = Vec::new();
            let mut a = parent[j];
            let mut found = false;
            while let Some(p) = a {
                if path.len() > nodes.len() {
                    return Err(bad("its nodes form a cycle".into()));
                }
                if joints.contains(&p) {
                    found = true;
                    break;
                }
                path.push(p);
                a = parent[p];
            }
            if found {
                kept.extend(path);
            } else {
                tops.push(j);
            }
        }
        if tops.len() != 1 {
            let names: Vec<String> = tops.iter().take(6).map(|&j| node_name(&nodes[j])).collect();
            return Err(bad(format!(
                "its joints are not one tree: {} joints have no joint above them ({}); parent \
                 them under one root bone",
                tops.len(),
                names.join(", ")
            )));
        }
        let top = tops[0];
        let mut armature = Similarity::IDENTITY;
        let mut above = Vec::new();
        let mut a = parent[top];
        while let Some(p) = a {
            above.push(p);
            a = parent[p];
        }
        for &p in above.iter().rev() {
            armature = armature.then(&similarity(self, &nodes[p])?);
        }
        // The tree, parents first.
        let mut rig_nodes: Vec<RigNode> = Vec::new();
        let mut stack = vec![(top, None)];
        let mut names = BTreeSet::new();
        while let Some((n, up)) = stack.pop() {
            let node = &nodes[n];
            let mut name = node_name(node);
            if !names.insert(name.clone()) {
                name = format!("{name}#{n}");
                names.insert(name.clone());
            }
            rig_nodes.push(RigNode {
                node: n,
                name,
                parent: up,
                local: similarity(self, node)?,
                joint: joints.contains(&n),
            });
            let me = rig_nodes.len() - 1;
            let children: Vec<usize> = node
                .children()
                .map(|c| c.index())
                .filter(|c| kept.contains(c))
                .collect();
            stack.extend(children.into_iter().rev().map(|c| (c, Some(me))));
        }
        let mut rig = SkinRig {
            skin: skin.index(),
            name: skin_name,
            nodes: rig_nodes,
            armature,
            notes,
        };
        if let Some(note) = self.bind_disagreement(skin, &rig) {
            rig.notes.push(note);
        }
        Ok(rig)
    }

    /// Where the nodes' rest pose is not the one the inverse bind matrices bound the mesh in:
    /// how far apart they are (every joint's world transform times its inverse bind matrix is
    /// the same matrix when they agree).
    fn bind_disagreement(&self, skin: &gltf::Skin, rig: &SkinRig) -> Option<String> {
        let reader = skin.reader(|_| Some(self.bin.as_slice()));
        let ibms: Vec<DMat4> = reader
            .read_inverse_bind_matrices()?
            .map(|m| DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from))))
            .collect();
        let world = rig.world();
        let of_node = |n: usize| rig.nodes.iter().position(|r| r.node == n);
        let products: Vec<(String, DMat4)> = skin
            .joints()
            .zip(&ibms)
            .filter_map(|(j, ibm)| {
                let i = of_node(j.index())?;
                Some((rig.nodes[i].name.clone(), world[i].to_mat4() * *ibm))
            })
            .collect();
        let (_, first) = products.first()?;
        let scale = first.x_axis.truncate().length().max(1e-12);
        // Per joint: how far (metres, degrees) its product is from the first joint's.
        let apart: Vec<(f64, f64, &String)> = products
            .iter()
            .map(|(name, m)| {
                let d = (m.w_axis.truncate() - first.w_axis.truncate()).length() / scale;
                let a = (m.x_axis.truncate() - first.x_axis.truncate())
                    .length()
                    .max((m.y_axis.truncate() - first.y_axis.truncate()).length())
                    / scale;
                (d, a.to_degrees(), name)
            })
            .collect();
        let score = |(d, a, _): &(f64, f64, &String)| d * 100.0 + a;
        let top = apart.iter().map(score).fold(0.0, f64::max);
        // Named at the highest joint where it is largest (the children of a moved joint move
        // with it): the nodes are in tree order, parents first.
        let at = rig.nodes.iter().find_map(|n| {
            apart
                .iter()
                .find(|x| x.2 == &n.name && score(x) >= top - 1e-3)
        })?;
        let worst = (at.0, at.1, at.2.clone());
        (worst.0 * 100.0 > 0.1 || worst.1 > 0.5).then(|| {
            format!(
                "the nodes' rest pose differs from the one the skin's inverse bind matrices bound \
                 the mesh in (by up to {:.1} cm and {:.1}° at `{}`): the nodes' transforms are used \
                 as the rest pose",
                worst.0 * 100.0,
                worst.1,
                worst.2
            )
        })
    }
}
