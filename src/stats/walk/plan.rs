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

/// The planned steps along a smooth curve through the waypoints (a cubic Hermite curve per
/// segment, each waypoint's tangent the bisector of its two segments, scaled by the segment's
/// length): every segment is divided by arc length into whole steps of about `stride`; the
/// first (last) step of the path about `first` (`last`) long where given (a start or end step);
/// `extra` more cycle steps in the last segment (to put the last step on the other foot). Each
/// step's direction is the curve's tangent at its target, so a corner's turn is spread over the
/// steps around it while every waypoint stays a step's target.
pub(super) fn plan(
    waypoints: &[DVec3],
    stride: f64,
    first: Option<f64>,
    last: Option<f64>,
    extra: usize,
) -> Vec<Planned> {
    let segments = waypoints.len() - 1;
    let direction = |a: DVec3, b: DVec3| (b - a).normalize_or_zero();
    let tangent = |i: usize| -> DVec3 {
        let before = (i > 0).then(|| direction(waypoints[i - 1], waypoints[i]));
        let after = (i < segments).then(|| direction(waypoints[i], waypoints[i + 1]));
        match (before, after) {
            (Some(b), Some(a)) => (a + b).normalize_or(a),
            (Some(b), None) => b,
            (None, Some(a)) => a,
            (None, None) => DVec3::ZERO,
        }
    };
    let mut out = Vec::new();
    for s in 0..segments {
        let (p0, p1) = (waypoints[s], waypoints[s + 1]);
        let chord = (p1 - p0).length();
        let (m0, m1) = (tangent(s) * chord, tangent(s + 1) * chord);
        let point = |u: f64| {
            let (u2, u3) = (u * u, u * u * u);
            p0 * (2.0 * u3 - 3.0 * u2 + 1.0)
                + m0 * (u3 - 2.0 * u2 + u)
                + p1 * (-2.0 * u3 + 3.0 * u2)
                + m1 * (u3 - u2)
        };
        let slope = |u: f64| {
            let u2 = u * u;
            p0 * (6.0 * u2 - 6.0 * u)
                + m0 * (3.0 * u2 - 4.0 * u + 1.0)
                + p1 * (-6.0 * u2 + 6.0 * u)
                + m1 * (3.0 * u2 - 2.0 * u)
        };
        // Arc length table.
        const SAMPLES: usize = 200;
        let mut arc = vec![0.0; SAMPLES + 1];
        for k in 1..=SAMPLES {
            let (a, b) = (
                point((k - 1) as f64 / SAMPLES as f64),
                point(k as f64 / SAMPLES as f64),
            );
            arc[k] = arc[k - 1] + a.distance(b);
        }
        let length = arc[SAMPLES];
        let at_length = |l: f64| -> f64 {
            let k = arc.partition_point(|a| *a < l).clamp(1, SAMPLES);
            let (a, b) = (arc[k - 1], arc[k]);
            let w = if b > a { (l - a) / (b - a) } else { 0.0 };
            ((k - 1) as f64 + w.clamp(0.0, 1.0)) / SAMPLES as f64
        };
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
            let (target, u) = if i + 1 == count {
                (p1, 1.0)
            } else {
                let u = at_length(along);
                (point(u), u)
            };
            let d = slope(u).normalize_or_zero();
            out.push(Planned {
                target,
                direction: if d == DVec3::ZERO {
                    direction(p0, p1)
                } else {
                    d
                },
                waypoint: i + 1 == count,
            });
        }
    }
    out
}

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
        let corner = p.iter().position(|s| s.waypoint).unwrap();
        assert!(p[corner].target.distance(w[1]) < 1e-9 && p[p.len() - 1].target == w[2]);
        assert_eq!(p.iter().filter(|s| s.waypoint).count(), 2);
        // Whole steps of about the stride along the curve.
        let gaps: Vec<f64> = std::iter::once(p[0].target.distance(w[0]))
            .chain(p.windows(2).map(|a| a[0].target.distance(a[1].target)))
            .collect();
        assert!(gaps.iter().all(|g| (55.0..85.0).contains(g)), "{gaps:?}");
        // At the corner the heading is half way round; the turn is spread over its neighbours.
        let heading = p[corner].direction;
        assert!((heading.x - heading.z).abs() < 1e-9 && heading.x > 0.0);
        let before = p[corner - 1].direction;
        let after = p[corner + 1].direction;
        assert!(before.x > 0.0 && before.x < heading.x, "{before}");
        assert!(after.x > heading.x && after.x < 1.0, "{after}");
        // A start step of 30 and an end step of 20 take their own share of the path.
        let q = plan(&w, 70.0, Some(30.0), Some(20.0), 0);
        let first = q[0].target.length();
        assert!((20.0..40.0).contains(&first), "{first}");
        let last = q[q.len() - 1].target.distance(q[q.len() - 2].target);
        assert!((14.0..26.0).contains(&last), "{last}");
        assert_eq!(plan(&w, 70.0, Some(30.0), Some(20.0), 1).len(), q.len() + 1);
        assert_eq!(ground_point(UpAxis::Y, 1.0, 2.0), DVec3::new(1.0, 0.0, 2.0));
        assert_eq!(ground_point(UpAxis::Z, 1.0, 2.0), DVec3::new(1.0, 2.0, 0.0));
    }
}
