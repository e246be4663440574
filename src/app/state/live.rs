//! Live re-solves while a waypoint or a reach target is dragged: one background job (from the
//! registry) holds the scene's models and the last solution, takes the newest scene from a
//! slot (a request replaces a stale one), re-solves it warm (paper eq. 8 per clip from the
//! previous latent vectors, unchanged actions reused; see
//! [`crate::stats::SceneContext::solve`]) and sends each result back as it is made. It ends
//! when cancelled or after a second without requests.

use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use super::AppState;
use super::quality::{CapturedFrom, ShownQuality};
use crate::app::AppError;
use crate::app::jobs::{Finished, JobKind, JobRegistry, Outbox, Ticket};
use crate::progress::Progress;
use crate::stats::{
    MotionModel, Scene, SceneContext, SceneModels, SceneParams, SceneSolution, Walk, WalkModels,
};

/// A live re-solve's walk and how it moves.
pub type LiveResult = (Walk, Option<ShownQuality>);

/// What a live re-solve starts from: the models of the last full solve and its solution.
#[derive(Clone)]
pub struct LiveSeed {
    pub models: Arc<Vec<Arc<MotionModel>>>,
    pub solution: SceneSolution,
    pub params: SceneParams,
    /// The capture figures each live walk is measured against.
    pub captures: Option<CapturedFrom>,
}

/// The live re-solver of the walk part.
#[derive(Default)]
pub struct LiveWalk {
    seed: Option<LiveSeed>,
    /// The newest scene not yet taken by the worker, and its wake-up.
    request: Arc<Slot>,
    job: Option<Ticket>,
}

/// A request slot: the newest scene, and the condition the worker waits on.
#[derive(Default)]
struct Slot {
    scene: Mutex<Option<Scene>>,
    ready: Condvar,
}

impl Slot {
    fn put(&self, scene: Option<Scene>) {
        if let Ok(mut slot) = self.scene.lock() {
            *slot = scene;
            self.ready.notify_one();
        }
    }

    /// The newest scene, waiting up to `wait` for one.
    fn take(&self, wait: Duration) -> Option<Scene> {
        let slot = self.scene.lock().ok()?;
        let (mut slot, _) = self
            .ready
            .wait_timeout_while(slot, wait, |s| s.is_none())
            .ok()?;
        slot.take()
    }
}

/// How long the worker waits for a new request before it ends.
const IDLE: Duration = Duration::from_secs(1);
/// How often a waiting worker looks at its cancel flag.
const CANCEL_CHECK: Duration = Duration::from_millis(50);

impl LiveWalk {
    /// The models and solution a re-solve starts from (after each full solve).
    pub fn set_seed(&mut self, seed: Option<LiveSeed>) {
        self.stop();
        self.seed = seed;
    }

    pub fn has_seed(&self) -> bool {
        self.seed.is_some()
    }

    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// Asks for a re-solve of `scene`, replacing any request not yet taken; starts the worker
    /// when it is not running. Returns false without a seed (no scene solved yet).
    pub fn request(&mut self, jobs: &JobRegistry, scene: Scene) -> bool {
        let Some(seed) = &self.seed else {
            return false;
        };
        self.request.put(Some(scene));
        if self.job.as_ref().is_some_and(|j| j.is_finished()) {
            self.job = None;
        }
        if self.job.is_none() {
            let seed = seed.clone();
            let request = self.request.clone();
            let work = move |progress: &crate::app::jobs::JobProgress,
                             outbox: &Outbox<AppState>| {
                worker(&seed, &request, progress, &|walk| {
                    outbox.send(move |state: &mut AppState| state.live_walk_arrived(walk));
                });
                Ok(())
            };
            self.job = Some(jobs.spawn_streaming(
                JobKind::Walk,
                "live walk",
                work,
                AppState::live_walk_ended,
            ));
        }
        true
    }

    /// Forgets the worker once it has ended.
    pub(super) fn ended(&mut self) {
        self.job = None;
    }

    /// Cancels the worker (a full solve follows, or the walk was cleared); walks it made
    /// and not yet shown are dropped.
    pub fn stop(&mut self) {
        if let Some(job) = &self.job {
            job.progress.cancel();
        }
        self.job = None;
        self.request.put(None);
    }
}

impl AppState {
    /// A live re-solve's walk, shown at once (or its error logged).
    fn live_walk_arrived(&mut self, walk: Result<LiveResult, AppError>) {
        match walk {
            Ok(walk) => {
                self.walk.show_live(walk);
                self.walk_playback();
                self.scene.invalidate();
            }
            Err(e) => self.log.error(e.within("live walk")),
        }
    }

    /// The live worker ended (idle, cancelled, or a bug).
    fn live_walk_ended(&mut self, done: Finished<()>) {
        self.walk.live_ended();
        if let Err(e @ AppError::Panicked) = done.result {
            self.log.error(e.within(done.name));
        }
    }
}

/// The worker's loop: prepare the models once, then re-solve each newest request warm.
fn worker(
    seed: &LiveSeed,
    request: &Slot,
    progress: &dyn Progress,
    emit: &dyn Fn(Result<LiveResult, AppError>),
) {
    let refs: Vec<&MotionModel> = seed.models.iter().map(|m| m.as_ref()).collect();
    let walk = WalkModels::from_models(&refs);
    let context = match SceneContext::new(SceneModels { walk, all: refs }) {
        Ok(c) => c,
        Err(e) => {
            emit(Err(e.into()));
            return;
        }
    };
    let mut solution = seed.solution.clone();
    let mut idle_since = Instant::now();
    while !progress.is_cancelled() {
        let Some(scene) = request.take(CANCEL_CHECK) else {
            if idle_since.elapsed() > IDLE {
                return;
            }
            continue;
        };
        let result = context.solve(&scene, &seed.params, Some(&solution), progress);
        match result {
            Ok(shot) => {
                let walk = shot.to_walk();
                let captures = seed.captures.as_ref().map(|c| &c.figures);
                let quality = ShownQuality::measure(&walk.take, "walk", captures);
                solution = shot.solution;
                emit(Ok((walk, quality)));
            }
            Err(crate::stats::SceneError::Cancelled) => return,
            Err(e) => emit(Err(e.into())),
        }
        idle_since = Instant::now();
    }
}
