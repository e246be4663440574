//! The files part: the explorer's file I/O as background jobs with progress and cancel
//! (sample, gallery and walk exports, N random samples, model files, database descriptions,
//! the animator's character), the native file dialog, the export folder and the recent files.
//! The UI thread only starts them and collects the outcome. With a character loaded, every
//! export is retargeted onto it; `.glb` paths are written as binary glTF.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::AppState;
use crate::app::AppError;
use crate::app::dialogs::{self, DialogAction};
use crate::app::jobs::{Finished, JobKind, JobProgress, JobRegistry, Ticket};
use crate::database::{DatabaseConfig, Primitive};
use crate::motion::Take;
use crate::motion::retarget::{Character, RestPose, onto_character};
use crate::progress::Progress as _;
use crate::stats::{MotionModel, SampledClip, Walk};

/// What a finished file job hands back.
pub enum FileOutcome {
    /// Done; the message goes to the log.
    Message(String),
    /// A model file was read; it is attached to its primitive.
    Model {
        path: PathBuf,
        model: Box<MotionModel>,
    },
    /// A character file was read; every export is retargeted onto it.
    Character {
        path: PathBuf,
        character: Arc<Character>,
    },
}

/// The animator's character: the file it came from and the rig.
pub type LoadedCharacter = (PathBuf, Arc<Character>);

/// The files part.
pub struct FilesPart {
    /// The file operation running (export, model file, database description).
    job: Option<Ticket>,
    export_dir: String,
    recent: Vec<PathBuf>,
    /// The native dialog open, and what its paths are for.
    dialog: Option<Ticket>,
    /// The animator's character, when one is loaded.
    character: Option<LoadedCharacter>,
}

/// Writes a take (BVH or `.glb` by the extension), retargeted onto `character` when given.
fn write_on(take: &Take, character: Option<&Character>, path: &Path) -> Result<(), AppError> {
    let take = onto_character(take, character)
        .map_err(|e| AppError::from(e).within(path.display().to_string()))?;
    // A `.glb` onto a glTF character carries the character's own meshes.
    let options = crate::export::ExportOptions {
        body: character
            .and_then(|c| c.body.clone())
            .filter(|b| b.asset.has_meshes()),
        ..Default::default()
    };
    crate::export::write_take(&take, path, &options)?;
    Ok(())
}

/// Writes a clip, its stance foot locked when `foot_lock`.
fn write_clip(
    model: &MotionModel,
    clip: &SampledClip,
    foot_lock: bool,
    character: Option<&Character>,
    path: &Path,
) -> Result<(), AppError> {
    let take = if foot_lock {
        model.foot_locked_take(clip)
    } else {
        model.to_take(clip)
    };
    write_on(&take, character, path)
}

fn create_dir(dir: &Path) -> Result<(), AppError> {
    std::fs::create_dir_all(dir).map_err(|e| AppError::io(dir, e))
}

impl Default for FilesPart {
    fn default() -> FilesPart {
        FilesPart {
            job: None,
            export_dir: std::env::temp_dir()
                .join("motion-atlas-export")
                .display()
                .to_string(),
            recent: load_recent(),
            dialog: None,
            character: None,
        }
    }
}

impl FilesPart {
    pub fn running(&self) -> Option<&Ticket> {
        self.job.as_ref()
    }

    pub fn export_dir(&self) -> &str {
        &self.export_dir
    }

    pub fn recent(&self) -> &[PathBuf] {
        &self.recent
    }

    /// The animator's character, when one is loaded.
    pub fn character(&self) -> Option<&LoadedCharacter> {
        self.character.as_ref()
    }

    pub(super) fn set_character(&mut self, character: Option<LoadedCharacter>) {
        self.character = character;
    }

    fn character_rig(&self) -> Option<Arc<Character>> {
        self.character.as_ref().map(|(_, c)| c.clone())
    }

    /// Reads a character file in the background.
    pub(super) fn load_character(
        &mut self,
        jobs: &JobRegistry,
        path: &Path,
    ) -> Result<(), AppError> {
        let path = path.to_path_buf();
        self.spawn(jobs, "load character", move |_| {
            let character = Character::read(&path, RestPose::Zero, None).map(Arc::new)?;
            Ok(FileOutcome::Character { path, character })
        })
    }

    pub(super) fn set_export_dir(&mut self, dir: String) {
        self.export_dir = dir;
    }

    /// Puts `path` first in the recent files (saved atomically).
    pub(super) fn remember(&mut self, path: PathBuf) {
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(10);
        save_recent(&self.recent);
    }

    /// Opens the native dialog for `action` (unless one is open).
    pub(super) fn open_dialog(&mut self, jobs: &JobRegistry, action: DialogAction) {
        if self.dialog.is_none() {
            let done = move |state: &mut AppState, done: Finished<Vec<PathBuf>>| {
                state.files.dialog = None;
                state.dialog_done(action, done.result.unwrap_or_default());
            };
            self.dialog = Some(dialogs::open(action, jobs, done));
        }
    }

    /// Starts a file job unless one is running.
    fn spawn(
        &mut self,
        jobs: &JobRegistry,
        name: &str,
        work: impl FnOnce(&JobProgress) -> Result<FileOutcome, AppError> + Send + 'static,
    ) -> Result<(), AppError> {
        if self.job.is_some() {
            return Err("another file operation is running; wait for it or cancel it".into());
        }
        self.job = Some(jobs.spawn_for(JobKind::File, name, work, AppState::file_done));
        Ok(())
    }

    /// Writes `clip` as BVH to `path` (its folder becomes the export folder).
    pub(super) fn export_sample(
        &mut self,
        jobs: &JobRegistry,
        model: Arc<MotionModel>,
        clip: SampledClip,
        foot_lock: bool,
        path: &Path,
    ) -> Result<(), AppError> {
        let path = path.to_path_buf();
        if let Some(dir) = path.parent() {
            self.export_dir = dir.display().to_string();
        }
        let character = self.character_rig();
        self.spawn(jobs, "export sample", move |_| {
            if let Some(dir) = path.parent() {
                create_dir(dir)?;
            }
            write_clip(&model, &clip, foot_lock, character.as_deref(), &path)?;
            Ok(FileOutcome::Message(format!("exported {}", path.display())))
        })
    }

    /// Writes clips of a primitive (aligned, as the models see them) into `dir`.
    pub(super) fn export_clips(
        &mut self,
        jobs: &JobRegistry,
        p: Primitive,
        clips: Vec<usize>,
        dir: &Path,
    ) -> Result<(), AppError> {
        let dir = dir.to_path_buf();
        let character = self.character_rig();
        self.spawn(jobs, "export the gallery", move |progress| {
            create_dir(&dir)?;
            for (n, &i) in clips.iter().enumerate() {
                if progress.is_cancelled() {
                    return Err(AppError::CancelledAfter {
                        done: n,
                        total: clips.len(),
                        what: "clips",
                    });
                }
                progress.report("export", n, clips.len());
                let take = crate::motion::features::take_from_features(
                    &p.skeleton,
                    p.frame_time,
                    p.clip_features(i),
                );
                let name = p.clips[i].name.replace(['/', '\\', ':'], "_");
                let path = dir.join(format!("{name}.bvh"));
                write_on(&take, character.as_deref(), &path)?;
            }
            progress.report("export", clips.len(), clips.len());
            Ok(FileOutcome::Message(format!(
                "exported {} clips to {}",
                clips.len(),
                dir.display()
            )))
        })
    }

    /// Writes `count` random samples (seeds `seed`, `seed + 1`, …) into `dir` (cancellable;
    /// what was written stays).
    pub(super) fn export_random(
        &mut self,
        jobs: &JobRegistry,
        model: Arc<MotionModel>,
        (seed, component, foot_lock): (u64, Option<usize>, bool),
        dir: &Path,
        count: usize,
    ) -> Result<(), AppError> {
        let dir = dir.to_path_buf();
        let character = self.character_rig();
        self.spawn(jobs, "export random samples", move |progress| {
            create_dir(&dir)?;
            for i in 0..count {
                if progress.is_cancelled() {
                    return Err(AppError::CancelledAfter {
                        done: i,
                        total: count,
                        what: "samples",
                    });
                }
                progress.report("export", i, count);
                let seed = seed.wrapping_add(i as u64);
                let clip = model.sample(&mut super::sampling::seeded(seed), component);
                write_clip(
                    &model,
                    &clip,
                    foot_lock,
                    character.as_deref(),
                    &dir.join(format!("{}_{seed}.bvh", model.name)),
                )?;
            }
            progress.report("export", count, count);
            Ok(FileOutcome::Message(format!(
                "exported {count} samples into {}",
                dir.display()
            )))
        })
    }

    /// Writes the walk (atomically; BVH or `.glb` by the extension).
    pub(super) fn export_walk(
        &mut self,
        jobs: &JobRegistry,
        walk: Arc<Walk>,
        path: &Path,
    ) -> Result<(), AppError> {
        let path = path.to_path_buf();
        let character = self.character_rig();
        self.spawn(jobs, "export walk", move |_| {
            write_on(&walk.take, character.as_deref(), &path)?;
            Ok(FileOutcome::Message(format!(
                "exported the walk to {}",
                path.display()
            )))
        })
    }

    /// Saves a model file (atomically).
    pub(super) fn save_model(
        &mut self,
        jobs: &JobRegistry,
        model: Arc<MotionModel>,
        path: &Path,
    ) -> Result<(), AppError> {
        let path = path.to_path_buf();
        self.spawn(jobs, "save model", move |_| {
            let bytes = crate::stats::save_model(&model, &path)?;
            Ok(FileOutcome::Message(format!(
                "saved {} ({bytes} bytes)",
                path.display()
            )))
        })
    }

    /// Loads a model file in the background.
    pub(super) fn load_model(&mut self, jobs: &JobRegistry, path: &Path) -> Result<(), AppError> {
        let path = path.to_path_buf();
        self.spawn(jobs, "load model", move |_| {
            let model = crate::stats::load_model(&path)?;
            Ok(FileOutcome::Model {
                path,
                model: Box::new(model),
            })
        })
    }

    /// Writes a database description (atomically, its paths made absolute).
    pub(super) fn save_config(
        &mut self,
        jobs: &JobRegistry,
        config: &DatabaseConfig,
        path: &Path,
    ) -> Result<(), AppError> {
        let text = config.with_absolute_paths().to_toml();
        let path = path.to_path_buf();
        self.spawn(jobs, "save database", move |_| {
            let text = text.map_err(|source| AppError::Toml {
                path: path.clone(),
                source,
            })?;
            crate::fsio::write_atomic(&path, text.as_bytes())
                .map_err(|e| AppError::io(&path, e))?;
            Ok(FileOutcome::Message(format!("saved {}", path.display())))
        })
    }
}

impl AppState {
    /// A finished file job: its message logged, a model file attached to its primitive, a
    /// character shown and used for exports from now on; or the error logged.
    fn file_done(&mut self, done: Finished<FileOutcome>) {
        self.files.job = None;
        match done.result {
            Ok(FileOutcome::Message(m)) => self.log.info(m),
            Ok(FileOutcome::Model { path, model }) => self.attach_model(&path, *model),
            Ok(FileOutcome::Character { path, character }) => {
                self.log.info(format!(
                    "character {} ({} joints): exports and the walk shown are retargeted onto it",
                    path.display(),
                    character.skeleton.num_joints()
                ));
                self.files.set_character(Some((path, character)));
                self.scene.invalidate();
            }
            Err(e) => self.log.error(e.within(done.name)),
        }
    }
}

fn recent_file() -> PathBuf {
    crate::database::default_cache_dir().join("recent.json")
}

fn load_recent() -> Vec<PathBuf> {
    std::fs::read(recent_file())
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default()
}

fn save_recent(recent: &[PathBuf]) {
    if let Ok(text) = serde_json::to_vec(recent) {
        let _ = std::fs::create_dir_all(crate::database::default_cache_dir());
        let _ = crate::fsio::write_atomic(&recent_file(), &text);
    }
}
