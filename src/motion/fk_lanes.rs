//! [`frame_error`](super::fk_adjoint::frame_error) on four frames at once: the same forward
//! kinematics and adjoint with every scalar a lane of four frames, so that each operation is
//! one 4-wide vector instruction (AVX2 where the CPU has it, through `pulp`'s run-time
//! dispatch). The frames of one clip share the skeleton, so the lanes never diverge.
//!
//! The arithmetic is the scalar version's, operation for operation and in the same order (Rust
//! never fuses a multiply and an add on its own), so the results are equal to the last bit; a
//! test checks it. That matters: L-BFGS-B's path depends on the objective's last bits, and on
//! the paper-scale runs a one-ulp change of the summation order ended a fit at a 6 % higher
//! objective.

use glam::DVec3;

use super::Skeleton;
use super::fk_adjoint::{FkScratch, frame_error};

/// Frames per call of [`frame_errors`].
pub const LANES: usize = 4;

/// One value per frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct V([f64; LANES]);

impl V {
    #[inline(always)]
    fn splat(v: f64) -> V {
        V([v; LANES])
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> V {
        V(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, o: V, f: impl Fn(f64, f64) -> f64) -> V {
        V(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }
}

impl std::ops::Add for V {
    type Output = V;
    #[inline(always)]
    fn add(self, o: V) -> V {
        self.zip(o, |a, b| a + b)
    }
}

impl std::ops::Sub for V {
    type Output = V;
    #[inline(always)]
    fn sub(self, o: V) -> V {
        self.zip(o, |a, b| a - b)
    }
}

impl std::ops::Mul for V {
    type Output = V;
    #[inline(always)]
    fn mul(self, o: V) -> V {
        self.zip(o, |a, b| a * b)
    }
}

impl std::ops::Div for V {
    type Output = V;
    #[inline(always)]
    fn div(self, o: V) -> V {
        self.zip(o, |a, b| a / b)
    }
}

impl std::ops::AddAssign for V {
    #[inline(always)]
    fn add_assign(&mut self, o: V) {
        *self = *self + o;
    }
}

/// A 3-vector of lanes.
#[derive(Clone, Copy, Debug, Default)]
struct V3 {
    x: V,
    y: V,
    z: V,
}

impl V3 {
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }

    #[inline(always)]
    fn scale(self, s: V) -> V3 {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
}

/// A 3 × 3 matrix of lanes by columns (as glam's `DMat3`).
#[derive(Clone, Copy, Debug, Default)]
struct M3 {
    c: [V3; 3],
}

impl M3 {
    /// `self · v`.
    #[inline(always)]
    fn mul_vec(&self, v: V3) -> V3 {
        self.c[0]
            .scale(v.x)
            .add(self.c[1].scale(v.y))
            .add(self.c[2].scale(v.z))
    }

    /// `self · v` for a vector shared by the lanes.
    #[inline(always)]
    fn mul_const(&self, v: DVec3) -> V3 {
        self.mul_vec(V3 {
            x: V::splat(v.x),
            y: V::splat(v.y),
            z: V::splat(v.z),
        })
    }

    /// `self · o`.
    #[inline(always)]
    fn mul(&self, o: &M3) -> M3 {
        M3 {
            c: [
                self.mul_vec(o.c[0]),
                self.mul_vec(o.c[1]),
                self.mul_vec(o.c[2]),
            ],
        }
    }

    #[inline(always)]
    fn transpose(&self) -> M3 {
        let c = &self.c;
        M3 {
            c: [
                V3 {
                    x: c[0].x,
                    y: c[1].x,
                    z: c[2].x,
                },
                V3 {
                    x: c[0].y,
                    y: c[1].y,
                    z: c[2].y,
                },
                V3 {
                    x: c[0].z,
                    y: c[1].z,
                    z: c[2].z,
                },
            ],
        }
    }

    #[inline(always)]
    fn add(&self, o: &M3) -> M3 {
        M3 {
            c: [
                self.c[0].add(o.c[0]),
                self.c[1].add(o.c[1]),
                self.c[2].add(o.c[2]),
            ],
        }
    }

    /// The rotation of a unit quaternion (w, x, y, z), as `DMat3::from_quat`.
    #[inline(always)]
    fn from_quat([w, x, y, z]: [V; 4]) -> M3 {
        let (x2, y2, z2) = (x + x, y + y, z + z);
        let (xx, xy, xz) = (x * x2, x * y2, x * z2);
        let (yy, yz, zz) = (y * y2, y * z2, z * z2);
        let (wx, wy, wz) = (w * x2, w * y2, w * z2);
        let one = V::splat(1.0);
        M3 {
            c: [
                V3 {
                    x: one - (yy + zz),
                    y: xy + wz,
                    z: xz - wy,
                },
                V3 {
                    x: xy - wz,
                    y: one - (xx + zz),
                    z: yz + wx,
                },
                V3 {
                    x: xz + wy,
                    y: yz - wx,
                    z: one - (xx + yy),
                },
            ],
        }
    }
}

/// `⟨G, ∂R/∂q_c⟩` for the components (w, x, y, z), as `rotation_adjoint` of the scalar code.
#[inline(always)]
fn rotation_adjoint(g: &M3, [w, x, y, z]: [V; 4]) -> [V; 4] {
    let (g00, g01, g02) = (g.c[0].x, g.c[1].x, g.c[2].x);
    let (g10, g11, g12) = (g.c[0].y, g.c[1].y, g.c[2].y);
    let (g20, g21, g22) = (g.c[0].z, g.c[1].z, g.c[2].z);
    let (s01, s02, s12) = (g01 + g10, g02 + g20, g12 + g21);
    let (a01, a02, a21) = (g10 - g01, g02 - g20, g21 - g12);
    let (two, four) = (V::splat(2.0), V::splat(4.0));
    [
        two * (z * a01 + y * a02 + x * a21),
        two * (y * s01 + z * s02 + w * a21) - four * x * (g11 + g22),
        two * (x * s01 + w * a02 + z * s12) - four * y * (g00 + g22),
        two * (w * a01 + x * s02 + y * s12) - four * z * (g00 + g11),
    ]
}

/// Scratch buffers of [`frame_errors`], reused across calls.
#[derive(Default)]
pub struct LaneScratch {
    local: Vec<M3>,
    world: Vec<M3>,
    pos: Vec<V3>,
    gpos: Vec<V3>,
    gworld: Vec<M3>,
    unit: Vec<[V; 4]>,
    norm: Vec<V>,
    /// The frames' features, feature by feature.
    features: Vec<V>,
    /// Their gradient, feature by feature.
    gfeatures: Vec<V>,
}

/// The squared joint-position errors of [`LANES`] consecutive frames, one per frame:
/// `frames` holds them row after row (d features each), `targets` their nj target positions
/// each. With `grad` (the same rows' gradients), adds each frame's gradient to its row, as
/// `frame_error` does. Call it inside `pulp::Arch::dispatch` to get vector instructions.
#[inline(always)]
pub fn frame_errors(
    skeleton: &Skeleton,
    frames: &[f64],
    targets: &[DVec3],
    scratch: &mut LaneScratch,
    grad: Option<&mut [f64]>,
) -> [f64; LANES] {
    let nj = skeleton.num_joints();
    let d = 3 + 4 * nj;
    let s = scratch;
    // Transposed once: each feature of the four frames is one vector load below.
    s.features.clear();
    s.features
        .extend((0..d).map(|c| V(std::array::from_fn(|l| frames[l * d + c]))));
    let features = &s.features;
    let feature = |c: usize| features[c];
    s.local.resize(nj, M3::default());
    s.world.resize(nj, M3::default());
    s.pos.resize(nj, V3::default());
    s.unit.resize(nj, [V::default(); 4]);
    s.norm.resize(nj, V::default());
    for j in 0..nj {
        let q = [
            feature(3 + 4 * j),
            feature(4 + 4 * j),
            feature(5 + 4 * j),
            feature(6 + 4 * j),
        ];
        let n =
            (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).map(|v| v.sqrt().max(1e-12));
        let u = q.map(|c| c / n);
        s.unit[j] = u;
        s.norm[j] = n;
        s.local[j] = M3::from_quat(u);
        match skeleton.joints[j].parent {
            None => {
                s.world[j] = s.local[j];
                s.pos[j] = V3 {
                    x: feature(0),
                    y: feature(1),
                    z: feature(2),
                };
            }
            Some(p) => {
                s.world[j] = s.world[p].mul(&s.local[j]);
                s.pos[j] = s.pos[p].add(s.world[p].mul_const(skeleton.joints[j].bone));
            }
        }
    }
    let target = |j: usize| {
        let t: [DVec3; LANES] = std::array::from_fn(|l| targets[l * nj + j]);
        V3 {
            x: V(t.map(|t| t.x)),
            y: V(t.map(|t| t.y)),
            z: V(t.map(|t| t.z)),
        }
    };
    let mut loss = V::default();
    s.gpos.clear();
    for (j, p) in s.pos.iter().enumerate() {
        let t = target(j);
        let e = V3 {
            x: p.x - t.x,
            y: p.y - t.y,
            z: p.z - t.z,
        };
        loss += e.x * e.x + e.y * e.y + e.z * e.z;
        s.gpos.push(e.scale(V::splat(2.0)));
    }
    let Some(grad) = grad else { return loss.0 };
    s.gworld.clear();
    s.gworld.resize(nj, M3::default());
    // Each feature of a frame gets one term: stored, then added to its row at the end.
    s.gfeatures.clear();
    s.gfeatures.resize(d, V::default());
    let gfeatures = &mut s.gfeatures;
    let mut add = |c: usize, v: V| gfeatures[c] = v;
    for j in (0..nj).rev() {
        let g_local = match skeleton.joints[j].parent {
            Some(p) => {
                let gp = s.gpos[j];
                s.gpos[p] = s.gpos[p].add(gp);
                let b = skeleton.joints[j].bone;
                let outer = M3 {
                    c: [
                        gp.scale(V::splat(b.x)),
                        gp.scale(V::splat(b.y)),
                        gp.scale(V::splat(b.z)),
                    ],
                };
                let gw = s.gworld[j];
                s.gworld[p] = s.gworld[p].add(&outer.add(&gw.mul(&s.local[j].transpose())));
                s.world[p].transpose().mul(&gw)
            }
            None => {
                add(0, s.gpos[j].x);
                add(1, s.gpos[j].y);
                add(2, s.gpos[j].z);
                s.gworld[j]
            }
        };
        let u = s.unit[j];
        let du = rotation_adjoint(&g_local, u);
        let dot = du[0] * u[0] + du[1] * u[1] + du[2] * u[2] + du[3] * u[3];
        for c in 0..4 {
            add(3 + 4 * j + c, (du[c] - u[c] * dot) / s.norm[j]);
        }
    }
    for (l, row) in grad.chunks_exact_mut(d).enumerate() {
        for (g, v) in row.iter_mut().zip(&s.gfeatures) {
            *g += v.0[l];
        }
    }
    loss.0
}

/// The squared joint-position errors of a clip's frames, summed, as one `pulp` operation:
/// `pulp::Arch::new().dispatch(LaneFrames { … })` compiles the loop for the CPU's vector
/// instructions. Groups of [`LANES`] frames go through [`frame_errors`], the last `T mod 4`
/// through the scalar `frame_error`; the errors are summed frame after frame, as a loop over
/// `frame_error` sums them, so the total is that loop's to the last bit.
pub struct LaneFrames<'a> {
    pub skeleton: &'a Skeleton,
    /// Rows of d features.
    pub frames: &'a [f64],
    /// nj target positions per frame.
    pub targets: &'a [DVec3],
    /// The rows' gradients, added to.
    pub grad: Option<&'a mut [f64]>,
}

impl pulp::WithSimd for LaneFrames<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> f64 {
        let nj = self.skeleton.num_joints();
        let d = 3 + 4 * nj;
        let t = self.frames.len() / d;
        let whole = t - t % LANES;
        let mut scratch = LaneScratch::default();
        let mut grad = self.grad;
        let mut loss = 0.0;
        for f in (0..whole).step_by(LANES) {
            let rows = grad
                .as_deref_mut()
                .map(|grad| &mut grad[f * d..(f + LANES) * d]);
            let frames = &self.frames[f * d..(f + LANES) * d];
            let targets = &self.targets[f * nj..(f + LANES) * nj];
            for e in frame_errors(self.skeleton, frames, targets, &mut scratch, rows) {
                loss += e;
            }
        }
        let mut scratch = FkScratch::default();
        for f in whole..t {
            loss += frame_error(
                self.skeleton,
                &self.frames[f * d..(f + 1) * d],
                &self.targets[f * nj..(f + 1) * nj],
                &mut scratch,
                grad.as_deref_mut()
                    .map(|grad| &mut grad[f * d..(f + 1) * d]),
            );
        }
        loss
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Joint;

    #[test]
    fn four_frames_at_once_equal_the_scalar_frames() {
        // A branching skeleton: root, a chain of three, and a second child of the root.
        let joint = |name: &str, parent: Option<usize>, bone: [f64; 3]| Joint {
            name: name.into(),
            parent,
            bone: DVec3::from(bone),
        };
        let skeleton = Skeleton {
            joints: vec![
                joint("root", None, [0.0, 0.0, 0.0]),
                joint("a", Some(0), [0.0, 10.0, 1.0]),
                joint("b", Some(1), [3.0, 8.0, -2.0]),
                joint("c", Some(2), [0.5, 4.0, 0.0]),
                joint("d", Some(0), [-6.0, -1.0, 2.0]),
            ],
            ..crate::demo::demo_skeleton()
        };
        let nj = skeleton.num_joints();
        let d = 3 + 4 * nj;
        // Quaternions off the unit sphere, and different per frame.
        let frames: Vec<f64> = (0..LANES * d)
            .map(|i| ((i * 37 % 101) as f64 / 50.0 - 1.0) * if i % d < 3 { 20.0 } else { 1.0 })
            .collect();
        let targets: Vec<DVec3> = (0..LANES * nj)
            .map(|i| DVec3::new(i as f64, (i * 7 % 5) as f64 - 2.0, 3.0 - i as f64 * 0.5))
            .collect();
        // The scalar frames, one by one: their errors and gradients (added to 0.25).
        let scalar = |frames: &[f64], targets: &[DVec3]| {
            let mut scratch = FkScratch::default();
            let mut grad = vec![0.25; frames.len()];
            let losses: Vec<f64> = (0..frames.len() / d)
                .map(|f| {
                    frame_error(
                        &skeleton,
                        &frames[f * d..(f + 1) * d],
                        &targets[f * nj..(f + 1) * nj],
                        &mut scratch,
                        Some(&mut grad[f * d..(f + 1) * d]),
                    )
                })
                .collect();
            (losses, grad)
        };
        // The same operations in the same order: equal to the last bit.
        let (scalar_losses, scalar_grad) = scalar(&frames, &targets);
        let mut grad = vec![0.25; LANES * d];
        let mut scratch = LaneScratch::default();
        let losses = frame_errors(&skeleton, &frames, &targets, &mut scratch, Some(&mut grad));
        assert_eq!(losses.to_vec(), scalar_losses);
        assert_eq!(grad, scalar_grad);
        let no_grad = frame_errors(&skeleton, &frames, &targets, &mut scratch, None);
        assert_eq!(no_grad, losses);
        // A clip of two groups and a tail of three, through the dispatched loop, summed frame
        // after frame.
        let mut clip = frames.clone();
        clip.extend(frames.iter().rev());
        clip.extend(&frames[..3 * d]);
        let mut clip_targets = targets.clone();
        clip_targets.extend(targets.iter().rev());
        clip_targets.extend(&targets[..3 * nj]);
        let mut grad = vec![0.25; clip.len()];
        let total = pulp::Arch::new().dispatch(LaneFrames {
            skeleton: &skeleton,
            frames: &clip,
            targets: &clip_targets,
            grad: Some(&mut grad),
        });
        let (scalar_losses, scalar_grad) = scalar(&clip, &clip_targets);
        let mut scalar_total = 0.0;
        for e in scalar_losses {
            scalar_total += e;
        }
        assert_eq!(total, scalar_total);
        assert_eq!(grad, scalar_grad);
    }
}
