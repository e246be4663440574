//! The walk part: ground waypoints placed in the viewport, a walk synthesized from the
//! database's stance-step primitives in the background (their models built on the way, at the
//! current method and dims), and whether it is shown.

use std::sync::Arc;

use glam::DVec3;

use super::ModelKey;
use crate::app::jobs::{Job, JobKind, JobRegistry};
use crate::database::PreparedDatabase;
use crate::stats::{MotionModel, Walk, WalkModels, WalkParams, synthesize_walk};

/// Models a walk job had to build on the way (cached afterwards).
pub type BuiltModels = Vec<(ModelKey, MotionModel)>;

/// What a walk job returns: the walk and the models it had to build.
pub type WalkOutcome = (Walk, BuiltModels);

/// The walk part.
#[derive(Default)]
pub struct WalkPart {
    /// Clicks in the viewport place waypoints (drag moves one, right-click deletes one).
    path_mode: bool,
    /// Ground waypoints in file units.
    waypoints: Vec<DVec3>,
    job: Option<Job<WalkOutcome>>,
    result: Option<Arc<Walk>>,
    /// Show the walk (instead of the selected clips) while there is one.
    show: bool,
}

/// The stance-step models of a walk: each primitive with its cached model, if built.
pub type StepModels = Vec<(usize, Option<Arc<MotionModel>>)>;

impl WalkPart {
    pub fn path_mode(&self) -> bool {
        self.path_mode
    }

    pub fn waypoints(&self) -> &[DVec3] {
        &self.waypoints
    }

    pub fn running(&self) -> Option<&Job<WalkOutcome>> {
        self.job.as_ref()
    }

    pub fn result(&self) -> Option<&Arc<Walk>> {
        self.result.as_ref()
    }

    /// The walk when it is shown.
    pub fn shown(&self) -> Option<&Arc<Walk>> {
        self.result.as_ref().filter(|_| self.show)
    }

    pub(super) fn set_path_mode(&mut self, on: bool) {
        self.path_mode = on;
    }

    pub(super) fn set_waypoints(&mut self, waypoints: Vec<DVec3>) {
        self.waypoints = waypoints;
    }

    /// Shows or hides the walk; false when there is none to show.
    pub(super) fn set_show(&mut self, show: bool) -> bool {
        self.show = show && self.result.is_some();
        self.show
    }

    /// Synthesizes a walk along the waypoints in the background: the stance-step models at
    /// `base`'s method and dims are taken from `cached` or built in the job.
    pub(super) fn synthesize(
        &mut self,
        jobs: &JobRegistry,
        db: Arc<PreparedDatabase>,
        base: ModelKey,
        cached: StepModels,
        params: WalkParams,
    ) -> Result<(), String> {
        if self.job.is_some() {
            return Ok(());
        }
        if self.waypoints.len() < 2 {
            return Err(
                "a walk needs at least 2 waypoints: turn on Path mode and click the ground".into(),
            );
        }
        if cached.is_empty() {
            return Err(
                "the database has no stance-step primitives (rule = \"steps\"); a walk chains them"
                    .into(),
            );
        }
        let waypoints = self.waypoints.clone();
        self.job = Some(jobs.spawn(JobKind::Walk, "walk", None, move |progress| {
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
        Ok(())
    }

    /// Collects a finished walk (shown from now on): the models built on the way and the log
    /// line, or the error.
    pub(super) fn poll(&mut self) -> Option<Result<(BuiltModels, String), String>> {
        let (name, seconds, result) = crate::app::jobs::poll(&mut self.job)?;
        Some(match result {
            Ok((walk, built)) => {
                let line = format!(
                    "{name}: {} steps, {} frames in {seconds:.1} s; largest waypoint error {:.2}",
                    walk.steps.len(),
                    walk.take.num_frames(),
                    walk.waypoint_errors.iter().fold(0.0f64, |a, b| a.max(*b))
                );
                self.result = Some(Arc::new(walk));
                self.show = true;
                Ok((built, line))
            }
            Err(e) => Err(format!("{name}: {e}")),
        })
    }
}
