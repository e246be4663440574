//! The output being built from chained clips: world feature rows, which feet carry the body on
//! each frame, and the state the next clip continues from.
//!
//! Every clip a walk or a scene chains is root-normalized when decoded. It is placed at the
//! ground position and hips heading of the frame one step after the previous clip's last
//! (linear extrapolation), then joined to it by inertialization (Bollo 2016): the feature and
//! velocity offsets at the join decay to zero with a quintic, so positions and velocities are
//! continuous.

use glam::{DQuat, DVec3};

use super::plan::inertialize;
use super::signed_angle;
use crate::motion::{Side, Skeleton, canonical_forward, features, heading};
use crate::stats::model::normalize_quaternions;

/// Which feet carry the body on a frame: `[left, right]`.
pub type Planted = [bool; 2];

/// The planted feet of a stance foot (`None`: no prior knowledge).
pub fn planted_of(stance: Option<Side>) -> Planted {
    match stance {
        Some(Side::Left) => [true, false],
        Some(Side::Right) => [false, true],
        None => [false, false],
    }
}

/// The state a clip continues from: the extrapolated frame after the previous clip's last
/// (world features), its per-frame velocity, and its world joint positions.
#[derive(Clone, Debug, PartialEq)]
pub struct Continuation {
    pub next: Vec<f64>,
    pub velocity: Vec<f64>,
    pub pose: Vec<DVec3>,
}

impl Continuation {
    /// A body standing still in `row` (world features).
    pub fn at_rest(sk: &Skeleton, row: &[f64]) -> Continuation {
        let mut pose = vec![DVec3::ZERO; sk.num_joints()];
        features::frame_positions(sk, row, &mut pose);
        Continuation {
            next: row.to_vec(),
            velocity: vec![0.0; row.len()],
            pose,
        }
    }

    /// Where a body moving as `self` comes to rest when [`join`] over `blend_seconds` stops it:
    /// `blend_seconds / 5` beyond `next` along the velocity, the nearest rest from which the
    /// quintic decay neither overshoots nor comes back (Bollo's bound `t1 ≤ −5 x0 / v0`).
    /// Holding `next` instead would carry the body past it and pull it back.
    pub fn coming_to_rest(
        &self,
        sk: &Skeleton,
        frame_time: f64,
        blend_seconds: f64,
    ) -> Continuation {
        let ahead = blend_seconds / (5.0 * frame_time.max(f64::EPSILON));
        let mut row: Vec<f64> = self
            .next
            .iter()
            .zip(&self.velocity)
            .map(|(x, v)| x + v * ahead)
            .collect();
        normalize_quaternions(&mut row);
        Continuation::at_rest(sk, &row)
    }

    /// The continuation after the world rows `world` (frames × D).
    pub fn after(sk: &Skeleton, world: &[f64]) -> Continuation {
        let d = features::dims(sk);
        let n = world.len() / d;
        let last = &world[(n - 1) * d..n * d];
        let before = if n > 1 {
            &world[(n - 2) * d..(n - 1) * d]
        } else {
            last
        };
        let velocity: Vec<f64> = last.iter().zip(before).map(|(a, b)| a - b).collect();
        let mut next: Vec<f64> = last.iter().zip(&velocity).map(|(a, v)| a + v).collect();
        normalize_quaternions(&mut next);
        let mut pose = vec![DVec3::ZERO; sk.num_joints()];
        features::frame_positions(sk, &next, &mut pose);
        Continuation {
            next,
            velocity,
            pose,
        }
    }

    /// Where a root-normalized clip that continues from here goes: `world = rotation · local +
    /// offset`, the rotation turning the canonical direction to the hips' heading.
    pub fn placement(&self, sk: &Skeleton) -> (DQuat, DVec3) {
        let up = sk.up.vector();
        let hips = heading(sk, &self.pose, features::quat(&self.next, 0));
        let rotation = DQuat::from_axis_angle(up, signed_angle(canonical_forward(sk.up), hips, up));
        let offset = sk
            .up
            .on_ground(DVec3::new(self.next[0], self.next[1], self.next[2]));
        (rotation, offset)
    }

    /// The pose in the local frame of `placement`.
    pub fn local_pose(&self, rotation: DQuat, offset: DVec3) -> Vec<DVec3> {
        let inv = rotation.inverse();
        self.pose.iter().map(|p| inv * (*p - offset)).collect()
    }
}

/// Root-normalized feature rows placed in the world: `rotation · local + offset`.
pub fn place(local: &[f64], d: usize, rotation: DQuat, offset: DVec3) -> Vec<f64> {
    let mut world = local.to_vec();
    for row in world.chunks_exact_mut(d) {
        let root = rotation * DVec3::new(row[0], row[1], row[2]) + offset;
        row[..3].copy_from_slice(&root.to_array());
        let q = rotation * features::quat(row, 0);
        row[3..7].copy_from_slice(&[q.w, q.x, q.y, q.z]);
    }
    world
}

/// Joins world rows onto `previous`: each joint's quaternions in the previous frame's
/// hemisphere, then the offsets inertialized away over `blend_seconds` (or the clip's length).
pub fn join(
    previous: &Continuation,
    world: &mut [f64],
    d: usize,
    frame_time: f64,
    blend_seconds: f64,
) {
    let nj = features::joints_of_dims(d);
    join_per_joint(previous, world, d, frame_time, &vec![blend_seconds; nj]);
}

/// [`join`] with each joint's offsets inertialized over its own time (`blend_seconds[j]`; the
/// root translation takes the root's).
pub fn join_per_joint(
    previous: &Continuation,
    world: &mut [f64],
    d: usize,
    frame_time: f64,
    blend_seconds: &[f64],
) {
    let n = world.len() / d;
    if n == 0 {
        return;
    }
    let nj = features::joints_of_dims(d);
    let prev_row = &previous.next;
    for j in 0..nj {
        let q = features::quat_range(j);
        let dot: f64 = q.clone().map(|k| prev_row[k] * world[k]).sum();
        if dot < 0.0 {
            for f in 0..n {
                for k in q.clone() {
                    world[f * d + k] = -world[f * d + k];
                }
            }
        }
    }
    let longest = n.saturating_sub(2) as f64 * frame_time;
    let t1: Vec<f64> = (0..d)
        .map(|i| blend_seconds[features::Feature::of(i).joint()].min(longest))
        .collect();
    let x0: Vec<f64> = (0..d).map(|i| prev_row[i] - world[i]).collect();
    let v0: Vec<f64> = (0..d)
        .map(|i| {
            let own = if n > 1 { world[d + i] - world[i] } else { 0.0 };
            (previous.velocity[i] - own) / frame_time
        })
        .collect();
    for f in 0..n {
        let t = f as f64 * frame_time;
        for i in 0..d {
            world[f * d + i] += inertialize(x0[i], v0[i], t1[i], t);
        }
        normalize_quaternions(&mut world[f * d..(f + 1) * d]);
    }
}

/// The frames built so far.
#[derive(Clone, Debug, Default)]
pub struct Track {
    /// World feature rows (frames × D).
    pub rows: Vec<f64>,
    /// Per frame: which feet carry the body.
    pub planted: Vec<Planted>,
}

impl Track {
    pub fn frames(&self, d: usize) -> usize {
        self.rows.len() / d
    }

    /// Appends world rows, every frame with the same planted feet.
    pub fn push(&mut self, world: &[f64], d: usize, planted: Planted) {
        self.planted
            .extend(std::iter::repeat_n(planted, world.len() / d));
        self.rows.extend_from_slice(world);
    }
}

/// `rows` (frames × D) resampled to `frames` frames over the same span (features linear, then
/// quaternions normalized).
pub fn resample(rows: &[f64], d: usize, frames: usize) -> Vec<f64> {
    let n = rows.len() / d;
    if n == 0 || frames == 0 {
        return Vec::new();
    }
    let mut out = vec![0.0; frames * d];
    for (f, row) in out.chunks_exact_mut(d).enumerate() {
        let t = if frames > 1 {
            f as f64 * (n - 1) as f64 / (frames - 1) as f64
        } else {
            0.0
        };
        let a = (t.floor() as usize).min(n - 1);
        let b = (a + 1).min(n - 1);
        let w = t - a as f64;
        for i in 0..d {
            row[i] = rows[a * d + i] * (1.0 - w) + rows[b * d + i] * w;
        }
        normalize_quaternions(row);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_keeps_the_ends_and_interpolates_between() {
        // One joint: D = 7; root moves along x.
        let rows: Vec<f64> = (0..3)
            .flat_map(|f| [f as f64 * 10.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
            .collect();
        let out = resample(&rows, 7, 5);
        assert_eq!(out.len(), 35);
        let xs: Vec<f64> = out.chunks(7).map(|r| r[0]).collect();
        assert_eq!(xs, vec![0.0, 5.0, 10.0, 15.0, 20.0]);
        assert!(out.chunks(7).all(|r| (r[3] - 1.0).abs() < 1e-12));
    }

    #[test]
    fn a_join_starts_on_the_previous_frame_and_ends_on_the_clip() {
        let d = 7;
        let previous = Continuation {
            next: vec![5.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            velocity: vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            pose: vec![DVec3::ZERO],
        };
        // A still clip at x = 0 whose quaternion is in the other hemisphere.
        let mut world: Vec<f64> = (0..40)
            .flat_map(|_| [0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
            .collect();
        join(&previous, &mut world, d, 0.01, 0.25);
        assert!((world[0] - 5.0).abs() < 1e-12);
        // The offset decays from 5 with the previous velocity (1 per frame = 100 per second).
        let expected = inertialize(5.0, 100.0, 0.25, 0.01);
        assert!(
            (world[d] - expected).abs() < 1e-9,
            "{} vs {expected}",
            world[d]
        );
        assert!(world[39 * d].abs() < 1e-9);
        assert!(world.chunks(d).all(|r| (r[3] - 1.0).abs() < 1e-12));
    }
}
