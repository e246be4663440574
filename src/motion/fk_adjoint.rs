//! Forward kinematics of one feature frame with its adjoint: the squared joint-position error
//! against target positions and its gradient with respect to the (unnormalized) features.

use glam::{DMat3, DQuat, DVec3};

use super::Skeleton;

/// The derivatives of `⟨G, R(q)⟩` (the Frobenius product) by the components (w, x, y, z) of a
/// unit quaternion, `R(q)` its rotation matrix: each `⟨G, ∂R/∂q_c⟩` written out, 30
/// products instead of four 3 × 3 partial matrices and their products.
fn rotation_adjoint(g: &DMat3, q: DQuat) -> [f64; 4] {
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    // g_rc: row r, column c (glam stores columns).
    let (g00, g01, g02) = (g.x_axis.x, g.y_axis.x, g.z_axis.x);
    let (g10, g11, g12) = (g.x_axis.y, g.y_axis.y, g.z_axis.y);
    let (g20, g21, g22) = (g.x_axis.z, g.y_axis.z, g.z_axis.z);
    let (s01, s02, s12) = (g01 + g10, g02 + g20, g12 + g21);
    let (a01, a02, a21) = (g10 - g01, g02 - g20, g21 - g12);
    [
        2.0 * (z * a01 + y * a02 + x * a21),
        2.0 * (y * s01 + z * s02 + w * a21) - 4.0 * x * (g11 + g22),
        2.0 * (x * s01 + w * a02 + z * s12) - 4.0 * y * (g00 + g22),
        2.0 * (w * a01 + x * s02 + y * s12) - 4.0 * z * (g00 + g11),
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
        let du = rotation_adjoint(&g_local, u);
        let uv = [u.w, u.x, u.y, u.z];
        let dot: f64 = du.iter().zip(&uv).map(|(a, b)| a * b).sum();
        for c in 0..4 {
            grad[3 + 4 * j + c] += (du[c] - uv[c] * dot) / s.norm[j];
        }
    }
    loss
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rotation_adjoint_is_the_derivative_of_the_frobenius_product() {
        let g = DMat3::from_cols(
            DVec3::new(0.3, -1.2, 0.7),
            DVec3::new(2.0, 0.1, -0.4),
            DVec3::new(-0.9, 0.5, 1.6),
        );
        let frobenius = |a: &DMat3, b: &DMat3| {
            a.x_axis.dot(b.x_axis) + a.y_axis.dot(b.y_axis) + a.z_axis.dot(b.z_axis)
        };
        for q in [
            DQuat::from_xyzw(0.1, -0.5, 0.3, 0.8).normalize(),
            DQuat::from_xyzw(-0.7, 0.2, 0.6, -0.1).normalize(),
        ] {
            let got = rotation_adjoint(&g, q);
            // glam's matrix of a quaternion is the same quadratic polynomial off the unit
            // sphere, so central differences are exact up to rounding.
            let h = 1e-6;
            for (c, got) in got.iter().enumerate() {
                let mut plus = [q.w, q.x, q.y, q.z];
                let mut minus = plus;
                plus[c] += h;
                minus[c] -= h;
                let m = |v: [f64; 4]| DMat3::from_quat(DQuat::from_xyzw(v[1], v[2], v[3], v[0]));
                let fd = (frobenius(&g, &m(plus)) - frobenius(&g, &m(minus))) / (2.0 * h);
                assert!((fd - got).abs() < 1e-8, "component {c}: {fd} against {got}");
            }
        }
    }
}
