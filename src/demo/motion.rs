//! Procedural motion for the demo character: walks that vary in speed, cadence, turning and
//! arm swing, with planted feet (two-bone IK onto footstep positions), and right-hand reaches
//! towards varied targets.

use glam::{DQuat, DVec3};

use super::skeleton::{ANKLE_HEIGHT, FOREARM, LEG, UPPER_ARM, demo_skeleton, joint};
use crate::motion::{Skeleton, Take};

/// Frames per second of the demo takes.
pub const FPS: f64 = 30.0;

/// One walk take.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkParams {
    /// cm / s.
    pub speed: f64,
    /// Seconds per gait cycle (two steps).
    pub cycle: f64,
    /// Degrees per second of turning (positive: to the left).
    pub turn_rate: f64,
    /// Peak arm swing (degrees).
    pub arm_swing: f64,
    /// Forward lean of the spine (degrees).
    pub lean: f64,
    pub seconds: f64,
}

/// One reach take: the right wrist goes to `target` (world, cm) and holds.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachParams {
    pub target: DVec3,
    /// Seconds to reach the target; the take holds for 0.3 s after.
    pub duration: f64,
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The rotation taking `base · rest` onto `dir`, applied after `base` (keeps `base`'s twist).
fn aim(base: DQuat, rest: DVec3, dir: DVec3) -> DQuat {
    DQuat::from_rotation_arc((base * rest).normalize(), dir.normalize()) * base
}

/// Two-bone IK: the middle joint for a chain from `root` to `target` with lengths `a`, `b`,
/// bending towards `pole`. Unreachable targets straighten the chain towards them.
fn two_bone(root: DVec3, target: DVec3, a: f64, b: f64, pole: DVec3) -> (DVec3, DVec3) {
    let to = target - root;
    let d = to.length().clamp(1e-6, (a + b) * 0.9999);
    let e = to.normalize();
    let end = root + e * d;
    let n = (pole - e * pole.dot(e)).normalize_or(DVec3::Z);
    let cos_b = ((a * a + d * d - b * b) / (2.0 * a * d)).clamp(-1.0, 1.0);
    let beta = cos_b.acos();
    (root + a * (beta.cos() * e + beta.sin() * n), end)
}

/// World rotations of every joint → the take's local rotations.
struct PoseBuilder {
    skeleton: Skeleton,
    world: Vec<DQuat>,
    root: Vec<DVec3>,
    rotations: Vec<DQuat>,
}

impl PoseBuilder {
    fn new() -> PoseBuilder {
        let skeleton = demo_skeleton();
        let nj = skeleton.num_joints();
        PoseBuilder {
            skeleton,
            world: vec![DQuat::IDENTITY; nj],
            root: Vec::new(),
            rotations: Vec::new(),
        }
    }

    /// World position of joint `j` from the world rotations set so far (parents first).
    fn position(&self, root: DVec3, j: usize) -> DVec3 {
        let mut chain = vec![j];
        while let Some(p) = self.skeleton.joints[*chain.last().expect("non-empty")].parent {
            chain.push(p);
        }
        let mut p = root;
        for w in chain.windows(2).rev() {
            let (child, parent) = (w[0], w[1]);
            p += self.world[parent] * self.skeleton.joints[child].bone;
        }
        p
    }

    fn push_frame(&mut self, root: DVec3) {
        self.root.push(root);
        for (j, joint) in self.skeleton.joints.iter().enumerate() {
            let local = match joint.parent {
                None => self.world[j],
                Some(p) => self.world[p].inverse() * self.world[j],
            };
            self.rotations.push(local.normalize());
        }
    }

    fn finish(self) -> Take {
        Take {
            skeleton: self.skeleton,
            frame_time: 1.0 / FPS,
            root_translation: self.root,
            rotations: self.rotations,
            varying: Vec::new(),
        }
    }
}

/// A walk: the root follows a path turning at a constant rate; each foot is planted on a
/// footstep for 60 % of the cycle and swings to the next one; legs reach their feet by IK.
pub fn walk_take(p: &WalkParams) -> Take {
    let dt = 1.0 / FPS;
    let frames = (p.seconds * FPS).round() as usize;
    // The root path, sampled finely enough to look up footsteps before the take starts.
    let lead = 2.0 * p.cycle;
    let path_at = |t: f64| -> (DVec3, f64) {
        // Closed form of a constant-rate turn.
        let psi = (p.turn_rate.to_radians()) * t;
        let w = p.turn_rate.to_radians();
        let pos = if w.abs() < 1e-9 {
            DVec3::new(0.0, 0.0, p.speed * t)
        } else {
            DVec3::new(
                p.speed / w * (1.0 - psi.cos()),
                0.0,
                p.speed / w * psi.sin(),
            )
        };
        (pos, psi)
    };
    let stance = 0.6;
    let foot = |t: f64, offset: f64, side: f64| -> DVec3 {
        let x = t / p.cycle + offset;
        let c = x.floor();
        let u = x - c;
        let plant = |c: f64| {
            let tp = (c + stance / 2.0 - offset) * p.cycle;
            let (pos, psi) = path_at(tp);
            let left = DVec3::new(psi.cos(), 0.0, -psi.sin());
            pos + left * (9.0 * side) + DVec3::Y * ANKLE_HEIGHT
        };
        if u < stance {
            plant(c)
        } else {
            let w = smoothstep((u - stance) / (1.0 - stance));
            let lift = 9.0 * (std::f64::consts::PI * w).sin();
            plant(c).lerp(plant(c + 1.0), w) + DVec3::Y * lift
        }
    };
    let _ = lead;
    let mut b = PoseBuilder::new();
    for f in 0..frames {
        let t = f as f64 * dt;
        let phase = std::f64::consts::TAU * t / p.cycle;
        let (pos, psi) = path_at(t);
        let yaw = DQuat::from_rotation_y(psi);
        let hip_height = 2.0 * LEG + ANKLE_HEIGHT - 8.0 + 1.5 * (2.0 * phase).cos();
        let root = pos + DVec3::Y * hip_height;
        let pelvis = yaw * DQuat::from_rotation_y(0.07 * phase.sin());
        b.world[joint::HIPS] = pelvis;
        let lean = DQuat::from_rotation_x(p.lean.to_radians());
        b.world[joint::SPINE] = pelvis * lean;
        b.world[joint::CHEST] = yaw * DQuat::from_rotation_y(-0.05 * phase.sin()) * lean;
        b.world[joint::NECK] = yaw * DQuat::from_rotation_x(-0.5 * p.lean.to_radians());
        b.world[joint::HEAD] = b.world[joint::NECK];
        for (leg, offset, side) in [(joint::LEG_L, 0.0, 1.0), (joint::LEG_R, 0.5, -1.0)] {
            let hip = root + pelvis * DVec3::new(9.0 * side, 0.0, 0.0);
            let ankle = foot(t, offset, side);
            let (knee, ankle) = two_bone(hip, ankle, LEG, LEG, yaw * DVec3::Z);
            b.world[leg] = aim(pelvis, DVec3::NEG_Y, knee - hip);
            b.world[leg + 1] = aim(b.world[leg], DVec3::NEG_Y, ankle - knee);
            b.world[leg + 2] = yaw;
            b.world[leg + 3] = yaw;
        }
        for (arm, side) in [(joint::ARM_L, 1.0), (joint::ARM_R, -1.0)] {
            // Arms swing against the legs: the left arm forward while the right foot is.
            let swing = side * p.arm_swing.to_radians() * (phase + 0.9).sin();
            let chest = b.world[joint::CHEST];
            b.world[arm] = chest;
            let upper =
                chest * DQuat::from_rotation_z(side * 0.12) * DQuat::from_rotation_x(-swing);
            b.world[arm + 1] = upper;
            b.world[arm + 2] = upper * DQuat::from_rotation_x(-(0.25 + 0.3 * swing.max(0.0)));
            b.world[arm + 3] = b.world[arm + 2];
        }
        b.push_frame(root);
    }
    b.finish()
}

/// A reach with the right hand: the wrist moves on a straight line to the target with a
/// smooth speed profile while the spine leans and turns towards it; then holds.
pub fn reach_take(p: &ReachParams) -> Take {
    let frames = ((p.duration + 0.3) * FPS).round() as usize;
    let mut b = PoseBuilder::new();
    let root = DVec3::Y * (2.0 * LEG + ANKLE_HEIGHT - 0.5);
    // Rest wrist position (arm hanging).
    for j in 0..b.world.len() {
        b.world[j] = DQuat::IDENTITY;
    }
    let rest_wrist = b.position(root, joint::ARM_R + 3);
    let to_target = p.target - root;
    let yaw_full = to_target.x.atan2(to_target.z).clamp(-0.6, 0.6) * 0.4;
    let lean_full = (0.25 * (140.0 - p.target.y).max(0.0) / 60.0
        + 0.15 * (to_target.z / 60.0).clamp(0.0, 1.0))
    .min(0.45);
    for f in 0..frames {
        let t = f as f64 / FPS;
        let s = smoothstep(t / p.duration);
        let torso = DQuat::from_rotation_y(yaw_full * s) * DQuat::from_rotation_x(lean_full * s);
        b.world[joint::HIPS] = DQuat::IDENTITY;
        b.world[joint::SPINE] = DQuat::from_rotation_x(0.4 * lean_full * s);
        b.world[joint::CHEST] = torso;
        b.world[joint::NECK] = torso * DQuat::from_rotation_x(-0.5 * lean_full * s);
        b.world[joint::HEAD] = b.world[joint::NECK];
        for leg in [joint::LEG_L, joint::LEG_R] {
            for k in 0..4 {
                b.world[leg + k] = DQuat::IDENTITY;
            }
        }
        // Left arm hangs with the chest.
        let chest = b.world[joint::CHEST];
        for k in 0..4 {
            b.world[joint::ARM_L + k] = chest * DQuat::from_rotation_z(0.1);
        }
        b.world[joint::ARM_L] = chest;
        b.world[joint::ARM_R] = chest;
        let shoulder = b.position(root, joint::ARM_R + 1);
        let goal = rest_wrist.lerp(p.target, s);
        let pole = DVec3::new(-0.6, -1.0, -0.3);
        let (elbow, wrist) = two_bone(shoulder, goal, UPPER_ARM, FOREARM, pole);
        let base = chest * DQuat::from_rotation_z(-0.1);
        b.world[joint::ARM_R + 1] = aim(base, DVec3::NEG_Y, elbow - shoulder);
        b.world[joint::ARM_R + 2] = aim(b.world[joint::ARM_R + 1], DVec3::NEG_Y, wrist - elbow);
        b.world[joint::ARM_R + 3] = b.world[joint::ARM_R + 2];
        b.push_frame(root);
    }
    b.finish()
}
