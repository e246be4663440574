//! The walk part: ground waypoints placed in the viewport, a walk synthesized from the
//! database's stance-step primitives in the background (their models built on the way, at the
//! current method and dims), live re-solves while a waypoint is dragged ([`LiveWalk`]), and
//! whether the walk is shown.

use std::sync::Arc;

use glam::DVec3;

use super::ModelKey;
use super::live::{LiveSeed, LiveWalk};
use crate::app::jobs::{Job, JobKind, JobRegistry};
use crate::database::PreparedDatabase;
use crate::stats::{
    MotionModel, Scene, SceneModels, SceneParams, Walk, WalkModels, WalkParams, synthesize_scene,
};

/// Models a walk job had to build on the way (cached afterwards).
pub type BuiltModels = Vec<(ModelKey, MotionModel)>;

/// What a walk job returns: the walk, the models it had to build, and what a live re-solve
/// starts from.
pub type WalkOutcome = (Walk, BuiltModels, LiveSeed);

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
    live: LiveWalk,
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

    /// Whether a live re-solve is under way (a waypoint is being dragged).
    pub fn live(&self) -> bool {
        self.live.running()
    }

    /// Moves the waypoints while one is dragged: once a walk has been solved, it is re-solved
    /// live from the previous solution (the newest request replacing stale ones).
    pub(super) fn drag_waypoints(&mut self, jobs: &JobRegistry, waypoints: Vec<DVec3>) {
        self.waypoints = waypoints;
        if self.job.is_none() && self.live.has_seed() {
            self.live.request(jobs, self.waypoints.clone());
        }
    }

    /// The newest live walk, shown at once: true when one arrived.
    pub(super) fn poll_live(&mut self) -> Option<Result<(), String>> {
        Some(match self.live.poll()? {
            Ok(walk) => {
                self.result = Some(Arc::new(walk));
                self.show = true;
                Ok(())
            }
            Err(e) => Err(format!("live walk: {e}")),
        })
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
        self.live.stop();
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
            let params = SceneParams {
                walk: params,
                ..SceneParams::default()
            };
            let scene_models = SceneModels {
                walk: walk_models,
                all: refs.clone(),
            };
            let shot = synthesize_scene(scene_models, &Scene::walk(waypoints), &params, progress)
                .map_err(|e| e.to_string())?;
            let seed = LiveSeed {
                models: Arc::new(models.clone()),
                solution: shot.solution.clone(),
                params,
            };
            Ok((shot.to_walk(), built, seed))
        }));
        Ok(())
    }

    /// Collects a finished walk (shown from now on): the models built on the way and the log
    /// line, or the error.
    pub(super) fn poll(&mut self) -> Option<Result<(BuiltModels, String), String>> {
        let (name, seconds, result) = crate::app::jobs::poll(&mut self.job)?;
        Some(match result {
            Ok((walk, built, seed)) => {
                self.live.set_seed(Some(seed));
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
