//! [`Take::from_bvh`]: a parsed BVH file turned into a [`Take`], with its up axis, height and
//! units guessed from the poses.

use glam::DVec3;

use super::fk::Pose;
use super::skeleton::{EndSite, Joint, MotionError, Skeleton, Take, VaryingTranslation};
use super::units::{Units, UpAxis};
use crate::bvh::{Bvh, NodeKind};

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
}

/// Guesses the up axis and the standing height from up to 16 evenly spaced frames.
///
/// Up axis: the dominant axis of the vector from the feet (joints named foot/ankle/toe) to the
/// head (a joint named head); without such names, the axis with the largest mean extent of the
/// joint cloud. Height: the largest extent along the up axis over the sampled frames.
pub fn detect_up_axis_and_height(take: &Take) -> (UpAxis, f64) {
    let frames = take.num_frames();
    if frames == 0 || take.skeleton.joints.is_empty() {
        return (UpAxis::Y, 0.0);
    }
    let lower: Vec<String> = take
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.to_ascii_lowercase())
        .collect();
    let head = lower.iter().position(|n| n.contains("head"));
    let feet: Vec<usize> = lower
        .iter()
        .enumerate()
        .filter(|(_, n)| n.contains("foot") || n.contains("ankle") || n.contains("toe"))
        .map(|(i, _)| i)
        .collect();
    let samples = frames.min(16);
    let mut pose = Pose::new(&take.skeleton);
    let mut head_minus_feet = DVec3::ZERO;
    let mut mean_extent = DVec3::ZERO;
    let mut extents = Vec::with_capacity(samples);
    for s in 0..samples {
        let f = s * (frames - 1) / samples.max(2).saturating_sub(1).max(1);
        let f = f.min(frames - 1);
        pose.compute(take, f);
        let mut cloud = pose.positions.clone();
        cloud.extend(pose.end_site_positions(&take.skeleton));
        let lo = cloud
            .iter()
            .fold(DVec3::splat(f64::INFINITY), |a, b| a.min(*b));
        let hi = cloud
            .iter()
            .fold(DVec3::splat(f64::NEG_INFINITY), |a, b| a.max(*b));
        extents.push(hi - lo);
        mean_extent += hi - lo;
        if let (Some(h), false) = (head, feet.is_empty()) {
            let foot_mean =
                feet.iter().map(|&i| pose.positions[i]).sum::<DVec3>() / feet.len() as f64;
            head_minus_feet += pose.positions[h] - foot_mean;
        }
    }
    let axis_of = |v: DVec3| {
        let a = v.abs();
        if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        }
    };
    let up = if head_minus_feet.length() > 0.0 {
        axis_of(head_minus_feet)
    } else if mean_extent.max_element() > 0.0 {
        axis_of(mean_extent)
    } else {
        1 // a single point (a rigid object's root): keep the BVH convention, Y up
    };
    let height = extents.iter().map(|e| e[up]).fold(0.0, f64::max);
    (UpAxis::from_index(up), height)
}
