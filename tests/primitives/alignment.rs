//! Alignment of real clips: DTW against a known warp, root normalization of a rotated clip and
//! quaternion continuity through a 180-degree turn.

use super::*;

#[test]
fn dtw_recovers_a_known_warp_of_a_real_clip() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let take =
        take(&shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh"))
            .promote_moving_child_root()
            .unwrap();
    let sk = take.skeleton.clone();
    let nj = sk.num_joints();
    let mut clip = Clip::from_take(&take, 40, 100, "c".into(), "f".into());
    make_continuous(&mut clip.rotations, nj);
    normalize_root(&sk, &mut clip.root, &mut clip.rotations);
    let t = clip.num_frames() as f64;
    // A smooth monotonic warp g: output frame i of 80 reads source time g(i).
    let m = 80;
    let g = |i: f64| {
        let u = i / (m - 1) as f64;
        (t - 1.0)
            * (u + 0.12 * (2.0 * std::f64::consts::PI * u).sin() / (2.0 * std::f64::consts::PI))
    };
    let times: Vec<f64> = (0..m).map(|i| g(i as f64)).collect();
    let (root, rot) = resample(&clip.root, &clip.rotations, nj, &times);
    let warped = Clip {
        root,
        rotations: rot,
        ..clip.clone()
    };
    // Align the warped clip onto the original: reference frame r matches warped time g⁻¹(r).
    let a = align(&clip.positions(&sk), &warped.positions(&sk), nj);
    for (r, w) in a.warp.iter().enumerate() {
        let (mut lo, mut hi) = (0.0, (m - 1) as f64);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if g(mid) < r as f64 {
                lo = mid
            } else {
                hi = mid
            }
        }
        assert!((w - lo).abs() <= 1.0, "frame {r}: warp {w}, truth {lo}");
    }
}

fn rotated_about_up(take: &Take, degrees: f64, shift: DVec3) -> Take {
    let up = take.skeleton.up.vector();
    let r = DQuat::from_axis_angle(up, degrees.to_radians());
    let nj = take.skeleton.num_joints();
    let mut out = take.clone();
    for f in 0..take.num_frames() {
        out.root_translation[f] = r * take.root_translation[f] + shift;
        out.rotations[f * nj] = r * take.rotations[f * nj];
    }
    out
}

#[test]
fn a_clip_rotated_180_degrees_normalizes_to_the_same_clip() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    for file in [
        "cmu-iclone/007_03.bvh",
        "xia-style/neutral_01_000.bvh",
        "bandai-namco/dataset-2/data/dataset-2_walk_normal_002.bvh",
    ] {
        let mut original = take(&shared.join("mocap").join(file));
        if let Some(p) = original.promote_moving_child_root() {
            original = p;
        }
        let sk = original.skeleton.clone();
        let shift = DVec3::new(50.0, 30.0, -20.0);
        let shift = shift - sk.up.vector() * shift.dot(sk.up.vector());
        let turned = rotated_about_up(&original, 180.0, shift);
        let n = original.num_frames().min(60);
        let normalized = |t: &Take| {
            let mut c = Clip::from_take(t, 0, n, "c".into(), "f".into());
            c.placement = normalize_root(&sk, &mut c.root, &mut c.rotations);
            c
        };
        let (a, b) = (normalized(&original), normalized(&turned));
        let (pa, pb) = (a.positions(&sk), b.positions(&sk));
        let worst = pa
            .iter()
            .zip(&pb)
            .map(|(x, y)| x.distance(*y))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9 * sk.height, "{file}: differ by {worst}");
        // Starts on the floor origin, facing the canonical direction.
        let up = sk.up.vector();
        assert!((a.root[0] - up * a.root[0].dot(up)).length() < 1e-9 * sk.height);
        // And the placement puts it back.
        let (back, _) = b
            .placement
            .restore(b.root[5], b.rotations[5 * sk.num_joints()]);
        assert!((back - turned.root_translation[5]).length() < 1e-9 * sk.height);
    }
}

#[test]
fn quaternion_continuity_on_a_clip_turning_180_degrees() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let base = take(&shared.join("mocap/cmu-iclone/007_03.bvh"));
    let nj = base.skeleton.num_joints();
    let up = base.skeleton.up.vector();
    let n = base.num_frames();
    let turning = |total: f64| {
        let mut t = base.clone();
        for f in 0..n {
            let r = DQuat::from_axis_angle(up, (total * f as f64 / (n - 1) as f64).to_radians());
            t.rotations[f * nj] = r * base.rotations[f * nj];
        }
        Clip::from_take(&t, 0, n, "c".into(), "f".into())
    };
    let mut a = turning(180.0);
    let mut b = turning(200.0);
    let truth_a = a.rotations.clone();
    // Scramble signs, and put clip b entirely in the other hemisphere.
    for (i, q) in a.rotations.iter_mut().enumerate() {
        if i % 3 == 0 {
            *q = -*q;
        }
    }
    b.rotations.iter_mut().for_each(|q| *q = -*q);
    make_continuous(&mut a.rotations, nj);
    make_continuous(&mut b.rotations, nj);
    for f in 1..n {
        for j in 0..nj {
            assert!(a.rotations[f * nj + j].dot(a.rotations[(f - 1) * nj + j]) > 0.0);
        }
    }
    // Same rotations as before the scrambling.
    for (q, t) in a.rotations.iter().zip(&truth_a) {
        assert!((q.dot(*t).abs() - 1.0).abs() < 1e-12);
    }
    let mut clips = vec![a.rotations.clone(), b.rotations.clone()];
    align_across_clips(&mut clips, nj, 0);
    for (k, (qa, qb)) in clips[0].iter().zip(&clips[1]).enumerate() {
        assert!(qa.dot(*qb) > 0.0, "frame {} joint {}", k / nj, k % nj);
    }
    // The root at the end has turned 180° from its start, yet stays continuous: the naive
    // flip towards frame 0 would have put it in the other hemisphere of its neighbour.
    let (first, last) = (clips[0][0], clips[0][(n - 1) * nj]);
    assert!(
        first.dot(last).abs() < 0.2,
        "the test clip really turns: {}",
        first.dot(last)
    );
}
