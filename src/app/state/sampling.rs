//! Sampling actions: sliders to clips, random samples, constrained synthesis, export and
//! model files.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec3;

use super::AppState;
use crate::app::jobs::Job;
use crate::stats::{Constraint, FrameRef, SynthesisParams, synthesize};

impl AppState {
    // ---- sampling -----------------------------------------------------------------------

    /// Decodes the sliders' latent vector.
    pub fn update_sample(&mut self) {
        let Some(model) = self.current_model() else {
            return;
        };
        self.sampler.units.resize(model.latent_dims(), 0.0);
        let mut clip = model.decode(&model.latent_from_std(&self.sampler.units));
        clip.component = self.sampler.component;
        self.sampler.sample = Some(clip);
        self.invalidate();
    }

    /// Draws a random sample (from the chosen component) and moves the sliders there.
    pub fn random_sample(&mut self) {
        use rand::SeedableRng as _;
        let Some(model) = self.current_model() else {
            return;
        };
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(self.sampler.seed);
        self.sampler.seed = self.sampler.seed.wrapping_add(1);
        let clip = model.sample(&mut rng, self.sampler.component);
        self.sampler.units = model.std_units(&clip.latent);
        self.sampler.sample = Some(clip);
        self.invalidate();
    }

    pub fn reset_sample(&mut self) {
        self.sampler.units.iter_mut().for_each(|u| *u = 0.0);
        self.update_sample();
    }

    /// Constrained synthesis (eq. 8) in the background.
    pub fn synthesize(&mut self) {
        let Some(model) = self.current_model() else {
            return;
        };
        let s = &self.sampler;
        let constraint = Constraint {
            joint: s.joint.min(model.skeleton.num_joints() - 1),
            frame: if s.last_frame {
                FrameRef::Last
            } else {
                FrameRef::Index(s.frame)
            },
            position: DVec3::from_array(s.target),
            orientation: None,
        };
        let seed = s.seed;
        self.synth_job = Some(Job::spawn(
            "constrained synthesis",
            self.ctx.as_ref(),
            move |_| {
                let params = SynthesisParams {
                    seed,
                    ..SynthesisParams::default()
                };
                synthesize(&model, &[constraint], &params)
                    .map(|s| s.clip)
                    .map_err(|e| e.to_string())
            },
        ));
    }

    /// Writes the current sample as BVH into `dir`; returns the file.
    pub fn export_sample(&mut self, dir: &Path) -> Option<PathBuf> {
        let model = self.current_model()?;
        let Some(clip) = self.sampler.sample.clone() else {
            self.log
                .error("no sample to export: build a model and sample first");
            return None;
        };
        let path = dir.join(format!("{}_sample_{}.bvh", model.name, self.sampler.seed));
        match std::fs::create_dir_all(dir)
            .map_err(|e| e.to_string())
            .and_then(|_| self.write_clip(&model, &clip, &path))
        {
            Ok(()) => {
                self.log.info(format!("exported {}", path.display()));
                Some(path)
            }
            Err(e) => {
                self.log.error(format!("{}: {e}", path.display()));
                None
            }
        }
    }

    /// Writes a clip as BVH, its stance foot locked when foot lock is on.
    fn write_clip(
        &self,
        model: &crate::stats::MotionModel,
        clip: &crate::stats::SampledClip,
        path: &Path,
    ) -> Result<(), String> {
        let take = if self.sampler.foot_lock {
            model.foot_locked_take(clip)
        } else {
            model.to_take(clip)
        };
        crate::stats::write_take(&take, path).map_err(|e| e.to_string())
    }

    /// Writes `count` random samples into `dir`.
    pub fn export_random(&mut self, dir: &Path, count: usize) {
        use rand::SeedableRng as _;
        let Some(model) = self.current_model() else {
            return;
        };
        let mut written = 0;
        for i in 0..count {
            let seed = self.sampler.seed.wrapping_add(i as u64);
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
            let clip = model.sample(&mut rng, self.sampler.component);
            let path = dir.join(format!("{}_{seed}.bvh", model.name));
            match std::fs::create_dir_all(dir)
                .map_err(|e| e.to_string())
                .and_then(|_| self.write_clip(&model, &clip, &path))
            {
                Ok(()) => written += 1,
                Err(e) => {
                    self.log.error(format!("{}: {e}", path.display()));
                    return;
                }
            }
        }
        self.log
            .info(format!("exported {written} samples into {}", dir.display()));
    }

    /// Loads a model file; it becomes the model of its primitive (by name) when one matches.
    pub fn load_model_file(&mut self, path: &Path) {
        match crate::stats::load_model(path) {
            Ok(model) => {
                let index = self
                    .db
                    .as_ref()
                    .and_then(|db| db.primitives.iter().position(|p| p.name == model.name));
                match index {
                    Some(i) => {
                        self.select_primitive(i);
                        self.method = model.reduction.method();
                        self.dims = model.spatial_dims();
                        self.models.insert(self.model_key(), Arc::new(model));
                        self.log.info(format!("loaded {}", path.display()));
                        self.reset_sample();
                    }
                    None => self.log.error(format!(
                        "{}: model of `{}`, which is not a primitive of the open database",
                        path.display(),
                        model.name
                    )),
                }
            }
            Err(e) => self.log.error(e.to_string()),
        }
    }

    pub fn save_model_file(&mut self, path: &Path) {
        let Some(model) = self.current_model() else {
            self.log.error("no model to save: build one first");
            return;
        };
        match crate::stats::save_model(&model, path) {
            Ok(bytes) => self
                .log
                .info(format!("saved {} ({bytes} bytes)", path.display())),
            Err(e) => self.log.error(e.to_string()),
        }
    }
}
