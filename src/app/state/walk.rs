//! Walks in the explorer: ground waypoints placed in the viewport, a walk synthesized from the
//! database's stance-step primitives in the background (their models built on the way, at the
//! current method and dims), its playback, and its export.

use std::sync::Arc;

use glam::DVec3;

use super::{AppState, ModelKey};
use crate::app::jobs::Job;
use crate::stats::{MotionModel, Walk, WalkModels, WalkParams, synthesize_walk};

/// What a walk job returns: the walk and the models it had to build (cached afterwards).
pub type WalkOutcome = (Walk, Vec<(ModelKey, MotionModel)>);

/// The walk section's state.
#[derive(Default)]
pub struct WalkState {
    /// Clicks in the viewport place waypoints (drag moves one, right-click deletes one).
    pub path_mode: bool,
    /// Ground waypoints in file units.
    pub waypoints: Vec<DVec3>,
    pub job: Option<Job<WalkOutcome>>,
    pub result: Option<Arc<Walk>>,
    /// Show the walk (instead of the selected clips) while there is one.
    pub show: bool,
}

impl AppState {
    /// The primitives of stance steps in the open database (indices).
    pub fn step_primitives(&self) -> Vec<usize> {
        self.db.as_ref().map_or_else(Vec::new, |db| {
            (0..db.primitives.len())
                .filter(|&i| db.primitives[i].steps.is_some())
                .collect()
        })
    }

    /// Synthesizes a walk along the waypoints in the background: the stance-step models at the
    /// current method and dims are taken from the cache or built in the job.
    pub fn synthesize_walk(&mut self) {
        let Some(db) = self.db.clone() else { return };
        if self.walk.job.is_some() {
            return;
        }
        if self.walk.waypoints.len() < 2 {
            self.log
                .error("a walk needs at least 2 waypoints: turn on Path mode and click the ground");
            return;
        }
        let steps = self.step_primitives();
        if steps.is_empty() {
            self.log.error(
                "the database has no stance-step primitives (rule = \"steps\"); a walk chains them",
            );
            return;
        }
        let base = self.model_key();
        let cached: Vec<(usize, Option<Arc<MotionModel>>)> = steps
            .iter()
            .map(|&i| {
                let key = ModelKey {
                    primitive: i,
                    ..base
                };
                (i, self.models.get(&key).cloned())
            })
            .collect();
        let waypoints = self.walk.waypoints.clone();
        let params = WalkParams {
            foot_lock: self.sampler.foot_lock,
            seed: self.sampler.seed,
            ..WalkParams::default()
        };
        self.walk.job = Some(Job::spawn("walk", self.ctx.as_ref(), move |progress| {
            let mut built = Vec::new();
            let mut models: Vec<Arc<MotionModel>> = Vec::new();
            for (i, model) in cached {
                let model = match model {
                    Some(m) => m,
                    None => {
                        let p = &db.primitives[i];
                        let key = ModelKey {
                            primitive: i,
                            ..base
                        };
                        let m = MotionModel::build(p, &db.name, &key.params(), progress)
                            .map_err(|e| format!("{}: {e}", p.name))?;
                        built.push((key, m.clone()));
                        Arc::new(m)
                    }
                };
                models.push(model);
            }
            let refs: Vec<&MotionModel> = models.iter().map(|m| m.as_ref()).collect();
            let walk_models = WalkModels::from_models(&refs);
            let walk = synthesize_walk(&walk_models, &waypoints, &params, progress)
                .map_err(|e| e.to_string())?;
            Ok((walk, built))
        }));
    }

    /// Collects a finished walk job (called every frame).
    pub(super) fn poll_walk(&mut self) {
        let Some((name, seconds, result)) = crate::app::jobs::poll(&mut self.walk.job) else {
            return;
        };
        match result {
            Ok((walk, built)) => {
                for (key, model) in built {
                    self.models.entry(key).or_insert_with(|| Arc::new(model));
                }
                self.log.info(format!(
                    "{name}: {} steps, {} frames in {seconds:.1} s; largest waypoint error {:.2}",
                    walk.steps.len(),
                    walk.take.num_frames(),
                    walk.waypoint_errors.iter().fold(0.0f64, |a, b| a.max(*b))
                ));
                let fps = 1.0 / walk.take.frame_time;
                self.playback.set_frames(walk.take.num_frames(), fps);
                self.playback.time = 0.0;
                self.walk.result = Some(Arc::new(walk));
                self.walk.show = true;
            }
            Err(e) => self.log.error(format!("{name}: {e}")),
        }
        self.invalidate();
    }

    /// Stops showing the walk; playback returns to the primitive's clips.
    pub fn hide_walk(&mut self) {
        self.walk.show = false;
        if let Some(p) = self.current_primitive() {
            let (frames, fps) = (p.frames, p.fps());
            self.playback.set_frames(frames, fps);
        }
        self.invalidate();
    }
}
