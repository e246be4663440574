//! Per-frame bookkeeping: finished jobs collected (what each changes decides what is
//! rebuilt), playback advanced, and the scene asked for when it changed.

use super::{AppState, FileOutcome};

impl AppState {
    /// Collects finished jobs, advances playback and requests a new scene if needed (built
    /// on a worker; the one shown is swapped when it arrives).
    pub fn tick(&mut self, dt: f64) {
        self.frames.frames += 1;
        if self.jobs.any_running() {
            self.frames.during_jobs += 1;
        }
        if let Some((name, seconds, result)) = self.data.poll_load() {
            match result {
                Ok(index) => {
                    let db = self.data.db().cloned();
                    if let Some(db) = db {
                        self.log.info(format!(
                            "{name}: {} primitives in {seconds:.1} s",
                            db.primitives.len()
                        ));
                    }
                    if let Some(f) = self.data.folder()
                        && !f.scan.unplaced.is_empty()
                    {
                        let n = f.scan.unplaced.len();
                        self.log
                            .info(format!("{name}: {n} file(s) not used (see the data panel)"));
                    }
                    self.show_new_data(index);
                }
                Err(e) => self.log.error(e.within(name)),
            }
        }
        if let Some((key, result)) = self.models.poll_build() {
            match result {
                Ok(line) => {
                    self.log.info(line);
                    if key == self.model_key() {
                        self.reset_sample();
                    }
                }
                Err(e) => self.log.error(e),
            }
            self.scene.invalidate();
        }
        if let Some(Err(e)) = self.models.poll_curves() {
            self.log.error(e);
        }
        if let Some(Err(e)) = self.latent.poll() {
            self.log.error(e);
        }
        let model = self.current_model();
        match self.sampling.poll_synthesis(model.as_deref()) {
            Some(Ok(line)) => {
                self.log.info(line);
                self.scene.invalidate();
            }
            Some(Err(e)) => self.log.error(e),
            None => {}
        }
        match self.data.poll_take() {
            Some((name, seconds, Ok(()))) => {
                if let Some(view) = self.data.take() {
                    let t = &view.take;
                    self.log.info(format!(
                        "{name}: {} frames in {seconds:.1} s",
                        t.num_frames()
                    ));
                    self.playback
                        .set_frames(t.num_frames(), 1.0 / t.frame_time.max(1e-6));
                    self.playback.time = 0.0;
                }
                self.scene.invalidate();
            }
            Some((name, _, Err(e))) => self.log.error(e.within(name)),
            None => {}
        }
        match self.walk.poll_live() {
            Some(Ok(())) => {
                self.walk_playback();
                self.scene.invalidate();
            }
            Some(Err(e)) => self.log.error(e),
            None => {}
        }
        match self.walk.poll() {
            Some(Ok((built, line))) => {
                self.models.insert_built(built);
                self.log.info(line);
                self.walk_playback();
                self.playback.time = 0.0;
                // The walk may leave the view: the camera frames it once it is shown.
                self.view.frame_request = true;
                self.scene.invalidate();
            }
            Some(Err(e)) => self.log.error(e),
            None => {}
        }
        match self.files.poll() {
            Some(Ok(FileOutcome::Message(m))) => self.log.info(m),
            Some(Ok(FileOutcome::Model { path, model })) => self.attach_model(&path, *model),
            Some(Ok(FileOutcome::Character { path, character })) => {
                self.log.info(format!(
                    "character {} ({} joints): exports and the walk shown are retargeted onto it",
                    path.display(),
                    character.skeleton.num_joints()
                ));
                self.files.set_character(Some((path, character)));
                self.scene.invalidate();
            }
            Some(Err(e)) => self.log.error(e),
            None => {}
        }
        if let Some((action, paths)) = self.files.poll_dialog() {
            self.dialog_done(action, paths);
        }
        self.playback.advance(dt);
        if self.scene.needs_request() {
            let inputs = self.scene_inputs();
            self.scene.request(inputs);
        }
        self.scene.poll();
    }
}
