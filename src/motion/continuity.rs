//! Quaternion hemisphere continuity: `q` and `−q` are the same rotation, but the models
//! average and interpolate quaternion components, so the signs must be consistent.

use glam::DQuat;

/// Within a clip: flips each frame's quaternion into the hemisphere of the previous frame's,
/// joint by joint (`rotations` is T × J).
pub fn make_continuous(rotations: &mut [DQuat], joints: usize) {
    let frames = rotations.len() / joints.max(1);
    for f in 1..frames {
        for j in 0..joints {
            let prev = rotations[(f - 1) * joints + j];
            let q = &mut rotations[f * joints + j];
            if q.dot(prev) < 0.0 {
                *q = -*q;
            }
        }
    }
}

/// Across the clips of a primitive (all T × J on the same canonical frames): per joint and
/// canonical frame, flips every clip's quaternion into the hemisphere of the mean. The mean is
/// seeded by the reference clip's quaternion at that frame and re-estimated once, so clips that
/// turn beyond 90° stay consistent (unlike flipping towards one fixed frame).
pub fn align_across_clips(clips: &mut [Vec<DQuat>], joints: usize, reference: usize) {
    let Some(frames) = clips.first().map(|c| c.len() / joints.max(1)) else {
        return;
    };
    for k in 0..frames * joints {
        let mut mean = clips[reference][k];
        for _ in 0..2 {
            let mut sum = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);
            for clip in clips.iter() {
                let q = clip[k];
                sum += if q.dot(mean) < 0.0 { -q } else { q };
            }
            if sum.length() > 1e-12 {
                mean = sum.normalize();
            }
        }
        for clip in clips.iter_mut() {
            if clip[k].dot(mean) < 0.0 {
                clip[k] = -clip[k];
            }
        }
    }
}
