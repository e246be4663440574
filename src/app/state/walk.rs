//! The walk part: ground waypoints placed in the viewport, a walk synthesized from the
//! database's stance-step primitives in the background (their models built on the way, at the
//! current method and dims), live re-solves while a waypoint is dragged ([`LiveWalk`]), and
//! whether the walk is shown.

use std::sync::Arc;

use glam::DVec3;

use super::AppState;
use super::ModelKey;
use super::live::{LiveResult, LiveSeed, LiveWalk};
use super::quality::{CapturedFrom, ShownQuality, captures_of};
use crate::app::AppError;
use crate::app::jobs::{Finished, JobKind, JobRegistry, Ticket};
use crate::database::{DatabaseConfig, PreparedDatabase};
use crate::stats::{
    Action, MotionModel, ReachAt, Scene, SceneModels, SceneParams, Walk, WalkModels, WalkParams,
    synthesize_scene,
};

/// Models a walk job had to build on the way (cached afterwards).
pub type BuiltModels = Vec<(ModelKey, MotionModel)>;

/// What a walk job returns.
pub struct WalkOutcome {
    pub walk: Walk,
    /// The models it had to build on the way.
    pub built: BuiltModels,
    /// What a live re-solve starts from.
    pub seed: LiveSeed,
    /// How the walk moves, against the takes its primitives were cut from.
    pub quality: Option<ShownQuality>,
}

/// An action of the scene after its walk.
#[derive(Clone, Debug, PartialEq)]
pub enum AfterWalk {
    /// Reach with the right hand to `target` (world, file units), with the database's reach
    /// primitive.
    Reach { target: DVec3 },
    /// Stand for `seconds`.
    Stand { seconds: f64 },
}

/// The reach primitive and joint a scene's reaches use.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachModel {
    pub primitive: usize,
    pub name: String,
    pub joint: String,
}

/// The walk part: a scene of one walk along the waypoints, then the actions after it.
#[derive(Default)]
pub struct WalkPart {
    /// What follows the walk, in order.
    after: Vec<AfterWalk>,
    /// The reach whose target the viewport's marker edits (ctrl-drag).
    selected_reach: Option<usize>,
    /// Clicks in the viewport place waypoints (drag moves one, right-click deletes one).
    path_mode: bool,
    /// Ground waypoints in file units.
    waypoints: Vec<DVec3>,
    job: Option<Ticket>,
    result: Option<Arc<Walk>>,
    /// How the shown walk moves (live re-solves measure theirs too).
    quality: Option<Arc<ShownQuality>>,
    /// The captures a walk of these primitives is measured against, kept for the next walk.
    captures: Option<CapturedFrom>,
    /// Show the walk (instead of the selected clips) while there is one.
    show: bool,
    live: LiveWalk,
}

/// What a walk job takes from the rest of the explorer.
pub(super) struct WalkRequest {
    pub db: Arc<PreparedDatabase>,
    /// The description the database was built from: the captures a walk is measured against
    /// are loaded through it.
    pub config: Option<DatabaseConfig>,
    /// The method and dims of the models.
    pub base: ModelKey,
    /// The primitives a scene uses, each with its cached model.
    pub cached: StepModels,
    pub params: WalkParams,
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

    pub fn after(&self) -> &[AfterWalk] {
        &self.after
    }

    pub fn selected_reach(&self) -> Option<usize> {
        self.selected_reach
            .filter(|i| matches!(self.after.get(*i), Some(AfterWalk::Reach { .. })))
    }

    /// Every reach's target, in scene order.
    pub fn reach_targets(&self) -> Vec<DVec3> {
        self.after
            .iter()
            .filter_map(|a| match a {
                AfterWalk::Reach { target } => Some(*target),
                AfterWalk::Stand { .. } => None,
            })
            .collect()
    }

    /// The selected reach's target (the viewport's marker on the Scene tab).
    pub fn reach_target(&self) -> Option<DVec3> {
        match self.after.get(self.selected_reach()?) {
            Some(AfterWalk::Reach { target }) => Some(*target),
            _ => None,
        }
    }

    /// The scene: the walk along the waypoints, then the actions after it.
    pub fn scene(&self, reach: Option<&ReachModel>) -> Scene {
        let mut actions = vec![Action::Walk {
            waypoints: self.waypoints.clone(),
        }];
        for a in &self.after {
            match (a, reach) {
                (AfterWalk::Reach { target }, Some(r)) => actions.push(Action::Reach {
                    primitive: r.name.clone(),
                    joint: r.joint.clone(),
                    target: *target,
                    at: ReachAt::Apex,
                }),
                (AfterWalk::Reach { .. }, None) => {}
                (AfterWalk::Stand { seconds }, _) => actions.push(Action::Stand {
                    seconds: *seconds,
                    primitive: None,
                }),
            }
        }
        Scene { actions }
    }

    /// Edits the actions after the walk (the caller re-solves).
    pub(super) fn edit_after(&mut self, edit: impl FnOnce(&mut Vec<AfterWalk>)) {
        edit(&mut self.after);
        if self.selected_reach().is_none() {
            self.selected_reach = self
                .after
                .iter()
                .position(|a| matches!(a, AfterWalk::Reach { .. }));
        }
    }

    pub(super) fn select_reach(&mut self, i: Option<usize>) {
        self.selected_reach = i;
    }

    /// Moves the selected reach's target while it is dragged: re-solved live once a scene has
    /// been solved.
    pub(super) fn drag_reach_target(
        &mut self,
        jobs: &JobRegistry,
        target: DVec3,
        reach: Option<&ReachModel>,
    ) {
        if let Some(i) = self.selected_reach()
            && let Some(AfterWalk::Reach { target: t }) = self.after.get_mut(i)
        {
            *t = target;
        }
        if self.job.is_none() && self.live.has_seed() && self.waypoints.len() >= 2 {
            self.live.request(jobs, self.scene(reach));
        }
    }

    pub fn running(&self) -> Option<&Ticket> {
        self.job.as_ref()
    }

    pub fn result(&self) -> Option<&Arc<Walk>> {
        self.result.as_ref()
    }

    /// How the last walk moves, when it could be measured.
    pub fn quality(&self) -> Option<&Arc<ShownQuality>> {
        self.quality.as_ref().filter(|_| self.result.is_some())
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
    pub(super) fn drag_waypoints(
        &mut self,
        jobs: &JobRegistry,
        waypoints: Vec<DVec3>,
        reach: Option<&ReachModel>,
    ) {
        self.waypoints = waypoints;
        if self.job.is_none() && self.live.has_seed() && self.waypoints.len() >= 2 {
            self.live.request(jobs, self.scene(reach));
        }
    }

    /// A live re-solve's walk, shown from now on.
    pub(super) fn show_live(&mut self, (walk, quality): LiveResult) {
        self.result = Some(Arc::new(walk));
        self.quality = quality.map(Arc::new);
        self.show = true;
    }

    pub(super) fn live_ended(&mut self) {
        self.live.ended();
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
        request: WalkRequest,
        reach: Option<&ReachModel>,
    ) -> Result<(), AppError> {
        let WalkRequest {
            db,
            config,
            base,
            cached,
            params,
        } = request;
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
        let scene = self.scene(reach);
        let primitives: Vec<usize> = cached.iter().map(|(i, _)| *i).collect();
        let known = self
            .captures
            .as_ref()
            .filter(|c| c.is_of(&db, &primitives))
            .map(|c| c.figures.clone());
        let work = move |progress: &crate::app::jobs::JobProgress| {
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
                            .map_err(|e| AppError::from(e).within(p.name.clone()))?;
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
            let shot = synthesize_scene(scene_models, &scene, &params, progress)?;
            // The captures are the takes the walk's primitives were cut from; a database
            // without its description (or with a take that no longer reads) is measured alone.
            let captures = known.or_else(|| {
                let config = config.as_ref()?;
                captures_of(config, &db, &primitives).ok()
            });
            let walk = shot.to_walk();
            let quality = ShownQuality::measure(&walk.take, "walk", captures.as_ref());
            let seed = LiveSeed {
                models: Arc::new(models.clone()),
                solution: shot.solution.clone(),
                params,
                captures: captures.map(|figures| CapturedFrom {
                    db: db.clone(),
                    primitives,
                    figures,
                }),
            };
            Ok(WalkOutcome {
                walk,
                built,
                seed,
                quality,
            })
        };
        self.job = Some(jobs.spawn_for(JobKind::Walk, "walk", work, AppState::walk_done));
        Ok(())
    }

    /// Keeps a finished walk (shown from now on) and the live re-solver's seed; returns the
    /// models built on the way and the log line.
    fn keep(&mut self, outcome: WalkOutcome, name: &str, seconds: f64) -> (BuiltModels, String) {
        let WalkOutcome {
            walk,
            built,
            seed,
            quality,
        } = outcome;
        self.captures = seed.captures.clone();
        self.quality = quality.map(Arc::new);
        self.live.set_seed(Some(seed));
        let line = format!(
            "{name}: {} steps, {} frames in {seconds:.1} s; largest waypoint error {:.2}",
            walk.steps.len(),
            walk.take.num_frames(),
            walk.waypoint_errors.iter().fold(0.0f64, |a, b| a.max(*b))
        );
        self.result = Some(Arc::new(walk));
        self.show = true;
        (built, line)
    }
}

impl AppState {
    /// A finished walk: shown from its start and framed by the camera (it may leave the
    /// view), the models built on the way kept; or the error logged.
    fn walk_done(&mut self, done: Finished<WalkOutcome>) {
        self.walk.job = None;
        match done.result {
            Ok(outcome) => {
                let (built, line) = self.walk.keep(outcome, &done.name, done.seconds);
                self.models.insert_built(built);
                self.log.info(line);
                self.walk_playback();
                self.playback.time = 0.0;
                self.view.frame_request = true;
                self.scene.invalidate();
            }
            Err(e) => self.log.error(e.within(done.name)),
        }
    }
}
