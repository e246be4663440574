//! Sampling actions: sliders to clips, random samples, constrained synthesis, export and
//! model files.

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
}
