//! [`AppState::apply`]: the one place where commands change the state.

use std::path::Path;
use std::sync::Arc;

use super::command::CommandGroup;
use super::walk::WalkRequest;
use super::{AfterWalk, ReachModel};
use super::{AppState, Command, DataSource, Gallery, GallerySource, ModelKey};
use crate::app::AppError;
use crate::app::dialogs::DialogAction;
use crate::app::scene::Pick;
use crate::database::{DatabaseConfig, Rule, bvh_files};
use crate::stats::{MotionModel, WalkParams};

impl AppState {
    /// Carries out `command`; the scene is rebuilt when the command changes what it shows.
    pub fn apply(&mut self, command: Command) {
        let rebuild = command.changes_scene();
        if let Err(e) = self.carry_out(command) {
            self.log.error(e);
        }
        if rebuild {
            self.scene.invalidate();
        }
    }

    /// Carries out `command` through the function of its group ([`Command::group`]).
    fn carry_out(&mut self, command: Command) -> Result<(), AppError> {
        let unhandled = match command.group() {
            CommandGroup::Data => self.data_command(command),
            CommandGroup::Models => self.model_command(command),
            CommandGroup::Sampling => self.sampling_command(command),
            CommandGroup::Walk => self.walk_command(command),
            CommandGroup::Files => self.file_command(command),
        }?;
        if let Some(command) = unhandled {
            debug_assert!(false, "{command:?} is not carried out by its group");
        }
        Ok(())
    }

    /// Commands on data, clips and playback; any other is handed back.
    fn data_command(&mut self, command: Command) -> Result<Option<Command>, AppError> {
        use Command::*;
        let jobs = self.jobs.clone();
        match command {
            Open(source) => self.open(source)?,
            SetRule(rule) => self.set_rule(rule)?,
            SelectPrimitive(i) => self.select_primitive(i),
            SelectClip { clip, add } => self.data.select_clip(clip, add),
            SelectClips(clips) => self.data.select_clips(clips),
            SetFilter(f) => self.data.set_filter(f),
            PlayFromStart => {
                self.playback.home();
                self.playback.playing = true;
            }
            PlayTake => self.data.play_take(&jobs)?,
            CloseTake => {
                self.data.close_take();
                self.clips_playback();
            }
            other => return Ok(Some(other)),
        }
        Ok(None)
    }

    /// Commands on models, curves, latent maps and the view; any other is handed back.
    fn model_command(&mut self, command: Command) -> Result<Option<Command>, AppError> {
        use Command::*;
        let jobs = self.jobs.clone();
        match command {
            SetMethod(m) => {
                self.models.set_method(m);
                self.update_sample();
            }
            SetDims(d) => {
                let clips = self.current_primitive().map(|p| p.num_clips());
                self.models.choose_dims(d, clips);
                self.update_sample();
            }
            SetSfpcaStart(start) => {
                self.models.set_sfpca_start(start);
                self.update_sample();
            }
            BuildModel => {
                let db = self.data.db().cloned().ok_or("no database loaded")?;
                let key = self.model_key();
                if let Some(line) = self.models.build(&jobs, db, key) {
                    self.log.info(line);
                }
            }
            ComputeCurves => {
                let db = self.data.db().cloned().ok_or("no database loaded")?;
                let index = self.data.primitive_index();
                self.models.compute_curves(&jobs, db, index);
            }
            SetCurvesGplvm(on) => self.models.set_curves_gplvm(on),
            SetCurvesMaxDims(d) => self.models.set_curves_max_dims(d),
            ComputeLatent => {
                let db = self.data.db().cloned().ok_or("no database loaded")?;
                let (index, dims) = (self.data.primitive_index(), self.models.dims());
                self.latent.compute(&jobs, db, index, dims);
            }
            SetCompare(c) => self.view.compare = c,
            SetColorByError(on) => self.view.color_by_error = on,
            SetShowSample(on) => self.view.show_sample = on,
            SetFollowRoot(on) => self.view.follow_root = on,
            SetFollowShot(on) => self.view.follow_shot = on,
            SetShowLog(on) => self.view.show_log = on,
            SetDrawOptions(o) => self.view.draw = o,
            other => return Ok(Some(other)),
        }
        Ok(None)
    }

    /// Commands on sampling, synthesis and the gallery; any other is handed back.
    fn sampling_command(&mut self, command: Command) -> Result<Option<Command>, AppError> {
        use Command::*;
        let jobs = self.jobs.clone();
        match command {
            SetComponent(c) => {
                self.sampling.set_component(c);
                self.update_sample();
            }
            SetLatent(units) => {
                if let Some(model) = self.current_model() {
                    self.sampling.decode(&model, &units);
                }
            }
            RandomSample => {
                if let Some(model) = self.current_model() {
                    self.sampling.random(&model);
                }
            }
            ResetSample => self.reset_sample(),
            SetSeed(s) => self.sampling.set_seed(s),
            SetSampleCount(n) => self.sampling.set_count(n),
            SetConstraint(c) => self.sampling.set_constraint(c),
            SetTarget(t) => self.sampling.set_target(t),
            Synthesize => {
                let model = self.current_model().ok_or("build a model first")?;
                self.sampling.synthesize(&jobs, model);
            }
            SetFootLock(on) => self.sampling.set_foot_lock(on),
            ShowGallery { source, count } => {
                // A new count keeps the gallery's seeds; a new source starts at the sampler's.
                let seed = match self.sampling.gallery() {
                    Some(g) if g.source == source => g.seed,
                    _ => self.sampling.seed(),
                };
                self.sampling.set_gallery(Some(Gallery {
                    source,
                    count,
                    seed,
                }));
            }
            HideGallery => self.sampling.set_gallery(None),
            other => return Ok(Some(other)),
        }
        Ok(None)
    }

    /// Commands on the walk and what follows it; any other is handed back.
    fn walk_command(&mut self, command: Command) -> Result<Option<Command>, AppError> {
        use Command::*;
        match command {
            SetPathMode(on) => self.walk.set_path_mode(on),
            SetWaypoints(w) => {
                self.scene.set_path(w.clone());
                self.walk.set_waypoints(w);
            }
            DragWaypoints(w) => {
                self.scene.set_path(w.clone());
                let reach = self.reach_model();
                self.walk.drag_waypoints(&self.jobs, w, reach.as_ref());
            }
            AddReach => {
                self.reach_model().ok_or(
                    "the database has no reach primitive (a `reach…` primitive of whole clips)",
                )?;
                let target = self.default_reach_target();
                self.walk
                    .edit_after(|a| a.push(AfterWalk::Reach { target }));
            }
            AddStand => self
                .walk
                .edit_after(|a| a.push(AfterWalk::Stand { seconds: 1.0 })),
            RemoveAfterWalk(i) => self.walk.edit_after(|a| {
                if i < a.len() {
                    a.remove(i);
                }
            }),
            MoveAfterWalkUp(i) => self.walk.edit_after(|a| {
                if i > 0 && i < a.len() {
                    a.swap(i - 1, i);
                }
            }),
            SetStandSeconds(i, seconds) => self.walk.edit_after(|a| {
                if let Some(AfterWalk::Stand { seconds: s }) = a.get_mut(i) {
                    *s = seconds.clamp(0.1, 30.0);
                }
            }),
            SelectReach(i) => self.walk.select_reach(i),
            DragReachTarget(target) => {
                let reach = self.reach_model();
                self.walk
                    .drag_reach_target(&self.jobs, target, reach.as_ref());
            }
            SynthesizeWalk => self.synthesize_walk()?,
            ShowWalk(show) => {
                if self.walk.set_show(show) && self.walk.result().is_some() {
                    self.walk_playback();
                } else {
                    self.clips_playback();
                }
            }
            other => return Ok(Some(other)),
        }
        Ok(None)
    }

    /// Commands on files, dialogs, picks and jobs; any other is handed back.
    fn file_command(&mut self, command: Command) -> Result<Option<Command>, AppError> {
        use Command::*;
        let jobs = self.jobs.clone();
        match command {
            SetExportDir(d) => self.files.set_export_dir(d),
            ExportSampleInto(dir) => {
                let name = self.current_model().map(|m| m.name.clone());
                let name = name.ok_or("no sample to export: build a model and sample first")?;
                let seed = self.sampling.seed();
                self.export_sample(&dir.join(format!("{name}_sample_{seed}.bvh")))?;
            }
            ExportSampleTo(path) => self.export_sample(&path)?,
            ExportRandom(dir) => self.export_random(&dir, self.sampling.count(), None)?,
            ExportGallery(dir) => self.export_gallery(&dir)?,
            ExportWalk(path) => {
                let walk = self.walk.result().cloned();
                let walk = walk.ok_or("no walk to export: synthesize one first")?;
                self.files.export_walk(&jobs, walk, &path)?;
            }
            SaveModel(path) => {
                let model = self
                    .current_model()
                    .ok_or("no model to save: build one first")?;
                self.files.save_model(&jobs, model, &path)?;
            }
            LoadModel(path) => self.files.load_model(&jobs, &path)?,
            LoadCharacter(path) => self.files.load_character(&jobs, &path)?,
            ClearCharacter => {
                self.files.set_character(None);
                self.log.info("exports are on the captures' skeleton again");
            }
            SaveDatabase(path) => {
                let config = self.data.config().cloned().ok_or("no database to save")?;
                self.files.save_config(&jobs, &config, &path)?;
            }
            OpenDialog(action) => self.files.open_dialog(&jobs, action),
            Pick(pick) => self.pick(pick),
            Cancel(kind) => self.jobs.cancel(kind),
            CancelAll => self.jobs.cancel_all(),
            other => return Ok(Some(other)),
        }
        Ok(None)
    }

    /// What the paths picked in a dialog are for.
    pub(super) fn dialog_done(&mut self, action: DialogAction, paths: Vec<std::path::PathBuf>) {
        let Some(first) = paths.first().cloned() else {
            return;
        };
        let command = match action {
            DialogAction::OpenFiles | DialogAction::OpenFolder => {
                Command::Open(DataSource::Files(paths))
            }
            DialogAction::OpenDatabase => Command::Open(DataSource::Database(first)),
            DialogAction::SaveDatabase => Command::SaveDatabase(first),
            DialogAction::ExportSample => Command::ExportSampleTo(first),
            DialogAction::ExportRandom => Command::ExportRandom(first),
            DialogAction::ExportGallery => Command::ExportGallery(first),
            DialogAction::ExportWalk => Command::ExportWalk(first),
            DialogAction::SaveModel => Command::SaveModel(first),
            DialogAction::LoadModel => Command::LoadModel(first),
            DialogAction::OpenCharacter => Command::LoadCharacter(first),
        };
        self.apply(command);
    }

    /// Shows prepared data as a finished load would (for benchmarks and tests that prepare
    /// the database themselves); the first primitive is selected.
    pub fn show_loaded(
        &mut self,
        source: DataSource,
        config: DatabaseConfig,
        db: crate::database::PreparedDatabase,
    ) {
        self.data.replace_with(source, db);
        self.data.set_config(config);
        self.show_new_data(0);
    }

    /// Caches a model built elsewhere under `key` (benchmarks and tests).
    pub fn insert_model(&mut self, key: ModelKey, model: MotionModel) {
        self.models.insert(key, Arc::new(model));
        if key == self.model_key() {
            self.reset_sample();
        }
        self.scene.invalidate();
    }

    // ---- data -------------------------------------------------------------------------

    fn open(&mut self, source: DataSource) -> Result<(), AppError> {
        let jobs = self.jobs.clone();
        match &source {
            DataSource::Files(files) => {
                if bvh_files(files).is_empty() {
                    return Err("no .bvh files to open".into());
                }
                self.files.remember(files[0].clone());
                self.data.set_source(source);
                if let Some(line) = self.data.load_files(&jobs, Rule::Whole) {
                    self.log.info(line);
                }
            }
            DataSource::Model(path) => {
                self.files.remember(path.clone());
                self.data.set_source(source.clone());
                self.files.load_model(&jobs, path)?;
            }
            DataSource::Database(p) => {
                let config = DatabaseConfig::from_path(p)?;
                self.files.remember(p.clone());
                self.data.set_source(source);
                let line = self.data.load_database(&jobs, config);
                self.log.info(line);
            }
            DataSource::Demo => {
                let config = crate::demo::write_demo_database(&crate::demo::default_demo_dir())
                    .map_err(AppError::Demo)
                    .and_then(|p| DatabaseConfig::from_path(&p).map_err(AppError::from))?;
                self.data.set_source(source);
                let line = self.data.load_database(&jobs, config);
                self.log.info(line);
            }
        }
        Ok(())
    }

    fn set_rule(&mut self, rule: Rule) -> Result<(), AppError> {
        let jobs = self.jobs.clone();
        // Opened files and folders: every group cut by the rule (steps: both stance sides,
        // each direction its own primitive).
        if matches!(self.data.source(), DataSource::Files(_)) && rule != Rule::Segments {
            if let Some(line) = self.data.load_files(&jobs, rule) {
                self.log.info(line);
            }
            return Ok(());
        }
        if let Some(config) = self.data.config_with_rule(rule) {
            let line = self.data.load_database(&jobs, config);
            self.log.info(line);
        }
        Ok(())
    }

    /// Selects a primitive: its first clip, its floor, dims that fit it, playback over it.
    pub(super) fn select_primitive(&mut self, index: usize) {
        if !self.data.select_primitive(index) {
            return;
        }
        let clips = self.current_primitive().map(|p| p.num_clips());
        self.models.fit_dims(clips);
        self.clips_playback();
        self.sampling.clear();
        self.scene.invalidate();
    }

    /// After new data arrived: the models and latent maps of the old dropped, `index` selected.
    pub(super) fn show_new_data(&mut self, index: usize) {
        self.models.clear();
        self.latent.clear();
        self.select_primitive(index);
    }

    /// Playback over the walk (or scene) shown, when there is one.
    pub(super) fn walk_playback(&mut self) {
        if let Some(walk) = self.walk.result() {
            let fps = 1.0 / walk.take.frame_time;
            self.playback.set_frames(walk.take.num_frames(), fps);
        }
    }

    /// Playback over the current primitive's clips.
    fn clips_playback(&mut self) {
        if let Some(p) = self.current_primitive() {
            let (frames, fps) = (p.frames, p.fps());
            self.playback.set_frames(frames, fps);
        }
    }

    // ---- sampling ---------------------------------------------------------------------

    /// Decodes the sliders' latent vector with the current model.
    pub(super) fn update_sample(&mut self) {
        if let Some(model) = self.current_model() {
            let units = self.sampling.units().to_vec();
            self.sampling.decode(&model, &units);
        }
    }

    pub(super) fn reset_sample(&mut self) {
        if let Some(model) = self.current_model() {
            self.sampling.reset(&model);
        }
    }

    fn pick(&mut self, pick: Pick) {
        match pick {
            Pick::Clip(i) => self.data.select_clip(i, false),
            Pick::Sample(n) => {
                let Some(model) = self.current_model() else {
                    return;
                };
                if let Some(clip) = self.sampling.gallery_sample(&model, n) {
                    let seed = self.sampling.gallery().map_or(0, |g| g.seed) + n as u64;
                    self.sampling.show(&model, clip);
                    self.log
                        .info(format!("picked sample {seed} of the gallery"));
                }
            }
        }
    }

    // ---- files ------------------------------------------------------------------------

    fn export_sample(&mut self, path: &Path) -> Result<(), AppError> {
        let no_sample = "no sample to export: build a model and sample first";
        let model = self.current_model().ok_or(no_sample)?;
        let clip = self.sampling.sample().cloned().ok_or(no_sample)?;
        let foot_lock = self.sampling.foot_lock();
        self.files
            .export_sample(&self.jobs, model, clip, foot_lock, path)
    }

    /// `count` random samples into `dir`, from `seed` (the sampler's when `None`).
    fn export_random(
        &mut self,
        dir: &Path,
        count: usize,
        seed: Option<u64>,
    ) -> Result<(), AppError> {
        let model = self
            .current_model()
            .ok_or("no model to sample: build one first")?;
        let s = &self.sampling;
        let settings = (seed.unwrap_or(s.seed()), s.component(), s.foot_lock());
        self.files
            .export_random(&self.jobs, model, settings, dir, count)
    }

    /// Every clip of the gallery into `dir`: its samples (as "export random" would with the
    /// gallery's seed) or its clips of the primitive.
    fn export_gallery(&mut self, dir: &Path) -> Result<(), AppError> {
        let gallery = self
            .sampling
            .gallery()
            .ok_or("no gallery to export: show one first")?;
        if gallery.source == GallerySource::Samples {
            return self.export_random(dir, gallery.count, Some(gallery.seed));
        }
        let p = self.current_primitive().cloned().ok_or("no primitive")?;
        let clips = self.gallery_clips(gallery);
        self.files.export_clips(&self.jobs, p, clips, dir)
    }

    /// Makes a loaded model the model of its primitive (same name, skeleton, K and T); when
    /// none fits, or the model was opened on its own, the model is shown by itself.
    pub(super) fn attach_model(&mut self, path: &Path, model: MotionModel) {
        let standalone = matches!(self.data.source(), DataSource::Model(p) if p == path);
        let found = self.data.db().filter(|_| !standalone).map(|db| {
            match db.primitives.iter().position(|p| p.name == model.name) {
                None => Err(format!(
                    "`{}` is not a primitive of the open database",
                    model.name
                )),
                Some(i) => match model.mismatch(&db.primitives[i]) {
                    Some(why) => Err(format!("it does not fit the open `{}`: {why}", model.name)),
                    None => Ok(i),
                },
            }
        });
        match found {
            Some(Ok(i)) => {
                self.select_primitive(i);
                self.use_model(model);
                self.log.info(format!("loaded {}", path.display()));
            }
            Some(Err(why)) => {
                self.log.info(format!(
                    "{}: opened on its own ({why}); its training clips are shown as it \
                     reconstructs them",
                    path.display()
                ));
                self.show_model_alone(path, model);
            }
            None => self.show_model_alone(path, model),
        }
        self.scene.invalidate();
    }

    /// The model becomes the current one: its method and dims, its sample at the mean.
    fn use_model(&mut self, model: MotionModel) {
        let clips = self.current_primitive().map(|p| p.num_clips());
        self.models.set_method(model.reduction.method());
        self.models.choose_dims(model.spatial_dims(), clips);
        let key = self.model_key();
        self.models.insert(key, Arc::new(model));
        self.reset_sample();
    }

    /// Replaces the data by the model alone: one primitive of its reconstructed training
    /// clips, the model attached to it.
    fn show_model_alone(&mut self, path: &Path, model: MotionModel) {
        let primitive = model.training_primitive(&path.display().to_string());
        let name = path
            .file_stem()
            .map_or("model".to_string(), |s| s.to_string_lossy().into_owned());
        self.data.replace_with(
            DataSource::Model(path.to_path_buf()),
            crate::database::PreparedDatabase {
                name: format!("model {name}"),
                primitives: vec![primitive],
            },
        );
        self.show_new_data(0);
        self.use_model(model);
        self.log.info(format!("opened model {}", path.display()));
    }

    // ---- walk -------------------------------------------------------------------------

    fn synthesize_walk(&mut self) -> Result<(), AppError> {
        let db = self.data.db().cloned().ok_or("no database loaded")?;
        let base = self.model_key();
        let reach = self.reach_model();
        // The walk's step primitives and `stand`, and the reach primitive, each with its
        // cached model.
        let mut primitives = self.data.walk_primitives();
        primitives.extend(reach.as_ref().map(|r| r.primitive));
        // A primitive of one clip (a scarce start or end step) cannot make a model.
        primitives.retain(|&i| db.primitives[i].num_clips() >= 2);
        let cached = primitives
            .into_iter()
            .map(|i| {
                let key = ModelKey {
                    primitive: i,
                    ..base
                };
                (i, self.models.get(&key))
            })
            .collect();
        let params = WalkParams {
            foot_lock: self.sampling.foot_lock(),
            seed: self.sampling.seed(),
            ..WalkParams::default()
        };
        let request = WalkRequest {
            db,
            config: self.data.config().cloned(),
            base,
            cached,
            params,
        };
        self.walk.synthesize(&self.jobs, request, reach.as_ref())
    }

    /// The reach primitive scenes use: the first primitive of whole clips named `reach…`, and
    /// its right hand.
    pub(super) fn reach_model(&self) -> Option<ReachModel> {
        let db = self.data.db()?;
        let (i, p) = db
            .primitives
            .iter()
            .enumerate()
            .find(|(_, p)| p.steps.is_none() && p.name.to_lowercase().starts_with("reach"))?;
        let hand = crate::motion::find_hand(&p.skeleton, crate::motion::Side::Right)?;
        Some(ReachModel {
            primitive: i,
            name: p.name.clone(),
            joint: p.skeleton.joints[hand].name.clone(),
        })
    }

    /// A new reach's target: 35 cm ahead of where the path ends, at 80 % of the standing
    /// height.
    fn default_reach_target(&self) -> glam::DVec3 {
        let w = self.walk.waypoints();
        let Some(db) = self.data.db() else {
            return glam::DVec3::ZERO;
        };
        let sk = &db.primitives[0].skeleton;
        let cm = sk.units.cm_per_unit().unwrap_or(1.0);
        let up = sk.up.vector();
        let (end, dir) = match w {
            [.., a, b] => (*b, sk.up.on_ground(*b - *a).normalize_or_zero()),
            [b] => (*b, crate::motion::canonical_forward(sk.up)),
            [] => (glam::DVec3::ZERO, crate::motion::canonical_forward(sk.up)),
        };
        sk.up.on_ground(end) + dir * (35.0 / cm) + up * (0.8 * sk.height)
    }
}
