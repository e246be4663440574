//! Procedural motion for the demo character: walks from standing to standing that vary in
//! speed, cadence, turning and arm swing, with planted feet (two-bone IK onto footstep
//! positions), and right-hand reaches towards varied targets.

use glam::{DQuat, DVec3};

use super::skeleton::{ANKLE_HEIGHT, FOREARM, LEG, UPPER_ARM, demo_skeleton, joint};
use crate::motion::{Skeleton, Take};

/// Frames per second of the demo takes.
pub const FPS: f64 = 30.0;

/// One walk take: standing, a start, a walk along a curving path, a stop, standing.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkParams {
    /// cm / s at full pace.
    pub speed: f64,
    /// Seconds per gait cycle (two steps).
    pub cycle: f64,
    /// Mean curvature of the path (degrees per metre; positive: to the left).
    pub curvature: f64,
    /// Amplitude of the curvature's variation along the path (degrees per metre; the path's
    /// curvature is `curvature + curvature_wave · sin(2π d / 3 m)` at distance d).
    pub curvature_wave: f64,
    /// Peak arm swing (degrees).
    pub arm_swing: f64,
    /// Forward lean of the spine (degrees).
    pub lean: f64,
    /// Seconds standing before the walk starts and after it stops.
    pub rest_before: f64,
    pub rest_after: f64,
    /// Seconds of walking at full pace (between the speed-up and the slow-down).
    pub walking: f64,
    /// The right foot leads (swings first) instead of the left.
    pub right_first: bool,
    /// The walk stops with the left foot just planted (else the right).
    pub stop_on_left: bool,
}

/// Seconds to speed up from standing to full pace, and to slow down.
const RAMP: f64 = 0.8;

impl WalkParams {
    /// The take's length in seconds.
    pub fn seconds(&self) -> f64 {
        self.rest_before + self.walking_clock() + RAMP + self.rest_after
    }

    /// The gait clock at the stop (seconds of full-pace walking the take covers), chosen so
    /// that both feet are planted there.
    fn walking_clock(&self) -> f64 {
        let start = if self.right_first { 0.5 } else { 0.0 };
        // Both feet planted: the left foot's phase in [0, 0.1) or [0.5, 0.6).
        let end_phase = if self.stop_on_left { 0.05 } else { 0.55 };
        let cycles = ((self.walking + RAMP) / self.cycle + start - end_phase).round();
        (cycles + end_phase - start).max(0.6) * self.cycle
    }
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

/// The ground path of a walk, by distance: positions and headings every centimetre, straight
/// backwards before its start.
struct GroundPath {
    points: Vec<(DVec3, f64)>,
}

impl GroundPath {
    fn new(p: &WalkParams, length: f64) -> GroundPath {
        let mut points = Vec::with_capacity(length.ceil() as usize + 2);
        let (mut pos, mut psi) = (DVec3::ZERO, 0.0f64);
        for i in 0..=(length.ceil() as usize + 1) {
            points.push((pos, psi));
            let d = i as f64;
            let kappa = p.curvature + p.curvature_wave * (std::f64::consts::TAU * d / 300.0).sin();
            psi += kappa.to_radians() / 100.0;
            pos += DVec3::new(psi.sin(), 0.0, psi.cos());
        }
        GroundPath { points }
    }

    /// Position and heading at distance `d` (cm).
    fn at(&self, d: f64) -> (DVec3, f64) {
        if d <= 0.0 {
            return (DVec3::new(0.0, 0.0, d), 0.0);
        }
        let i = (d.floor() as usize).min(self.points.len() - 2);
        let w = (d - i as f64).min(1.0);
        let (a, b) = (self.points[i], self.points[i + 1]);
        (a.0.lerp(b.0, w), a.1 + (b.1 - a.1) * w)
    }
}

/// The gait clock (seconds of full-pace walking) at time `t`: still while standing, then
/// speeding up and slowing down with smoothsteps over [`RAMP`].
fn gait_clock(p: &WalkParams, t: f64) -> f64 {
    let t0 = p.rest_before;
    let total = p.walking_clock();
    // Integral of the smoothstep ramp from 0 to x (in ramps): x³ − x⁴ / 2.
    let ramp = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        RAMP * (x * x * x - 0.5 * x * x * x * x)
    };
    let t1 = t0 + total;
    if t <= t0 {
        0.0
    } else if t < t0 + RAMP {
        ramp((t - t0) / RAMP)
    } else if t < t1 {
        RAMP / 2.0 + (t - t0 - RAMP)
    } else if t < t1 + RAMP {
        total - RAMP / 2.0 + (RAMP / 2.0 - ramp(1.0 - (t - t1) / RAMP))
    } else {
        total
    }
}

/// A walk: the root follows a curving path; the gait clock starts from standing and stops at
/// standing; each foot is planted on a footstep for 60 % of the cycle and swings to the next
/// one; legs reach their feet by IK. Arm swing and the hips' bob follow the pace.
pub fn walk_take(p: &WalkParams) -> Take {
    let dt = 1.0 / FPS;
    let frames = (p.seconds() * FPS).round() as usize;
    let total = p.walking_clock();
    let path = GroundPath::new(p, p.speed * (total + p.cycle));
    let start = if p.right_first { 0.5 } else { 0.0 };
    // Root ground position and heading at gait clock τ.
    let path_at = |tau: f64| path.at(p.speed * tau);
    let stance = 0.6;
    let foot = |tau: f64, offset: f64, side: f64| -> DVec3 {
        let x = tau / p.cycle + offset + start;
        let c = x.floor();
        let u = x - c;
        let plant = |c: f64| {
            let tp = (c + stance / 2.0 - offset - start) * p.cycle;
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
    let mut b = PoseBuilder::new();
    for f in 0..frames {
        let t = f as f64 * dt;
        let tau = gait_clock(p, t);
        // The pace: 0 standing, 1 at full pace.
        let pace =
            ((gait_clock(p, t + 0.5 * dt) - gait_clock(p, t - 0.5 * dt)) / dt).clamp(0.0, 1.0);
        let phase = std::f64::consts::TAU * (tau / p.cycle + start);
        let (pos, psi) = path_at(tau);
        let yaw = DQuat::from_rotation_y(psi);
        let hip_height = 2.0 * LEG + ANKLE_HEIGHT - 8.0 + 1.5 * pace * (2.0 * phase).cos();
        let root = pos + DVec3::Y * hip_height;
        let pelvis = yaw * DQuat::from_rotation_y(0.07 * pace * phase.sin());
        b.world[joint::HIPS] = pelvis;
        let lean = DQuat::from_rotation_x((p.lean * pace).to_radians());
        b.world[joint::SPINE] = pelvis * lean;
        b.world[joint::CHEST] = yaw * DQuat::from_rotation_y(-0.05 * pace * phase.sin()) * lean;
        b.world[joint::NECK] = yaw * DQuat::from_rotation_x(-0.5 * (p.lean * pace).to_radians());
        b.world[joint::HEAD] = b.world[joint::NECK];
        for (leg, offset, side) in [(joint::LEG_L, 0.0, 1.0), (joint::LEG_R, 0.5, -1.0)] {
            let hip = root + pelvis * DVec3::new(9.0 * side, 0.0, 0.0);
            let ankle = foot(tau, offset, side);
            let (knee, ankle) = two_bone(hip, ankle, LEG, LEG, yaw * DVec3::Z);
            b.world[leg] = aim(pelvis, DVec3::NEG_Y, knee - hip);
            b.world[leg + 1] = aim(b.world[leg], DVec3::NEG_Y, ankle - knee);
            b.world[leg + 2] = yaw;
            b.world[leg + 3] = yaw;
        }
        for (arm, side) in [(joint::ARM_L, 1.0), (joint::ARM_R, -1.0)] {
            // Arms swing against the legs: the left arm forward while the right foot is.
            let swing = side * pace * p.arm_swing.to_radians() * (phase + 0.9).sin();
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
