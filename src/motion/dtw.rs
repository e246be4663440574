//! Dynamic time warping of clips onto a reference clip, on root-normalized joint positions,
//! and resampling by interpolation (linear for translation, slerp for rotations).

use glam::{DQuat, DVec3};

/// Every pair's squared pose distance (sum over joints), `n × m` row-major for `n` poses of
/// `a` and `m` of `b` (`joints` positions each): `|x|² + |y|² − 2 x·y`, with the dot products
/// one matrix product (faer), several times faster than the per-cell sums of differences on
/// long clips. Clamped at 0 against rounding.
fn pose_distances(a: &[DVec3], b: &[DVec3], joints: usize) -> Vec<f64> {
    use faer::{Accum, Mat, MatRef, Par};
    let flat = |p: &[DVec3]| -> Vec<f64> { p.iter().flat_map(|v| v.to_array()).collect() };
    let norms = |p: &[DVec3]| -> Vec<f64> {
        p.chunks_exact(joints)
            .map(|pose| pose.iter().map(|v| v.length_squared()).sum())
            .collect()
    };
    let (n, m, w) = (a.len() / joints, b.len() / joints, 3 * joints);
    let (fa, fb) = (flat(&a[..n * joints]), flat(&b[..m * joints]));
    let mut dots = Mat::<f64>::zeros(n, m);
    faer::linalg::matmul::matmul(
        dots.as_mut(),
        Accum::Replace,
        MatRef::from_row_major_slice(&fa, n, w),
        MatRef::from_row_major_slice(&fb, m, w).transpose(),
        1.0,
        Par::Seq,
    );
    let (na, nb) = (norms(&a[..n * joints]), norms(&b[..m * joints]));
    let mut out = vec![0.0; n * m];
    for (i, row) in out.chunks_exact_mut(m.max(1)).enumerate().take(n) {
        for (j, d) in row.iter_mut().enumerate() {
            *d = (na[i] + nb[j] - 2.0 * dots[(i, j)]).max(0.0);
        }
    }
    out
}

/// The alignment of a clip onto the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Alignment {
    /// Total cost along the optimal path divided by the path length.
    pub cost: f64,
    /// For each reference (canonical) frame, the matching source-frame time; non-decreasing.
    pub warp: Vec<f64>,
}

/// Turns the pose distances (row-major, rows of `m`) into accumulated DTW costs in place: each
/// cell adds the cheapest of its diagonal, upper and left predecessors (the one there is on the
/// borders). The rows are slices, so the inner loop has no bounds checks or border cases.
fn accumulate(acc: &mut [f64], m: usize) {
    for j in 1..m {
        acc[j] += acc[j - 1];
    }
    for i in 1..acc.len() / m {
        let (done, rest) = acc.split_at_mut(i * m);
        let prev = &done[(i - 1) * m..];
        let row = &mut rest[..m];
        row[0] += prev[0];
        for j in 1..m {
            row[j] += prev[j - 1].min(prev[j]).min(row[j - 1]);
        }
    }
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
    // Accumulated cost, row-major n × m, over the pose distances.
    let mut acc = pose_distances(reference, clip, joints);
    accumulate(&mut acc, m);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// [`accumulate`] gives the bits of the cell-by-cell recursion with its border cases, on
    /// small integer distances (many ties) and on fractional ones, square and not.
    #[test]
    fn the_row_slices_accumulate_as_the_cell_recursion() {
        for (n, m, seed) in [(1, 1, 1u64), (1, 7, 2), (6, 1, 3), (9, 13, 4), (40, 31, 5)] {
            let mut state = seed;
            let mut next = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 33) as f64
            };
            let d: Vec<f64> = (0..n * m)
                .map(|c| {
                    if c % 2 == 0 {
                        next() % 4.0
                    } else {
                        next() / 7.3e6
                    }
                })
                .collect();
            let mut expected = d.clone();
            for i in 0..n {
                for j in 0..m {
                    let best = match (i, j) {
                        (0, 0) => 0.0,
                        (0, _) => expected[j - 1],
                        (_, 0) => expected[(i - 1) * m],
                        _ => expected[(i - 1) * m + j - 1]
                            .min(expected[(i - 1) * m + j])
                            .min(expected[i * m + j - 1]),
                    };
                    expected[i * m + j] = best + d[i * m + j];
                }
            }
            let mut acc = d.clone();
            accumulate(&mut acc, m);
            assert_eq!(acc, expected, "{n} × {m}");
        }
    }

    #[test]
    fn the_matrix_product_distances_equal_the_sums_of_squared_differences() {
        let joints = 4;
        // Poses far from the origin (centimetres) and close to each other: the case where
        // `|x|² + |y|² − 2 x·y` loses digits to cancellation.
        let pose = |t: f64| -> Vec<DVec3> {
            (0..joints)
                .map(|j| DVec3::new(150.0 + j as f64 * 20.0 + t.sin(), 90.0 - t, 40.0 * t.cos()))
                .collect()
        };
        let a: Vec<DVec3> = (0..7).flat_map(|i| pose(i as f64 * 0.1)).collect();
        let b: Vec<DVec3> = (0..5).flat_map(|i| pose(0.05 + i as f64 * 0.13)).collect();
        let got = pose_distances(&a, &b, joints);
        assert_eq!(got.len(), 7 * 5);
        for i in 0..7 {
            for j in 0..5 {
                let direct: f64 = (0..joints)
                    .map(|k| a[i * joints + k].distance_squared(b[j * joints + k]))
                    .sum();
                let scale = 1e-10 * (150.0f64 + 20.0 * joints as f64).powi(2);
                assert!((got[i * 5 + j] - direct).abs() < scale, "{i} {j}");
            }
        }
        // Identical poses are at distance zero, never below it.
        assert!(pose_distances(&a, &a, joints).iter().all(|d| *d >= 0.0));
    }
}
