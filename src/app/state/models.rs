//! The model part: the method, dims and SFPCA switch the model panel asks for, the models
//! built (cached per settings) with their researcher's insight, and the Fig. 3 error curves;
//! with the jobs that compute them.

use std::collections::HashMap;
use std::sync::Arc;

use super::AppState;
use crate::analysis::{CurveParams, CurveSummary, kfold_splits, make_folds, summarize};
use crate::app::AppError;
use crate::app::jobs::{Finished, JobKind, JobRegistry, Ticket};
use crate::database::{PreparedDatabase, Primitive};
use crate::reduce::{FunctionalSet, Method, MethodParams, ReductionParams, SfpcaStart};
use crate::stats::{ModelParams, MotionModel};

/// What the model panel builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ModelKey {
    pub primitive: usize,
    pub method: Method,
    pub dims: usize,
    /// SFPCA only: where the weight fit starts ([`crate::reduce::SfpcaParams::start`]); the
    /// default for the other methods.
    pub sfpca_start: SfpcaStart,
}

impl ModelKey {
    /// The build settings this key stands for.
    pub fn params(&self) -> ModelParams {
        let mut params = ModelParams::new(self.method, self.dims);
        params.reduction.method = params
            .reduction
            .method
            .with_sfpca(|s| s.start = self.sfpca_start);
        params
    }
}

/// What the researcher's view shows of a built model, computed beside it in the build job.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInsight {
    /// Normalized FPCA's weights on the same clips (the SFPCA weights are in the model).
    pub normalization_weights: Vec<f64>,
    /// Explained-variance ratio per latent dimension of each method at the model's dims (the
    /// fixed-weight methods are fitted in the job; the model's own method comes from it).
    pub explained: Vec<(Method, Vec<f64>)>,
}

/// A model and its insight, as the build job returns them.
pub struct BuiltModel {
    pub model: MotionModel,
    pub insight: ModelInsight,
}

/// Folds of the GUI's error curves.
pub const CURVE_FOLDS: usize = 5;

/// Dims a new primitive starts with when the user has not chosen any.
const DEFAULT_DIMS: usize = 10;

/// The model part.
pub struct ModelPart {
    method: Method,
    /// The dims in use: the user's choice where the primitive's clips allow it.
    dims: usize,
    /// The dims the user chose last (kept when a small primitive clamps `dims`).
    chosen_dims: usize,
    sfpca_start: SfpcaStart,
    models: HashMap<ModelKey, Arc<MotionModel>>,
    insights: HashMap<ModelKey, ModelInsight>,
    job: Option<(ModelKey, Ticket)>,
    /// Fig. 3 per primitive: mean ± sd over [`CURVE_FOLDS`] folds.
    curves: HashMap<usize, Vec<CurveSummary>>,
    curves_job: Option<(usize, Ticket)>,
    /// Largest dims of the error curves.
    curves_max_dims: usize,
    /// Whether the error curves include the DP-BGPLVM (the slowest method to fit).
    curves_gplvm: bool,
}

impl Default for ModelPart {
    fn default() -> ModelPart {
        ModelPart {
            method: Method::Sfpca,
            dims: DEFAULT_DIMS,
            chosen_dims: DEFAULT_DIMS,
            sfpca_start: SfpcaStart::Default,
            models: HashMap::new(),
            insights: HashMap::new(),
            job: None,
            curves: HashMap::new(),
            curves_job: None,
            curves_max_dims: 15,
            curves_gplvm: true,
        }
    }
}

impl ModelPart {
    pub fn method(&self) -> Method {
        self.method
    }

    pub fn dims(&self) -> usize {
        self.dims
    }

    pub fn sfpca_start(&self) -> SfpcaStart {
        self.sfpca_start
    }

    pub fn curves_max_dims(&self) -> usize {
        self.curves_max_dims
    }

    pub fn curves_gplvm(&self) -> bool {
        self.curves_gplvm
    }

    /// The key of the model the settings ask for on `primitive`.
    pub fn key_for(&self, primitive: usize) -> ModelKey {
        ModelKey {
            primitive,
            method: self.method,
            dims: self.dims,
            sfpca_start: match self.method {
                Method::Sfpca => self.sfpca_start,
                _ => SfpcaStart::Default,
            },
        }
    }

    pub fn get(&self, key: &ModelKey) -> Option<Arc<MotionModel>> {
        self.models.get(key).cloned()
    }

    pub fn contains(&self, key: &ModelKey) -> bool {
        self.models.contains_key(key)
    }

    pub fn is_empty(&self) -> bool {
        self.models.is_empty()
    }

    pub fn len(&self) -> usize {
        self.models.len()
    }

    pub fn keys(&self) -> impl Iterator<Item = &ModelKey> {
        self.models.keys()
    }

    pub fn insight(&self, key: &ModelKey) -> Option<&ModelInsight> {
        self.insights.get(key)
    }

    /// The build running: its key and job.
    pub fn building(&self) -> Option<&(ModelKey, Ticket)> {
        self.job.as_ref()
    }

    pub fn curves(&self, primitive: usize) -> Option<&[CurveSummary]> {
        self.curves.get(&primitive).map(Vec::as_slice)
    }

    pub fn has_curves(&self) -> bool {
        !self.curves.is_empty()
    }

    pub fn curves_running(&self) -> Option<&Ticket> {
        self.curves_job.as_ref().map(|(_, j)| j)
    }

    /// The models built for `primitive` at the current dims, in method order.
    pub fn at_dims(&self, primitive: usize) -> Vec<Arc<MotionModel>> {
        let mut keys: Vec<_> = self
            .models
            .keys()
            .filter(|k| k.primitive == primitive && k.dims == self.dims)
            .copied()
            .collect();
        keys.sort_by_key(|k| {
            Method::ALL
                .iter()
                .position(|m| *m == k.method)
                .unwrap_or(usize::MAX)
        });
        keys.iter().map(|k| self.models[k].clone()).collect()
    }

    // ---- changes ------------------------------------------------------------------------

    pub(super) fn set_method(&mut self, method: Method) {
        self.method = method;
    }

    /// The user's choice of dims (kept for later primitives), clamped to what `clips`
    /// allow.
    pub(super) fn choose_dims(&mut self, dims: usize, clips: Option<usize>) {
        self.chosen_dims = dims.max(1);
        self.fit_dims(clips);
    }

    /// The dims for a primitive of `clips` clips: the user's last choice where it fits.
    pub(super) fn fit_dims(&mut self, clips: Option<usize>) {
        self.dims = match clips {
            Some(c) => self.chosen_dims.min(c.saturating_sub(1)).max(1),
            None => self.chosen_dims,
        };
    }

    pub(super) fn set_sfpca_start(&mut self, start: SfpcaStart) {
        self.sfpca_start = start;
    }

    pub(super) fn set_curves_max_dims(&mut self, dims: usize) {
        self.curves_max_dims = dims.max(1);
    }

    pub(super) fn set_curves_gplvm(&mut self, on: bool) {
        self.curves_gplvm = on;
    }

    /// Drops every model, insight and curve (the data changed).
    pub(super) fn clear(&mut self) {
        self.models.clear();
        self.insights.clear();
        self.curves.clear();
    }

    pub(super) fn insert(&mut self, key: ModelKey, model: Arc<MotionModel>) {
        self.models.insert(key, model);
    }

    /// Caches models built elsewhere (a walk's step models), keeping those already there.
    pub(super) fn insert_built(&mut self, built: Vec<(ModelKey, MotionModel)>) {
        for (key, model) in built {
            self.models.entry(key).or_insert_with(|| Arc::new(model));
        }
    }

    /// Builds the model for `key` in the background (unless built or a build runs).
    pub(super) fn build(
        &mut self,
        jobs: &JobRegistry,
        db: Arc<PreparedDatabase>,
        key: ModelKey,
    ) -> Option<String> {
        if self.models.contains_key(&key) || self.job.is_some() {
            return None;
        }
        let params = key.params();
        let name = format!(
            "{} {} ({} dims)",
            key.method.label(),
            db.primitives.get(key.primitive)?.name,
            key.dims
        );
        let message = format!("building {name}…");
        let job = jobs.spawn_for(
            JobKind::Model,
            name,
            move |progress| {
                let primitive = &db.primitives[key.primitive];
                let model = MotionModel::build(primitive, &db.name, &params, progress)?;
                let insight = model_insight(primitive, &model);
                Ok(BuiltModel { model, insight })
            },
            move |state: &mut AppState, done| state.model_built(key, done),
        );
        self.job = Some((key, job));
        Some(message)
    }

    /// Keeps a built model; returns the log line.
    fn keep_built(&mut self, key: ModelKey, built: BuiltModel, name: &str, seconds: f64) -> String {
        let BuiltModel { model, insight } = built;
        let weights = match model.reduction.method() {
            Method::Gplvm => "no feature weights (a GPLVM)".to_string(),
            _ => format!("{} weights", model.reduction.weight_source().name()),
        };
        let line = format!(
            "{name}: built in {seconds:.1} s, {weights}, {} mixture components",
            model.gmm.components()
        );
        self.models.insert(key, Arc::new(model));
        self.insights.insert(key, insight);
        line
    }

    /// Fig. 3 curves for `index`: 5-fold cross-validation of FPCA, normalized FPCA, SFPCA,
    /// plain PCA and (unless switched off) the DP-BGPLVM, dims up to `curves_max_dims`.
    pub(super) fn compute_curves(
        &mut self,
        jobs: &JobRegistry,
        db: Arc<PreparedDatabase>,
        index: usize,
    ) {
        if self.curves_job.is_some() {
            return;
        }
        let max_dims = self.curves_max_dims;
        let mut methods = gui_methods();
        if self.curves_gplvm {
            methods.push(MethodParams::new(Method::Gplvm));
        }
        let work = move |progress: &crate::app::jobs::JobProgress| {
            let p = &db.primitives[index];
            let all = FunctionalSet::from_primitive(p, None);
            let folds = all.len().min(CURVE_FOLDS);
            if folds < 2 {
                return Err(AppError::Refused(format!(
                    "{} clips are too few for error curves",
                    all.len()
                )));
            }
            let folds = make_folds(&all, &kfold_splits(all.len(), folds, 0));
            let max = crate::analysis::max_dims(&folds).min(max_dims);
            let params = CurveParams {
                methods,
                dims: (1..=max).collect(),
            };
            crate::analysis::error_curves(&folds, &params, progress)
                .map(|rows| summarize(&rows))
                .map_err(AppError::from)
        };
        let job = jobs.spawn_for(JobKind::Curves, "error curves", work, move |s, done| {
            AppState::curves_done(s, index, done)
        });
        self.curves_job = Some((index, job));
    }
}

/// What the model part's finished jobs change.
impl AppState {
    /// A finished build: kept and logged; the sample starts over where it is the model shown.
    fn model_built(&mut self, key: ModelKey, done: Finished<BuiltModel>) {
        self.models.job = None;
        match done.result {
            Ok(built) => {
                let line = self.models.keep_built(key, built, &done.name, done.seconds);
                self.log.info(line);
                if key == self.model_key() {
                    self.reset_sample();
                }
            }
            Err(e) => self.log.error(e.within(done.name)),
        }
        self.scene.invalidate();
    }

    /// Finished error curves of primitive `index`, kept (or the error logged).
    fn curves_done(&mut self, index: usize, done: Finished<Vec<CurveSummary>>) {
        self.models.curves_job = None;
        match done.result {
            Ok(curves) => {
                self.models.curves.insert(index, curves);
            }
            Err(e) => self.log.error(e.within(done.name)),
        }
    }
}

/// SFPCA iterations of the GUI's curves and maps (fewer than the CLI's 200, to stay quick).
pub(super) const GUI_SFPCA_ITERATIONS: usize = 100;

/// The methods of the GUI's Fig. 3: FPCA, normalized FPCA, SFPCA (eq. 7 optimum), plain PCA.
fn gui_methods() -> Vec<MethodParams> {
    Method::ALL
        .map(|m| MethodParams::new(m).with_sfpca(|s| s.max_iterations = GUI_SFPCA_ITERATIONS))
        .to_vec()
}

/// The researcher's view of `model`: normalization weights and every method's explained
/// variance at the model's dims (runs in the build job).
fn model_insight(primitive: &Primitive, model: &MotionModel) -> ModelInsight {
    let set = FunctionalSet::from_primitive(primitive, None);
    let dims = model.spatial_dims();
    let explained = Method::ALL
        .into_iter()
        .filter_map(|m| {
            if m == model.reduction.method() {
                return Some((m, model.reduction.explained_variance_ratio()));
            }
            if m == Method::Sfpca {
                return None; // only the built model has SFPCA weights
            }
            let fitted = ReductionParams::new(m, dims)
                .fit(&set, &crate::progress::NoProgress)
                .ok()?;
            Some((m, fitted.explained_variance_ratio()))
        })
        .collect();
    ModelInsight {
        normalization_weights: crate::reduce::normalization_weights(&set),
        explained,
    }
}

#[cfg(test)]
mod tests {
    use super::ModelPart;

    #[test]
    fn dims_follow_the_primitive_and_keep_the_users_choice() {
        let mut m = ModelPart::default();
        assert_eq!(m.dims(), 10);
        // A folder whose first group has 2 clips: 1 dim there…
        m.fit_dims(Some(2));
        assert_eq!(m.dims(), 1);
        // …and the default again on a 98-clip primitive selected next.
        m.fit_dims(Some(98));
        assert_eq!(m.dims(), 10);
        // The user's choice is kept where it fits and clamped where it does not.
        m.choose_dims(25, Some(98));
        assert_eq!(m.dims(), 25);
        m.fit_dims(Some(12));
        assert_eq!(m.dims(), 11);
        m.fit_dims(Some(40));
        assert_eq!(m.dims(), 25);
    }
}
