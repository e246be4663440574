//! Dynamic time warping of clips onto a reference clip, on root-normalized joint positions,
//! and resampling by interpolation (linear for translation, slerp for rotations).

use glam::{DQuat, DVec3};

/// Squared distance between two poses (sum over joints).
fn pose_distance(a: &[DVec3], b: &[DVec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.distance_squared(*y)).sum()
}

/// The alignment of a clip onto the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Alignment {
    /// Total cost along the optimal path divided by the path length.
    pub cost: f64,
    /// For each reference (canonical) frame, the matching source-frame time; non-decreasing.
    pub warp: Vec<f64>,
}

/// Aligns `clip` (Tc × J positions) to `reference` (Tr × J) with the symmetric step pattern
/// (match, insertion, deletion). The warp of reference frame i is the mean of the source frames
/// the optimal path matches to it.
pub fn align(reference: &[DVec3], clip: &[DVec3], joints: usize) -> Alignment {
    let (n, m) = (reference.len() / joints, clip.len() / joints);
    if n == 0 || m == 0 {
        return Alignment {
            cost: f64::INFINITY,
            warp: vec![0.0; n],
        };
    }
    // Accumulated cost, row-major n × m.
    let mut acc = vec![f64::INFINITY; n * m];
    for i in 0..n {
        for j in 0..m {
            let d = pose_distance(
                &reference[i * joints..(i + 1) * joints],
                &clip[j * joints..(j + 1) * joints],
            );
            let best = match (i, j) {
                (0, 0) => 0.0,
                (0, _) => acc[j - 1],
                (_, 0) => acc[(i - 1) * m],
                _ => acc[(i - 1) * m + j - 1]
                    .min(acc[(i - 1) * m + j])
                    .min(acc[i * m + j - 1]),
            };
            acc[i * m + j] = best + d;
        }
    }
    // Backtrack.
    let (mut i, mut j) = (n - 1, m - 1);
    let mut sum = vec![0.0; n];
    let mut count = vec![0usize; n];
    let mut length = 0usize;
    loop {
        sum[i] += j as f64;
        count[i] += 1;
        length += 1;
        if i == 0 && j == 0 {
            break;
        }
        if i == 0 {
            j -= 1;
        } else if j == 0 {
            i -= 1;
        } else {
            let diag = acc[(i - 1) * m + j - 1];
            let up = acc[(i - 1) * m + j];
            let left = acc[i * m + j - 1];
            if diag <= up && diag <= left {
                i -= 1;
                j -= 1;
            } else if up <= left {
                i -= 1;
            } else {
                j -= 1;
            }
        }
    }
    let warp = sum.iter().zip(&count).map(|(s, c)| s / *c as f64).collect();
    Alignment {
        cost: acc[n * m - 1] / length as f64,
        warp,
    }
}

/// Samples a clip at fractional source times: translation linearly, rotations by slerp
/// (rotations must already be continuous frame to frame).
pub fn resample(
    root: &[DVec3],
    rotations: &[DQuat],
    joints: usize,
    times: &[f64],
) -> (Vec<DVec3>, Vec<DQuat>) {
    let last = root.len().saturating_sub(1);
    let mut out_root = Vec::with_capacity(times.len());
    let mut out_rot = Vec::with_capacity(times.len() * joints);
    for &t in times {
        let t = t.clamp(0.0, last as f64);
        let a = (t.floor() as usize).min(last);
        let b = (a + 1).min(last);
        let u = t - a as f64;
        out_root.push(root[a].lerp(root[b], u));
        for j in 0..joints {
            let (qa, qb) = (rotations[a * joints + j], rotations[b * joints + j]);
            out_rot.push(if u == 0.0 { qa } else { qa.slerp(qb, u) });
        }
    }
    (out_root, out_rot)
}
