//! The explorer's state and the actions on it. Nothing here draws; panels read this state and
//! call these actions, and heavy work goes to background [`Job`]s.

mod files;
mod frame;
mod sampling;
mod view;
mod walk;

pub use files::FileOutcome;

pub use walk::WalkState;

use std::collections::{BTreeSet, HashMap};
use std::path::PathBuf;
use std::sync::Arc;

use super::jobs::Job;
use super::log::Log;
use super::playback::Playback;
use super::scene::Scene;
use super::viewport::batch::DrawOptions;
use crate::analysis::{
    CurveParams, CurveSummary, LatentParams, LatentReport, kfold_splits, make_folds, summarize,
};
use crate::database::{
    DatabaseConfig, FolderParams, FolderReport, PreparedDatabase, Primitive, Rule, bvh_files,
};
use crate::reduce::{FunctionalSet, Method, MethodParams, ReductionParams};
use crate::stats::{ModelParams, MotionModel, SampledClip};

/// Where the data came from.
#[derive(Clone, Debug, PartialEq)]
pub enum DataSource {
    /// The built-in procedural database.
    Demo,
    /// A database description (TOML).
    Database(PathBuf),
    /// BVH files and folders, grouped by skeleton.
    Files(Vec<PathBuf>),
    /// A model file on its own: its training clips as it reconstructs them.
    Model(PathBuf),
}

impl DataSource {
    /// What a list of paths opens: one `.toml` a database, one model file the model alone,
    /// no path the demo, anything else BVH files and folders.
    pub fn from_paths(paths: &[PathBuf]) -> DataSource {
        let ext = |p: &PathBuf, e: &str| p.extension().is_some_and(|x| x == e);
        match paths {
            [] => DataSource::Demo,
            [one] if ext(one, "toml") => DataSource::Database(one.clone()),
            [one] if ext(one, crate::stats::MODEL_EXTENSION) => DataSource::Model(one.clone()),
            paths => DataSource::Files(paths.to_vec()),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            DataSource::Demo => "built-in demo".into(),
            DataSource::Database(p) => p.display().to_string(),
            DataSource::Files(f) if f.len() == 1 => f[0].display().to_string(),
            DataSource::Files(f) => format!("{} files", f.len()),
            DataSource::Model(p) => format!("model {}", p.display()),
        }
    }
}

/// What a data job returns: the description, the prepared data and, for opened files and
/// folders, the skeleton groups found in them.
pub struct LoadedData {
    pub config: DatabaseConfig,
    pub db: PreparedDatabase,
    pub folder: Option<FolderReport>,
}

/// What the model panel builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ModelKey {
    pub primitive: usize,
    pub method: Method,
    pub dims: usize,
    /// SFPCA only: the weights fitted from both start points, the lower optimum kept
    /// ([`crate::reduce::SfpcaParams::both_starts`]); false for the other methods.
    pub sfpca_both_starts: bool,
}

impl ModelKey {
    /// The build settings this key stands for.
    pub fn params(&self) -> ModelParams {
        let mut params = ModelParams::new(self.method, self.dims);
        params.reduction.method = params
            .reduction
            .method
            .with_sfpca(|s| s.both_starts = self.sfpca_both_starts);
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

/// A whole source take, played with its cut clips marked on the timeline.
#[derive(Clone, Debug)]
pub struct TakeView {
    /// The source file, as the clips record it.
    pub source: String,
    pub take: Arc<crate::motion::Take>,
}

/// View options.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSettings {
    pub compare: Compare,
    pub color_by_error: bool,
    pub follow_root: bool,
    pub show_sample: bool,
    /// How the skeletons are drawn (shaded or wireframe, trails, onion skin, in place).
    pub draw: DrawOptions,
    /// The gallery, when shown (it replaces the selection in the viewport).
    pub gallery: Option<Gallery>,
}

/// The sampling panel's state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sampler {
    pub component: Option<usize>,
    /// Latent coordinates in standard deviations.
    pub units: Vec<f64>,
    pub seed: u64,
    pub sample: Option<SampledClip>,
    pub count: usize,
    /// Constraint input.
    pub joint: usize,
    pub last_frame: bool,
    pub frame: usize,
    pub target: [f64; 3],
    /// Pin the stance foot of samples and walks (shown and exported).
    pub foot_lock: bool,
}

/// The whole explorer state.
pub struct AppState {
    pub ctx: Option<egui::Context>,
    pub source: DataSource,
    pub config: Option<DatabaseConfig>,
    pub db: Option<Arc<PreparedDatabase>>,
    pub db_job: Option<Job<LoadedData>>,
    /// Opened files and folders: their skeleton groups, files not used and why (shared with
    /// the data panel, which draws it every frame).
    pub folder: Option<Arc<FolderReport>>,
    pub primitive: usize,
    pub selected: BTreeSet<usize>,
    pub filter: String,
    pub playback: Playback,
    pub method: Method,
    pub dims: usize,
    /// The model panel's "SFPCA from both starts" switch (see [`ModelKey::sfpca_both_starts`]).
    pub sfpca_both_starts: bool,
    pub models: HashMap<ModelKey, Arc<MotionModel>>,
    pub insights: HashMap<ModelKey, ModelInsight>,
    pub model_job: Option<(ModelKey, Job<BuiltModel>)>,
    /// Fig. 3 per primitive: mean ± sd over [`CURVE_FOLDS`] folds.
    pub curves: HashMap<usize, Vec<CurveSummary>>,
    pub curves_job: Option<(usize, Job<Vec<CurveSummary>>)>,
    /// Largest dims of the error curves.
    pub curves_max_dims: usize,
    /// Whether the error curves include the DP-BGPLVM (the slowest method to fit).
    pub curves_gplvm: bool,
    pub latent: HashMap<(usize, usize), LatentReport>,
    pub latent_job: Option<((usize, usize), Job<LatentReport>)>,
    pub sampler: Sampler,
    pub synth_job: Option<Job<SampledClip>>,
    pub walk: WalkState,
    /// The file operation running (export, model file, database description).
    pub file_job: Option<Job<FileOutcome>>,
    pub view: ViewSettings,
    pub log: Log,
    pub scene: Scene,
    scene_dirty: bool,
    /// The current primitive's floor height (from its clips' feet).
    pub floor: f64,
    /// The whole source take of the first selected clip, when it is played.
    pub take_view: Option<TakeView>,
    pub take_job: Option<Job<TakeView>>,
    /// Frames drawn, and frames drawn while a job was running.
    pub frames: u64,
    pub frames_during_jobs: u64,
    pub export_dir: String,
    pub recent: Vec<PathBuf>,
}

impl AppState {
    pub fn new(ctx: Option<egui::Context>) -> AppState {
        AppState {
            ctx,
            source: DataSource::Demo,
            config: None,
            db: None,
            db_job: None,
            folder: None,
            primitive: 0,
            selected: BTreeSet::new(),
            filter: String::new(),
            playback: Playback::default(),
            method: Method::Sfpca,
            dims: 10,
            sfpca_both_starts: false,
            models: HashMap::new(),
            insights: HashMap::new(),
            model_job: None,
            curves: HashMap::new(),
            curves_job: None,
            curves_max_dims: 15,
            curves_gplvm: true,
            latent: HashMap::new(),
            latent_job: None,
            sampler: Sampler {
                count: 10,
                last_frame: true,
                foot_lock: true,
                ..Sampler::default()
            },
            synth_job: None,
            walk: WalkState::default(),
            file_job: None,
            view: ViewSettings {
                compare: Compare::Overlay,
                color_by_error: true,
                follow_root: false,
                show_sample: true,
                draw: DrawOptions::default(),
                gallery: None,
            },
            log: Log::default(),
            scene: Scene::default(),
            scene_dirty: true,
            floor: 0.0,
            take_view: None,
            take_job: None,
            frames: 0,
            frames_during_jobs: 0,
            export_dir: std::env::temp_dir()
                .join("motion-atlas-export")
                .display()
                .to_string(),
            recent: load_recent(),
        }
    }

    pub fn any_job_running(&self) -> bool {
        self.db_job.is_some()
            || self.model_job.is_some()
            || self.curves_job.is_some()
            || self.latent_job.is_some()
            || self.synth_job.is_some()
            || self.walk.job.is_some()
            || self.file_job.is_some()
            || self.take_job.is_some()
    }

    /// Marks the scene for a rebuild (selection, model or view changed).
    pub fn invalidate(&mut self) {
        self.scene_dirty = true;
    }

    pub fn current_primitive(&self) -> Option<&Primitive> {
        self.db.as_ref()?.primitives.get(self.primitive)
    }

    pub fn model_key(&self) -> ModelKey {
        ModelKey {
            primitive: self.primitive,
            method: self.method,
            dims: self.dims,
            sfpca_both_starts: self.method == Method::Sfpca && self.sfpca_both_starts,
        }
    }

    /// The model for the current settings, if built.
    pub fn current_model(&self) -> Option<Arc<MotionModel>> {
        self.models.get(&self.model_key()).cloned()
    }

    // ---- data -------------------------------------------------------------------------

    /// Loads a data source in the background (the current data stays until it is ready).
    pub fn open(&mut self, source: DataSource) {
        if let DataSource::Files(files) = &source {
            if bvh_files(files).is_empty() {
                self.log.error("no .bvh files to open");
                return;
            }
            self.remember(files[0].clone());
            self.source = source.clone();
            self.open_files(Rule::Whole);
            return;
        }
        if let DataSource::Model(path) = &source {
            self.remember(path.clone());
            self.source = source.clone();
            self.load_model_file(path);
            return;
        }
        let config = match &source {
            DataSource::Database(p) => DatabaseConfig::from_path(p).map_err(|e| e.to_string()),
            _ => crate::demo::write_demo_database(&crate::demo::default_demo_dir())
                .map_err(|e| format!("cannot write the demo data: {e}"))
                .and_then(|p| DatabaseConfig::from_path(&p).map_err(|e| e.to_string())),
        };
        match config {
            Ok(c) => {
                if let DataSource::Database(p) = &source {
                    self.remember(p.clone());
                }
                self.source = source;
                self.build_database(c);
            }
            Err(e) => self.log.error(e),
        }
    }

    /// Opened files and folders: grouped by skeleton, cut by `rule` (`whole`, or `steps` by
    /// side and direction), each group built in the background.
    fn open_files(&mut self, rule: Rule) {
        let DataSource::Files(files) = &self.source else {
            return;
        };
        let files = files.clone();
        let name = self.source.describe();
        self.log.info(format!("loading {name}…"));
        let params = FolderParams {
            rule,
            cache_dir: Some(crate::database::default_cache_dir()),
            ..FolderParams::default()
        };
        self.db_job = Some(Job::spawn(
            format!("load {name}"),
            self.ctx.as_ref(),
            move |progress| {
                crate::database::build_folder(&files, &params, progress)
                    .map(|f| LoadedData {
                        config: f.config,
                        db: f.db,
                        folder: Some(f.report),
                    })
                    .map_err(|e| e.to_string())
            },
        ));
    }

    /// Builds (or loads from the cache) a database description in the background.
    pub fn build_database(&mut self, config: DatabaseConfig) {
        let name = config.display_name();
        self.log.info(format!("loading {name}…"));
        let dir = crate::database::default_cache_dir();
        self.db_job = Some(Job::spawn(
            format!("load {name}"),
            self.ctx.as_ref(),
            move |progress| {
                crate::database::load_or_build(&config, Some(&dir), progress)
                    .map(|(db, _)| LoadedData {
                        config,
                        db,
                        folder: None,
                    })
                    .map_err(|e| e.to_string())
            },
        ));
    }

    /// Changes the cutting rule of the current primitive and rebuilds.
    pub fn set_rule(&mut self, rule: Rule) {
        // Opened files and folders: every group cut by the rule (steps: both stance sides,
        // each direction its own primitive).
        if matches!(self.source, DataSource::Files(_)) && rule != Rule::Segments {
            self.open_files(rule);
            return;
        }
        let Some(mut config) = self.config.clone() else {
            return;
        };
        let Some(p) = config.primitives.get_mut(self.primitive) else {
            return;
        };
        p.rule = rule;
        if rule == Rule::Steps && p.side.is_none() {
            p.side = Some(crate::motion::Side::Left);
        }
        config.refresh_text();
        self.build_database(config);
    }

    fn remember(&mut self, path: PathBuf) {
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(10);
        save_recent(&self.recent);
    }

    pub fn select_primitive(&mut self, index: usize) {
        if index == self.primitive && !self.selected.is_empty() {
            return;
        }
        self.primitive = index;
        self.selected.clear();
        if let Some(p) = self.current_primitive() {
            let (frames, fps, clips) = (p.frames, p.fps(), p.num_clips());
            let floor = crate::app::scene::primitive_floor(p);
            if clips > 0 {
                self.selected.insert(0);
            }
            self.playback.set_frames(frames, fps);
            self.dims = self.dims.min(clips.saturating_sub(1)).max(1);
            self.floor = floor;
        }
        self.sampler.sample = None;
        self.sampler.units.clear();
        self.take_view = None;
        self.invalidate();
    }

    /// Selects one clip (or toggles it into the selection with `add`).
    pub fn select_clip(&mut self, clip: usize, add: bool) {
        if add {
            if !self.selected.remove(&clip) {
                self.selected.insert(clip);
            }
        } else {
            self.selected.clear();
            self.selected.insert(clip);
        }
        self.invalidate();
    }

    // ---- models -----------------------------------------------------------------------

    /// Builds the model for the current settings in the background.
    pub fn build_model(&mut self) {
        let Some(db) = self.db.clone() else { return };
        let key = self.model_key();
        if self.models.contains_key(&key) || self.model_job.is_some() {
            return;
        }
        let params = key.params();
        let name = format!(
            "{} {} ({} dims)",
            key.method.label(),
            db.primitives[key.primitive].name,
            key.dims
        );
        self.log.info(format!("building {name}…"));
        let job = Job::spawn(name, self.ctx.as_ref(), move |progress| {
            let primitive = &db.primitives[key.primitive];
            let model = MotionModel::build(primitive, &db.name, &params, progress)
                .map_err(|e| e.to_string())?;
            let insight = model_insight(primitive, &model);
            Ok(BuiltModel { model, insight })
        });
        self.model_job = Some((key, job));
    }

    pub fn cancel_jobs(&mut self) {
        for p in [
            self.model_job.as_ref().map(|j| j.1.progress.clone()),
            self.curves_job.as_ref().map(|j| j.1.progress.clone()),
            self.latent_job.as_ref().map(|j| j.1.progress.clone()),
            self.walk.job.as_ref().map(|j| j.progress.clone()),
            self.file_job.as_ref().map(|j| j.progress.clone()),
        ]
        .into_iter()
        .flatten()
        {
            p.cancel();
        }
    }

    /// Fig. 3 curves for the current primitive: 5-fold cross-validation of FPCA, normalized
    /// FPCA, SFPCA, plain PCA and (unless switched off) the DP-BGPLVM, dims up to
    /// [`AppState::curves_max_dims`].
    pub fn compute_curves(&mut self) {
        let Some(db) = self.db.clone() else { return };
        let index = self.primitive;
        let max_dims = self.curves_max_dims;
        let mut methods = gui_methods();
        if self.curves_gplvm {
            methods.push(MethodParams::new(Method::Gplvm));
        }
        if self.curves_job.is_some() {
            return;
        }
        let job = Job::spawn("error curves", self.ctx.as_ref(), move |progress| {
            let p = &db.primitives[index];
            let all = FunctionalSet::from_primitive(p, None);
            let folds = all.len().min(CURVE_FOLDS);
            if folds < 2 {
                return Err(format!("{} clips are too few for error curves", all.len()));
            }
            let folds = make_folds(&all, &kfold_splits(all.len(), folds, 0));
            let max = crate::analysis::max_dims(&folds).min(max_dims);
            let params = CurveParams {
                methods,
                dims: (1..=max).collect(),
            };
            crate::analysis::error_curves(&folds, &params, progress)
                .map(|rows| summarize(&rows))
                .map_err(|e| e.to_string())
        });
        self.curves_job = Some((index, job));
    }

    /// t-SNE maps of the current primitive at the current dims.
    pub fn compute_latent(&mut self) {
        let Some(db) = self.db.clone() else { return };
        let key = (self.primitive, self.dims);
        if self.latent_job.is_some() {
            return;
        }
        let job = Job::spawn("latent maps", self.ctx.as_ref(), move |progress| {
            let set = FunctionalSet::from_primitive(&db.primitives[key.0], None);
            let mut params = LatentParams::new(key.1, 3);
            params.cache_dir = Some(crate::database::default_cache_dir());
            params.methods = params
                .methods
                .into_iter()
                .chain([MethodParams::new(Method::Gplvm)])
                .map(|m| m.with_sfpca(|s| s.max_iterations = GUI_SFPCA_ITERATIONS))
                .collect();
            crate::analysis::latent_maps(&set, &params, progress).map_err(|e| e.to_string())
        });
        self.latent_job = Some((key, job));
    }
}

/// SFPCA iterations of the GUI's curves and maps (fewer than the CLI's 200, to stay quick).
const GUI_SFPCA_ITERATIONS: usize = 100;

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

fn recent_file() -> PathBuf {
    crate::database::default_cache_dir().join("recent.json")
}

fn load_recent() -> Vec<PathBuf> {
    std::fs::read(recent_file())
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default()
}

fn save_recent(recent: &[PathBuf]) {
    if let Ok(text) = serde_json::to_vec(recent) {
        let _ = std::fs::create_dir_all(crate::database::default_cache_dir());
        let _ = crate::fsio::write_atomic(&recent_file(), &text);
    }
}
