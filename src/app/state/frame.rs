//! Per-frame bookkeeping: finished jobs, playback, and the scene rebuilt when it changed.

use std::sync::Arc;

use glam::DVec3;

use super::{AppState, BuiltModel, Compare};
use crate::app::jobs::{poll, poll_keyed};
use crate::app::scene::{ACTOR_COLORS, Actor, Scene};
use crate::motion::features;
use crate::reduce::FunctionalSet;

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
        self.poll_walk();
        self.poll_files();
        self.playback.advance(dt);
        if self.scene_dirty {
            self.scene = self.build_scene();
            self.scene_dirty = false;
        }
    }

    /// The actors for the current selection, model and view settings.
    pub fn build_scene(&self) -> Scene {
        let Some(p) = self.current_primitive() else {
            return Scene::default();
        };
        let sk = &p.skeleton;
        let nj = sk.num_joints();
        let model = self.current_model();
        let mut scene = Scene {
            skeleton: Some(sk.clone()),
            actors: Vec::new(),
            max_error: sk.units.cm_per_unit().map_or(0.05 * sk.height, |c| 5.0 / c),
            path: self.walk.waypoints.clone(),
            footprints: Vec::new(),
        };
        if let (true, Some(walk)) = (self.walk.show, &self.walk.result)
            && walk.take.skeleton.num_joints() == nj
        {
            scene.footprints = footprints(walk);
            scene.actors.push(Actor::from_take(
                &walk.take,
                format!("walk: {} steps", walk.steps.len()),
                egui::Color32::from_rgb(255, 200, 80),
            ));
            return scene;
        }
        let side = DVec3::X * 0.6 * sk.height;
        for (n, &i) in self.selected.iter().take(50).enumerate() {
            let color = ACTOR_COLORS[n % ACTOR_COLORS.len()];
            let original =
                Actor::from_features(sk, p.clips[i].name.clone(), p.clip_features(i), color);
            if let (Some(model), true) = (&model, self.view.compare != Compare::Off) {
                let set = FunctionalSet::from_primitive(p, Some(&[i]));
                let truth = set.curves(0);
                let rec = set
                    .fitter
                    .evaluate(&model.reduction.reconstruct(set.clip(0)), set.dims);
                let mut actor = Actor::from_features(
                    sk,
                    format!("{} ({})", p.clips[i].name, model.reduction.label()),
                    &rec,
                    egui::Color32::from_gray(230),
                );
                let target = features::clip_positions(sk, &truth, set.frames());
                if self.view.color_by_error {
                    actor.joint_error = Some(
                        actor
                            .positions
                            .iter()
                            .zip(&target)
                            .map(|(a, b)| a.distance(*b))
                            .collect(),
                    );
                }
                if self.view.compare == Compare::SideBySide {
                    actor.offset = side;
                }
                scene.actors.push(original);
                scene.actors.push(actor);
            } else {
                scene.actors.push(original);
            }
        }
        if self.view.show_sample
            && let (Some(model), Some(sample)) = (&model, &self.sampler.sample)
        {
            let color = egui::Color32::from_rgb(255, 90, 200);
            let mut actor = if self.sampler.foot_lock {
                Actor::from_take(
                    &model.foot_locked_take(sample),
                    "sample (feet locked)".into(),
                    color,
                )
            } else {
                Actor::from_features(sk, "sample".into(), &sample.features, color)
            };
            // Beside the clips (and their reconstructions when side by side).
            let slots = if self.view.compare == Compare::SideBySide {
                2.0
            } else {
                1.0
            };
            actor.offset = side * slots;
            scene.actors.push(actor);
        }
        debug_assert!(
            scene
                .actors
                .iter()
                .all(|a| a.positions.len() == a.frames * nj)
        );
        scene
    }
}

/// The pinned ground position of each locked contact of a walk (mean ankle position over the
/// run, on the floor).
fn footprints(walk: &crate::stats::Walk) -> Vec<DVec3> {
    let sk = &walk.take.skeleton;
    let up = sk.up.vector();
    let mut out = Vec::new();
    for side in [crate::motion::Side::Left, crate::motion::Side::Right] {
        let Some(foot) = crate::motion::find_foot(sk, side) else {
            continue;
        };
        let track = &crate::analysis::joint_tracks(&walk.take, &[foot])[0];
        let floor = track
            .iter()
            .map(|p| p.dot(up))
            .fold(f64::INFINITY, f64::min);
        let mut f = 0;
        while f < walk.stance.len() {
            if walk.stance[f] != Some(side) {
                f += 1;
                continue;
            }
            let start = f;
            while f < walk.stance.len() && walk.stance[f] == Some(side) {
                f += 1;
            }
            let mid = track[(start + f) / 2];
            out.push(mid - up * (mid.dot(up) - floor));
        }
    }
    out
}
