//! Where the floor is under a skeleton's clips: the lowest point of its feet and toes.

use glam::DVec3;

use super::names::{Side, find_foot};
use super::skeleton::Skeleton;

/// The feet (the ankles found by name) and every joint below them (toes), in joint order.
pub fn foot_chain(sk: &Skeleton) -> Vec<usize> {
    let mut in_chain = vec![false; sk.num_joints()];
    for f in [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|s| find_foot(sk, s))
    {
        in_chain[f] = true;
    }
    // Parents precede children.
    for (j, joint) in sk.joints.iter().enumerate() {
        if let Some(p) = joint.parent
            && in_chain[p]
        {
            in_chain[j] = true;
        }
    }
    (0..sk.num_joints()).filter(|&j| in_chain[j]).collect()
}

/// The floor under clips (each frames × joints positions, plus an offset): the lowest point of
/// the feet and their descendant joints (toes); where a rig ends at the ankle, the ankle less
/// 4 % of the standing height (about the ankle's height above the sole). 0 without feet or
/// positions.
pub fn lowest_foot_point<'a>(
    sk: &Skeleton,
    clips: impl Iterator<Item = (&'a [DVec3], DVec3)>,
) -> f64 {
    let (nj, up) = (sk.num_joints(), sk.up.vector());
    let chain = foot_chain(sk);
    if chain.is_empty() || nj == 0 {
        return 0.0;
    }
    let feet = [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|s| find_foot(sk, s))
        .count();
    let toes = chain.len() > feet;
    let lowest = clips
        .flat_map(|(positions, offset)| {
            positions
                .chunks_exact(nj)
                .flat_map(|frame| chain.iter().map(|&j| (frame[j] + offset).dot(up)))
                .collect::<Vec<_>>()
        })
        .fold(f64::INFINITY, f64::min);
    match (lowest.is_finite(), toes) {
        (false, _) => 0.0,
        (true, true) => lowest,
        (true, false) => lowest - 0.04 * sk.height,
    }
}
