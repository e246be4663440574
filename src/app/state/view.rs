//! What the viewport shows, built from the state when it changes: the selected clips (with
//! their reconstructions), the compare-scalings row, the gallery, the sample, the whole
//! take, or the walk; and the actions that change it (picks, the gallery, the whole take).

use glam::DVec3;

use std::sync::Arc;

use super::{AppState, Compare, Gallery, GallerySource, TakeView};
use crate::app::jobs::Job;
use crate::app::scene::{ACTOR_COLORS, Actor, Pick, Scene};
use crate::database::Primitive;
use crate::motion::features;
use crate::reduce::{FunctionalSet, Method};
use crate::stats::MotionModel;

/// The colour of each method in the compare row (the original keeps the clip's hue).
fn method_color(method: Method) -> egui::Color32 {
    match method {
        Method::Pca => egui::Color32::from_rgb(200, 200, 200),
        Method::Fpca => egui::Color32::from_rgb(110, 220, 120),
        Method::Nfpca => egui::Color32::from_rgb(190, 140, 255),
        Method::Sfpca => egui::Color32::from_rgb(255, 160, 60),
        Method::Gplvm => egui::Color32::from_rgb(90, 220, 220),
    }
}

/// Clip `i` reconstructed by `model`, with its per-joint errors against the clip's spline
/// fit (the curves the model was built on).
fn reconstruction(
    p: &Primitive,
    i: usize,
    model: &MotionModel,
    label: String,
    color: egui::Color32,
    color_by_error: bool,
) -> Actor {
    let sk = &p.skeleton;
    let set = FunctionalSet::from_primitive(p, Some(&[i]));
    let truth = set.curves(0);
    let rec = set
        .fitter
        .evaluate(&model.reduction.reconstruct(set.clip(0)), set.dims);
    let mut actor = Actor::from_features(sk, label, &rec, color);
    let target = features::clip_positions(sk, &truth, set.frames());
    let errors: Vec<f64> = actor
        .positions
        .iter()
        .zip(&target)
        .map(|(a, b)| a.distance(*b))
        .collect();
    actor.mean_error = Some(errors.iter().sum::<f64>() / errors.len().max(1) as f64);
    if color_by_error {
        actor.joint_error = Some(errors);
    }
    actor
}

impl AppState {
    /// What a click on an actor in the viewport does: a clip is selected (its scatter
    /// point with it), a gallery sample becomes the current sample.
    pub fn pick(&mut self, pick: crate::app::scene::Pick) {
        use rand::SeedableRng as _;
        match pick {
            crate::app::scene::Pick::Clip(i) => self.select_clip(i, false),
            crate::app::scene::Pick::Sample(n) => {
                let (Some(model), Some(g)) = (self.current_model(), self.view.gallery) else {
                    return;
                };
                let seed = g.seed.wrapping_add(n as u64);
                let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
                let clip = model.sample(&mut rng, self.sampler.component);
                self.sampler.units = model.std_units(&clip.latent);
                self.sampler.sample = Some(clip);
                self.log
                    .info(format!("picked sample {seed} of the gallery"));
                self.invalidate();
            }
        }
    }

    /// Shows a gallery of `count` clips from `source` (samples start at the sampler's seed).
    pub fn show_gallery(&mut self, source: GallerySource, count: usize) {
        self.view.gallery = Some(Gallery {
            source,
            count,
            seed: self.sampler.seed,
        });
        self.invalidate();
    }

    /// Loads the first selected clip's whole source take in the background and plays it.
    pub fn play_take(&mut self) {
        let (Some(config), Some(p), Some(&first)) = (
            self.config.clone(),
            self.current_primitive().cloned(),
            self.selected.first(),
        ) else {
            self.log
                .error("the whole take needs a database description and a selected clip");
            return;
        };
        let source = p.clips[first].source.clone();
        self.take_job = Some(Job::spawn("load the take", self.ctx.as_ref(), move |_| {
            let take = crate::database::load_source_take(
                &config,
                &p.name,
                std::path::Path::new(&source),
                &p.skeleton,
            )
            .map_err(|e| e.to_string())?;
            Ok(TakeView {
                source,
                take: Arc::new(take),
            })
        }));
    }

    /// Back from the whole take to the clips.
    pub fn close_take(&mut self) {
        self.take_view = None;
        if let Some(p) = self.current_primitive() {
            let (frames, fps) = (p.frames, p.fps());
            self.playback.set_frames(frames, fps);
        }
        self.invalidate();
    }

    /// The actors for the current selection, model and view settings.
    pub fn build_scene(&self) -> Scene {
        let Some(p) = self.current_primitive() else {
            return Scene::default();
        };
        let sk = &p.skeleton;
        let nj = sk.num_joints();
        let mut scene = Scene::for_skeleton(sk.clone(), p.frame_time);
        scene.path = self.walk.waypoints.clone();
        if let (true, Some(walk)) = (self.walk.show, &self.walk.result)
            && walk.take.skeleton.num_joints() == nj
        {
            scene.footprints = footprints(walk);
            scene.actors.push(Actor::from_take(
                &walk.take,
                format!("walk: {} steps", walk.steps.len()),
                egui::Color32::from_rgb(255, 200, 80),
            ));
            scene.finish();
            return scene;
        }
        if let Some(view) = &self.take_view {
            let name = std::path::Path::new(&view.source)
                .file_name()
                .map_or(view.source.clone(), |f| f.to_string_lossy().into_owned());
            scene.actors.push(Actor::from_take(
                &view.take,
                format!("{name} (whole take)"),
                ACTOR_COLORS[0],
            ));
            scene.finish();
            return scene;
        }
        if let Some(gallery) = self.view.gallery {
            self.gallery_actors(p, gallery, &mut scene);
        } else if self.view.compare == Compare::Methods {
            self.compare_row(p, &mut scene);
        } else {
            self.selection_actors(p, &mut scene);
        }
        debug_assert!(
            scene
                .actors
                .iter()
                .all(|a| a.positions.len() == a.frames * nj)
        );
        scene.finish_with_floor(Some(self.floor));
        scene
    }

    /// The selected clips, with their reconstructions overlaid or beside them, and the sample.
    fn selection_actors(&self, p: &Primitive, scene: &mut Scene) {
        let sk = &p.skeleton;
        let model = self.current_model();
        let side = DVec3::X * 0.6 * sk.height;
        for (n, &i) in self.selected.iter().take(50).enumerate() {
            let color = ACTOR_COLORS[n % ACTOR_COLORS.len()];
            let original =
                Actor::from_features(sk, p.clips[i].name.clone(), p.clip_features(i), color);
            scene.actors.push(original);
            if let (Some(model), true) = (&model, self.view.compare != Compare::Off) {
                let mut actor = reconstruction(
                    p,
                    i,
                    model,
                    format!("{} ({})", p.clips[i].name, model.reduction.label()),
                    egui::Color32::from_gray(230),
                    self.view.color_by_error,
                );
                if self.view.compare == Compare::SideBySide {
                    actor.offset = side;
                }
                scene.actors.push(actor);
            }
        }
        if self.view.show_sample
            && let (Some(model), Some(sample)) = (&model, &self.sampler.sample)
        {
            let color = egui::Color32::from_rgb(255, 90, 200);
            let mut actor = if self.sampler.foot_lock {
                Actor::from_take(
                    &model.foot_locked_take(sample),
                    "sample (feet locked)".into(),
                    color,
                )
            } else {
                Actor::from_features(sk, "sample".into(), &sample.features, color)
            };
            // Beside the clips (and their reconstructions when side by side).
            let slots = if self.view.compare == Compare::SideBySide {
                2.0
            } else {
                1.0
            };
            actor.offset = side * slots;
            scene.actors.push(actor);
        }
    }

    /// The models built for the current primitive at the current dims, in method order.
    pub fn models_at_dims(&self) -> Vec<std::sync::Arc<MotionModel>> {
        let mut keys: Vec<_> = self
            .models
            .keys()
            .filter(|k| k.primitive == self.primitive && k.dims == self.dims)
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

    /// Compare scalings: the first selected clip, then its reconstruction by every method
    /// built at the current dims, side by side, each labelled with its mean joint error.
    fn compare_row(&self, p: &Primitive, scene: &mut Scene) {
        let sk = &p.skeleton;
        let Some(&i) = self.selected.first() else {
            return;
        };
        let spacing = DVec3::X * 0.9 * sk.height;
        scene.title = Some(format!(
            "{}: original and every method at {} dims",
            p.clips[i].name, self.dims
        ));
        let mut original =
            Actor::from_features(sk, "original".into(), p.clip_features(i), ACTOR_COLORS[0]);
        original.floating_label = true;
        original.pick = Some(Pick::Clip(i));
        scene.actors.push(original);
        for model in self.models_at_dims() {
            let method = model.reduction.method();
            let mut actor = reconstruction(
                p,
                i,
                &model,
                model.reduction.label().to_string(),
                method_color(method),
                self.view.color_by_error,
            );
            actor.offset = spacing * scene.actors.len() as f64;
            actor.floating_label = true;
            actor.pick = Some(Pick::Clip(i));
            scene.actors.push(actor);
        }
    }

    /// The clips a gallery shows (clip indices), for clip and cluster galleries.
    pub fn gallery_clips(&self, gallery: Gallery) -> Vec<usize> {
        let Some(p) = self.current_primitive() else {
            return Vec::new();
        };
        let filter = self.filter.to_lowercase();
        let matches =
            |i: &usize| filter.is_empty() || p.clips[*i].name.to_lowercase().contains(&filter);
        match gallery.source {
            GallerySource::Samples => Vec::new(),
            GallerySource::Clips => (0..p.num_clips())
                .filter(matches)
                .take(gallery.count)
                .collect(),
            GallerySource::Cluster(k) => self
                .latent
                .get(&(self.primitive, self.dims))
                .map(|r| {
                    (0..p.num_clips())
                        .filter(|&i| r.labels.get(i) == Some(&k))
                        .take(gallery.count)
                        .collect()
                })
                .unwrap_or_default(),
        }
    }

    /// A grid of clips or samples on the ground, all playing in sync.
    fn gallery_actors(&self, p: &Primitive, gallery: Gallery, scene: &mut Scene) {
        use rand::SeedableRng as _;
        let sk = &p.skeleton;
        let mut actors = Vec::new();
        match gallery.source {
            GallerySource::Samples => {
                let Some(model) = self.current_model() else {
                    return;
                };
                for n in 0..gallery.count {
                    let seed = gallery.seed.wrapping_add(n as u64);
                    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
                    let clip = model.sample(&mut rng, self.sampler.component);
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
                for (n, i) in self.gallery_clips(gallery).into_iter().enumerate() {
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
        let (ga, gb) = crate::app::viewport::batch::ground_axes(sk.up.vector());
        let spacing = 0.9 * sk.height;
        let centre = (columns as f64 - 1.0) / 2.0;
        let rows = actors.len().div_ceil(columns);
        let row_centre = (rows as f64 - 1.0) / 2.0;
        for (n, a) in actors.iter_mut().enumerate() {
            let (col, row) = ((n % columns) as f64, (n / columns) as f64);
            a.offset = ga * (col - centre) * spacing + gb * (row_centre - row) * spacing;
            let selected = match a.pick {
                Some(Pick::Clip(i)) => self.selected.contains(&i),
                _ => false,
            };
            if selected {
                a.color = egui::Color32::WHITE;
            }
        }
        scene.actors = actors;
    }
}

/// The pinned ground position of each locked contact of a walk (mean ankle position over the
/// run, on the floor).
fn footprints(walk: &crate::stats::Walk) -> Vec<DVec3> {
    let sk = &walk.take.skeleton;
    let up = sk.up.vector();
    let mut out = Vec::new();
    for side in [crate::motion::Side::Left, crate::motion::Side::Right] {
        let Some(foot) = crate::motion::find_foot(sk, side) else {
            continue;
        };
        let track = &crate::analysis::joint_tracks(&walk.take, &[foot])[0];
        let floor = track
            .iter()
            .map(|p| p.dot(up))
            .fold(f64::INFINITY, f64::min);
        let mut f = 0;
        while f < walk.stance.len() {
            if walk.stance[f] != Some(side) {
                f += 1;
                continue;
            }
            let start = f;
            while f < walk.stance.len() && walk.stance[f] == Some(side) {
                f += 1;
            }
            let mid = track[(start + f) / 2];
            out.push(mid - up * (mid.dot(up) - floor));
        }
    }
    out
}
