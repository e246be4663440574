//! Steps from foot contacts and rest: the stance steps between heel strikes, and the start and
//! end steps that join a walk to standing (the rule of [`super::segment_steps`], in its module
//! docs).

use glam::DVec3;

use super::names::Side;
use super::units::UpAxis;

/// Every joint slower than this (cm/s) means the whole body is at rest: what a standing
/// stretch (the `stand` primitive's clips) requires, and what the quality report calls rest.
pub const REST_SPEED_CM: f64 = 20.0;

/// Thresholds of the contact detector and the step filter.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepParams {
    pub height_fraction: f64,
    pub speed_fraction: f64,
    pub min_gap_s: f64,
    pub min_contact_s: f64,
    pub min_step_s: f64,
    pub max_step_s: f64,
    /// The root is still below this fraction of the standing height per second.
    pub still_speed_fraction: f64,
    /// Shortest rest that starts or ends a walk.
    pub min_rest_s: f64,
    /// How much of the rest a start (end) step keeps before (after) it, where the rest is that
    /// long: a clip that begins well inside the stillness, not where the body starts to move.
    pub lead_s: f64,
    /// Shortest standing stretch.
    pub min_stand_s: f64,
    /// A standing stretch has every joint slower than this (cm/s, over ±0.1 s), not only the
    /// feet planted and the hips still: a hand being raised is not standing.
    pub stand_speed_cm: f64,
    /// Longest settle an end step may end with: after its closing strike both feet stay
    /// planted while the body comes to rest (a weight shift before standing still).
    pub max_settle_s: f64,
    /// Override of the left foot joint name.
    pub left_foot: Option<String>,
    /// Override of the right foot joint name.
    pub right_foot: Option<String>,
}

impl Default for StepParams {
    fn default() -> Self {
        StepParams {
            height_fraction: 0.05,
            speed_fraction: 0.5,
            min_gap_s: 0.06,
            min_contact_s: 0.06,
            min_step_s: 0.3,
            max_step_s: 1.2,
            still_speed_fraction: 0.06,
            min_rest_s: 0.25,
            lead_s: 0.5,
            min_stand_s: 0.5,
            stand_speed_cm: REST_SPEED_CM,
            max_settle_s: 2.5,
            left_foot: None,
            right_foot: None,
        }
    }
}

/// Where a step stands in a walk; `Stand` names the standing stretches (no stance side; they
/// are [`Segmentation::standing`], never in `steps`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepKind {
    Start,
    Cycle,
    End,
    Stand,
}

impl StepKind {
    /// The word used in primitive names: `walk_…` for cycles, `walkStart_…`, `walkEnd_…`.
    pub fn name_suffix(self) -> &'static str {
        match self {
            StepKind::Cycle => "",
            StepKind::Start => "Start",
            StepKind::End => "End",
            StepKind::Stand => "Stand",
        }
    }
}

/// Which way a step travels, from the root's ground travel over the step against the facing
/// (the hips' heading) at its start: within 45° of the facing `forward`, within 45° of its
/// back `backward`, else `left` / `right` (a step that barely travels counts as forward).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepDirection {
    Forward,
    Backward,
    Left,
    Right,
}

impl StepDirection {
    /// Every direction.
    pub const ALL: [StepDirection; 4] = [
        StepDirection::Forward,
        StepDirection::Backward,
        StepDirection::Left,
        StepDirection::Right,
    ];

    /// The direction of a ground travel `travel` for a body facing `facing` (`up` the up axis).
    pub fn of(travel: DVec3, facing: DVec3, up: UpAxis, min_travel: f64) -> StepDirection {
        let (t, f) = (up.on_ground(travel), up.on_ground(facing));
        let up = up.vector();
        if t.length() < min_travel || f.length() < 1e-12 {
            return StepDirection::Forward;
        }
        // Signed angle from the facing to the travel about `up`: positive is to the left.
        let angle = f.cross(t).dot(up).atan2(f.dot(t)).to_degrees();
        match angle {
            a if a.abs() <= 45.0 => StepDirection::Forward,
            a if a.abs() >= 135.0 => StepDirection::Backward,
            a if a > 0.0 => StepDirection::Left,
            _ => StepDirection::Right,
        }
    }
}

/// One stance step: frames `start..end` (end exclusive), `side` = the stance foot.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Step {
    pub side: Side,
    pub start: usize,
    pub end: usize,
    pub kind: StepKind,
    pub direction: StepDirection,
}

/// A contact interval `start..end` (end exclusive).
pub type Interval = (usize, usize);

/// Runs of `true`, `start..end`.
pub(crate) fn intervals(on: &[bool]) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &v) in on.iter().enumerate() {
        match (v, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, on.len()));
    }
    out
}

/// Closes gaps shorter than `min_gap` frames, then drops intervals shorter than `min_len`.
pub(crate) fn clean_intervals(raw: &[Interval], min_gap: usize, min_len: usize) -> Vec<Interval> {
    let mut merged: Vec<Interval> = Vec::new();
    for &(s, e) in raw {
        match merged.last_mut() {
            Some(last) if s - last.1 < min_gap => last.1 = e,
            _ => merged.push((s, e)),
        }
    }
    merged.retain(|(s, e)| e - s >= min_len);
    merged
}

/// The frames at rest: both feet in contact (`mask`) and the root's ground speed below
/// `still_speed`, short gaps closed and stretches shorter than `min_len` frames dropped.
pub(crate) fn rest_intervals(
    mask: &[[bool; 2]],
    root_speeds: &[f64],
    still_speed: f64,
    min_gap: usize,
    min_len: usize,
) -> Vec<Interval> {
    let on: Vec<bool> = mask
        .iter()
        .zip(root_speeds)
        .map(|(m, &s)| m[0] && m[1] && s < still_speed)
        .collect();
    clean_intervals(&intervals(&on), min_gap, min_len)
}

/// Heel strikes in time order (contacts under way on frame 0 have none); of consecutive
/// strikes of one foot only the first is kept, so the sides alternate.
fn strikes(contacts: &[Vec<Interval>; 2]) -> Vec<(usize, Side)> {
    let mut out: Vec<(usize, Side)> = Vec::new();
    for (k, side) in [Side::Left, Side::Right].into_iter().enumerate() {
        out.extend(
            contacts[k]
                .iter()
                .filter(|(s, _)| *s > 0)
                .map(|(s, _)| (*s, side)),
        );
    }
    out.sort_by_key(|&(f, s)| (f, s == Side::Right));
    out.dedup_by(|b, a| a.1 == b.1);
    out
}

/// Every step of a take of `n` frames at `fps`: cycle steps from strike to strike (none across
/// a rest), a start step out of each rest that a strike follows, an end step into each rest
/// that two strikes precede; sorted by their first frame.
pub(crate) fn steps_from_contacts(
    contacts: &[Vec<Interval>; 2],
    rests: &[Interval],
    n: usize,
    fps: f64,
    params: &StepParams,
) -> Vec<Step> {
    let strikes = strikes(contacts);
    let frames_of = |s: f64| (s * fps).round() as usize;
    let (min_step, max_step) = (frames_of(params.min_step_s), frames_of(params.max_step_s));
    let max_settle = frames_of(params.max_settle_s);
    let lead = frames_of(params.lead_s.max(params.min_rest_s));
    let across_rest = |s: usize, e: usize| rests.iter().any(|&(a, b)| a < e && b > s);
    let step = |side, start, end, kind| Step {
        side,
        start,
        end,
        kind,
        direction: StepDirection::Forward,
    };
    let mut steps: Vec<Step> = strikes
        .windows(2)
        .filter(|w| {
            let (s, e) = (w[0].0, w[1].0);
            (min_step..=max_step).contains(&(e - s)) && !across_rest(s, e)
        })
        .map(|w| step(w[0].1, w[0].0, w[1].0, StepKind::Cycle))
        .collect();
    let in_contact = |k: usize, f: usize| contacts[k].iter().any(|&(s, e)| s <= f && f < e);
    for (r, &(s0, s1)) in rests.iter().enumerate() {
        let previous_end = if r > 0 { rests[r - 1].1 } else { 0 };
        let next_start = rests.get(r + 1).map_or(n, |x| x.0);
        // Start: the rest's last `lead` frames (or all of it), then one foot swings to the first strike while
        // the other stays planted.
        if let Some(&(e1, swing)) = strikes.iter().find(|&&(f, _)| f >= s1 && f < next_start) {
            let stance = swing.other();
            let k = usize::from(stance == Side::Right);
            let planted = (s1..e1).filter(|&f| in_contact(k, f)).count();
            if e1 - s1 <= max_step && 5 * planted >= 4 * (e1 - s1) {
                steps.push(step(stance, s1 - lead.min(s1 - s0), e1, StepKind::Start));
            }
        }
        // End: from the stance foot's last strike, the other foot closes (its strike) and the
        // body comes to rest, at once or after a settle on both feet; the step takes the
        // rest's first `lead` frames too.
        let before: Vec<&(usize, Side)> = strikes
            .iter()
            .filter(|&&(f, _)| f <= s0 && f >= previous_end)
            .collect();
        let settles = |from: usize, to: usize| {
            let both = (from..to)
                .filter(|&f| in_contact(0, f) && in_contact(1, f))
                .count();
            to - from <= max_settle && 5 * both >= 4 * (to - from)
        };
        if let [.., &(k_prev, stance), &(k_last, _)] = before[..]
            && (min_step..=max_step).contains(&(k_last - k_prev))
            && (s0 - k_last <= max_step || settles(k_last, s0))
        {
            steps.retain(|s| s.start != k_prev);
            let end = (s0 + lead).min(s1);
            steps.push(step(stance, k_prev, end, StepKind::End));
        }
    }
    steps.sort_by_key(|s| (s.start, s.end));
    steps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_close_and_blips_drop() {
        let raw = [(0, 5), (6, 10), (20, 21), (30, 40)];
        assert_eq!(clean_intervals(&raw, 2, 3), vec![(0, 10), (30, 40)]);
    }

    #[test]
    fn steps_alternate_from_strikes() {
        let left = vec![(10, 25), (40, 55), (70, 85)];
        let right = vec![(0, 12), (25, 40), (55, 70)];
        let params = StepParams::default();
        let steps = steps_from_contacts(&[left, right], &[], 100, 30.0, &params);
        let got: Vec<(Side, usize, usize)> =
            steps.iter().map(|s| (s.side, s.start, s.end)).collect();
        assert_eq!(
            got,
            vec![
                (Side::Left, 10, 25),
                (Side::Right, 25, 40),
                (Side::Left, 40, 55),
                (Side::Right, 55, 70),
            ]
        );
        assert!(steps.iter().all(|s| s.kind == StepKind::Cycle));
    }

    /// Standing (0–30), the right foot swings and strikes at 45, the left at 60, the right at
    /// 75, the left closes beside it at 90, standing from 95 on.
    #[test]
    fn a_walk_between_two_rests_has_a_start_and_an_end_step() {
        let left = vec![(0, 48), (60, 78), (90, 130)];
        let right = vec![(0, 30), (45, 63), (75, 130)];
        let rests = [(0, 30), (95, 130)];
        let params = StepParams::default();
        let steps = steps_from_contacts(&[left, right], &rests, 130, 30.0, &params);
        let got: Vec<(Side, usize, usize, StepKind)> = steps
            .iter()
            .map(|s| (s.side, s.start, s.end, s.kind))
            .collect();
        // The start step keeps the rest's last 0.5 s (15 frames); the end step its first.
        assert_eq!(
            got,
            vec![
                (Side::Left, 15, 45, StepKind::Start),
                (Side::Right, 45, 60, StepKind::Cycle),
                (Side::Left, 60, 75, StepKind::Cycle),
                (Side::Right, 75, 110, StepKind::End),
            ]
        );
    }
}
