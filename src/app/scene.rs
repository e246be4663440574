//! What the viewport shows, computed from the app state when it changes (not every frame):
//! skeleton actors with positions per frame, optional per-joint errors and foot contacts, the
//! floor, and what a click on an actor picks. The viewport's batches are built from it
//! each frame ([`super::viewport::batch`]).

use std::sync::Arc;

use egui::Color32;
use glam::{DMat4, DQuat, DVec3};

use crate::gltf_asset::SkinnedMesh;
use crate::motion::{Side, Skeleton, StepParams, features, foot_contacts};

/// What clicking an actor selects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pick {
    /// A clip of the primitive (its index).
    Clip(usize),
    /// The gallery's sample number `n`.
    Sample(usize),
}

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
    /// Mean joint error over the clip (file units), shown in its label.
    pub mean_error: Option<f64>,
    /// Added to every position (side-by-side layouts).
    pub offset: DVec3,
    /// Per frame, whether the left and right foot are in contact (filled by
    /// [`Stage::finish`]).
    pub contacts: Vec<[bool; 2]>,
    /// What a click on this actor selects.
    pub pick: Option<Pick>,
    /// Drawn as a label over the actor's head (gallery, compare row).
    pub floating_label: bool,
    /// The character's skinned mesh over the skeleton, where the actor is on a glTF
    /// character.
    pub skin: Option<ActorSkin>,
    /// The motion the positions came from (its frame time not meaningful for feature clips),
    /// so that the actor can be moved onto the animator's character.
    pub motion: Option<Arc<crate::motion::Take>>,
}

/// A character's skinned mesh over an actor: per frame every joint's world rotation, and per
/// joint the scale its bind pose is drawn at.
#[derive(Clone, Debug, PartialEq)]
pub struct ActorSkin {
    pub mesh: Arc<SkinnedMesh>,
    /// frames × joints world rotations.
    pub rotations: Vec<DQuat>,
    /// Per joint, the stage's units per the mesh's times the rig's own scale at the joint.
    pub scales: Vec<f64>,
}

impl ActorSkin {
    /// Linear blend skinning's joint matrices (stage from bind space) for the shown `pose` at
    /// `fraction` of `frames`: each joint at its drawn position, turned by its rotation
    /// (slerped between frames as the positions are interpolated), times its inverse bind
    /// matrix.
    pub fn joint_matrices(
        &self,
        fraction: f64,
        frames: usize,
        pose: &[DVec3],
        out: &mut Vec<[f32; 16]>,
    ) {
        out.clear();
        let nj = pose.len();
        if frames == 0 || self.rotations.len() < frames * nj {
            return;
        }
        let x = fraction.clamp(0.0, 1.0) * (frames - 1) as f64;
        let (a, t) = (x.floor() as usize, x.fract());
        let b = (a + 1).min(frames - 1);
        for (j, p) in pose.iter().enumerate() {
            let (qa, qb) = (self.rotations[a * nj + j], self.rotations[b * nj + j]);
            let qb = if qa.dot(qb) < 0.0 { -qb } else { qb };
            let q = qa.slerp(qb, t).normalize();
            let scale = self.scales.get(j).copied().unwrap_or(1.0);
            let world = DMat4::from_scale_rotation_translation(DVec3::splat(scale), q, *p);
            let bind = self
                .mesh
                .inverse_bind
                .get(j)
                .copied()
                .unwrap_or(DMat4::IDENTITY);
            out.push((world * bind).as_mat4().to_cols_array());
        }
    }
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
        let motion = features::take_from_features(skeleton, 1.0 / 30.0, feature_frames);
        Actor {
            label,
            frames,
            positions: features::clip_positions(skeleton, feature_frames, frames),
            color,
            joint_error: None,
            mean_error: None,
            offset: DVec3::ZERO,
            contacts: Vec::new(),
            pick: None,
            floating_label: false,
            skin: None,
            motion: Some(Arc::new(motion)),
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
            mean_error: None,
            offset: DVec3::ZERO,
            contacts: Vec::new(),
            pick: None,
            floating_label: false,
            skin: None,
            motion: Some(Arc::new(take.clone())),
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

    /// The pose as drawn at a fraction of the clip: [`Actor::pose_at`], less the root's
    /// ground travel when `in_place` (root motion removed).
    pub fn shown_pose_at(
        &self,
        fraction: f64,
        joints: usize,
        up: DVec3,
        in_place: bool,
        out: &mut Vec<DVec3>,
    ) {
        self.pose_at(fraction, joints, out);
        if in_place {
            let shift = self.root_shift_at(fraction, joints, up);
            out.iter_mut().for_each(|p| *p -= shift);
        }
    }

    /// The frame nearest a fraction of the clip.
    pub fn frame_at(&self, fraction: f64) -> usize {
        (fraction.clamp(0.0, 1.0) * (self.frames.max(1) - 1) as f64).round() as usize
    }

    /// The root's ground travel from the first frame to `frame` (what in-place playback
    /// removes).
    pub fn root_shift(&self, frame: usize, joints: usize, up: DVec3) -> DVec3 {
        if self.frames == 0 || joints == 0 {
            return DVec3::ZERO;
        }
        let d = self.positions[frame.min(self.frames - 1) * joints] - self.positions[0];
        d - up * d.dot(up)
    }

    /// [`Actor::root_shift`] at a fraction of the clip (linear between frames, as
    /// [`Actor::pose_at`]).
    pub fn root_shift_at(&self, fraction: f64, joints: usize, up: DVec3) -> DVec3 {
        if self.frames == 0 || joints == 0 {
            return DVec3::ZERO;
        }
        let x = fraction.clamp(0.0, 1.0) * (self.frames - 1) as f64;
        let (a, t) = (x.floor() as usize, x.fract());
        let b = (a + 1).min(self.frames - 1);
        self.root_shift(a, joints, up)
            .lerp(self.root_shift(b, joints, up), t)
    }

    /// Per-joint error at a fraction of the clip (nearest frame).
    pub fn error_at(&self, fraction: f64, joints: usize) -> Option<&[f64]> {
        let e = self.joint_error.as_ref()?;
        let f = self.frame_at(fraction);
        Some(&e[f * joints..(f + 1) * joints])
    }
}

/// Everything the viewport draws: the stage (actors, path, footprints, floor). Not to be
/// confused with [`crate::stats::Scene`], the actions a shot is solved from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stage {
    pub skeleton: Option<Skeleton>,
    pub actors: Vec<Actor>,
    /// Error that maps to the hottest colour (file units).
    pub max_error: f64,
    /// A walk's ground waypoints (drawn as a polyline with marks).
    pub path: Vec<DVec3>,
    /// A walk's footprints: the pinned ground positions of its locked contacts.
    pub footprints: Vec<DVec3>,
    /// Floor height on the up axis (file units), from the feet.
    pub floor: f64,
    /// A line over the actors' labels (the compared clip's name).
    pub title: Option<String>,
    /// Frames per second of the actors (for the contact rule's speeds).
    pub fps: f64,
    pub style: SkeletonStyle,
}

impl Stage {
    /// An empty scene of one skeleton, its floor at 0 until [`Stage::finish`] measures it.
    pub fn for_skeleton(skeleton: Skeleton, frame_time: f64) -> Stage {
        Stage {
            style: SkeletonStyle::new(&skeleton),
            max_error: skeleton
                .units
                .cm_per_unit()
                .map_or(0.05 * skeleton.height, |c| 5.0 / c),
            skeleton: Some(skeleton),
            fps: if frame_time > 0.0 {
                1.0 / frame_time
            } else {
                30.0
            },
            ..Stage::default()
        }
    }

    /// Sets the floor (the visual ground) from the actors' feet when none was given and
    /// finds each actor's foot contacts with the segmenter's rule
    /// ([`crate::motion::foot_contacts`]: the same frames `segment` reports).
    pub fn finish_with_floor(&mut self, floor: Option<f64>) {
        let Some(sk) = &self.skeleton else { return };
        let nj = sk.num_joints();
        self.floor = floor.unwrap_or_else(|| {
            crate::motion::lowest_foot_point(
                sk,
                self.actors.iter().map(|a| (&a.positions[..], a.offset)),
            )
        });
        let rule = StepParams::default();
        for a in &mut self.actors {
            a.contacts = match self.style.feet {
                [Some(l), Some(r)] => {
                    let track = |j: usize| (0..a.frames).map(|f| a.positions[f * nj + j]).collect();
                    let tracks = [track(l), track(r)];
                    foot_contacts(&tracks, self.fps, sk.up, sk.height, &rule).mask(a.frames)
                }
                _ => vec![[false; 2]; a.frames],
            };
        }
    }

    /// [`Stage::finish_with_floor`] with the floor measured from the actors.
    pub fn finish(&mut self) {
        self.finish_with_floor(None);
    }

    /// The point on the floor under `p`.
    pub fn on_floor(&self, p: DVec3) -> DVec3 {
        let up = self.skeleton.as_ref().map_or(DVec3::Y, |sk| sk.up.vector());
        p - up * (p.dot(up) - self.floor)
    }

    /// Half the extent of the actors' ground layout around the origin (for the ground size).
    pub fn footprint_radius(&self) -> f64 {
        self.actors
            .iter()
            .map(|a| a.offset.length())
            .fold(0.0, f64::max)
    }
}

/// What the batches need to know about a skeleton, computed once per scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkeletonStyle {
    /// Side of each joint (from its name).
    pub sides: Vec<Option<Side>>,
    /// Left and right foot (ankle) joints.
    pub feet: [Option<usize>; 2],
    /// Left and right hand (wrist) joints.
    pub hands: [Option<usize>; 2],
}

impl SkeletonStyle {
    pub fn new(sk: &Skeleton) -> SkeletonStyle {
        use crate::motion::{find_foot, find_hand, joint_side};
        SkeletonStyle {
            sides: sk.joints.iter().map(|j| joint_side(&j.name)).collect(),
            feet: [find_foot(sk, Side::Left), find_foot(sk, Side::Right)],
            hands: [find_hand(sk, Side::Left), find_hand(sk, Side::Right)],
        }
    }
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

/// The one colour of each reduction method: its curves and bars in the plots, its
/// reconstruction in the viewport's compare row. None is the original clip's blue
/// ([`ACTOR_COLORS`]`[0]`), which the compare row shows beside them.
pub fn method_color(method: crate::reduce::Method) -> Color32 {
    use crate::reduce::Method;
    match method {
        Method::Fpca => Color32::from_rgb(110, 220, 120),
        Method::Nfpca => Color32::from_rgb(190, 140, 255),
        Method::Sfpca => Color32::from_rgb(255, 160, 60),
        Method::Pca => Color32::from_rgb(200, 200, 200),
        Method::Gplvm => Color32::from_rgb(90, 220, 220),
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reduce::Method;

    /// One colour per method, each unlike the others and unlike the original clip's beside
    /// them in the compare row.
    #[test]
    fn method_colours_are_distinct_and_not_the_original_s() {
        let methods = [
            Method::Fpca,
            Method::Nfpca,
            Method::Sfpca,
            Method::Pca,
            Method::Gplvm,
        ];
        let colours: Vec<Color32> = methods.iter().map(|&m| method_color(m)).collect();
        for (i, a) in colours.iter().enumerate() {
            assert_ne!(*a, ACTOR_COLORS[0], "{:?}", methods[i]);
            for b in &colours[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
