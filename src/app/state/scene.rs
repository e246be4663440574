//! The scene part: what the viewport shows, built on a worker thread from a snapshot of the
//! state ([`StageInputs`]) whenever it changed; the newest request replaces a stale one that
//! has not started, and the scene shown is swapped when a newer one arrives. The UI thread
//! only takes the snapshot (cheap: shared pointers and small settings) and draws.

use std::sync::{Arc, Condvar, Mutex};

use glam::DVec3;

use super::{AppState, Compare, Gallery, GallerySource, TakeView};
use crate::app::scene::{ACTOR_COLORS, Actor, ActorSkin, Pick, Stage, method_color};
use crate::database::{PreparedDatabase, Primitive};
use crate::motion::Take;
use crate::motion::retarget::{Character, RetargetParams, retarget};
use crate::reduce::FunctionalSet;
use crate::stats::{MotionModel, SampledClip, Walk};

/// Everything a scene is built from: a snapshot of the state.
#[derive(Clone)]
pub struct StageInputs {
    pub db: Option<Arc<PreparedDatabase>>,
    pub primitive: usize,
    pub selected: Vec<usize>,
    pub floor: f64,
    /// The current model and every model built at the current dims (method order).
    pub model: Option<Arc<MotionModel>>,
    pub models_at_dims: Vec<Arc<MotionModel>>,
    pub dims: usize,
    pub compare: Compare,
    pub color_by_error: bool,
    /// The sample shown beside the clips, and whether its stance foot is locked.
    pub sample: Option<(SampledClip, bool)>,
    pub component: Option<usize>,
    /// The gallery and, for clip galleries, its clips.
    pub gallery: Option<(Gallery, Vec<usize>)>,
    pub walk: Option<Arc<Walk>>,
    pub take: Option<TakeView>,
    pub path: Vec<DVec3>,
    /// The animator's character: the walk is shown on it.
    pub character: Option<Arc<Character>>,
}

impl AppState {
    /// The snapshot the next scene is built from.
    pub fn scene_inputs(&self) -> StageInputs {
        let gallery = self.sampling.gallery().map(|g| (g, self.gallery_clips(g)));
        StageInputs {
            db: self.data.db().cloned(),
            primitive: self.data.primitive_index(),
            selected: self.data.selected().iter().copied().collect(),
            floor: self.data.floor(),
            model: self.current_model(),
            models_at_dims: self.models_at_dims(),
            dims: self.models.dims(),
            compare: self.view.compare,
            color_by_error: self.view.color_by_error,
            sample: self
                .sampling
                .sample()
                .filter(|_| self.view.show_sample)
                .map(|s| (s.clone(), self.sampling.foot_lock())),
            component: self.sampling.component(),
            gallery,
            walk: self.walk.shown().cloned(),
            take: self.data.take().cloned(),
            path: self.walk.waypoints().to_vec(),
            character: self.files.character().map(|(_, c)| c.clone()),
        }
    }
}

#[derive(Default)]
struct Slot {
    /// The newest request not yet started, and the context to repaint when it is built.
    queued: Option<(u64, StageInputs, Option<egui::Context>)>,
    /// The newest scene built and not yet shown.
    done: Option<(u64, Stage)>,
    /// Generation of the newest scene built (shown or not).
    built: u64,
    shutdown: bool,
}

struct Shared {
    slot: Mutex<Slot>,
    /// Signals a new request to the worker and a finished scene to [`StagePart::wait`].
    changed: Condvar,
}

/// What the viewport shows, and the worker that builds it.
pub struct StagePart {
    shown: Stage,
    /// The state changed since the last request.
    dirty: bool,
    /// Generation of the newest request and of the scene shown.
    requested: u64,
    shown_generation: u64,
    shared: Arc<Shared>,
    ctx: Option<egui::Context>,
}

impl Default for StagePart {
    fn default() -> StagePart {
        let shared = Arc::new(Shared {
            slot: Mutex::new(Slot::default()),
            changed: Condvar::new(),
        });
        let worker = shared.clone();
        let spawned = std::thread::Builder::new()
            .name("scene builder".into())
            .spawn(move || run_worker(&worker));
        if spawned.is_err() {
            // Without a thread the scene is built on the UI thread (see `request`).
            if let Ok(mut s) = shared.slot.lock() {
                s.shutdown = true;
            }
        }
        StagePart {
            shown: Stage::default(),
            dirty: true,
            requested: 0,
            shown_generation: 0,
            shared,
            ctx: None,
        }
    }
}

impl Drop for StagePart {
    fn drop(&mut self) {
        if let Ok(mut s) = self.shared.slot.lock() {
            s.shutdown = true;
        }
        self.shared.changed.notify_all();
    }
}

fn run_worker(shared: &Shared) {
    loop {
        let (generation, inputs, ctx) = {
            let Ok(mut slot) = shared.slot.lock() else {
                return;
            };
            loop {
                if slot.shutdown {
                    return;
                }
                if let Some(request) = slot.queued.take() {
                    break request;
                }
                slot = match shared.changed.wait(slot) {
                    Ok(s) => s,
                    Err(_) => return,
                };
            }
        };
        // A panic while building is a bug, but it must not take the viewport down: an empty
        // scene is shown instead.
        let scene = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| build_stage(&inputs)))
            .unwrap_or_default();
        if let Ok(mut slot) = shared.slot.lock() {
            if generation > slot.built {
                slot.built = generation;
                slot.done = Some((generation, scene));
            }
            shared.changed.notify_all();
        }
        if let Some(ctx) = ctx {
            ctx.request_repaint();
        }
    }
}

impl StagePart {
    /// The scene shown now.
    pub fn shown(&self) -> &Stage {
        &self.shown
    }

    /// Whether a newer scene than the one shown has been asked for.
    pub fn pending(&self) -> bool {
        self.dirty || self.requested > self.shown_generation
    }

    pub(super) fn invalidate(&mut self) {
        self.dirty = true;
    }

    pub(super) fn needs_request(&self) -> bool {
        self.dirty
    }

    /// The path drawn over the ground follows the waypoints at once (no rebuild).
    pub(super) fn set_path(&mut self, path: Vec<DVec3>) {
        self.shown.path = path;
    }

    /// Asks the worker for the scene of `inputs` (replacing a request it has not started).
    pub(super) fn request(&mut self, inputs: StageInputs) {
        self.dirty = false;
        self.requested += 1;
        let generation = self.requested;
        let mut slot = match self.shared.slot.lock() {
            Ok(s) => s,
            Err(_) => return,
        };
        if slot.shutdown {
            // No worker thread: build here.
            drop(slot);
            self.shown = build_stage(&inputs);
            self.shown_generation = generation;
            return;
        }
        slot.queued = Some((generation, inputs, self.ctx.clone()));
        drop(slot);
        self.shared.changed.notify_all();
    }

    /// Shows the newest scene built, if newer than the one shown.
    pub(super) fn poll(&mut self) {
        let done = self.shared.slot.lock().ok().and_then(|mut s| s.done.take());
        if let Some((generation, scene)) = done
            && generation > self.shown_generation
        {
            self.shown_generation = generation;
            self.shown = scene;
        }
    }

    /// The context repainted when a scene arrives.
    pub(super) fn set_context(&mut self, ctx: Option<egui::Context>) {
        self.ctx = ctx;
    }

    /// Blocks until the newest requested scene is built, then shows it.
    pub(super) fn wait(&mut self) {
        if let Ok(mut slot) = self.shared.slot.lock() {
            while slot.built < self.requested && !slot.shutdown {
                slot = match self.shared.changed.wait(slot) {
                    Ok(s) => s,
                    Err(_) => return,
                };
            }
        }
        self.poll();
    }
}
/// Clip `i` reconstructed by `model`, with its per-joint errors against the clip's spline
/// fit (the curves the model was built on), from [`crate::analysis::clip_reconstruction`].
fn reconstruction(
    p: &Primitive,
    i: usize,
    model: &MotionModel,
    label: String,
    color: egui::Color32,
    color_by_error: bool,
) -> Actor {
    let set = FunctionalSet::from_primitive(p, Some(&[i]));
    let r = crate::analysis::clip_reconstruction(&set, 0, &model.reduction);
    let mut actor = Actor::from_features(&p.skeleton, label, &r.features, color);
    actor.mean_error = Some(r.mean_joint_error());
    if color_by_error {
        actor.joint_error = Some(r.joint_errors);
    }
    actor
}

/// The actors for `inputs`: the walk, the whole take, the gallery, the compare-scalings row,
/// or the selected clips with their reconstructions and the sample.
pub fn build_stage(inputs: &StageInputs) -> Stage {
    let Some(p) = inputs
        .db
        .as_ref()
        .and_then(|db| db.primitives.get(inputs.primitive))
    else {
        return Stage::default();
    };
    let sk = &p.skeleton;
    let nj = sk.num_joints();
    let mut scene = Stage::for_skeleton(sk.clone(), p.frame_time);
    scene.path = inputs.path.clone();
    if let (Some(walk), Some(character)) = (&inputs.walk, &inputs.character)
        && let Some(scene) = walk_on_character(walk, character, &inputs.path)
    {
        return scene;
    }
    if let Some(walk) = &inputs.walk
        && walk.take.skeleton.num_joints() == nj
    {
        scene.footprints = walk.footprints.clone();
        scene.actors.push(Actor::from_take(
            &walk.take,
            format!("walk: {} steps", walk.steps.len()),
            egui::Color32::from_rgb(255, 200, 80),
        ));
        scene.finish();
        return scene;
    }
    if let Some(view) = &inputs.take {
        let name = std::path::Path::new(&view.source)
            .file_name()
            .map_or(view.source.clone(), |f| f.to_string_lossy().into_owned());
        if let Some(character) = &inputs.character
            && let Some(mut on) = take_on_character(
                &view.take,
                character,
                format!("{name} (whole take), on the character"),
                ACTOR_COLORS[0],
            )
        {
            on.finish();
            return on;
        }
        scene.actors.push(Actor::from_take(
            &view.take,
            format!("{name} (whole take)"),
            ACTOR_COLORS[0],
        ));
        scene.finish();
        return scene;
    }
    if let Some((gallery, clips)) = &inputs.gallery {
        gallery_actors(inputs, p, *gallery, clips, &mut scene);
    } else if inputs.compare == Compare::Methods {
        compare_row(inputs, p, &mut scene);
    } else {
        selection_actors(inputs, p, &mut scene);
    }
    // Clips, their reconstructions, samples and the gallery on the character (the methods'
    // row compares joint errors on the captures' skeleton, so it stays there).
    if let Some(character) = &inputs.character
        && inputs.compare != Compare::Methods
        && let Some(mut on) = stage_on_character(&scene, character)
    {
        on.finish();
        return on;
    }
    debug_assert!(
        scene
            .actors
            .iter()
            .all(|a| a.positions.len() == a.frames * nj)
    );
    scene.finish_with_floor(Some(inputs.floor));
    scene
}

/// The walk retargeted onto the animator's character ([`take_on_character`]) with its path
/// and footprints; `None` when it cannot be.
fn walk_on_character(walk: &Walk, character: &Character, path: &[DVec3]) -> Option<Stage> {
    let mut scene = take_on_character(
        &walk.take,
        character,
        format!("walk: {} steps, on the character", walk.steps.len()),
        egui::Color32::from_rgb(255, 200, 80),
    )?;
    scene.path = path.to_vec();
    scene.footprints = walk.footprints.clone();
    scene.finish();
    Some(scene)
}

/// Every actor of `stage` moved onto the character ([`take_on_character`]), with its label,
/// colour, offset and pick; `None` when any cannot be.
fn stage_on_character(stage: &Stage, character: &Character) -> Option<Stage> {
    let frame_time = 1.0 / stage.fps.max(1e-9);
    let mut out: Option<Stage> = None;
    for actor in &stage.actors {
        let mut take = (**actor.motion.as_ref()?).clone();
        take.frame_time = frame_time;
        let label = format!("{}, on the character", actor.label);
        let mut one = take_on_character(&take, character, label, actor.color)?;
        let mut moved = one.actors.pop()?;
        moved.offset = actor.offset;
        moved.pick = actor.pick;
        moved.floating_label = actor.floating_label;
        match &mut out {
            Some(s) => s.actors.push(moved),
            None => {
                one.actors.push(moved);
                one.title = stage.title.clone();
                out = Some(one);
            }
        }
    }
    out
}

/// A take retargeted onto the animator's character, drawn at the take's leg length and in its
/// units, so the path, the footprints and waypoint editing keep their coordinates; with the
/// character's skinned mesh where it is a glTF character with meshes. `None` when it cannot be
/// retargeted or the rigs' up axes differ (the take is then shown on its own skeleton). The
/// stage is not finished (its caller adds what it shows beside the actor).
fn take_on_character(
    source: &Take,
    character: &Character,
    label: String,
    color: egui::Color32,
) -> Option<Stage> {
    let from = &source.skeleton;
    if from.up != character.skeleton.up {
        return None;
    }
    let r = retarget(source, character, &RetargetParams::default()).ok()?;
    let mut take = r.take;
    let to_stage = |cm: Option<f64>| Some(cm? / from.units.cm_per_unit()?);
    let stage_per_unit = to_stage(take.skeleton.units.cm_per_unit())?;
    take.convert_units(from.units).ok()?;
    let k = 1.0 / r.scale.max(1e-9);
    let sk = &mut take.skeleton;
    sk.joints.iter_mut().for_each(|j| j.bone *= k);
    sk.end_sites.iter_mut().for_each(|e| e.offset *= k);
    sk.height *= k;
    take.root_translation.iter_mut().for_each(|t| *t *= k);
    let mut scene = Stage::for_skeleton(take.skeleton.clone(), source.frame_time);
    let mut actor = Actor::from_take(&take, label, color);
    actor.skin = character_skin(character, &take, stage_per_unit * k);
    scene.actors.push(actor);
    Some(scene)
}

/// The character's skinned mesh over `take` (on the character's skeleton, drawn at
/// `stage_per_unit` stage units per character unit), where it is a glTF character with meshes.
fn character_skin(character: &Character, take: &Take, stage_per_unit: f64) -> Option<ActorSkin> {
    let body = character.body.as_ref()?;
    let mesh = body.mesh.clone()?;
    let nj = take.skeleton.num_joints();
    let mut pose = crate::motion::Pose::new(&take.skeleton);
    let mut rotations = Vec::with_capacity(take.num_frames() * nj);
    for f in 0..take.num_frames() {
        pose.compute(take, f);
        rotations.extend_from_slice(&pose.rotations);
    }
    let scales = body
        .rig
        .world()
        .iter()
        .map(|w| w.scale * stage_per_unit)
        .collect();
    Some(ActorSkin {
        mesh,
        rotations,
        scales,
    })
}

/// The selected clips, with their reconstructions overlaid or beside them, and the sample.
fn selection_actors(inputs: &StageInputs, p: &Primitive, scene: &mut Stage) {
    let sk = &p.skeleton;
    let side = DVec3::X * 0.6 * sk.height;
    for (n, &i) in inputs.selected.iter().take(50).enumerate() {
        let color = ACTOR_COLORS[n % ACTOR_COLORS.len()];
        let original = Actor::from_features(sk, p.clips[i].name.clone(), p.clip_features(i), color);
        scene.actors.push(original);
        if let (Some(model), true) = (&inputs.model, inputs.compare != Compare::Off) {
            let mut actor = reconstruction(
                p,
                i,
                model,
                format!("{} ({})", p.clips[i].name, model.reduction.label()),
                egui::Color32::from_gray(230),
                inputs.color_by_error,
            );
            if inputs.compare == Compare::SideBySide {
                actor.offset = side;
            }
            scene.actors.push(actor);
        }
    }
    if let (Some(model), Some((sample, foot_lock))) = (&inputs.model, &inputs.sample) {
        let color = egui::Color32::from_rgb(255, 90, 200);
        let mut actor = if *foot_lock {
            Actor::from_take(
                &model.foot_locked_take(sample),
                "sample (feet locked)".into(),
                color,
            )
        } else {
            Actor::from_features(sk, "sample".into(), &sample.features, color)
        };
        // Beside the clips (and their reconstructions when side by side).
        let slots = if inputs.compare == Compare::SideBySide {
            2.0
        } else {
            1.0
        };
        actor.offset = side * slots;
        scene.actors.push(actor);
    }
}

/// Compare scalings: the first selected clip, then its reconstruction by every method built
/// at the current dims, side by side, each labelled with its mean joint error.
fn compare_row(inputs: &StageInputs, p: &Primitive, scene: &mut Stage) {
    let sk = &p.skeleton;
    let Some(&i) = inputs.selected.first() else {
        return;
    };
    let spacing = DVec3::X * 0.9 * sk.height;
    scene.title = Some(format!(
        "{}: original and every method at {} dims",
        p.clips[i].name, inputs.dims
    ));
    let mut original =
        Actor::from_features(sk, "original".into(), p.clip_features(i), ACTOR_COLORS[0]);
    original.floating_label = true;
    original.pick = Some(Pick::Clip(i));
    scene.actors.push(original);
    for model in &inputs.models_at_dims {
        let method = model.reduction.method();
        let mut actor = reconstruction(
            p,
            i,
            model,
            model.reduction.label().to_string(),
            method_color(method),
            inputs.color_by_error,
        );
        actor.offset = spacing * scene.actors.len() as f64;
        actor.floating_label = true;
        actor.pick = Some(Pick::Clip(i));
        scene.actors.push(actor);
    }
}

/// A grid of clips or samples on the ground, all playing in sync.
fn gallery_actors(
    inputs: &StageInputs,
    p: &Primitive,
    gallery: Gallery,
    clips: &[usize],
    scene: &mut Stage,
) {
    let sk = &p.skeleton;
    let mut actors = Vec::new();
    match gallery.source {
        GallerySource::Samples => {
            let Some(model) = &inputs.model else {
                return;
            };
            for n in 0..gallery.count {
                let seed = gallery.seed.wrapping_add(n as u64);
                let clip = model.sample(&mut super::sampling::seeded(seed), inputs.component);
                let mut a = Actor::from_features(
                    sk,
                    format!("sample {seed}"),
                    &clip.features,
                    ACTOR_COLORS[n % ACTOR_COLORS.len()],
                );
                a.pick = Some(Pick::Sample(n));
                actors.push(a);
            }
        }
        GallerySource::Clips | GallerySource::Cluster(_) => {
            for (n, &i) in clips.iter().enumerate() {
                let mut a = Actor::from_features(
                    sk,
                    p.clips[i].name.clone(),
                    p.clip_features(i),
                    ACTOR_COLORS[n % ACTOR_COLORS.len()],
                );
                a.pick = Some(Pick::Clip(i));
                actors.push(a);
            }
        }
    }
    let columns = (actors.len() as f64).sqrt().ceil().max(1.0) as usize;
    let [ga, gb] = sk.up.ground_axes();
    let spacing = 0.9 * sk.height;
    let centre = (columns as f64 - 1.0) / 2.0;
    let rows = actors.len().div_ceil(columns);
    let row_centre = (rows as f64 - 1.0) / 2.0;
    for (n, a) in actors.iter_mut().enumerate() {
        let (col, row) = ((n % columns) as f64, (n / columns) as f64);
        a.offset = ga * (col - centre) * spacing + gb * (row_centre - row) * spacing;
        let selected = match a.pick {
            Some(Pick::Clip(i)) => inputs.selected.contains(&i),
            _ => false,
        };
        if selected {
            a.color = egui::Color32::WHITE;
        }
    }
    scene.actors = actors;
}
