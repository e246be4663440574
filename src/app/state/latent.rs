//! The latent part: t-SNE maps (Fig. 4) per primitive and dims, computed by one job.

use std::collections::HashMap;
use std::sync::Arc;

use super::AppState;
use crate::analysis::{LatentParams, LatentReport};
use crate::app::AppError;
use crate::app::jobs::{Finished, JobKind, JobRegistry, Ticket};
use crate::database::PreparedDatabase;
use crate::reduce::{FunctionalSet, Method, MethodParams};

/// The latent part: t-SNE maps (Fig. 4) per (primitive, dims), and the job computing one.
#[derive(Default)]
pub struct LatentPart {
    maps: HashMap<(usize, usize), LatentReport>,
    job: Option<Ticket>,
}

impl LatentPart {
    pub fn get(&self, primitive: usize, dims: usize) -> Option<&LatentReport> {
        self.maps.get(&(primitive, dims))
    }

    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
    }

    pub fn running(&self) -> Option<&Ticket> {
        self.job.as_ref()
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
        let work = move |progress: &crate::app::jobs::JobProgress| {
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
        };
        self.job = Some(
            jobs.spawn_for(JobKind::Latent, "latent maps", work, move |s, done| {
                AppState::latent_done(s, key, done)
            }),
        );
    }
}

impl AppState {
    /// Finished maps of (primitive, dims), kept (or the error logged).
    fn latent_done(&mut self, key: (usize, usize), done: Finished<LatentReport>) {
        self.latent.job = None;
        match done.result {
            Ok(maps) => {
                self.latent.maps.insert(key, maps);
            }
            Err(e) => self.log.error(e.within(done.name)),
        }
    }
}
