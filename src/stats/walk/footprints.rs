//! A walk's footprints: where each stance run pins its foot.

use glam::DVec3;

use crate::motion::{Pose, Side, Take, find_foot};

/// Per stance run of each foot (left runs first, in time order), the mean ankle position over
/// the run, moved down onto the floor (the lowest height that ankle reaches in the walk).
/// `stance` gives the stance foot of each frame of `take`.
pub fn footprints(take: &Take, stance: &[Option<Side>]) -> Vec<DVec3> {
    let sk = &take.skeleton;
    let up = sk.up;
    let n = take.num_frames().min(stance.len());
    let mut pose = Pose::new(sk);
    let feet: Vec<(Side, usize)> = [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|s| Some((s, find_foot(sk, s)?)))
        .collect();
    let mut tracks: Vec<Vec<DVec3>> = vec![Vec::with_capacity(n); feet.len()];
    for f in 0..n {
        pose.compute(take, f);
        for (track, (_, j)) in tracks.iter_mut().zip(&feet) {
            track.push(pose.positions[*j]);
        }
    }
    let mut out = Vec::new();
    for ((side, _), track) in feet.iter().zip(&tracks) {
        let floor = track
            .iter()
            .map(|p| p.dot(up.vector()))
            .fold(f64::INFINITY, f64::min);
        let mut f = 0;
        while f < n {
            if stance[f] != Some(*side) {
                f += 1;
                continue;
            }
            let start = f;
            while f < n && stance[f] == Some(*side) {
                f += 1;
            }
            let mean = track[start..f].iter().sum::<DVec3>() / (f - start) as f64;
            out.push(up.on_ground(mean) + up.vector() * floor);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_footprint_is_the_mean_of_its_run_on_the_floor() {
        // A two-joint rig whose "LeftFoot" slides from x = 0 to x = 3 over a four-frame run.
        let bvh = crate::bvh::Bvh::parse(
            b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT LeftFoot\n {\n  OFFSET 0 -10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 5\nFrame Time: 0.033333\n0 12 0 0 0 0 0 0 0\n1 10 0 0 0 0 0 0 0\n2 10 0 0 0 0 0 0 0\n3 10 0 0 0 0 0 0 0\n9 11 0 0 0 0 0 0 0\n",
        )
        .unwrap();
        let take = Take::from_bvh(&bvh).unwrap();
        let left = Some(Side::Left);
        let prints = footprints(&take, &[None, left, left, left, left]);
        assert_eq!(prints.len(), 1);
        // Mean x over frames 1..5 is (1 + 2 + 3 + 9) / 4; the floor is the lowest ankle (y 0).
        assert!(
            (prints[0] - DVec3::new(3.75, 0.0, 0.0)).length() < 1e-9,
            "{}",
            prints[0]
        );
    }
}
