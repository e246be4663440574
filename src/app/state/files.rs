//! The explorer's file I/O as background jobs with progress and cancel: sample and walk
//! exports, N random samples, model files and database descriptions. The UI thread only
//! starts them and collects the outcome.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::AppState;
use crate::app::jobs::{Job, JobProgress};
use crate::progress::Progress as _;
use crate::stats::{MotionModel, SampledClip, write_take};

/// What a finished file job hands back.
pub enum FileOutcome {
    /// Done; the message goes to the log.
    Message(String),
    /// A model file was read; it is attached to its primitive.
    Model {
        path: PathBuf,
        model: Box<MotionModel>,
    },
}

/// Writes a clip as BVH, its stance foot locked when `foot_lock`.
fn write_clip(
    model: &MotionModel,
    clip: &SampledClip,
    foot_lock: bool,
    path: &Path,
) -> Result<(), String> {
    let take = if foot_lock {
        model.foot_locked_take(clip)
    } else {
        model.to_take(clip)
    };
    write_take(&take, path).map_err(|e| format!("{}: {e}", path.display()))
}

impl AppState {
    /// Starts a file job unless one is running.
    fn spawn_file_job(
        &mut self,
        name: &str,
        work: impl FnOnce(&JobProgress) -> Result<FileOutcome, String> + Send + 'static,
    ) {
        if self.file_job.is_some() {
            self.log
                .error("another file operation is running; wait for it or cancel it");
            return;
        }
        self.file_job = Some(Job::spawn(name, self.ctx.as_ref(), work));
    }

    /// Writes the current sample as BVH into `dir`.
    pub fn export_sample(&mut self, dir: &Path) {
        let seed = self.sampler.seed;
        let name = self.current_model().map(|m| m.name.clone());
        if let Some(name) = name {
            self.export_sample_to(&dir.join(format!("{name}_sample_{seed}.bvh")));
        } else {
            self.log
                .error("no sample to export: build a model and sample first");
        }
    }

    /// Writes the current sample as BVH to `path`.
    pub fn export_sample_to(&mut self, path: &Path) {
        let (Some(model), Some(clip)) = (self.current_model(), self.sampler.sample.clone()) else {
            self.log
                .error("no sample to export: build a model and sample first");
            return;
        };
        let (foot_lock, path) = (self.sampler.foot_lock, path.to_path_buf());
        if let Some(dir) = path.parent() {
            self.export_dir = dir.display().to_string();
        }
        self.spawn_file_job("export sample", move |_| {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            write_clip(&model, &clip, foot_lock, &path)?;
            Ok(FileOutcome::Message(format!("exported {}", path.display())))
        });
    }

    /// Writes every clip of the gallery into `dir`: its samples (as "export random" would with
    /// the gallery's seed) or its clips of the primitive (aligned, as the models see them).
    pub fn export_gallery(&mut self, dir: &Path) {
        let Some(gallery) = self.view.gallery else {
            self.log.error("no gallery to export: show one first");
            return;
        };
        if gallery.source == super::GallerySource::Samples {
            let seed = std::mem::replace(&mut self.sampler.seed, gallery.seed);
            self.export_random(dir, gallery.count);
            self.sampler.seed = seed;
            return;
        }
        let Some(p) = self.current_primitive().cloned() else {
            return;
        };
        let clips = self.gallery_clips(gallery);
        let dir = dir.to_path_buf();
        self.spawn_file_job("export the gallery", move |progress| {
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            for (n, &i) in clips.iter().enumerate() {
                if progress.is_cancelled() {
                    return Err(format!("cancelled after {n} of {} clips", clips.len()));
                }
                progress.report("export", n, clips.len());
                let take = crate::motion::features::take_from_features(
                    &p.skeleton,
                    p.frame_time,
                    p.clip_features(i),
                );
                let name = p.clips[i].name.replace(['/', '\\', ':'], "_");
                let path = dir.join(format!("{name}.bvh"));
                write_take(&take, &path).map_err(|e| format!("{}: {e}", path.display()))?;
            }
            progress.report("export", clips.len(), clips.len());
            Ok(FileOutcome::Message(format!(
                "exported {} clips to {}",
                clips.len(),
                dir.display()
            )))
        });
    }

    /// Writes `count` random samples into `dir` (cancellable; what was written stays).
    pub fn export_random(&mut self, dir: &Path, count: usize) {
        use rand::SeedableRng as _;
        let Some(model) = self.current_model() else {
            self.log.error("no model to sample: build one first");
            return;
        };
        let (seed, component, foot_lock) = (
            self.sampler.seed,
            self.sampler.component,
            self.sampler.foot_lock,
        );
        let dir = dir.to_path_buf();
        self.spawn_file_job("export random samples", move |progress| {
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            for i in 0..count {
                if progress.is_cancelled() {
                    return Err(format!("cancelled after {i} of {count} samples"));
                }
                progress.report("export", i, count);
                let seed = seed.wrapping_add(i as u64);
                let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
                let clip = model.sample(&mut rng, component);
                write_clip(
                    &model,
                    &clip,
                    foot_lock,
                    &dir.join(format!("{}_{seed}.bvh", model.name)),
                )?;
            }
            progress.report("export", count, count);
            Ok(FileOutcome::Message(format!(
                "exported {count} samples into {}",
                dir.display()
            )))
        });
    }

    /// Writes the walk as BVH (atomically).
    pub fn export_walk(&mut self, path: &Path) {
        let Some(walk) = self.walk.result.clone() else {
            self.log.error("no walk to export: synthesize one first");
            return;
        };
        let path = path.to_path_buf();
        self.spawn_file_job("export walk", move |_| {
            write_take(&walk.take, &path).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(FileOutcome::Message(format!(
                "exported the walk to {}",
                path.display()
            )))
        });
    }

    /// Saves the current model file (atomically).
    pub fn save_model_file(&mut self, path: &Path) {
        let Some(model) = self.current_model() else {
            self.log.error("no model to save: build one first");
            return;
        };
        let path = path.to_path_buf();
        self.spawn_file_job("save model", move |_| {
            let bytes = crate::stats::save_model(&model, &path).map_err(|e| e.to_string())?;
            Ok(FileOutcome::Message(format!(
                "saved {} ({bytes} bytes)",
                path.display()
            )))
        });
    }

    /// Loads a model file in the background; it becomes the model of its primitive (by name)
    /// when one matches.
    pub fn load_model_file(&mut self, path: &Path) {
        let path = path.to_path_buf();
        self.spawn_file_job("load model", move |_| {
            let model = crate::stats::load_model(&path).map_err(|e| e.to_string())?;
            Ok(FileOutcome::Model {
                path,
                model: Box::new(model),
            })
        });
    }

    /// Writes the current database description (atomically).
    pub fn save_config(&mut self, path: &Path) {
        let Some(config) = &self.config else {
            self.log.error("no database to save");
            return;
        };
        let text = config.with_absolute_paths().to_toml();
        let path = path.to_path_buf();
        self.spawn_file_job("save database", move |_| {
            let text = text.map_err(|e| format!("{}: {e}", path.display()))?;
            crate::fsio::write_atomic(&path, text.as_bytes())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(FileOutcome::Message(format!("saved {}", path.display())))
        });
    }

    /// Collects a finished file job (called every frame).
    pub(super) fn poll_files(&mut self) {
        let Some((name, _, result)) = crate::app::jobs::poll(&mut self.file_job) else {
            return;
        };
        match result {
            Ok(FileOutcome::Message(m)) => self.log.info(m),
            Ok(FileOutcome::Model { path, model }) => self.attach_model(&path, *model),
            Err(e) => self.log.error(format!("{name}: {e}")),
        }
    }

    /// Makes a loaded model the model of its primitive (same name, skeleton, K and T); when
    /// none fits, or the model was opened on its own, the model is shown by itself.
    fn attach_model(&mut self, path: &Path, model: MotionModel) {
        let standalone = matches!(&self.source, super::DataSource::Model(p) if p == path);
        let found = self.db.as_ref().filter(|_| !standalone).map(|db| {
            match db.primitives.iter().position(|p| p.name == model.name) {
                None => Err(format!(
                    "`{}` is not a primitive of the open database",
                    model.name
                )),
                Some(i) => match model.mismatch(&db.primitives[i]) {
                    Some(why) => Err(format!("it does not fit the open `{}`: {why}", model.name)),
                    None => Ok(i),
                },
            }
        });
        match found {
            Some(Ok(i)) => {
                self.select_primitive(i);
                self.method = model.reduction.method();
                self.dims = model.spatial_dims();
                self.models.insert(self.model_key(), Arc::new(model));
                self.log.info(format!("loaded {}", path.display()));
                self.reset_sample();
            }
            Some(Err(why)) => {
                self.log.info(format!(
                    "{}: opened on its own ({why}); its training clips are shown as it \
                     reconstructs them",
                    path.display()
                ));
                self.show_model_alone(path, model);
            }
            None => self.show_model_alone(path, model),
        }
    }

    /// Replaces the data by the model alone: one primitive of its reconstructed training
    /// clips, the model attached to it.
    fn show_model_alone(&mut self, path: &Path, model: MotionModel) {
        let primitive = model.training_primitive(&path.display().to_string());
        let name = path
            .file_stem()
            .map_or("model".to_string(), |s| s.to_string_lossy().into_owned());
        self.source = super::DataSource::Model(path.to_path_buf());
        self.config = None;
        self.folder = None;
        self.db = Some(Arc::new(crate::database::PreparedDatabase {
            name: format!("model {name}"),
            primitives: vec![primitive],
        }));
        self.models.clear();
        self.insights.clear();
        self.curves.clear();
        self.latent.clear();
        self.primitive = usize::MAX;
        self.select_primitive(0);
        self.method = model.reduction.method();
        self.dims = model.spatial_dims();
        self.models.insert(self.model_key(), Arc::new(model));
        self.log.info(format!("opened model {}", path.display()));
        self.reset_sample();
    }
}
