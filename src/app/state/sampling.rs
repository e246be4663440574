//! The sampling part: the mixture component, the sliders' latent vector, the sample they
//! decode, constrained synthesis (eq. 8) in the background, foot lock, and the gallery of
//! samples or clips laid out on the ground.

use glam::DVec3;

use super::AppState;
use crate::app::AppError;
use crate::app::jobs::{Finished, JobKind, JobRegistry, Ticket};
use crate::database::Primitive;
use crate::stats::{Constraint, FrameRef, MotionModel, SampledClip, SynthesisParams, synthesize};

/// What the gallery lays out on the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GallerySource {
    /// Samples of the current model (seeds `seed`, `seed + 1`, …, as "export these" writes).
    Samples,
    /// The first clips of the primitive (those matching the filter).
    Clips,
    /// The clips of one k-means cluster of the latent maps at the current dims.
    Cluster(usize),
}

/// A grid of clips playing in sync.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Gallery {
    pub source: GallerySource,
    pub count: usize,
    pub seed: u64,
}

/// The constraint of constrained synthesis, as typed in the panel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstraintInput {
    pub joint: usize,
    pub last_frame: bool,
    pub frame: usize,
    /// World position, file units.
    pub target: [f64; 3],
}

impl Default for ConstraintInput {
    fn default() -> ConstraintInput {
        ConstraintInput {
            joint: 0,
            last_frame: true,
            frame: 0,
            target: [0.0; 3],
        }
    }
}

/// The sampling part.
pub struct SamplingPart {
    component: Option<usize>,
    /// Latent coordinates in standard deviations.
    units: Vec<f64>,
    seed: u64,
    sample: Option<SampledClip>,
    /// N of "export N random".
    count: usize,
    constraint: ConstraintInput,
    /// Pin the stance foot of samples and walks (shown and exported).
    foot_lock: bool,
    job: Option<Ticket>,
    /// The gallery, when shown (it replaces the selection in the viewport).
    gallery: Option<Gallery>,
}

impl Default for SamplingPart {
    fn default() -> SamplingPart {
        SamplingPart {
            component: None,
            units: Vec::new(),
            seed: 0,
            sample: None,
            count: 10,
            constraint: ConstraintInput::default(),
            foot_lock: true,
            job: None,
            gallery: None,
        }
    }
}

impl SamplingPart {
    pub fn component(&self) -> Option<usize> {
        self.component
    }

    pub fn units(&self) -> &[f64] {
        &self.units
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn sample(&self) -> Option<&SampledClip> {
        self.sample.as_ref()
    }

    pub fn count(&self) -> usize {
        self.count
    }

    pub fn constraint(&self) -> ConstraintInput {
        self.constraint
    }

    pub fn foot_lock(&self) -> bool {
        self.foot_lock
    }

    pub fn synthesizing(&self) -> bool {
        self.job.is_some()
    }

    pub fn gallery(&self) -> Option<Gallery> {
        self.gallery
    }

    // ---- changes ------------------------------------------------------------------------

    pub(super) fn set_component(&mut self, c: Option<usize>) {
        self.component = c;
    }

    pub(super) fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }

    pub(super) fn set_count(&mut self, count: usize) {
        self.count = count.max(1);
    }

    pub(super) fn set_constraint(&mut self, c: ConstraintInput) {
        self.constraint = c;
    }

    pub(super) fn set_target(&mut self, target: [f64; 3]) {
        self.constraint.target = target;
    }

    pub(super) fn set_foot_lock(&mut self, on: bool) {
        self.foot_lock = on;
    }

    pub(super) fn set_gallery(&mut self, gallery: Option<Gallery>) {
        self.gallery = gallery;
    }

    /// Forgets the sample (a new primitive).
    pub(super) fn clear(&mut self) {
        self.sample = None;
        self.units.clear();
    }

    /// Decodes `units` (standard deviations) with `model`.
    pub(super) fn decode(&mut self, model: &MotionModel, units: &[f64]) {
        self.units = units.to_vec();
        self.units.resize(model.latent_dims(), 0.0);
        let mut clip = model.decode(&model.latent_from_std(&self.units));
        clip.component = self.component;
        self.sample = Some(clip);
    }

    /// The sliders back at the mean.
    pub(super) fn reset(&mut self, model: &MotionModel) {
        self.decode(model, &vec![0.0; model.latent_dims()]);
    }

    /// Makes `clip` the current sample, the sliders moved to it.
    pub(super) fn show(&mut self, model: &MotionModel, clip: SampledClip) {
        self.units = model.std_units(&clip.latent);
        self.sample = Some(clip);
    }

    /// Draws a random sample (from the chosen component) and moves the sliders there.
    pub(super) fn random(&mut self, model: &MotionModel) {
        let mut rng = seeded(self.seed);
        self.seed = self.seed.wrapping_add(1);
        let clip = model.sample(&mut rng, self.component);
        self.show(model, clip);
    }

    /// Gallery sample `n` (its seed the gallery's plus `n`).
    pub(super) fn gallery_sample(&self, model: &MotionModel, n: usize) -> Option<SampledClip> {
        let g = self.gallery?;
        let mut rng = seeded(g.seed.wrapping_add(n as u64));
        Some(model.sample(&mut rng, self.component))
    }

    /// Constrained synthesis (eq. 8) in the background.
    pub(super) fn synthesize(&mut self, jobs: &JobRegistry, model: std::sync::Arc<MotionModel>) {
        let s = &self.constraint;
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
        let seed = self.seed;
        self.job = Some(jobs.spawn_for(
            JobKind::Synthesis,
            "constrained synthesis",
            move |_| {
                let params = SynthesisParams {
                    seed,
                    ..SynthesisParams::default()
                };
                synthesize(&model, &[constraint], &params)
                    .map(|s| s.clip)
                    .map_err(AppError::from)
            },
            AppState::synthesis_done,
        ));
    }
}

impl AppState {
    /// A finished synthesis: the sample shown (with the current model's sliders), or the
    /// error logged.
    fn synthesis_done(&mut self, done: Finished<SampledClip>) {
        self.sampling.job = None;
        let name = done.name;
        match done.result {
            Ok(clip) => {
                match self.current_model() {
                    Some(m) => self.sampling.show(&m, clip),
                    None => self.sampling.sample = Some(clip),
                }
                self.log.info(format!("{name}: {:.2} s", done.seconds));
                self.scene.invalidate();
            }
            Err(e) => self.log.error(e.within(name)),
        }
    }
}

/// The generator of sample seed `seed` (galleries, random samples and exports agree).
pub fn seeded(seed: u64) -> rand_xoshiro::Xoshiro256PlusPlus {
    use rand::SeedableRng as _;
    rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// The clips a gallery shows: the first `count` matching `filter`, or those of one k-means
/// cluster (`labels`, when the latent maps are computed).
pub fn gallery_clips(
    p: &Primitive,
    filter: &str,
    labels: Option<&[usize]>,
    gallery: Gallery,
) -> Vec<usize> {
    let filter = filter.to_lowercase();
    let matches =
        |i: &usize| filter.is_empty() || p.clips[*i].name.to_lowercase().contains(&filter);
    match gallery.source {
        GallerySource::Samples => Vec::new(),
        GallerySource::Clips => (0..p.num_clips())
            .filter(matches)
            .take(gallery.count)
            .collect(),
        GallerySource::Cluster(k) => labels
            .map(|labels| {
                (0..p.num_clips())
                    .filter(|&i| labels.get(i) == Some(&k))
                    .take(gallery.count)
                    .collect()
            })
            .unwrap_or_default(),
    }
}
