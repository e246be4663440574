//! The small parts: view settings (how the viewport shows the clips) and the latent maps.

use crate::app::AppError;
use std::collections::HashMap;
use std::sync::Arc;

use crate::analysis::{LatentParams, LatentReport};
use crate::app::jobs::{Job, JobKind, JobRegistry};
use crate::database::PreparedDatabase;
use crate::reduce::{FunctionalSet, Method, MethodParams};

/// Original vs reconstruction layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compare {
    Off,
    Overlay,
    SideBySide,
    /// The first selected clip and its reconstruction by every method built at the same
    /// dims, in a row ("compare scalings").
    Methods,
}

/// How the skeletons are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DrawOptions {
    /// Bones as one-pixel lines with joint crosses instead of shaded capsules.
    pub wireframe: bool,
    /// Trails of the root, hands and feet over the clip.
    pub trails: bool,
    /// Ghost poses every few frames, fading with their distance in time.
    pub onion: bool,
    /// Root motion removed: every actor stays over its own place.
    pub in_place: bool,
    /// Feet in contact highlighted (the segmenter's contact rule).
    pub contacts: bool,
}

impl Default for DrawOptions {
    fn default() -> Self {
        DrawOptions {
            wireframe: false,
            trails: false,
            onion: false,
            in_place: false,
            contacts: true,
        }
    }
}

/// View options (plain settings: the commands that change them say what is rebuilt).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSettings {
    pub compare: Compare,
    pub color_by_error: bool,
    pub follow_root: bool,
    /// The camera follows the root of a walk or scene while it is shown, whatever
    /// `follow_root` says (on by default: a walk leaves any fixed view within a few steps).
    pub follow_shot: bool,
    pub show_sample: bool,
    pub show_log: bool,
    /// How the skeletons are drawn (shaded or wireframe, trails, onion skin, in place).
    pub draw: DrawOptions,
    /// The camera should frame the scene once it is shown (a new walk, say).
    pub frame_request: bool,
}

impl Default for ViewSettings {
    fn default() -> ViewSettings {
        ViewSettings {
            compare: Compare::Overlay,
            color_by_error: true,
            follow_root: false,
            follow_shot: true,
            show_sample: true,
            show_log: true,
            draw: DrawOptions::default(),
            frame_request: false,
        }
    }
}

/// The latent part: t-SNE maps (Fig. 4) per (primitive, dims), and the job computing one.
#[derive(Default)]
pub struct LatentPart {
    maps: HashMap<(usize, usize), LatentReport>,
    job: Option<((usize, usize), Job<LatentReport>)>,
}

impl LatentPart {
    pub fn get(&self, primitive: usize, dims: usize) -> Option<&LatentReport> {
        self.maps.get(&(primitive, dims))
    }

    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
    }

    pub fn running(&self) -> Option<&Job<LatentReport>> {
        self.job.as_ref().map(|(_, j)| j)
    }

    pub(super) fn clear(&mut self) {
        self.maps.clear();
    }

    /// t-SNE maps of primitive `index` at `dims` in the background.
    pub(super) fn compute(
        &mut self,
        jobs: &JobRegistry,
        db: Arc<PreparedDatabase>,
        index: usize,
        dims: usize,
    ) {
        if self.job.is_some() {
            return;
        }
        let key = (index, dims);
        let job = jobs.spawn(JobKind::Latent, "latent maps", None, move |progress| {
            let set = FunctionalSet::from_primitive(&db.primitives[key.0], None);
            let mut params = LatentParams::new(key.1, 3);
            params.cache_dir = Some(crate::database::default_cache_dir());
            params.methods = params
                .methods
                .into_iter()
                .chain([MethodParams::new(Method::Gplvm)])
                .map(|m| m.with_sfpca(|s| s.max_iterations = super::models::GUI_SFPCA_ITERATIONS))
                .collect();
            crate::analysis::latent_maps(&set, &params, progress).map_err(AppError::from)
        });
        self.job = Some((key, job));
    }

    /// Collects finished maps (an error is returned for the log).
    pub(super) fn poll(&mut self) -> Option<Result<(), AppError>> {
        crate::app::jobs::poll_into(&mut self.job, &mut self.maps)
    }
}
