//! Euler angles ↔ quaternions with BVH semantics.
//!
//! BVH rotations are *intrinsic* and applied in the order the channels are listed: for
//! `Zrotation Xrotation Yrotation` the local rotation is `Rz · Rx · Ry`, and a vector in the
//! joint's frame maps to the parent's frame as `v_parent = Rz · Rx · Ry · v`.

use glam::{DQuat, DVec3};

use crate::bvh::Channel;

/// The order of three rotation channels, e.g. `ZXY` for `Zrotation Xrotation Yrotation`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RotationOrder {
    XYZ,
    XZY,
    YXZ,
    YZX,
    ZXY,
    ZYX,
}

impl RotationOrder {
    /// The three rotation channels in order.
    pub fn channels(self) -> [Channel; 3] {
        use Channel::{Xrotation as X, Yrotation as Y, Zrotation as Z};
        match self {
            RotationOrder::XYZ => [X, Y, Z],
            RotationOrder::XZY => [X, Z, Y],
            RotationOrder::YXZ => [Y, X, Z],
            RotationOrder::YZX => [Y, Z, X],
            RotationOrder::ZXY => [Z, X, Y],
            RotationOrder::ZYX => [Z, Y, X],
        }
    }

    fn glam(self) -> glam::EulerRot {
        match self {
            RotationOrder::XYZ => glam::EulerRot::XYZ,
            RotationOrder::XZY => glam::EulerRot::XZY,
            RotationOrder::YXZ => glam::EulerRot::YXZ,
            RotationOrder::YZX => glam::EulerRot::YZX,
            RotationOrder::ZXY => glam::EulerRot::ZXY,
            RotationOrder::ZYX => glam::EulerRot::ZYX,
        }
    }
}

/// The rotation about one axis by `degrees`.
pub fn axis_rotation(axis: usize, degrees: f64) -> DQuat {
    let r = degrees.to_radians();
    match axis {
        0 => DQuat::from_rotation_x(r),
        1 => DQuat::from_rotation_y(r),
        _ => DQuat::from_rotation_z(r),
    }
}

/// Composes rotation channels in listed order (any number, any order, repeats allowed).
pub fn euler_to_quat(channels: impl IntoIterator<Item = (Channel, f64)>) -> DQuat {
    channels
        .into_iter()
        .filter(|(c, _)| c.is_rotation())
        .fold(DQuat::IDENTITY, |q, (c, deg)| {
            q * axis_rotation(c.axis(), deg)
        })
}

/// Decomposes a unit quaternion into three angles in degrees for `order` (intrinsic, listed
/// order), such that `euler_to_quat(order.channels() zip angles) == ±q`.
pub fn quat_to_euler(q: DQuat, order: RotationOrder) -> DVec3 {
    let (a, b, c) = q.normalize().to_euler(order.glam());
    DVec3::new(a.to_degrees(), b.to_degrees(), c.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip_all_orders() {
        let orders = [
            RotationOrder::XYZ,
            RotationOrder::XZY,
            RotationOrder::YXZ,
            RotationOrder::YZX,
            RotationOrder::ZXY,
            RotationOrder::ZYX,
        ];
        let angles = [
            (10.0, -35.0, 170.0),
            (-120.0, 80.0, 5.0),
            (0.5, -0.25, 45.0),
        ];
        for order in orders {
            for &(a, b, c) in &angles {
                let [c0, c1, c2] = order.channels();
                let q = euler_to_quat([(c0, a), (c1, b), (c2, c)]);
                let e = quat_to_euler(q, order);
                let q2 = euler_to_quat([(c0, e.x), (c1, e.y), (c2, e.z)]);
                assert!(q.dot(q2).abs() > 1.0 - 1e-12, "{order:?} {a} {b} {c}");
            }
        }
    }

    #[test]
    fn intrinsic_order_is_listed_order() {
        // Zrotation 90 then Xrotation 90: X axis of the child maps to Rz(Rx(x)) = Rz(x) = +Y.
        let q = euler_to_quat([(Channel::Zrotation, 90.0), (Channel::Xrotation, 90.0)]);
        let v = q * DVec3::Y;
        // Rx(90) takes +Y to +Z; Rz(90) leaves +Z alone.
        assert!((v - DVec3::Z).length() < 1e-12, "{v}");
    }
}
