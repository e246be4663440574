//! What the viewport shows, computed from the app state when it changes (not every frame):
//! skeleton actors with positions per frame, optional per-joint errors, and the line list
//! for one instant.

use egui::Color32;
use glam::DVec3;

use super::viewport::lines::LineVertex;
use crate::motion::{Skeleton, features};

/// A skeleton animation to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Actor {
    pub label: String,
    pub frames: usize,
    /// frames × joints world positions.
    pub positions: Vec<DVec3>,
    pub color: Color32,
    /// frames × joints error of each joint (file units), for colouring by error.
    pub joint_error: Option<Vec<f64>>,
    /// Added to every position (side-by-side layouts).
    pub offset: DVec3,
}

impl Actor {
    /// An actor from feature frames (frames × D).
    pub fn from_features(
        skeleton: &Skeleton,
        label: String,
        feature_frames: &[f64],
        color: Color32,
    ) -> Actor {
        let d = features::dims(skeleton);
        let frames = feature_frames.len() / d;
        Actor {
            label,
            frames,
            positions: features::clip_positions(skeleton, feature_frames, frames),
            color,
            joint_error: None,
            offset: DVec3::ZERO,
        }
    }

    /// An actor from a take's forward kinematics.
    pub fn from_take(take: &crate::motion::Take, label: String, color: Color32) -> Actor {
        let mut pose = crate::motion::Pose::new(&take.skeleton);
        let mut positions = Vec::with_capacity(take.num_frames() * take.skeleton.num_joints());
        for f in 0..take.num_frames() {
            pose.compute(take, f);
            positions.extend_from_slice(&pose.positions);
        }
        Actor {
            label,
            frames: take.num_frames(),
            positions,
            color,
            joint_error: None,
            offset: DVec3::ZERO,
        }
    }

    /// Positions at a fraction 0..=1 of the clip (linear between frames).
    pub fn pose_at(&self, fraction: f64, joints: usize, out: &mut Vec<DVec3>) {
        out.clear();
        if self.frames == 0 {
            return;
        }
        let x = fraction.clamp(0.0, 1.0) * (self.frames - 1) as f64;
        let (a, t) = (x.floor() as usize, x.fract());
        let b = (a + 1).min(self.frames - 1);
        for j in 0..joints {
            let p = self.positions[a * joints + j].lerp(self.positions[b * joints + j], t);
            out.push(p + self.offset);
        }
    }

    /// Per-joint error at a fraction of the clip (nearest frame).
    pub fn error_at(&self, fraction: f64, joints: usize) -> Option<&[f64]> {
        let e = self.joint_error.as_ref()?;
        let f = (fraction.clamp(0.0, 1.0) * (self.frames.max(1) - 1) as f64).round() as usize;
        Some(&e[f * joints..(f + 1) * joints])
    }
}

/// Everything the viewport draws.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    pub skeleton: Option<Skeleton>,
    pub actors: Vec<Actor>,
    /// Error that maps to the hottest colour (file units).
    pub max_error: f64,
    /// A walk's ground waypoints (drawn as a polyline with marks).
    pub path: Vec<DVec3>,
    /// A walk's footprints: the pinned ground positions of its locked contacts.
    pub footprints: Vec<DVec3>,
}

/// Distinct actor colours.
pub const ACTOR_COLORS: [Color32; 8] = [
    Color32::from_rgb(90, 170, 255),
    Color32::from_rgb(255, 160, 60),
    Color32::from_rgb(110, 220, 120),
    Color32::from_rgb(240, 90, 110),
    Color32::from_rgb(190, 140, 255),
    Color32::from_rgb(240, 220, 90),
    Color32::from_rgb(90, 220, 220),
    Color32::from_rgb(230, 130, 200),
];

/// Blue (0) → green → red (`max`) for an error value.
pub fn error_color(e: f64, max: f64) -> Color32 {
    let t = if max > 0.0 {
        (e / max).clamp(0.0, 1.0)
    } else {
        0.0
    } as f32;
    let (r, g, b) = if t < 0.5 {
        let s = t * 2.0;
        (0.1, 0.4 + 0.5 * s, 1.0 - 0.8 * s)
    } else {
        let s = (t - 0.5) * 2.0;
        (0.1 + 0.9 * s, 0.9 - 0.7 * s, 0.2)
    };
    Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

fn rgba(c: Color32, alpha: f32) -> [f32; 4] {
    let [r, g, b, _] = c.to_normalized_gamma_f32();
    [r, g, b, alpha]
}

/// Ground grid, axes, and every actor's bones at `fraction`, as a line list.
pub fn build_lines(
    scene: &Scene,
    fraction: f64,
    grid_spacing: f64,
    grid_centre: DVec3,
    out: &mut Vec<LineVertex>,
) {
    out.clear();
    let Some(sk) = &scene.skeleton else {
        return;
    };
    let up = sk.up.vector();
    let (a, b) = if up.y.abs() > 0.5 {
        (DVec3::X, DVec3::Z)
    } else if up.z.abs() > 0.5 {
        (DVec3::X, DVec3::Y)
    } else {
        (DVec3::Y, DVec3::Z)
    };
    let line = |p: DVec3, q: DVec3, c: [f32; 4], out: &mut Vec<LineVertex>| {
        out.push(LineVertex {
            position: p.as_vec3().to_array(),
            color: c,
        });
        out.push(LineVertex {
            position: q.as_vec3().to_array(),
            color: c,
        });
    };
    // Grid snapped to its spacing around the centre, so it does not swim when following.
    let n = 12i32;
    let s = grid_spacing.max(1e-9);
    let ca = (grid_centre.dot(a) / s).round() * s;
    let cb = (grid_centre.dot(b) / s).round() * s;
    let half = n as f64 * s;
    let grey = [0.5, 0.5, 0.5, 0.35];
    for i in -n..=n {
        let o = i as f64 * s;
        line(
            a * (ca + o) + b * (cb - half),
            a * (ca + o) + b * (cb + half),
            grey,
            out,
        );
        line(
            a * (ca - half) + b * (cb + o),
            a * (ca + half) + b * (cb + o),
            grey,
            out,
        );
    }
    // Axes at the origin.
    for (axis, c) in [
        (DVec3::X, [0.9, 0.2, 0.2, 1.0]),
        (DVec3::Y, [0.2, 0.9, 0.2, 1.0]),
        (DVec3::Z, [0.2, 0.4, 1.0, 1.0]),
    ] {
        line(DVec3::ZERO, axis * 2.0 * s, c, out);
    }
    // The walk's path and footprints on the ground.
    let path_color = [1.0, 0.85, 0.3, 1.0];
    let mark = 0.03 * sk.height.max(1e-9);
    for w in scene.path.windows(2) {
        line(w[0], w[1], path_color, out);
    }
    for p in &scene.path {
        line(*p - a * mark, *p + a * mark, path_color, out);
        line(*p - b * mark, *p + b * mark, path_color, out);
    }
    let foot = [0.55, 0.9, 1.0, 0.9];
    for p in &scene.footprints {
        let (u, v) = (a * 0.6 * mark, b * 0.6 * mark);
        line(*p - u - v, *p + u - v, foot, out);
        line(*p + u - v, *p + u + v, foot, out);
        line(*p + u + v, *p - u + v, foot, out);
        line(*p - u + v, *p - u - v, foot, out);
    }
    let nj = sk.num_joints();
    let mut pose = Vec::with_capacity(nj);
    for actor in &scene.actors {
        actor.pose_at(fraction, nj, &mut pose);
        if pose.len() < nj {
            continue;
        }
        let errors = actor.error_at(fraction, nj);
        for (j, joint) in sk.joints.iter().enumerate() {
            let Some(p) = joint.parent else { continue };
            let color = match errors {
                Some(e) => rgba(error_color(e[j], scene.max_error), 1.0),
                None => rgba(actor.color, 1.0),
            };
            line(pose[p], pose[j], color, out);
        }
        // Joints as small crosses.
        let r = 0.012 * sk.height.max(1e-9);
        for (j, p) in pose.iter().enumerate() {
            let color = match errors {
                Some(e) => rgba(error_color(e[j], scene.max_error), 1.0),
                None => [1.0, 1.0, 1.0, 0.9],
            };
            line(*p - a * r, *p + a * r, color, out);
            line(*p - up * r, *p + up * r, color, out);
        }
    }
}
