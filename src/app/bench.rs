//! CPU time per frame of the whole UI (panels + viewport) with many animated skeletons,
//! headless: egui's pass and tessellation, without a GPU.

use std::sync::Arc;
use std::time::Instant;

use super::{AppError, AppState, Command, Compare, DataSource, GallerySource, MotionAtlasApp};
use crate::progress::NoProgress;
use crate::reduce::Method;
use crate::stats::{ModelParams, MotionModel};

/// Frame-time figures in milliseconds.
#[derive(Clone, Debug)]
pub struct FrameTimes {
    pub skeletons: usize,
    pub frames: usize,
    pub mean_ms: f64,
    pub p95_ms: f64,
    pub max_ms: f64,
    /// What the viewport sent in the last frame: capsule instances (bones and joints),
    /// shadow instances, line vertices, and the draw calls they take.
    pub capsules: usize,
    pub shadows: usize,
    pub line_vertices: usize,
    /// Vertices of the skinned character meshes drawn.
    pub skinned_vertices: usize,
    pub draw_calls: usize,
    /// CPU time of the UI thread per frame (Linux: from `/proc/thread-self/schedstat`).
    pub cpu_mean_ms: Option<f64>,
    /// With a background t-SNE: whether it was still running at the last frame.
    pub tsne_running_to_the_end: Option<bool>,
}

/// CPU time this thread has used, when the system reports it.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// What the benchmark shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// N selected clips.
    Clips(usize),
    /// N selected clips, each with its reconstruction overlaid.
    ClipsAndReconstructions(usize),
    /// A gallery of N samples.
    Gallery(usize),
    /// The demo's first walk take played on the built-in glTF character of N mesh vertices.
    Character(usize),
}

impl Layout {
    pub fn describe(&self) -> String {
        match self {
            Layout::Clips(_) => "clips".into(),
            Layout::ClipsAndReconstructions(_) => "clips + reconstructions".into(),
            Layout::Gallery(n) => format!("gallery of {n} samples"),
            Layout::Character(n) => {
                format!("a whole take on a skinned glTF character of {n} vertices")
            }
        }
    }
}

/// Runs `frames` UI frames of the demo's walk steps in `layout`, the viewport in wgpu mode
/// (its batch building is counted; the GPU upload and drawing are not). With
/// `during_tsne = Some(n)`, a t-SNE of `n` clustered points in 20 dims runs on a background
/// thread (the latent maps' job does the same work) and the frames are paced at 60 Hz.
pub fn frame_times(
    layout: Layout,
    frames: usize,
    during_tsne: Option<usize>,
) -> Result<FrameTimes, AppError> {
    let toml = crate::demo::write_demo_database(&crate::demo::default_demo_dir())
        .map_err(AppError::Demo)?;
    let config = crate::database::DatabaseConfig::from_path(&toml)?;
    let db = crate::database::build_database(&config, &NoProgress)?;
    let ctx = egui::Context::default();
    let mut state = state_with(&ctx, DataSource::Demo, config, db);
    state.apply(Command::SetMethod(Method::Fpca));
    state.apply(Command::SetDims(10));
    let p = state.current_primitive().ok_or("no primitive")?.clone();
    let model = MotionModel::build(&p, "demo", &ModelParams::new(Method::Fpca, 10), &NoProgress)?;
    state.insert_model(state.model_key(), model);
    let (clips, compare) = match layout {
        Layout::Clips(n) => (n, Compare::Off),
        Layout::ClipsAndReconstructions(n) => (n, Compare::Overlay),
        Layout::Gallery(_) | Layout::Character(_) => (1, Compare::Off),
    };
    state.apply(Command::SelectClips(
        (0..clips.min(p.num_clips())).collect(),
    ));
    state.apply(Command::SetCompare(compare));
    if let Layout::Gallery(n) = layout {
        state.apply(Command::ShowGallery {
            source: GallerySource::Samples,
            count: n,
        });
    }
    if let Layout::Character(vertices) = layout {
        let path = crate::demo::default_demo_dir().join(format!("character-{vertices}.glb"));
        crate::fsio::write_atomic(&path, &crate::demo::demo_character_glb(vertices))
            .map_err(|e| AppError::io(&path, e))?;
        state.apply(Command::LoadCharacter(path));
        let start = Instant::now();
        while state.files().character().is_none() {
            if start.elapsed().as_secs() > 60 {
                return Err("the demo character did not load".into());
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
            state.tick(0.0);
        }
        state.apply(Command::PlayTake);
    }
    let mut app = MotionAtlasApp::headless(state, true);
    app.state.settle();
    let background = during_tsne.map(|n| {
        std::thread::spawn(move || {
            let (x, _) = crate::analysis::clustered_points(n, 20, 11);
            crate::analysis::tsne(&x, n, 20, 30.0, 1000, 0).map(|_| ())
        })
    });
    let (times, cpu_mean_ms) = run_frames(&ctx, &mut app, frames, background.is_some(), |_, _| {});
    let tsne_running_to_the_end = background.map(|t| {
        let running = !t.is_finished();
        let _ = t.join();
        running
    });
    let skeletons = app.state.scene().shown().actors.len();
    Ok(summary(
        &app,
        skeletons,
        times,
        cpu_mean_ms,
        tsne_running_to_the_end,
    ))
}

/// Frame times on a database of the user's (a TOML description, loaded through the on-disk
/// cache as the app loads it) while the primitive changes every `switch_every` frames, paced
/// at 60 Hz: what a user browsing a large database sees. A switch only drops the view's
/// state; the clips are already in memory and the heavy work (models, t-SNE) runs in
/// background jobs, so no frame should wait for it. Returns the figures and the number of
/// primitives cycled through.
pub fn switching_frame_times(
    database: &std::path::Path,
    frames: usize,
    switch_every: usize,
) -> Result<(FrameTimes, usize), AppError> {
    let (config, db) = load_database(database)?;
    let primitives = db.primitives.len();
    let ctx = egui::Context::default();
    let state = state_with(
        &ctx,
        DataSource::Database(database.to_path_buf()),
        config,
        db,
    );
    let mut app = MotionAtlasApp::headless(state, true);
    let every = switch_every.max(1);
    let (times, cpu_mean_ms) = run_frames(&ctx, &mut app, frames, true, |app, f| {
        if f % every == 0 {
            app.state
                .apply(Command::SelectPrimitive((f / every) % primitives));
        }
    });
    let skeletons = app.state.scene().shown().actors.len();
    Ok((
        summary(&app, skeletons, times, cpu_mean_ms, None),
        primitives,
    ))
}

/// Frame times on a database of stance steps (e.g. `assets/bandai-walk.toml`) with a gallery
/// of `gallery` samples shown, while every `switch_every` frames the primitive changes and the
/// gallery alternates between `gallery` and a quarter of it, paced at 60 Hz. The models (FPCA,
/// 10 dims) are built before the frames are timed; what is timed is what a switch costs the
/// UI thread: the gallery's samples decoded and laid out for the new primitive.
pub fn gallery_switching_frame_times(
    database: &std::path::Path,
    frames: usize,
    switch_every: usize,
    gallery: usize,
) -> Result<(FrameTimes, usize), AppError> {
    let (config, db) = load_database(database)?;
    let primitives = db.primitives.len();
    let ctx = egui::Context::default();
    let db = Arc::new(db);
    let mut state = state_with(
        &ctx,
        DataSource::Database(database.to_path_buf()),
        config,
        (*db).clone(),
    );
    state.apply(Command::SetMethod(Method::Fpca));
    state.apply(Command::SetDims(10));
    for (i, p) in db.primitives.iter().enumerate() {
        let dims = 10.min(p.num_clips().saturating_sub(1)).max(1);
        let model = MotionModel::build(
            p,
            &db.name,
            &ModelParams::new(Method::Fpca, dims),
            &NoProgress,
        )
        .map_err(|e| AppError::from(e).within(p.name.clone()))?;
        let key = super::state::ModelKey {
            primitive: i,
            method: Method::Fpca,
            dims,
            sfpca_start: crate::reduce::SfpcaStart::Default,
        };
        state.insert_model(key, model);
    }
    state.apply(Command::ShowGallery {
        source: GallerySource::Samples,
        count: gallery,
    });
    let mut app = MotionAtlasApp::headless(state, true);
    let every = switch_every.max(1);
    let small = (gallery / 4).max(1);
    let (times, cpu_mean_ms) = run_frames(&ctx, &mut app, frames, true, |app, f| {
        if f % every == 0 {
            let switch = f / every;
            let s = &mut app.state;
            s.apply(Command::SelectPrimitive(switch % primitives));
            let count = if switch.is_multiple_of(2) {
                gallery
            } else {
                small
            };
            s.apply(Command::ShowGallery {
                source: GallerySource::Samples,
                count,
            });
        }
    });
    let skeletons = app.state.scene().shown().actors.len();
    Ok((
        summary(&app, skeletons, times, cpu_mean_ms, None),
        primitives,
    ))
}

/// A database description loaded through the on-disk cache, as the app loads it; an error
/// when it has no primitives.
fn load_database(
    database: &std::path::Path,
) -> Result<
    (
        crate::database::DatabaseConfig,
        crate::database::PreparedDatabase,
    ),
    AppError,
> {
    let config = crate::database::DatabaseConfig::from_path(database)?;
    let cache = crate::database::default_cache_dir();
    let (db, _) = crate::database::load_or_build(&config, Some(&cache), &NoProgress)?;
    if db.primitives.is_empty() {
        return Err(AppError::Refused(format!(
            "{}: no primitives",
            database.display()
        )));
    }
    Ok((config, db))
}

/// A state showing `db` (as a finished load would leave it), its first primitive selected.
fn state_with(
    ctx: &egui::Context,
    source: DataSource,
    config: crate::database::DatabaseConfig,
    db: crate::database::PreparedDatabase,
) -> AppState {
    let mut state = AppState::new(Some(ctx.clone()));
    state.show_loaded(source, config, db);
    state
}

/// Runs `frames` UI frames (after 10 unmeasured ones) at 1440 × 900, calling `before` ahead of
/// each with the app and the frame's index; paced at 60 Hz when `paced`. Returns the frames'
/// wall times in ms and the UI thread's mean CPU time per frame.
fn run_frames(
    ctx: &egui::Context,
    app: &mut MotionAtlasApp,
    frames: usize,
    paced: bool,
    mut before: impl FnMut(&mut MotionAtlasApp, usize),
) -> (Vec<f64>, Option<f64>) {
    let mut times = Vec::with_capacity(frames);
    let mut cpu_start = None;
    let mut input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1440.0, 900.0),
        )),
        ..Default::default()
    };
    for f in 0..frames + 10 {
        if f == 10 {
            cpu_start = thread_cpu_seconds();
        }
        input.time = Some(f as f64 / 60.0);
        let started = Instant::now();
        before(app, f);
        let mut output = ctx.run_ui(input.take(), |ui| app.draw(ui));
        let _ = ctx.tessellate(output.shapes, output.pixels_per_point);
        // No GPU here: the font atlas's uploads are dropped on purpose.
        output.textures_delta.clear();
        let elapsed = started.elapsed();
        if f >= 10 {
            times.push(elapsed.as_secs_f64() * 1e3);
        }
        if paced {
            std::thread::sleep(
                std::time::Duration::from_secs_f64(1.0 / 60.0).saturating_sub(elapsed),
            );
        }
        input.screen_rect = Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1440.0, 900.0),
        ));
    }
    let cpu_mean_ms = cpu_start
        .zip(thread_cpu_seconds())
        .map(|(a, b)| (b - a) * 1e3 / frames.max(1) as f64);
    (times, cpu_mean_ms)
}

/// The figures of a run.
fn summary(
    app: &MotionAtlasApp,
    skeletons: usize,
    mut times: Vec<f64>,
    cpu_mean_ms: Option<f64>,
    tsne_running_to_the_end: Option<bool>,
) -> FrameTimes {
    times.sort_by(f64::total_cmp);
    FrameTimes {
        skeletons,
        frames: times.len(),
        mean_ms: times.iter().sum::<f64>() / times.len().max(1) as f64,
        p95_ms: times
            .get((times.len() * 95 / 100).min(times.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0),
        max_ms: times.last().copied().unwrap_or(0.0),
        capsules: app.viewport.batch().capsules.len(),
        shadows: app.viewport.batch().blobs.len(),
        line_vertices: app.viewport.vertex_count(),
        skinned_vertices: app
            .viewport
            .batch()
            .skins
            .iter()
            .map(|s| s.mesh.positions.len())
            .sum(),
        draw_calls: app.viewport.batch().draw_calls().len(),
        cpu_mean_ms,
        tsne_running_to_the_end,
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_missing_or_broken_database_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nowhere.toml");
        let e = super::switching_frame_times(&missing, 5, 2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("nowhere.toml"), "{e}");
        let broken = dir.path().join("broken.toml");
        std::fs::write(&broken, "name = [unclosed\n").unwrap();
        let e = super::switching_frame_times(&broken, 5, 2).unwrap_err();
        assert!(matches!(e, crate::app::AppError::Database(_)), "{e:?}");
        let e = e.to_string();
        assert!(e.contains("broken.toml") && e.contains("line 1"), "{e}");
    }
}
