//! Foot skating: how far a foot slides while it is on the ground.
//!
//! Definition (the walk-synthesis issue's): a frame `f` of a foot (its ankle joint) is a
//! *contact frame* when the foot is within `band` (5 cm) of the lowest height it reaches in the
//! clip in frame `f` and in frame `f + 1`; its *slide* is the horizontal distance the foot moves
//! from `f` to `f + 1`. Reported: the mean slide per contact frame and the share of contact
//! frames moving faster than `fast_speed` (50 cm/s).

use glam::DVec3;

use crate::motion::{
    MotionError, Pose, SegmentError, Side, StepKind, StepParams, Take, UpAxis, find_foot,
    segment_steps,
};

/// Foot-skate figures of one or more feet over one or more clips.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FootSkate {
    pub contact_frames: usize,
    /// Sum of the horizontal slides over contact frames (file units).
    pub total_slide: f64,
    /// Contact frames faster than the threshold.
    pub fast_frames: usize,
}

impl FootSkate {
    /// Mean horizontal slide per contact frame (file units).
    pub fn mean_slide(&self) -> f64 {
        self.total_slide / self.contact_frames.max(1) as f64
    }

    /// Share of contact frames faster than the threshold (0..1).
    pub fn fast_share(&self) -> f64 {
        self.fast_frames as f64 / self.contact_frames.max(1) as f64
    }

    /// Both figures pooled over contact frames.
    pub fn add(&mut self, other: FootSkate) {
        self.contact_frames += other.contact_frames;
        self.total_slide += other.total_slide;
        self.fast_frames += other.fast_frames;
    }
}

/// Thresholds of [`foot_skate`] in file units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkateParams {
    /// Height band above the foot's lowest height (5 cm).
    pub band: f64,
    /// Speed above which a contact frame counts as fast (50 cm/s).
    pub fast_speed: f64,
}

impl SkateParams {
    /// The definition's thresholds (5 cm, 50 cm/s) converted to file units with `cm_per_unit`.
    pub fn from_cm_per_unit(cm_per_unit: f64) -> SkateParams {
        SkateParams {
            band: 5.0 / cm_per_unit,
            fast_speed: 50.0 / cm_per_unit,
        }
    }
}

/// World positions of `joints` at every frame of `take` (frame-major).
pub fn joint_tracks(take: &Take, joints: &[usize]) -> Vec<Vec<DVec3>> {
    let mut pose = Pose::new(&take.skeleton);
    let mut tracks = vec![Vec::with_capacity(take.num_frames()); joints.len()];
    for f in 0..take.num_frames() {
        pose.compute(take, f);
        for (t, &j) in tracks.iter_mut().zip(joints) {
            t.push(pose.positions[j]);
        }
    }
    tracks
}

/// Foot skating of one foot track (world positions per frame) at `fps`.
pub fn foot_skate(track: &[DVec3], up: UpAxis, fps: f64, params: &SkateParams) -> FootSkate {
    let u = up.vector();
    let height = |p: &DVec3| p.dot(u);
    let lowest = track.iter().map(height).fold(f64::INFINITY, f64::min);
    let mut out = FootSkate::default();
    for w in track.windows(2) {
        if height(&w[0]) > lowest + params.band || height(&w[1]) > lowest + params.band {
            continue;
        }
        let d = w[1] - w[0];
        let slide = (d - u * d.dot(u)).length();
        out.contact_frames += 1;
        out.total_slide += slide;
        if slide * fps > params.fast_speed {
            out.fast_frames += 1;
        }
    }
    out
}

/// Largest frame-to-frame displacement over all joints, per consecutive frame pair of
/// `take` in `start..end`.
pub fn max_joint_displacements(take: &Take, start: usize, end: usize) -> Vec<f64> {
    let mut pose = Pose::new(&take.skeleton);
    let mut previous: Option<Vec<DVec3>> = None;
    let mut out = Vec::new();
    for f in start..end.min(take.num_frames()) {
        pose.compute(take, f);
        if let Some(prev) = &previous {
            out.push(
                prev.iter()
                    .zip(&pose.positions)
                    .map(|(a, b)| a.distance(*b))
                    .fold(0.0, f64::max),
            );
        }
        previous = Some(pose.positions.clone());
    }
    out
}

/// Figures of captured stance steps: the stance foot's skating and the largest joint
/// displacement of every frame pair inside the steps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CapturedSteps {
    pub steps: usize,
    pub skate: FootSkate,
    /// Sorted.
    pub displacements: Vec<f64>,
}

impl CapturedSteps {
    /// The `q`-quantile (0..1) of the per-frame largest joint displacements.
    pub fn displacement_quantile(&self, q: f64) -> f64 {
        let n = self.displacements.len();
        if n == 0 {
            return 0.0;
        }
        self.displacements[((n - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize]
    }
}

/// Why [`captured_steps`] cannot measure a file.
#[derive(Debug, thiserror::Error)]
pub enum CapturedStepsError {
    #[error(transparent)]
    Bvh(#[from] crate::bvh::BvhError),
    #[error("{}: {source}", path.display())]
    Motion {
        path: std::path::PathBuf,
        source: MotionError,
    },
    #[error("{}: {source}", path.display())]
    Segment {
        path: std::path::PathBuf,
        source: SegmentError,
    },
    #[error("no foot joint")]
    NoFoot,
}

/// Cuts the `side`-stance steps of `kinds` from BVH files with the default step rule (as a
/// database's `steps` rule does) and measures them (`cm_per_unit` for the skate thresholds).
pub fn captured_steps(
    files: &[std::path::PathBuf],
    side: Side,
    kinds: &[StepKind],
    cm_per_unit: f64,
) -> Result<CapturedSteps, CapturedStepsError> {
    let mut out = CapturedSteps::default();
    let params = SkateParams::from_cm_per_unit(cm_per_unit);
    for path in files {
        let bvh = crate::bvh::Bvh::from_path(path)?;
        let mut take = Take::from_bvh(&bvh).map_err(|source| CapturedStepsError::Motion {
            path: path.clone(),
            source,
        })?;
        if let Some(promoted) = take.promote_moving_child_root() {
            take = promoted;
        }
        let seg = segment_steps(&take, &StepParams::default()).map_err(|source| {
            CapturedStepsError::Segment {
                path: path.clone(),
                source,
            }
        })?;
        let foot = find_foot(&take.skeleton, side).ok_or(CapturedStepsError::NoFoot)?;
        let track = &joint_tracks(&take, &[foot])[0];
        let fps = 1.0 / take.frame_time;
        for s in seg
            .steps
            .iter()
            .filter(|s| s.side == side && kinds.contains(&s.kind))
        {
            out.steps += 1;
            out.skate.add(foot_skate(
                &track[s.start..s.end],
                take.skeleton.up,
                fps,
                &params,
            ));
            out.displacements
                .extend(max_joint_displacements(&take, s.start, s.end));
        }
    }
    out.displacements.sort_by(f64::total_cmp);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planted_foot_does_not_skate_and_a_sliding_one_does() {
        let params = SkateParams::from_cm_per_unit(1.0);
        // 10 frames planted, then lifted 20 cm: only the planted pairs count.
        let mut track: Vec<DVec3> = (0..10).map(|_| DVec3::new(3.0, 1.0, 7.0)).collect();
        track.extend((0..5).map(|i| DVec3::new(3.0 + 10.0 * i as f64, 21.0, 7.0)));
        let s = foot_skate(&track, UpAxis::Y, 30.0, &params);
        assert_eq!(s.contact_frames, 9);
        assert_eq!(s.total_slide, 0.0);
        // Sliding 1 cm per frame on the floor at 30 fps = 30 cm/s: slow; 2 cm = 60 cm/s: fast.
        for (step, fast) in [(1.0, 0), (2.0, 4)] {
            let track: Vec<DVec3> = (0..5)
                .map(|i| DVec3::new(step * i as f64, 0.0, 0.0))
                .collect();
            let s = foot_skate(&track, UpAxis::Y, 30.0, &params);
            assert_eq!(s.contact_frames, 4);
            assert!((s.mean_slide() - step).abs() < 1e-12);
            assert_eq!(s.fast_frames, fast);
        }
    }
}
