//! Planning a path into steps, and the inertialization that joins them.

use glam::DVec3;

/// Quintic inertialization offset at time `t` (Bollo 2016): starts at `x0` with velocity
/// `v0` and reaches 0 with zero velocity and acceleration at `t1`.
pub(super) fn inertialize(x0: f64, v0: f64, t1: f64, t: f64) -> f64 {
    let mut t1 = t1;
    if x0 * v0 < 0.0 {
        t1 = t1.min(-5.0 * x0 / v0);
    }
    if t >= t1 || t1 <= 0.0 {
        return 0.0;
    }
    let a0 = (-8.0 * v0 * t1 - 20.0 * x0) / (t1 * t1);
    let a = -(a0 * t1 * t1 + 6.0 * v0 * t1 + 12.0 * x0) / (2.0 * t1.powi(5));
    let b = (3.0 * a0 * t1 * t1 + 16.0 * v0 * t1 + 30.0 * x0) / (2.0 * t1.powi(4));
    let c = -(3.0 * a0 * t1 * t1 + 12.0 * v0 * t1 + 20.0 * x0) / (2.0 * t1.powi(3));
    ((((a * t + b) * t + c) * t + 0.5 * a0) * t + v0) * t + x0
}

/// One planned step: its target (the root's ground position at its last frame), the path
/// direction there, and whether the target is a waypoint.
pub(super) struct Planned {
    pub(super) target: DVec3,
    pub(super) direction: DVec3,
    pub(super) waypoint: bool,
}

/// The planned steps: every segment divided into whole steps of about `stride`; the first
/// (last) step of the path about `first` (`last`) long where given (a start or end step);
/// `extra` more cycle steps in the last segment (to put the last step on the other foot).
pub(super) fn plan(
    waypoints: &[DVec3],
    stride: f64,
    first: Option<f64>,
    last: Option<f64>,
    extra: usize,
) -> Vec<Planned> {
    let mut targets = Vec::new();
    let segments = waypoints.len() - 1;
    for (s, w) in waypoints.windows(2).enumerate() {
        let length = (w[1] - w[0]).length();
        let head = first.filter(|_| s == 0);
        let tail = last.filter(|_| s + 1 == segments);
        let fixed = head.unwrap_or(0.0) + tail.unwrap_or(0.0);
        let specials = usize::from(head.is_some()) + usize::from(tail.is_some());
        let cycles = ((length - fixed).max(0.0) / stride).round() as usize;
        let cycles = if cycles + specials == 0 { 1 } else { cycles };
        let cycles = cycles + if s + 1 == segments { extra } else { 0 };
        // Nominal lengths, scaled so they add up to the segment.
        let mut lengths: Vec<f64> = head.into_iter().collect();
        lengths.extend(std::iter::repeat_n(stride, cycles));
        lengths.extend(tail);
        let scale = length / lengths.iter().sum::<f64>();
        let mut along = 0.0;
        let count = lengths.len();
        for (i, l) in lengths.into_iter().enumerate() {
            along += l * scale;
            targets.push(if i + 1 == count {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * (along / length)
            });
        }
    }
    let last_dir = (waypoints[waypoints.len() - 1] - waypoints[waypoints.len() - 2]).normalize();
    let first_dir = (waypoints[1] - waypoints[0]).normalize();
    // The heading of step m: the direction from 2 targets before to 2 after, so a corner's
    // turn is spread over about four steps.
    let at = |i: isize| -> DVec3 {
        if i < 0 {
            waypoints[0] + first_dir * (stride * i as f64)
        } else if (i as usize) < targets.len() {
            targets[i as usize]
        } else {
            targets[targets.len() - 1]
                + last_dir * (stride * (i as usize + 1 - targets.len()) as f64)
        }
    };
    (0..targets.len())
        .map(|m| {
            let m = m as isize;
            let dir = (at(m + HEADING_REACH) - at(m - HEADING_REACH)).normalize_or_zero();
            let dir = if dir == DVec3::ZERO { last_dir } else { dir };
            let target = targets[m as usize];
            Planned {
                target,
                direction: dir,
                waypoint: waypoints.iter().any(|w| w.distance(target) < 1e-9),
            }
        })
        .collect()
}

/// How many steps ahead and behind the heading of a step looks along the path.
const HEADING_REACH: isize = 2;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::UpAxis;
    use crate::stats::walk::ground_point;
    #[test]
    fn inertialization_starts_at_the_offset_and_ends_at_rest() {
        for (x0, v0) in [(1.0, 0.0), (1.0, 3.0), (-2.0, 1.0), (0.5, -10.0)] {
            let t1 = 0.25;
            assert!((inertialize(x0, v0, t1, 0.0) - x0).abs() < 1e-12);
            let h = 1e-6;
            let slope = (inertialize(x0, v0, t1, h) - inertialize(x0, v0, t1, 0.0)) / h;
            assert!(
                (slope - v0).abs() < 1e-3 * (1.0 + v0.abs()),
                "{slope} vs {v0}"
            );
            assert_eq!(inertialize(x0, v0, t1, t1), 0.0);
            assert!(inertialize(x0, v0, t1, t1 - 1e-4).abs() < 1e-6);
        }
    }

    #[test]
    fn the_plan_hits_every_waypoint_with_whole_steps() {
        let w = [
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, 300.0),
            DVec3::new(300.0, 0.0, 300.0),
        ];
        let p = plan(&w, 70.0, None, None, 0);
        assert_eq!(p.len(), 4 + 4);
        assert!(p[3].target.distance(w[1]) < 1e-9 && p[7].target.distance(w[2]) < 1e-9);
        assert!(p[3].waypoint && p[7].waypoint && !p[2].waypoint);
        // At the corner the heading is half way round; the turn is spread over its neighbours.
        let corner = p[3].direction;
        assert!(p[4].direction.x > corner.x && p[4].direction.x < 1.0);
        assert!((corner.x - corner.z).abs() < 1e-9 && corner.x > 0.0);
        // A start step of 30 and an end step of 20 take their own share of the path.
        let p = plan(&w, 70.0, Some(30.0), Some(20.0), 0);
        assert_eq!(p.len(), 5 + 5);
        let first = p[0].target.length();
        assert!((first - 30.0 * 300.0 / 310.0).abs() < 1e-9, "{first}");
        let last = p[9].target.distance(p[8].target);
        assert!((last - 20.0 * 300.0 / 300.0).abs() < 1e-9, "{last}");
        assert!(p[4].waypoint && p[9].waypoint && !p[8].waypoint);
        assert_eq!(plan(&w, 70.0, Some(30.0), Some(20.0), 1).len(), 11);
        assert_eq!(ground_point(UpAxis::Y, 1.0, 2.0), DVec3::new(1.0, 0.0, 2.0));
        assert_eq!(ground_point(UpAxis::Z, 1.0, 2.0), DVec3::new(1.0, 2.0, 0.0));
    }
}
