//! The explorer's state, one owned part per feature, and the one place that changes it.
//!
//! Each part ([`DataPart`], [`ModelPart`], [`LatentPart`], [`SamplingPart`], [`WalkPart`],
//! [`ViewSettings`], [`FilesPart`], the shown scene) owns its fields, its jobs and its caches;
//! other code reads them through the parts' methods. Panels never mutate the state: they push
//! [`Command`]s, which [`AppState::apply`] carries out, and what a command changes decides
//! what is rebuilt ([`Command::changes_scene`]). Finished jobs are collected in
//! [`AppState::tick`], the other place where the state changes. Nothing here draws.

mod apply;
mod command;
mod data;
mod files;
mod latent;
mod live;
mod models;
mod quality;
mod sampling;
mod scene;
mod tick;
mod view;
mod walk;

pub use data::{DataPart, DataSource, LoadedData, TakeView};
pub use files::{FileOutcome, FilesPart};
pub use latent::LatentPart;
pub use models::{BuiltModel, CURVE_FOLDS, ModelInsight, ModelKey, ModelPart};
pub use quality::{CapturedFrom, Captures, ShownQuality, TimelineMark, pop_marks};
pub use sampling::{ConstraintInput, Gallery, GallerySource, SamplingPart};
pub use scene::{StageInputs, StagePart};
pub use view::{BodyShown, Compare, DrawOptions, ViewSettings};
pub use walk::{AfterWalk, ReachModel, WalkOutcome, WalkPart};

pub use command::Command;

use std::sync::Arc;

use super::jobs::JobRegistry;
use super::log::Log;
use super::playback::Playback;
use crate::database::Primitive;
use crate::stats::MotionModel;

/// Frames drawn, and frames drawn while a job was running (the UI keeps drawing during jobs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameCount {
    pub frames: u64,
    pub during_jobs: u64,
}

/// The whole explorer state: its parts. Each part is read through its accessor; it changes
/// only through [`AppState::apply`] (and the playhead, which the playback bar moves in place
/// through [`AppState::playback_mut`]).
pub struct AppState {
    /// Every background job, started and listed in one place.
    jobs: JobRegistry,
    log: Log,
    data: DataPart,
    models: ModelPart,
    latent: LatentPart,
    sampling: SamplingPart,
    walk: WalkPart,
    view: ViewSettings,
    playback: Playback,
    files: FilesPart,
    /// What the viewport shows, built off the UI thread.
    scene: StagePart,
    frames: FrameCount,
}

/// Read access to each part.
impl AppState {
    pub fn jobs(&self) -> &JobRegistry {
        &self.jobs
    }
    pub fn log(&self) -> &Log {
        &self.log
    }
    pub fn data(&self) -> &DataPart {
        &self.data
    }
    pub fn models(&self) -> &ModelPart {
        &self.models
    }
    pub fn latent(&self) -> &LatentPart {
        &self.latent
    }
    pub fn sampling(&self) -> &SamplingPart {
        &self.sampling
    }
    pub fn walk(&self) -> &WalkPart {
        &self.walk
    }
    pub fn view(&self) -> &ViewSettings {
        &self.view
    }
    pub fn playback(&self) -> &Playback {
        &self.playback
    }
    pub fn files(&self) -> &FilesPart {
        &self.files
    }
    pub fn scene(&self) -> &StagePart {
        &self.scene
    }
    pub fn frames(&self) -> FrameCount {
        self.frames
    }
    /// The playback bar changes its own part (play, pause, scrub, speed).
    pub fn playback_mut(&mut self) -> &mut Playback {
        &mut self.playback
    }
}

impl AppState {
    pub fn new(ctx: Option<egui::Context>) -> AppState {
        let mut scene = StagePart::default();
        scene.set_context(ctx.clone());
        AppState {
            jobs: JobRegistry::new(ctx),
            log: Log::default(),
            data: DataPart::default(),
            models: ModelPart::default(),
            latent: LatentPart::default(),
            sampling: SamplingPart::default(),
            walk: WalkPart::default(),
            view: ViewSettings::default(),
            playback: Playback::default(),
            files: FilesPart::default(),
            scene,
            frames: FrameCount::default(),
        }
    }

    /// Whether any background job is running (from the registry).
    pub fn any_job_running(&self) -> bool {
        self.jobs.any_running()
    }

    pub fn current_primitive(&self) -> Option<&Primitive> {
        self.data.current()
    }

    /// The key of the model the settings ask for, on the current primitive.
    pub fn model_key(&self) -> ModelKey {
        self.models.key_for(self.data.primitive_index())
    }

    /// The model for the current settings, if built.
    pub fn current_model(&self) -> Option<Arc<MotionModel>> {
        self.models.get(&self.model_key())
    }

    /// The models built for the current primitive at the current dims, in method order.
    pub fn models_at_dims(&self) -> Vec<Arc<MotionModel>> {
        self.models.at_dims(self.data.primitive_index())
    }

    /// The primitives a walk or scene uses ([`DataPart::walk_primitives`]).
    pub fn walk_primitives(&self) -> Vec<usize> {
        self.data.walk_primitives()
    }

    /// The clips a gallery shows (clip indices), for clip and cluster galleries.
    pub fn gallery_clips(&self, gallery: Gallery) -> Vec<usize> {
        let Some(p) = self.current_primitive() else {
            return Vec::new();
        };
        let labels = self
            .latent
            .get(self.data.primitive_index(), self.models.dims())
            .map(|r| &r.labels[..]);
        sampling::gallery_clips(p, self.data.filter(), labels, gallery)
    }

    /// Applies every command of a frame, in order.
    pub fn apply_all(&mut self, commands: impl IntoIterator<Item = Command>) {
        for c in commands {
            self.apply(c);
        }
    }

    /// Whether the camera should frame the scene now: asked for (a new walk) and the scene
    /// asked for is shown. Answers true once per request.
    pub fn take_frame_request(&mut self) -> bool {
        let ready = self.view.frame_request && !self.scene.pending();
        if ready {
            self.view.frame_request = false;
        }
        ready
    }

    /// Blocks until the scene asked for last is shown (tests and benchmarks; the UI never
    /// waits, it shows each scene when it arrives).
    pub fn settle(&mut self) {
        self.tick(0.0);
        self.scene.wait();
        self.tick(0.0);
    }
}
