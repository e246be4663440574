//! Forward kinematics of one feature frame with its adjoint: the squared joint-position error
//! against target positions and its gradient with respect to the (unnormalized) features.

use glam::{DMat3, DQuat, DVec3};

use crate::motion::Skeleton;

fn rows(r: [[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(r[0][0], r[1][0], r[2][0]),
        DVec3::new(r[0][1], r[1][1], r[2][1]),
        DVec3::new(r[0][2], r[1][2], r[2][2]),
    )
}

fn frobenius(a: &DMat3, b: &DMat3) -> f64 {
    a.x_axis.dot(b.x_axis) + a.y_axis.dot(b.y_axis) + a.z_axis.dot(b.z_axis)
}

/// Derivatives of the rotation matrix of a unit quaternion (w, x, y, z) by each component.
fn rotation_partials(w: f64, x: f64, y: f64, z: f64) -> [DMat3; 4] {
    [
        rows([
            [0.0, -2.0 * z, 2.0 * y],
            [2.0 * z, 0.0, -2.0 * x],
            [-2.0 * y, 2.0 * x, 0.0],
        ]),
        rows([
            [0.0, 2.0 * y, 2.0 * z],
            [2.0 * y, -4.0 * x, -2.0 * w],
            [2.0 * z, 2.0 * w, -4.0 * x],
        ]),
        rows([
            [-4.0 * y, 2.0 * x, 2.0 * w],
            [2.0 * x, 0.0, 2.0 * z],
            [-2.0 * w, 2.0 * z, -4.0 * y],
        ]),
        rows([
            [-4.0 * z, -2.0 * w, 2.0 * x],
            [2.0 * w, -4.0 * z, 2.0 * y],
            [2.0 * x, 2.0 * y, 0.0],
        ]),
    ]
}

/// Scratch buffers, reused across frames.
#[derive(Default)]
pub struct FkScratch {
    local: Vec<DMat3>,
    world: Vec<DMat3>,
    pos: Vec<DVec3>,
    gpos: Vec<DVec3>,
    gworld: Vec<DMat3>,
    unit: Vec<DQuat>,
    norm: Vec<f64>,
}

/// Σ_j |p_j(frame) − target_j|², and when `grad` is given, adds its gradient with respect to the
/// frame's features (root translation, then (w, x, y, z) per joint; quaternions are normalized
/// inside, so the gradient is tangent to the normalization).
pub fn frame_error(
    skeleton: &Skeleton,
    frame: &[f64],
    target: &[DVec3],
    scratch: &mut FkScratch,
    grad: Option<&mut [f64]>,
) -> f64 {
    let nj = skeleton.num_joints();
    let s = scratch;
    s.local.resize(nj, DMat3::IDENTITY);
    s.world.resize(nj, DMat3::IDENTITY);
    s.pos.resize(nj, DVec3::ZERO);
    s.unit.resize(nj, DQuat::IDENTITY);
    s.norm.resize(nj, 1.0);
    for j in 0..nj {
        let q = &frame[3 + 4 * j..7 + 4 * j];
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            .sqrt()
            .max(1e-12);
        let u = DQuat::from_xyzw(q[1] / n, q[2] / n, q[3] / n, q[0] / n);
        s.unit[j] = u;
        s.norm[j] = n;
        s.local[j] = DMat3::from_quat(u);
        match skeleton.joints[j].parent {
            None => {
                s.world[j] = s.local[j];
                s.pos[j] = DVec3::new(frame[0], frame[1], frame[2]);
            }
            Some(p) => {
                s.world[j] = s.world[p] * s.local[j];
                s.pos[j] = s.pos[p] + s.world[p] * skeleton.joints[j].bone;
            }
        }
    }
    let mut loss = 0.0;
    for (p, t) in s.pos.iter().zip(target) {
        loss += p.distance_squared(*t);
    }
    let Some(grad) = grad else { return loss };
    s.gpos.clear();
    s.gpos
        .extend(s.pos.iter().zip(target).map(|(p, t)| 2.0 * (*p - *t)));
    s.gworld.clear();
    s.gworld.resize(nj, DMat3::ZERO);
    for j in (0..nj).rev() {
        let g_local = match skeleton.joints[j].parent {
            Some(p) => {
                let gp = s.gpos[j];
                s.gpos[p] += gp;
                let b = skeleton.joints[j].bone;
                let outer = DMat3::from_cols(gp * b.x, gp * b.y, gp * b.z);
                let gw = s.gworld[j];
                s.gworld[p] += outer + gw * s.local[j].transpose();
                s.world[p].transpose() * gw
            }
            None => {
                grad[0] += s.gpos[j].x;
                grad[1] += s.gpos[j].y;
                grad[2] += s.gpos[j].z;
                s.gworld[j]
            }
        };
        let u = s.unit[j];
        let partials = rotation_partials(u.w, u.x, u.y, u.z);
        let du = [
            frobenius(&g_local, &partials[0]),
            frobenius(&g_local, &partials[1]),
            frobenius(&g_local, &partials[2]),
            frobenius(&g_local, &partials[3]),
        ];
        let uv = [u.w, u.x, u.y, u.z];
        let dot: f64 = du.iter().zip(&uv).map(|(a, b)| a * b).sum();
        for c in 0..4 {
            grad[3 + 4 * j + c] += (du[c] - uv[c] * dot) / s.norm[j];
        }
    }
    loss
}
