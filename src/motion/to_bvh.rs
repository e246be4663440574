//! A [`Take`] (quaternions) back to a [`Bvh`] with one rotation order for every joint.

use crate::bvh::{Bvh, BvhNode, Channel, NodeKind};

use super::rotation::{RotationOrder, quat_to_euler};
use super::skeleton::Take;

impl Take {
    /// Builds BVH channel data from the quaternions. Every joint gets the rotation channels of
    /// `order` (the writer's choice is this one order for all joints; `ZXY` is the common
    /// default); the root and joints with varying translations also get
    /// `Xposition Yposition Zposition` first.
    pub fn to_bvh(&self, order: RotationOrder) -> Bvh {
        let sk = &self.skeleton;
        let positions = [Channel::Xposition, Channel::Yposition, Channel::Zposition];
        let varying_of = |j: usize| self.varying.iter().find(|v| v.joint == j);
        let mut nodes = Vec::with_capacity(sk.joints.len() + sk.end_sites.len());
        let mut node_of_joint = vec![0usize; sk.joints.len()];
        let mut num_channels = 0;
        // Children must follow their parents and End Sites their joints: emit in joint order,
        // each joint's End Sites right after it, which keeps file order valid.
        for (j, joint) in sk.joints.iter().enumerate() {
            let mut channels = Vec::with_capacity(6);
            if joint.parent.is_none() || varying_of(j).is_some() {
                channels.extend(positions);
            }
            channels.extend(order.channels());
            node_of_joint[j] = nodes.len();
            nodes.push(BvhNode {
                name: joint.name.clone(),
                kind: if joint.parent.is_none() {
                    NodeKind::Root
                } else {
                    NodeKind::Joint
                },
                parent: joint.parent.map(|p| node_of_joint[p]),
                offset: joint.bone.to_array(),
                first_channel: num_channels,
                channels,
                line: 0,
            });
            num_channels += nodes.last().map_or(0, |n| n.channels.len());
            for e in sk.end_sites.iter().filter(|e| e.parent == j) {
                nodes.push(BvhNode {
                    name: e.name.clone(),
                    kind: NodeKind::EndSite,
                    parent: Some(node_of_joint[j]),
                    offset: e.offset.to_array(),
                    channels: Vec::new(),
                    first_channel: num_channels,
                    line: 0,
                });
            }
        }
        let frames = self.num_frames();
        let mut values = Vec::with_capacity(frames * num_channels);
        for f in 0..frames {
            for (j, q) in self.frame_rotations(f).iter().enumerate() {
                if j == 0 {
                    values.extend(self.root_translation[f].to_array());
                } else if let Some(v) = varying_of(j) {
                    values.extend(v.values[f].to_array());
                }
                values.extend(quat_to_euler(*q, order).to_array());
            }
        }
        Bvh {
            nodes,
            frame_time: self.frame_time,
            num_channels,
            frames,
            values,
        }
    }
}
