//! The per-frame feature vector the models use (paper eq. 2): root translation (3), then one
//! unit quaternion (w, x, y, z) per joint in skeleton order, so D = 3 + 4 J.

use glam::{DQuat, DVec3};

use super::fk::forward_kinematics;
use super::skeleton::Skeleton;

/// D = 3 + 4 J.
pub fn dims(skeleton: &Skeleton) -> usize {
    3 + 4 * skeleton.num_joints()
}

/// J of feature rows of `d` dims.
pub fn joints_of_dims(d: usize) -> usize {
    d.saturating_sub(3) / 4
}

/// The indices of joint `j`'s quaternion (w, x, y, z) in a feature frame.
pub fn quat_range(j: usize) -> std::ops::Range<usize> {
    3 + 4 * j..7 + 4 * j
}

/// What feature dimension `i` is.
///
/// ```
/// use motion_atlas::motion::features::Feature;
/// assert_eq!(Feature::of(1), Feature::Root { axis: 1 });
/// assert_eq!(Feature::of(8), Feature::Quat { joint: 1, component: 1 });
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// The root translation's `axis` (x, y, z).
    Root { axis: usize },
    /// Component `component` (w, x, y, z) of joint `joint`'s quaternion.
    Quat { joint: usize, component: usize },
}

impl Feature {
    pub fn of(i: usize) -> Feature {
        if i < 3 {
            Feature::Root { axis: i }
        } else {
            Feature::Quat {
                joint: (i - 3) / 4,
                component: (i - 3) % 4,
            }
        }
    }

    /// Its group: 0 for the root translation, 1 + j for joint j's quaternion.
    pub fn group(self) -> usize {
        match self {
            Feature::Root { .. } => 0,
            Feature::Quat { joint, .. } => 1 + joint,
        }
    }

    /// The joint whose motion the feature drives (the root translation is joint 0's).
    pub fn joint(self) -> usize {
        match self {
            Feature::Root { .. } => 0,
            Feature::Quat { joint, .. } => joint,
        }
    }
}

/// Writes one frame's features.
pub fn write_frame(root: DVec3, rotations: &[DQuat], out: &mut [f64]) {
    out[..3].copy_from_slice(&root.to_array());
    for (j, q) in rotations.iter().enumerate() {
        out[quat_range(j)].copy_from_slice(&[q.w, q.x, q.y, q.z]);
    }
}

/// The quaternion of joint `j` in a feature frame (not normalized).
pub fn quat(frame: &[f64], j: usize) -> DQuat {
    let q = &frame[quat_range(j)];
    DQuat::from_xyzw(q[1], q[2], q[3], q[0])
}

/// Joint positions of one feature frame; quaternions are normalized first (a reconstruction
/// or a sample is not exactly unit length).
pub fn frame_positions(skeleton: &Skeleton, frame: &[f64], out: &mut [DVec3]) {
    let nj = skeleton.num_joints();
    // Local and world rotations on the stack for common rigs; the heap only for big ones.
    let mut stack = [DQuat::IDENTITY; 128];
    let mut heap;
    let buffers: &mut [DQuat] = if 2 * nj <= stack.len() {
        &mut stack[..2 * nj]
    } else {
        heap = vec![DQuat::IDENTITY; 2 * nj];
        &mut heap
    };
    let (local, world) = buffers.split_at_mut(nj);
    for (j, q) in local.iter_mut().enumerate() {
        *q = quat(frame, j);
    }
    let root = DVec3::new(frame[0], frame[1], frame[2]);
    forward_kinematics(skeleton, root, local, |_| None, out, world);
}

/// A take from feature frames (frames × D): the root translation and joint rotations as
/// they are (root at wherever the features put it).
pub fn take_from_features(skeleton: &Skeleton, frame_time: f64, features: &[f64]) -> super::Take {
    let d = dims(skeleton);
    let nj = skeleton.num_joints();
    let frames = features.len() / d;
    let mut root = Vec::with_capacity(frames);
    let mut rotations = Vec::with_capacity(frames * nj);
    for row in features.chunks_exact(d) {
        root.push(DVec3::new(row[0], row[1], row[2]));
        rotations.extend((0..nj).map(|j| quat(row, j)));
    }
    super::Take {
        skeleton: skeleton.clone(),
        frame_time,
        root_translation: root,
        rotations,
        varying: Vec::new(),
    }
}

/// Joint positions of all T frames of a clip (T × D row-major) → T × J.
pub fn clip_positions(skeleton: &Skeleton, clip: &[f64], frames: usize) -> Vec<DVec3> {
    let d = dims(skeleton);
    let nj = skeleton.num_joints();
    let mut out = vec![DVec3::ZERO; frames * nj];
    for t in 0..frames {
        frame_positions(
            skeleton,
            &clip[t * d..(t + 1) * d],
            &mut out[t * nj..(t + 1) * nj],
        );
    }
    out
}
