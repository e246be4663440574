//! One frame of the viewport as GPU-ready batches, built on the CPU from the [`Stage`]: the
//! ground, blob shadows, shaded bones and joints (capsule instances), onion-skin ghosts and
//! lines (trails, path, footprints, wireframe bones). Nothing here touches the GPU; the
//! renderer uploads the batches and issues exactly [`FrameBatch::draw_calls`].
//!
//! Colour rule: the actor's colour is the hue (which clip); the side sets the lightness (left
//! lighter, right darker, the centre line between); per-joint error colours replace the hue
//! when the actor has errors.

use std::sync::Arc;

use glam::DVec3;

use crate::app::scene::{Actor, Stage, error_color};
use crate::app::state::{BodyShown, DrawOptions};
use crate::gltf_asset::SkinnedMesh;
use crate::motion::{Side, Skeleton};

/// A bone (a tapered capsule from `a` to `b`) or a joint (a sphere: `a == b`), instanced.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Capsule {
    pub a: [f32; 3],
    pub radius_a: f32,
    pub b: [f32; 3],
    pub radius_b: f32,
    /// Gamma-space RGBA.
    pub color: [f32; 4],
}

/// A soft round shadow on the ground, instanced.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Blob {
    pub centre: [f32; 3],
    pub radius: f32,
    /// Darkening at the centre, 0..1.
    pub strength: f32,
    pub _pad: [f32; 3],
}

/// One line vertex: position (world) and colour (gamma-space RGBA).
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct LineVertex {
    pub position: [f32; 3],
    pub color: [f32; 4],
}

/// The ground plane: a square of half-size `extent` around `centre` (on the floor), with a
/// grid of `spacing` along the axes `a` and `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    pub centre: DVec3,
    pub up: DVec3,
    pub a: DVec3,
    pub b: DVec3,
    pub spacing: f64,
    pub extent: f64,
}

/// A character's skinned mesh in this frame's pose: its joint matrices (stage from bind space,
/// column-major).
#[derive(Clone, Debug, PartialEq)]
pub struct SkinDraw {
    pub mesh: Arc<SkinnedMesh>,
    pub joints: Vec<[f32; 16]>,
}

/// What the GPU draws this frame, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DrawCall {
    /// The ground quad (one instance).
    Ground,
    /// Blob shadows (instances).
    Blobs(u32),
    /// Opaque shaded bones and joints of every skeleton (instances).
    Capsules(u32),
    /// One character's skinned mesh ([`FrameBatch::skins`]'s index).
    Skin(usize),
    /// Lines (vertices).
    Lines(u32),
    /// Translucent onion-skin bones (instances, after the capsules in the same buffer).
    Ghosts(u32),
}

/// Everything the viewport draws this frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameBatch {
    pub ground: Option<Ground>,
    pub blobs: Vec<Blob>,
    pub capsules: Vec<Capsule>,
    pub ghosts: Vec<Capsule>,
    pub lines: Vec<LineVertex>,
    pub skins: Vec<SkinDraw>,
}

impl FrameBatch {
    /// The draw calls of the skeleton pass: one per batch, whatever the number of skeletons.
    pub fn draw_calls(&self) -> Vec<DrawCall> {
        let mut calls = Vec::with_capacity(5);
        if self.ground.is_some() {
            calls.push(DrawCall::Ground);
        }
        let n = |len: usize| len as u32;
        if !self.blobs.is_empty() {
            calls.push(DrawCall::Blobs(n(self.blobs.len())));
        }
        if !self.capsules.is_empty() {
            calls.push(DrawCall::Capsules(n(self.capsules.len())));
        }
        calls.extend((0..self.skins.len()).map(DrawCall::Skin));
        if !self.lines.is_empty() {
            calls.push(DrawCall::Lines(n(self.lines.len())));
        }
        if !self.ghosts.is_empty() {
            calls.push(DrawCall::Ghosts(n(self.ghosts.len())));
        }
        calls
    }

    fn clear(&mut self) {
        self.ground = None;
        self.blobs.clear();
        self.capsules.clear();
        self.ghosts.clear();
        self.lines.clear();
        self.skins.clear();
    }

    fn line(&mut self, p: DVec3, q: DVec3, color: [f32; 4]) {
        for x in [p, q] {
            self.lines.push(LineVertex {
                position: x.as_vec3().to_array(),
                color,
            });
        }
    }
}

/// Lightness by side: left lighter, right darker, the centre between.
pub fn side_shade(color: [f32; 3], side: Option<Side>) -> [f32; 3] {
    match side {
        Some(Side::Left) => color.map(|c| c + (1.0 - c) * 0.35),
        Some(Side::Right) => color.map(|c| c * 0.55),
        None => color.map(|c| c * 0.8 + 0.08),
    }
}

fn rgb(c: egui::Color32) -> [f32; 3] {
    let [r, g, b, _] = c.to_normalized_gamma_f32();
    [r, g, b]
}

fn rgba(c: [f32; 3], alpha: f32) -> [f32; 4] {
    [c[0], c[1], c[2], alpha]
}

/// The colour of a foot in contact (its joint sphere and the ring under it).
pub const CONTACT_COLOR: [f32; 4] = [0.4, 1.0, 0.65, 1.0];

/// Maximal actors with trails and ghosts (they cost many lines and instances each).
const TIME_AIDS_MAX_ACTORS: usize = 8;

/// Builds the frame at `fraction` of the clips. `grid_centre` is where the camera looks (the
/// ground is centred under it and snapped to the grid).
pub fn build(
    scene: &Stage,
    fraction: f64,
    options: &DrawOptions,
    grid_spacing: f64,
    grid_centre: DVec3,
    out: &mut FrameBatch,
) {
    out.clear();
    let Some(sk) = &scene.skeleton else {
        return;
    };
    let up = sk.up.vector();
    let h = sk.height.max(1e-9);
    let [a, b] = sk.up.ground_axes();
    let s = grid_spacing.max(1e-9);
    let snap = |v: f64| (v / s).round() * s;
    let footprint = scene.footprint_radius();
    out.ground = Some(Ground {
        centre: a * snap(grid_centre.dot(a)) + b * snap(grid_centre.dot(b)) + up * scene.floor,
        up,
        a,
        b,
        spacing: s,
        extent: (14.0 * s).max(footprint + 4.0 * s),
    });
    let on_floor = |p: DVec3| scene.on_floor(p);
    // Axes at the origin, on the floor.
    let lift = up * (0.002 * h);
    let origin = on_floor(DVec3::ZERO) + lift;
    for (axis, c) in [
        (DVec3::X, [0.9, 0.25, 0.25, 1.0]),
        (DVec3::Y, [0.25, 0.9, 0.25, 1.0]),
        (DVec3::Z, [0.25, 0.45, 1.0, 1.0]),
    ] {
        out.line(origin, origin + axis * s, c);
    }
    // A walk's path and footprints.
    let path_color = [1.0, 0.85, 0.3, 1.0];
    let mark = 0.03 * h;
    for w in scene.path.windows(2) {
        out.line(on_floor(w[0]) + lift, on_floor(w[1]) + lift, path_color);
    }
    for p in &scene.path {
        let p = on_floor(*p) + lift;
        out.line(p - a * mark, p + a * mark, path_color);
        out.line(p - b * mark, p + b * mark, path_color);
    }
    let foot_color = [0.55, 0.9, 1.0, 0.9];
    for p in &scene.footprints {
        let p = on_floor(*p) + lift;
        let (u, v) = (a * 0.6 * mark, b * 0.6 * mark);
        out.line(p - u - v, p + u - v, foot_color);
        out.line(p + u - v, p + u + v, foot_color);
        out.line(p + u + v, p - u + v, foot_color);
        out.line(p - u + v, p - u - v, foot_color);
    }
    let nj = sk.num_joints();
    let mut pose = Vec::with_capacity(nj);
    for (n, actor) in scene.actors.iter().enumerate() {
        actor.shown_pose_at(fraction, nj, up, options.in_place, &mut pose);
        if pose.len() < nj {
            continue;
        }
        let frame = actor.frame_at(fraction);
        let errors = actor.error_at(fraction, nj);
        let contacts = if options.contacts {
            actor.contacts.get(frame).copied().unwrap_or_default()
        } else {
            [false; 2]
        };
        // A glTF character's mesh over the skeleton (wireframe shows the bones alone).
        let skin = actor
            .skin
            .as_ref()
            .filter(|_| !options.wireframe && options.body != BodyShown::Bones);
        if let Some(skin) = skin {
            let mut joints = Vec::with_capacity(nj);
            skin.joint_matrices(fraction, actor.frames, &pose, &mut joints);
            out.skins.push(SkinDraw {
                mesh: skin.mesh.clone(),
                joints,
            });
        }
        if options.wireframe {
            let errors = errors.map(|e| (e, scene.max_error));
            wire_skeleton(out, sk, &pose, actor, errors, a, up);
        } else if skin.is_none() || options.body == BodyShown::Both {
            shaded_skeleton(out, sk, scene, &pose, actor, errors, contacts);
        }
        // Shadows under the feet (stronger near the ground) and the root.
        for foot in scene.style.feet.iter().flatten() {
            let p = pose[*foot];
            let height = (p.dot(up) - scene.floor).max(0.0);
            let strength = 0.75 * (1.0 - (height / (0.3 * h)).min(1.0));
            if strength > 0.0 {
                out.blobs.push(blob(on_floor(p) + lift, 0.09 * h, strength));
            }
        }
        out.blobs
            .push(blob(on_floor(pose[0]) + lift, 0.22 * h, 0.3));
        // Contact markers: a ring on the ground under a foot in contact.
        for (side, foot) in scene.style.feet.iter().enumerate() {
            if let (true, Some(foot)) = (contacts[side], foot) {
                ring(out, on_floor(pose[*foot]) + lift * 2.0, 0.06 * h, a, b);
            }
        }
        if n < TIME_AIDS_MAX_ACTORS {
            if options.trails {
                trails(out, scene, actor, frame, options.in_place);
            }
            if options.onion && !options.wireframe {
                ghosts(out, scene, actor, frame, options.in_place);
            }
        }
    }
}

fn blob(centre: DVec3, radius: f64, strength: f64) -> Blob {
    Blob {
        centre: centre.as_vec3().to_array(),
        radius: radius as f32,
        strength: strength as f32,
        _pad: [0.0; 3],
    }
}

fn ring(out: &mut FrameBatch, centre: DVec3, radius: f64, a: DVec3, b: DVec3) {
    let color = CONTACT_COLOR;
    let k = 20;
    for i in 0..k {
        let t = |i: usize| std::f64::consts::TAU * i as f64 / k as f64;
        let p = |t: f64| centre + (a * t.cos() + b * t.sin()) * radius;
        out.line(p(t(i)), p(t(i + 1)), color);
    }
}

/// Bone radii at the parent and child end (tapered), and the joint radius, for a figure of
/// height `h`.
fn bone_radii(length: f64, h: f64) -> (f64, f64) {
    let ra = (0.022 * h).min(0.3 * length);
    (ra, 0.6 * ra)
}

fn capsule(a: DVec3, ra: f64, b: DVec3, rb: f64, color: [f32; 4]) -> Capsule {
    Capsule {
        a: a.as_vec3().to_array(),
        radius_a: ra as f32,
        b: b.as_vec3().to_array(),
        radius_b: rb as f32,
        color,
    }
}

fn shaded_skeleton(
    out: &mut FrameBatch,
    sk: &Skeleton,
    scene: &Stage,
    pose: &[DVec3],
    actor: &Actor,
    errors: Option<&[f64]>,
    contacts: [bool; 2],
) {
    let h = sk.height.max(1e-9);
    let hue = rgb(actor.color);
    let color_of = |j: usize| match errors {
        Some(e) => rgba(rgb(error_color(e[j], scene.max_error)), 1.0),
        None => rgba(side_shade(hue, scene.style.sides[j]), 1.0),
    };
    for (j, joint) in sk.joints.iter().enumerate() {
        let Some(p) = joint.parent else { continue };
        let length = pose[p].distance(pose[j]);
        if length < 1e-6 * h {
            continue;
        }
        let (ra, rb) = bone_radii(length, h);
        out.capsules
            .push(capsule(pose[p], ra, pose[j], rb, color_of(j)));
    }
    for (j, p) in pose.iter().enumerate() {
        let contact = scene
            .style
            .feet
            .iter()
            .zip(contacts)
            .any(|(f, c)| c && *f == Some(j));
        let (r, color) = if contact {
            (0.034 * h, CONTACT_COLOR)
        } else {
            (0.02 * h, color_of(j))
        };
        out.capsules.push(capsule(*p, r, *p, r, color));
    }
}

/// The skeleton as lines, coloured by `errors` (each joint's error and the largest) where
/// given.
fn wire_skeleton(
    out: &mut FrameBatch,
    sk: &Skeleton,
    pose: &[DVec3],
    actor: &Actor,
    errors: Option<(&[f64], f64)>,
    a: DVec3,
    up: DVec3,
) {
    let hue = rgb(actor.color);
    for (j, joint) in sk.joints.iter().enumerate() {
        let Some(p) = joint.parent else { continue };
        let color = match errors {
            Some((e, max_error)) => rgba(rgb(error_color(e[j], max_error)), 1.0),
            None => rgba(hue, 1.0),
        };
        out.line(pose[p], pose[j], color);
    }
    let r = 0.012 * sk.height.max(1e-9);
    for (j, p) in pose.iter().enumerate() {
        let color = match errors {
            Some((e, max_error)) => rgba(rgb(error_color(e[j], max_error)), 1.0),
            None => [1.0, 1.0, 1.0, 0.9],
        };
        out.line(*p - a * r, *p + a * r, color);
        out.line(*p - up * r, *p + up * r, color);
    }
}

/// Polylines of the root, hands and feet over the whole clip, brighter near the current frame.
fn trails(out: &mut FrameBatch, scene: &Stage, actor: &Actor, frame: usize, in_place: bool) {
    let Some(sk) = &scene.skeleton else { return };
    let (nj, up) = (sk.num_joints(), sk.up.vector());
    let style = &scene.style;
    let joints = std::iter::once(0)
        .chain(style.hands.iter().flatten().copied())
        .chain(style.feet.iter().flatten().copied());
    let hue = rgb(actor.color);
    let frames = actor.frames.max(2);
    for j in joints {
        let side = style.sides.get(j).copied().flatten();
        let c = side_shade(hue, side);
        let at = |f: usize| {
            let shift = if in_place {
                actor.root_shift(f, nj, up)
            } else {
                DVec3::ZERO
            };
            actor.positions[f * nj + j] + actor.offset - shift
        };
        for f in 1..actor.frames {
            let near = 1.0 - (f as f64 - frame as f64).abs() / frames as f64;
            let alpha = (0.15 + 0.75 * near * near) as f32;
            out.line(at(f - 1), at(f), rgba(c, alpha));
        }
    }
}

/// Ghost poses every `frames / 8` frames, fading with their distance from the current frame.
fn ghosts(out: &mut FrameBatch, scene: &Stage, actor: &Actor, frame: usize, in_place: bool) {
    let Some(sk) = &scene.skeleton else { return };
    let (nj, up, h) = (sk.num_joints(), sk.up.vector(), sk.height.max(1e-9));
    let step = (actor.frames / 8).max(1);
    let hue = rgb(actor.color);
    for g in (0..actor.frames).step_by(step) {
        if g == frame {
            continue;
        }
        let distance = (g as f64 - frame as f64).abs() / actor.frames.max(1) as f64;
        let alpha = (0.35 * (1.0 - distance)) as f32;
        let shift = if in_place {
            actor.root_shift(g, nj, up)
        } else {
            DVec3::ZERO
        };
        let at = |j: usize| actor.positions[g * nj + j] + actor.offset - shift;
        for (j, joint) in sk.joints.iter().enumerate() {
            let Some(p) = joint.parent else { continue };
            let length = at(p).distance(at(j));
            if length < 1e-6 * h {
                continue;
            }
            let (ra, rb) = bone_radii(length, h);
            let c = side_shade(hue, scene.style.sides[j]);
            out.ghosts
                .push(capsule(at(p), 0.7 * ra, at(j), 0.7 * rb, rgba(c, alpha)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::scene::ACTOR_COLORS;

    fn scene_of(actors: usize) -> Stage {
        let take = crate::demo::walk_take(&crate::demo::demo_takes().0[0]);
        let mut scene = Stage::for_skeleton(take.skeleton.clone(), 1.0 / 60.0);
        for n in 0..actors {
            let mut a = Actor::from_take(&take, format!("a{n}"), ACTOR_COLORS[n % 8]);
            a.offset = DVec3::X * n as f64 * 100.0;
            scene.actors.push(a);
        }
        scene.finish();
        scene
    }

    #[test]
    fn fifty_skeletons_are_one_capsule_batch() {
        let scene = scene_of(50);
        let mut batch = FrameBatch::default();
        build(
            &scene,
            0.3,
            &DrawOptions::default(),
            50.0,
            DVec3::ZERO,
            &mut batch,
        );
        let calls = batch.draw_calls();
        assert!(calls.len() <= 5, "{calls:?}");
        let sk = scene.skeleton.as_ref().unwrap();
        let bones = sk.joints.iter().filter(|j| j.parent.is_some()).count();
        assert!(batch.capsules.len() >= 50 * (bones + sk.num_joints()) * 9 / 10);
        assert!(matches!(calls[0], DrawCall::Ground));
    }

    #[test]
    fn left_is_lighter_than_right() {
        let c = [0.4, 0.6, 0.9];
        let l = side_shade(c, Some(Side::Left));
        let r = side_shade(c, Some(Side::Right));
        let m = side_shade(c, None);
        let lum = |c: [f32; 3]| c[0] + c[1] + c[2];
        assert!(lum(l) > lum(m) && lum(m) > lum(r));
    }

    #[test]
    fn in_place_keeps_the_root_over_its_start() {
        let scene = scene_of(1);
        let sk = scene.skeleton.as_ref().unwrap();
        let options = DrawOptions {
            in_place: true,
            ..DrawOptions::default()
        };
        let mut batch = FrameBatch::default();
        let mut roots = Vec::new();
        for fraction in [0.0, 0.5, 1.0] {
            build(&scene, fraction, &options, 50.0, DVec3::ZERO, &mut batch);
            // The root's joint sphere is the first joint instance after the bones.
            let bones = batch.capsules.len() - sk.num_joints();
            let root = DVec3::from(glam::Vec3::from(batch.capsules[bones].a));
            roots.push(sk.up.on_ground(root));
        }
        let walked = scene.actors[0].positions[(scene.actors[0].frames - 1) * sk.num_joints()]
            .distance(scene.actors[0].positions[0]);
        assert!(walked > 10.0, "the demo take walks ({walked})");
        for r in &roots[1..] {
            assert!(r.distance(roots[0]) < 1e-3, "{roots:?}");
        }
    }

    #[test]
    fn a_foot_on_the_floor_casts_a_strong_shadow_and_is_marked() {
        let scene = scene_of(1);
        let actor = &scene.actors[0];
        let frame = actor
            .contacts
            .iter()
            .position(|c| c[0] || c[1])
            .expect("the demo walk has contacts");
        let fraction = frame as f64 / (actor.frames - 1) as f64;
        let mut batch = FrameBatch::default();
        build(
            &scene,
            fraction,
            &DrawOptions::default(),
            50.0,
            DVec3::ZERO,
            &mut batch,
        );
        assert!(batch.blobs.iter().any(|b| b.strength > 0.5));
        assert!(batch.capsules.iter().any(|c| c.color == CONTACT_COLOR));
    }
}
