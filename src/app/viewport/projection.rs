//! Screen ↔ world: projecting points, unprojecting the pointer onto planes, distances on
//! screen, and the grid spacing.

use egui::{Pos2, Rect};
use glam::DVec3;

/// Distance from `p` to the segment `a`–`b` on screen.
pub(super) fn distance_to_segment(p: Pos2, a: Pos2, b: Pos2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_sq().max(1e-9)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// The point under `at` (screen) on the plane through `point` with `normal`, seen from the
/// camera at `eye`.
pub(super) fn unproject_on(
    view_proj: glam::DMat4,
    rect: Rect,
    at: Pos2,
    eye: DVec3,
    point: DVec3,
    normal: DVec3,
) -> Option<DVec3> {
    let x = 2.0 * ((at.x - rect.left()) / rect.width()) as f64 - 1.0;
    let y = 1.0 - 2.0 * ((at.y - rect.top()) / rect.height()) as f64;
    let far = view_proj.inverse().project_point3(DVec3::new(x, y, 1.0));
    let dir = (far - eye).normalize_or_zero();
    let denom = dir.dot(normal);
    if denom.abs() < 1e-9 {
        return None;
    }
    let t = (point - eye).dot(normal) / denom;
    (t > 0.0).then(|| eye + dir * t)
}

/// The point under `at` on the plane through `anchor` facing the camera at `eye`.
pub(super) fn unproject_on_plane(
    view_proj: glam::DMat4,
    rect: Rect,
    at: Pos2,
    anchor: DVec3,
    eye: DVec3,
) -> Option<DVec3> {
    unproject_on(
        view_proj,
        rect,
        at,
        eye,
        anchor,
        (anchor - eye).normalize_or_zero(),
    )
}

/// The screen position of a world point.
pub(super) fn project(view_proj: glam::DMat4, rect: Rect, p: DVec3) -> Option<Pos2> {
    let c = view_proj * p.extend(1.0);
    if c.w <= 1e-9 {
        return None;
    }
    let (x, y) = (c.x / c.w, c.y / c.w);
    Some(Pos2::new(
        rect.left() + (x as f32 + 1.0) * 0.5 * rect.width(),
        rect.top() + (1.0 - y as f32) * 0.5 * rect.height(),
    ))
}

/// Grid spacing: 50 cm where the units are known, else a quarter of the height.
pub fn grid_spacing(sk: &crate::motion::Skeleton) -> f64 {
    sk.units
        .cm_per_unit()
        .map_or(sk.height.max(1e-6) / 4.0, |c| 50.0 / c)
}
