//! Headless renders of the explorer through wgpu (lavapipe on CI).
//!
//! `cargo test --test screenshots` checks that the wgpu viewport really draws skeletons.
//! `UPDATE_SCREENSHOTS=1 cargo test --test screenshots -- --ignored` re-renders the committed
//! `screenshots/*.png` on the Bandai captures in `../shared` (about a minute).

mod common;

use std::path::PathBuf;
use std::time::Duration;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use motion_atlas::app::panels::model::ModelView;
use motion_atlas::app::{Command, Compare, DataSource, MotionAtlasApp, Tab};
use motion_atlas::reduce::Method;

fn harness(source: DataSource) -> Harness<'static, MotionAtlasApp> {
    Harness::builder()
        .with_size([1440.0, 900.0])
        .wgpu()
        .build_eframe(move |cc| MotionAtlasApp::new(cc, source))
}

fn step_until(
    h: &mut Harness<'_, MotionAtlasApp>,
    what: &str,
    done: impl Fn(&MotionAtlasApp) -> bool,
) {
    for _ in 0..60_000 {
        h.step();
        if done(h.state()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("timed out waiting for {what}");
}

/// Where the screenshots go: `screenshots/` with `UPDATE_SCREENSHOTS` set, else a folder
/// under the target directory (created).
fn screenshot_dir() -> PathBuf {
    let out = if std::env::var_os("UPDATE_SCREENSHOTS").is_some() {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("screenshots")
    } else {
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("screenshots")
    };
    std::fs::create_dir_all(&out).unwrap();
    out
}

/// Lets the frame settle (a few steps), then renders it to `path`.
fn save(h: &mut Harness<'static, MotionAtlasApp>, path: &std::path::Path) {
    for _ in 0..10 {
        h.step();
    }
    h.render().unwrap().save(path).unwrap();
}

/// Pixels of the viewport area that differ from its background.
fn drawn_pixels(image: &image::RgbaImage, rect: egui::Rect) -> usize {
    let bg = [24u8, 26, 30];
    let mut n = 0;
    for y in rect.top() as u32 + 30..rect.bottom() as u32 - 30 {
        for x in rect.left() as u32 + 10..rect.right() as u32 - 10 {
            let p = image.get_pixel(x, y);
            if (0..3).any(|c| p[c].abs_diff(bg[c]) > 40) {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn wgpu_viewport_draws_the_skeleton() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("shot-demo");
    let toml = motion_atlas::demo::write_demo_database(&dir).unwrap();
    let mut h = harness(DataSource::Database(toml));
    step_until(&mut h, "the demo", |a| a.state.data().db().is_some());
    assert!(
        h.state().viewport.wgpu,
        "the app must use the wgpu line pipeline here"
    );
    h.state_mut().state.playback_mut().playing = false;
    h.state_mut().state.settle();
    h.step();
    h.step();
    let rect = h
        .state()
        .viewport
        .last_rect
        .expect("the viewport was laid out");
    let with = drawn_pixels(&h.render().unwrap(), rect);
    // Hide the skeleton: the grid alone draws far fewer bright pixels.
    h.state_mut().state.apply(Command::SelectClips(Vec::new()));
    h.state_mut().state.settle();
    h.step();
    h.step();
    let without = drawn_pixels(&h.render().unwrap(), rect);
    assert!(
        with > without + 200,
        "skeleton pixels: {with} with, {without} without"
    );
}

#[test]
#[ignore = "renders screenshots/ on ../shared data; run with UPDATE_SCREENSHOTS=1"]
fn render_screenshots() {
    let Some(_) = common::shared_dir() else {
        panic!("the screenshots need ../shared");
    };
    let out = screenshot_dir();
    let db = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-walk.toml");
    let mut h = harness(DataSource::Database(db));
    step_until(&mut h, "the Bandai walks", |a| {
        a.state.data().db().is_some()
    });
    {
        let s = &mut h.state_mut().state;
        s.apply_all([
            Command::SetMethod(Method::Sfpca),
            Command::SetDims(5),
            Command::SetCurvesMaxDims(10),
            Command::SelectClips(vec![40]),
            Command::SetCompare(Compare::Overlay),
            Command::SetShowSample(false),
        ]);
    }
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the SFPCA model", |a| !a.state.models().is_empty());
    h.get_by_label("Compute error curves").click();
    step_until(&mut h, "the error curves", |a| {
        a.state.models().has_curves()
    });
    h.state_mut().state.playback_mut().playing = false;
    h.state_mut().state.playback_mut().time = 6.0;
    h.state_mut().viewport.camera = None;
    h.state_mut().state.settle();
    save(&mut h, &out.join("model-reconstruction.png"));

    // Compare scalings: one walk step and its reconstruction by every method at 5 dims.
    for method in [Method::Fpca, Method::Nfpca, Method::Gplvm] {
        h.state_mut().state.apply(Command::SetMethod(method));
        h.step();
        h.get_by_label("Build").click();
        step_until(&mut h, "another model", |a| {
            a.state.models().keys().any(|k| k.method == method)
        });
    }
    {
        let s = &mut h.state_mut().state;
        s.apply_all([
            Command::SetMethod(Method::Sfpca),
            Command::SelectClips(vec![40]),
            Command::SetCompare(Compare::Methods),
        ]);
        s.settle();
    }
    h.step();
    {
        let app = h.state_mut();
        let scene = app.state.scene().shown().clone();
        let fraction = app.state.playback().fraction();
        if let Some(c) = &mut app.viewport.camera {
            c.preset(motion_atlas::app::viewport::camera::CameraPreset::Front);
            c.pitch = 0.3;
        }
        app.viewport.frame_all(&scene, fraction, false);
    }
    save(&mut h, &out.join("compare-scalings.png"));
    {
        let s = &mut h.state_mut().state;
        s.apply_all([
            Command::SelectClips(vec![0, 40, 120]),
            Command::SetCompare(Compare::SideBySide),
            Command::SetShowSample(true),
        ]);
    }
    h.state_mut().viewport.camera = None;

    // The researcher's view: SFPCA weights beside the normalization weights.
    h.state_mut().model_panel.view = ModelView::Weights;
    for _ in 0..5 {
        h.step();
    }
    h.render()
        .unwrap()
        .save(out.join("model-weights.png"))
        .unwrap();
    h.state_mut().model_panel.view = ModelView::Curves;

    h.state_mut().tab = Tab::Latent;
    h.step();
    h.get_by_label("Compute latent maps").click();
    step_until(&mut h, "the latent maps", |a| !a.state.latent().is_empty());
    for _ in 0..20 {
        h.step();
    }
    h.render()
        .unwrap()
        .save(out.join("latent-maps.png"))
        .unwrap();

    {
        let s = &mut h.state_mut().state;
        s.apply_all([
            Command::SetCompare(Compare::Off),
            Command::SelectClips(vec![3]),
            Command::SetSeed(4),
        ]);
    }
    h.state_mut().tab = Tab::Sampling;
    h.step();
    h.get_by_label("Random sample").click();
    save(&mut h, &out.join("sampling.png"));

    // A gallery of 16 SFPCA samples playing in sync, with trails.
    {
        let s = &mut h.state_mut().state;
        let mut draw = s.view().draw;
        draw.trails = true;
        s.apply_all([
            Command::ShowGallery {
                source: motion_atlas::app::GallerySource::Samples,
                count: 16,
            },
            Command::SetDrawOptions(draw),
        ]);
        s.settle();
    }
    h.step();
    {
        let app = h.state_mut();
        let scene = app.state.scene().shown().clone();
        let fraction = app.state.playback().fraction();
        app.viewport.frame_all(&scene, fraction, false);
    }
    save(&mut h, &out.join("gallery.png"));
    {
        let s = &mut h.state_mut().state;
        let mut draw = s.view().draw;
        draw.trails = false;
        s.apply_all([Command::HideGallery, Command::SetDrawOptions(draw)]);
    }
    h.state_mut().viewport.camera = None;

    // A walk along three waypoints with a gentle turn (these are straight walks), with its
    // path and footprints.
    {
        h.state_mut().state.apply(Command::SetWaypoints(vec![
            glam::DVec3::ZERO,
            glam::DVec3::new(0.0, 0.0, 300.0),
            glam::DVec3::new(90.0, 0.0, 520.0),
        ]));
    }
    h.state_mut().tab = Tab::Scene;
    h.step();
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the walk", |a| a.state.walk().result().is_some());
    h.state_mut().viewport.camera = None;
    {
        let s = &mut h.state_mut().state;
        s.playback_mut().playing = false;
        s.playback_mut().time = 0.55 * s.playback().last_frame();
        s.apply(Command::SetFollowRoot(true));
        s.settle();
    }
    save(&mut h, &out.join("walk.png"));
}

/// The Scene tab on the built-in demo: a walk with two turns, then a reach and a stand.
#[test]
#[ignore = "renders screenshots/scene.png; run with UPDATE_SCREENSHOTS=1"]
fn render_scene_screenshot() {
    let out = screenshot_dir();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("shot-scene-demo");
    let toml = motion_atlas::demo::write_demo_database(&dir).unwrap();
    let mut h = harness(DataSource::Database(toml));
    step_until(&mut h, "the demo", |a| a.state.data().db().is_some());
    {
        let s = &mut h.state_mut().state;
        s.apply_all([
            Command::SetMethod(Method::Sfpca),
            Command::SetDims(10),
            Command::SetWaypoints(vec![
                glam::DVec3::ZERO,
                glam::DVec3::new(0.0, 0.0, 200.0),
                glam::DVec3::new(200.0, 0.0, 200.0),
                glam::DVec3::new(200.0, 0.0, 400.0),
            ]),
            Command::AddReach,
            Command::AddStand,
            Command::SetPathMode(true),
        ]);
    }
    h.state_mut().tab = Tab::Scene;
    h.step();
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the scene", |a| {
        a.state.walk().result().is_some() && a.state.walk().running().is_none()
    });
    h.state_mut().viewport.camera = None;
    {
        let s = &mut h.state_mut().state;
        s.playback_mut().playing = false;
        s.playback_mut().time = 0.8 * s.playback().last_frame();
        s.settle();
    }
    save(&mut h, &out.join("scene.png"));
}

/// The demo's walk shown on an animator's character (the iClone `CC_Base_` rig of the shared
/// captures), loaded with File → Character….
#[test]
#[ignore = "renders screenshots/character.png; run with UPDATE_SCREENSHOTS=1"]
fn render_character_screenshot() {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/mocap");
    let rig = shared.join("cmu-iclone/002_01.bvh");
    assert!(rig.exists(), "the screenshots need ../shared");
    walk_on_character_screenshot(rig, "shot-character-demo", "character.png");
}

/// The demo's scene walk on a glTF character with its skinned mesh (the Unity-named A-pose
/// test character of `tests/common/characters.rs`, authored in cm under a 0.01-scaled
/// armature), loaded with File → Character….
#[test]
#[ignore = "renders screenshots/character-mesh.png; run with UPDATE_SCREENSHOTS=1"]
fn render_character_mesh_screenshot() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("shot-character-mesh");
    std::fs::create_dir_all(&dir).unwrap();
    let (_, unity) = common::characters::characters().remove(3);
    let rig = dir.join("unity.glb");
    common::characters::write_rig(&unity, &rig, false);
    walk_on_character_screenshot(rig, "shot-character-mesh", "character-mesh.png");
}

/// The demo (SFPCA, 10 dims) with `rig` loaded as the character, a scene walked with two
/// turns and shown on it, paused near its middle, saved as `name`.
fn walk_on_character_screenshot(rig: PathBuf, work: &str, name: &str) {
    let out = screenshot_dir();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(work);
    let toml = motion_atlas::demo::write_demo_database(&dir.join("demo")).unwrap();
    let mut h = harness(DataSource::Database(toml));
    step_until(&mut h, "the demo", |a| a.state.data().db().is_some());
    {
        let s = &mut h.state_mut().state;
        s.apply_all([
            Command::SetMethod(Method::Sfpca),
            Command::SetDims(10),
            Command::LoadCharacter(rig),
            Command::SetWaypoints(vec![
                glam::DVec3::ZERO,
                glam::DVec3::new(0.0, 0.0, 250.0),
                glam::DVec3::new(150.0, 0.0, 400.0),
            ]),
        ]);
    }
    step_until(&mut h, "the character", |a| {
        a.state.files().character().is_some()
    });
    h.state_mut().tab = Tab::Scene;
    h.step();
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the walk on the character", |a| {
        a.state.walk().running().is_none()
            && !a.state.scene().pending()
            && a.state.scene().shown().actors.first().is_some_and(|x| {
                x.label.starts_with("walk") && x.label.ends_with("on the character")
            })
    });
    h.state_mut().viewport.camera = None;
    {
        let s = &mut h.state_mut().state;
        s.playback_mut().playing = false;
        s.playback_mut().time = 0.45 * s.playback().last_frame();
        s.settle();
    }
    save(&mut h, &out.join(name));
}
