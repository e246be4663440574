//! Root normalization: a clip starts on the origin of the floor plane, facing the canonical
//! direction; only a rotation about the up axis and a floor-plane translation are removed, and
//! both are kept so the clip can be put back.

use glam::{DQuat, DVec3};

use super::fk::forward_kinematics;
use super::names::{Side, find_upper_leg};
use super::skeleton::Skeleton;
use super::units::UpAxis;

/// The transform removed by normalization: `normalized = rotation · (p − offset)`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Placement {
    /// A rotation about the up axis.
    pub rotation: DQuat,
    /// A point on the floor plane (the root's ground projection at the first frame).
    pub offset: DVec3,
}

impl Placement {
    pub fn identity() -> Placement {
        Placement {
            rotation: DQuat::IDENTITY,
            offset: DVec3::ZERO,
        }
    }

    /// Puts a normalized root translation and rotation back where the clip was captured.
    pub fn restore(&self, root: DVec3, rotation: DQuat) -> (DVec3, DQuat) {
        let inv = self.rotation.inverse();
        (inv * root + self.offset, inv * rotation)
    }
}

/// The canonical facing direction on the floor: +Z for Y-up, +Y for Z-up, +Z for X-up.
pub fn canonical_forward(up: UpAxis) -> DVec3 {
    match up {
        UpAxis::Y | UpAxis::X => DVec3::Z,
        UpAxis::Z => DVec3::Y,
    }
}

/// The facing direction of a pose on the floor plane: perpendicular to the line from the
/// right to the left upper leg (`forward = left × up`); without such joints, the root
/// rotation applied to the canonical forward vector.
pub fn heading(skeleton: &Skeleton, positions: &[DVec3], root_rotation: DQuat) -> DVec3 {
    let up = skeleton.up.vector();
    let flat = |v: DVec3| skeleton.up.on_ground(v);
    let legs = (
        find_upper_leg(skeleton, Side::Left),
        find_upper_leg(skeleton, Side::Right),
    );
    if let (Some(l), Some(r)) = legs {
        let f = flat((positions[l] - positions[r]).cross(up));
        if f.length() > 1e-9 * skeleton.height.max(1.0) {
            return f.normalize();
        }
    }
    let f = flat(root_rotation * canonical_forward(skeleton.up));
    if f.length() > 1e-12 {
        f.normalize()
    } else {
        canonical_forward(skeleton.up)
    }
}

/// Normalizes a clip in place (root translation per frame, rotations T × J) and returns the
/// removed transform.
pub fn normalize_root(
    skeleton: &Skeleton,
    root: &mut [DVec3],
    rotations: &mut [DQuat],
) -> Placement {
    let nj = skeleton.num_joints();
    if root.is_empty() {
        return Placement::identity();
    }
    let up = skeleton.up.vector();
    let mut positions = vec![DVec3::ZERO; nj];
    let mut world = vec![DQuat::IDENTITY; nj];
    forward_kinematics(
        skeleton,
        root[0],
        &rotations[..nj],
        |_| None,
        &mut positions,
        &mut world,
    );
    let h = heading(skeleton, &positions, rotations[0]);
    let target = canonical_forward(skeleton.up);
    // Signed angle about `up` from h to target.
    let angle = h.cross(target).dot(up).atan2(h.dot(target));
    let rotation = DQuat::from_axis_angle(up, angle);
    let offset = skeleton.up.on_ground(root[0]);
    for (f, t) in root.iter_mut().enumerate() {
        *t = rotation * (*t - offset);
        rotations[f * nj] = rotation * rotations[f * nj];
    }
    Placement { rotation, offset }
}
