//! Per-frame bookkeeping: finished jobs delivered (each part's jobs say what their results
//! change, next to the part), playback advanced, and the scene asked for when it changed.

use super::AppState;

impl AppState {
    /// Applies what finished jobs hand back, advances playback and requests a new scene if
    /// needed (built on a worker; the one shown is swapped when it arrives).
    pub fn tick(&mut self, dt: f64) {
        self.frames.frames += 1;
        if self.jobs.any_running() {
            self.frames.during_jobs += 1;
        }
        let jobs = self.jobs.clone();
        jobs.deliver_to(self);
        self.playback.advance(dt);
        if self.scene.needs_request() {
            let inputs = self.scene_inputs();
            self.scene.request(inputs);
        }
        self.scene.poll();
    }
}
