//! Per-frame bookkeeping: finished jobs, playback, and the scene rebuilt when it changed.

use std::sync::Arc;

use super::{AppState, BuiltModel};
use crate::app::jobs::{poll, poll_keyed};

impl AppState {
    // ---- per frame --------------------------------------------------------------------

    /// Collects finished jobs, advances playback and rebuilds the scene if needed.
    pub fn tick(&mut self, dt: f64) {
        self.frames += 1;
        if self.any_job_running() {
            self.frames_during_jobs += 1;
        }
        if let Some((name, seconds, result)) = poll(&mut self.db_job) {
            match result {
                Ok(super::LoadedData { config, db, folder }) => {
                    self.log.info(format!(
                        "{name}: {} primitives in {seconds:.1} s",
                        db.primitives.len()
                    ));
                    let keep = self
                        .db
                        .as_ref()
                        .and_then(|old| old.primitives.get(self.primitive))
                        .map(|p| p.name.clone());
                    if let Some(f) = &folder
                        && !f.scan.unplaced.is_empty()
                    {
                        self.log.info(format!(
                            "{name}: {} file(s) not used (see the data panel)",
                            f.scan.unplaced.len()
                        ));
                    }
                    self.config = Some(config);
                    self.folder = folder.map(Arc::new);
                    self.db = Some(Arc::new(db));
                    self.models.clear();
                    self.insights.clear();
                    self.curves.clear();
                    self.latent.clear();
                    let index = keep
                        .and_then(|n| {
                            self.db
                                .as_ref()
                                .and_then(|d| d.primitives.iter().position(|p| p.name == n))
                        })
                        .unwrap_or(0);
                    self.primitive = usize::MAX;
                    self.select_primitive(index);
                }
                Err(e) => self.log.error(format!("{name}: {e}")),
            }
        }
        if let Some((key, name, seconds, result)) = poll_keyed(&mut self.model_job) {
            match result {
                Ok(BuiltModel { model, insight }) => {
                    self.log.info(format!(
                        "{name}: built in {seconds:.1} s, {} weights, {} mixture components",
                        model.reduction.weight_source().name(),
                        model.gmm.components()
                    ));
                    self.models.insert(key, Arc::new(model));
                    self.insights.insert(key, insight);
                    if key == self.model_key() {
                        self.reset_sample();
                    }
                }
                Err(e) => self.log.error(format!("{name}: {e}")),
            }
            self.invalidate();
        }
        match poll_keyed(&mut self.curves_job) {
            Some((key, _, _, Ok(rows))) => {
                self.curves.insert(key, rows);
            }
            Some((_, name, _, Err(e))) => self.log.error(format!("{name}: {e}")),
            None => {}
        }
        match poll_keyed(&mut self.latent_job) {
            Some((key, _, _, Ok(report))) => {
                self.latent.insert(key, report);
            }
            Some((_, name, _, Err(e))) => self.log.error(format!("{name}: {e}")),
            None => {}
        }
        if let Some((name, seconds, result)) = poll(&mut self.synth_job) {
            match result {
                Ok(clip) => {
                    if let Some(model) = self.current_model() {
                        self.sampler.units = model.std_units(&clip.latent);
                    }
                    self.sampler.sample = Some(clip);
                    self.log.info(format!("{name}: {seconds:.2} s"));
                    self.invalidate();
                }
                Err(e) => self.log.error(format!("{name}: {e}")),
            }
        }
        if let Some((name, seconds, result)) = poll(&mut self.take_job) {
            match result {
                Ok(view) => {
                    let t = &view.take;
                    self.log.info(format!(
                        "{name}: {} frames in {seconds:.1} s",
                        t.num_frames()
                    ));
                    self.playback
                        .set_frames(t.num_frames(), 1.0 / t.frame_time.max(1e-6));
                    self.playback.time = 0.0;
                    self.take_view = Some(view);
                    self.invalidate();
                }
                Err(e) => self.log.error(format!("{name}: {e}")),
            }
        }
        self.poll_walk();
        self.poll_files();
        self.playback.advance(dt);
        if self.scene_dirty {
            self.scene = self.build_scene();
            self.scene_dirty = false;
        }
    }
}
