//! The data part: where the data came from, the prepared database and its skeleton groups,
//! the primitive and clips selected, the clip filter, and the whole source take when it is
//! played; with the jobs that load them.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::Arc;

use super::AppState;
use crate::app::AppError;
use crate::app::jobs::{Finished, JobKind, JobRegistry, Ticket};
use crate::database::{
    DatabaseConfig, FolderParams, FolderReport, PreparedDatabase, Primitive, Rule,
};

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
    /// Each primitive's floor height, measured in the job (FK of its clips' feet).
    pub floors: Vec<f64>,
}

impl LoadedData {
    fn new(config: DatabaseConfig, db: PreparedDatabase, folder: Option<FolderReport>) -> Self {
        let floors = floors(&db);
        LoadedData {
            config,
            db,
            folder,
            floors,
        }
    }
}

/// The floor height of every primitive.
fn floors(db: &PreparedDatabase) -> Vec<f64> {
    db.primitives.iter().map(Primitive::floor_height).collect()
}

/// A whole source take, played with its cut clips marked on the timeline.
#[derive(Clone, Debug)]
pub struct TakeView {
    /// The source file, as the clips record it.
    pub source: String,
    pub take: Arc<crate::motion::Take>,
    /// How the take moves (its pops against the default threshold), measured as it loads.
    pub quality: Option<Arc<super::ShownQuality>>,
}

/// The data part.
pub struct DataPart {
    source: DataSource,
    config: Option<DatabaseConfig>,
    db: Option<Arc<PreparedDatabase>>,
    /// Opened files and folders: their skeleton groups, files not used and why.
    folder: Option<Arc<FolderReport>>,
    primitive: usize,
    selected: BTreeSet<usize>,
    filter: String,
    /// Each primitive's floor height (from its clips' feet), measured with the data.
    floors: Vec<f64>,
    job: Option<Ticket>,
    /// The whole source take of the first selected clip, when it is played.
    take: Option<TakeView>,
    take_job: Option<Ticket>,
}

impl Default for DataPart {
    fn default() -> DataPart {
        DataPart {
            source: DataSource::Demo,
            config: None,
            db: None,
            folder: None,
            primitive: 0,
            selected: BTreeSet::new(),
            filter: String::new(),
            floors: Vec::new(),
            job: None,
            take: None,
            take_job: None,
        }
    }
}

impl DataPart {
    pub fn source(&self) -> &DataSource {
        &self.source
    }

    pub fn config(&self) -> Option<&DatabaseConfig> {
        self.config.as_ref()
    }

    pub fn db(&self) -> Option<&Arc<PreparedDatabase>> {
        self.db.as_ref()
    }

    pub fn folder(&self) -> Option<&Arc<FolderReport>> {
        self.folder.as_ref()
    }

    pub fn primitive_index(&self) -> usize {
        self.primitive
    }

    pub fn current(&self) -> Option<&Primitive> {
        self.db.as_ref()?.primitives.get(self.primitive)
    }

    pub fn selected(&self) -> &BTreeSet<usize> {
        &self.selected
    }

    pub fn filter(&self) -> &str {
        &self.filter
    }

    /// The current primitive's floor height.
    pub fn floor(&self) -> f64 {
        self.floors.get(self.primitive).copied().unwrap_or(0.0)
    }

    /// The load running, if any.
    pub fn loading(&self) -> Option<&Ticket> {
        self.job.as_ref()
    }

    pub fn take(&self) -> Option<&TakeView> {
        self.take.as_ref()
    }

    pub fn take_loading(&self) -> bool {
        self.take_job.is_some()
    }

    /// The primitives a walk or scene uses: with opened files and folders, the forward steps
    /// (cycle, start and end, both sides) and `stand` of the selected primitive's skeleton
    /// group; with a database description, every step primitive and `stand`. Ascending.
    pub fn walk_primitives(&self) -> Vec<usize> {
        let Some(db) = self.db.as_ref() else {
            return Vec::new();
        };
        let is_stand = |name: &str| name == "stand";
        let mut out: Vec<usize> = match (self.folder.as_ref(), self.current_group()) {
            (Some(folder), Some(group)) => {
                let prefix = folder.scan.prefix(group);
                folder
                    .group_primitives(group)
                    .into_iter()
                    .filter(|&i| {
                        let name = db.primitives[i].name.strip_prefix(&prefix).unwrap_or("");
                        let forward = ["walk_", "walkStart_", "walkEnd_"]
                            .iter()
                            .any(|stem| name.starts_with(stem));
                        (forward && db.primitives[i].steps.is_some()) || is_stand(name)
                    })
                    .collect()
            }
            _ => (0..db.primitives.len())
                .filter(|&i| db.primitives[i].steps.is_some() || is_stand(&db.primitives[i].name))
                .collect(),
        };
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The skeleton group of the selected primitive (opened files and folders).
    fn current_group(&self) -> Option<usize> {
        let folder = self.folder.as_ref()?;
        let group = *folder.primitive_groups.get(self.primitive)?;
        (group < folder.scan.groups.len()).then_some(group)
    }

    /// Clips of the current primitive that match the filter.
    pub fn filtered_clips(&self) -> Vec<usize> {
        let Some(p) = self.current() else {
            return Vec::new();
        };
        let filter = self.filter.to_lowercase();
        (0..p.num_clips())
            .filter(|&i| filter.is_empty() || p.clips[i].name.to_lowercase().contains(&filter))
            .collect()
    }

    // ---- changes (called by AppState::apply and tick) ----------------------------------

    pub(super) fn set_source(&mut self, source: DataSource) {
        self.source = source;
    }

    pub(super) fn set_config(&mut self, config: DatabaseConfig) {
        self.config = Some(config);
    }

    pub(super) fn set_filter(&mut self, filter: String) {
        self.filter = filter;
    }

    /// Opened files and folders: grouped by skeleton, cut by `rule`, built in the background.
    pub(super) fn load_files(&mut self, jobs: &JobRegistry, rule: Rule) -> Option<String> {
        let DataSource::Files(files) = &self.source else {
            return None;
        };
        let files = files.clone();
        let name = self.source.describe();
        let params = FolderParams {
            rule,
            cache_dir: Some(crate::database::default_cache_dir()),
            ..FolderParams::default()
        };
        self.job = Some(jobs.spawn_for(
            JobKind::Database,
            format!("load {name}"),
            move |progress| {
                crate::database::build_folder(&files, &params, progress)
                    .map(|f| LoadedData::new(f.config, f.db, Some(f.report)))
                    .map_err(AppError::from)
            },
            AppState::data_loaded,
        ));
        Some(format!("loading {name}…"))
    }

    /// Builds (or loads from the cache) a database description in the background.
    pub(super) fn load_database(&mut self, jobs: &JobRegistry, config: DatabaseConfig) -> String {
        let name = config.display_name();
        let dir = crate::database::default_cache_dir();
        self.job = Some(jobs.spawn_for(
            JobKind::Database,
            format!("load {name}"),
            move |progress| {
                crate::database::load_or_build(&config, Some(&dir), progress)
                    .map(|(db, _)| LoadedData::new(config, db, None))
                    .map_err(AppError::from)
            },
            AppState::data_loaded,
        ));
        format!("loading {name}…")
    }

    /// The description with the current primitive cut by `rule` (None without one).
    pub(super) fn config_with_rule(&self, rule: Rule) -> Option<DatabaseConfig> {
        let mut config = self.config.clone()?;
        let p = config.primitives.get_mut(self.primitive)?;
        p.rule = rule;
        if rule == Rule::Steps && p.side.is_none() {
            p.side = Some(crate::motion::Side::Left);
        }
        config.refresh_text();
        Some(config)
    }

    /// Takes loaded data in (the primitive of the same name kept selected where there is
    /// one). Returns the primitive to select.
    fn keep_loaded(&mut self, loaded: LoadedData) -> usize {
        let keep = self.current().map(|p| p.name.clone());
        let keep_group = self.current_group_name();
        self.config = Some(loaded.config);
        self.folder = loaded.folder.map(Arc::new);
        self.floors = loaded.floors;
        let db = Arc::new(loaded.db);
        let index = kept_primitive(
            &db,
            self.folder.as_deref(),
            keep.as_deref(),
            keep_group.as_deref(),
        );
        self.db = Some(db);
        self.primitive = usize::MAX;
        index
    }

    /// The skeleton group of the selected primitive, by name (opened files and folders).
    fn current_group_name(&self) -> Option<String> {
        let group = self.current_group()?;
        Some(self.folder.as_ref()?.scan.groups[group].name.clone())
    }

    /// Replaces the data by prepared data (a model opened on its own: one primitive).
    pub(super) fn replace_with(&mut self, source: DataSource, db: PreparedDatabase) {
        self.source = source;
        self.config = None;
        self.folder = None;
        self.floors = floors(&db);
        self.db = Some(Arc::new(db));
        self.primitive = usize::MAX;
    }

    /// Selects primitive `index` (its first clip selected). Returns
    /// false when it was already selected.
    pub(super) fn select_primitive(&mut self, index: usize) -> bool {
        if index == self.primitive && !self.selected.is_empty() {
            return false;
        }
        self.primitive = index;
        self.selected.clear();
        self.take = None;
        if self.current().is_some_and(|p| p.num_clips() > 0) {
            self.selected.insert(0);
        }
        true
    }

    /// Selects one clip (or toggles it into the selection with `add`).
    pub(super) fn select_clip(&mut self, clip: usize, add: bool) {
        if add {
            if !self.selected.remove(&clip) {
                self.selected.insert(clip);
            }
        } else {
            self.selected.clear();
            self.selected.insert(clip);
        }
    }

    pub(super) fn select_clips(&mut self, clips: impl IntoIterator<Item = usize>) {
        self.selected = clips.into_iter().collect();
    }

    /// Loads the first selected clip's whole source take in the background.
    pub(super) fn play_take(&mut self, jobs: &JobRegistry) -> Result<(), AppError> {
        let (Some(config), Some(p), Some(&first)) = (
            self.config.clone(),
            self.current().cloned(),
            self.selected.first(),
        ) else {
            return Err("the whole take needs a database description and a selected clip".into());
        };
        let source = p.clips[first].source.clone();
        self.take_job = Some(jobs.spawn_for(
            JobKind::Take,
            "load the take",
            move |_| {
                let take = crate::database::load_source_take(
                    &config,
                    &p.name,
                    std::path::Path::new(&source),
                    &p.skeleton,
                )?;
                let quality = super::ShownQuality::measure(&take, &source, None).map(Arc::new);
                Ok(TakeView {
                    source,
                    take: Arc::new(take),
                    quality,
                })
            },
            AppState::take_loaded,
        ));
        Ok(())
    }

    pub(super) fn close_take(&mut self) {
        self.take = None;
    }
}

/// What the data part's finished jobs change.
impl AppState {
    /// A finished load: the new data shown (or the error logged).
    fn data_loaded(&mut self, done: Finished<LoadedData>) {
        self.data.job = None;
        let Finished {
            name,
            seconds,
            result,
        } = done;
        let loaded = match result {
            Ok(loaded) => loaded,
            Err(e) => return self.log.error(e.within(name)),
        };
        let index = self.data.keep_loaded(loaded);
        if let Some(db) = self.data.db() {
            let line = format!(
                "{name}: {} primitives in {seconds:.1} s",
                db.primitives.len()
            );
            self.log.info(line);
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

    /// A loaded take, played from its start (shown from now on).
    fn take_loaded(&mut self, done: Finished<TakeView>) {
        self.data.take_job = None;
        let name = done.name;
        match done.result {
            Ok(view) => {
                let t = &view.take;
                let line = format!("{name}: {} frames in {:.1} s", t.num_frames(), done.seconds);
                self.log.info(line);
                self.playback
                    .set_frames(t.num_frames(), 1.0 / t.frame_time.max(1e-6));
                self.playback.time = 0.0;
                self.data.take = Some(view);
                self.scene.invalidate();
            }
            Err(e) => self.log.error(e.within(name)),
        }
    }
}

/// The primitive to select after new data arrived (a rule changed, say): the one of the same
/// name in the same skeleton group, else that group's first, else the first of that name,
/// else the first.
fn kept_primitive(
    db: &PreparedDatabase,
    folder: Option<&FolderReport>,
    name: Option<&str>,
    group: Option<&str>,
) -> usize {
    let in_group: Vec<usize> = match (folder, group) {
        (Some(f), Some(g)) => f
            .scan
            .groups
            .iter()
            .position(|x| x.name == g)
            .map(|g| f.group_primitives(g))
            .unwrap_or_default(),
        _ => Vec::new(),
    };
    let named =
        |i: &usize| name.is_some_and(|n| db.primitives.get(*i).is_some_and(|p| p.name == n));
    in_group
        .iter()
        .copied()
        .find(named)
        .or_else(|| in_group.first().copied())
        .or_else(|| (0..db.primitives.len()).find(named))
        .unwrap_or(0)
}
