//! The desktop explorer driven headless through egui_kittest: the demo database, a model
//! build, sampling sliders, the latent scatter, export, and a malformed file.

mod common;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use motion_atlas::app::{Command, DataSource, MotionAtlasApp};
use motion_atlas::reduce::{Method, MethodParams};

fn demo_toml() -> PathBuf {
    // One demo folder per test binary run; the generator is deterministic.
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gui-demo");
    motion_atlas::demo::write_demo_database(&dir).unwrap()
}

fn harness(source: DataSource) -> Harness<'static, MotionAtlasApp> {
    Harness::builder()
        .with_size([1440.0, 900.0])
        .build_eframe(move |cc| MotionAtlasApp::new(cc, source))
}

/// Steps frames (sleeping between them, as a real frame loop would) until `done` holds.
fn step_until(
    h: &mut Harness<'_, MotionAtlasApp>,
    what: &str,
    mut done: impl FnMut(&MotionAtlasApp) -> bool,
) -> usize {
    for frame in 0..6000 {
        h.step();
        if done(h.state()) {
            return frame;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!(
        "timed out waiting for {what}; log: {:?}",
        h.state().state.log().messages
    );
}

/// The demo loaded, FPCA at 4 dims chosen, the Walk tab open.
fn demo_on_the_walk_tab() -> Harness<'static, MotionAtlasApp> {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Fpca));
    h.state_mut().state.apply(Command::SetDims(4));
    h.get_by_label("Scene").click();
    h
}

fn click_at(h: &Harness<'_, MotionAtlasApp>, pos: egui::Pos2) {
    h.event(egui::Event::PointerMoved(pos));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
    }
}

#[test]
fn explorer_builds_samples_selects_exports_and_reports_bad_files() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    let clips = h.state().state.current_primitive().unwrap().num_clips();
    assert!(clips > 50, "{clips} demo clips");

    // Build an FPCA model from the Model tab.
    h.state_mut().state.apply(Command::SetMethod(Method::Fpca));
    h.state_mut().state.apply(Command::SetDims(6));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the model", |a| !a.state.models().is_empty());
    assert!(h.state().state.current_model().is_some());

    // Sampling: moving a slider changes the sample.
    h.get_by_label("Sampling").click();
    h.step();
    h.step();
    let before = h
        .state()
        .state
        .sampling()
        .sample()
        .cloned()
        .expect("a sample at the mean");
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "latent 1")
        .set_value_accesskit(2.0);
    h.step();
    h.step();
    let after = h.state().state.sampling().sample().cloned().unwrap();
    assert!((h.state().state.sampling().units()[0] - 2.0).abs() < 1e-9);
    assert_ne!(
        before.features, after.features,
        "the slider must change the sample"
    );

    // Ctrl-click in the viewport moves the constraint target there.
    let before_target = h.state().state.sampling().constraint().target;
    let rect = h.state().viewport.last_rect.unwrap();
    let at = rect.center() + egui::vec2(rect.width() * 0.2, -rect.height() * 0.2);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::COMMAND));
    h.event(egui::Event::PointerMoved(at));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::COMMAND,
        });
    }
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.step();
    h.step();
    let target = h.state().state.sampling().constraint().target;
    assert_ne!(target, before_target, "ctrl-click must move the target");
    assert!(target.iter().all(|v| v.is_finite()));

    // Export the sample into a temporary folder and read it back.
    let out = tempfile::tempdir().unwrap();
    h.state_mut()
        .state
        .apply(Command::SetExportDir(out.path().display().to_string()));
    h.step();
    h.get_by_label("Export sample to folder").click();
    h.step();
    // The export runs as a background job: the UI keeps drawing until it is done.
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    let files: Vec<PathBuf> = std::fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let bvh = motion_atlas::bvh::Bvh::parse(&std::fs::read(&files[0]).unwrap()).unwrap();
    let take = motion_atlas::motion::Take::from_bvh(&bvh).unwrap();
    assert_eq!(take.num_frames(), after.num_frames);
    assert_eq!(take.skeleton.num_joints(), 21);

    // Latent maps: clicking a point selects its clip.
    h.get_by_label("Latent").click();
    h.step();
    h.get_by_label("Compute latent maps").click();
    step_until(&mut h, "the latent maps", |a| !a.state.latent().is_empty());
    // Let the plots settle their bounds.
    for _ in 0..20 {
        h.step();
    }
    // The most isolated point of the first map (so the click is unambiguous).
    let points: Vec<(usize, egui::Pos2)> = h
        .state()
        .scatter
        .points
        .iter()
        .filter(|(m, _, _)| *m == 0)
        .map(|(_, c, p)| (*c, *p))
        .collect();
    assert_eq!(points.len(), clips);
    let isolation = |i: usize| {
        points
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, q)| q.1.distance(points[i].1))
            .fold(f32::INFINITY, f32::min)
    };
    let best = (0..points.len())
        .filter(|&i| !h.state().state.data().selected().contains(&points[i].0))
        .max_by(|&a, &b| isolation(a).total_cmp(&isolation(b)))
        .unwrap();
    let (clip, pos) = points[best];
    let rect = h.state().scatter.rects[0];
    assert!(rect.contains(pos), "{pos:?} outside the plot {rect:?}");
    click_at(&h, pos);
    h.step();
    h.step();
    let selected: Vec<usize> = h.state().state.data().selected().iter().copied().collect();
    assert_eq!(
        selected,
        vec![clip],
        "clicking the point must select clip {clip}"
    );

    // A malformed BVH: the error names the file and the line, in the log on screen.
    let bad = out.path().join("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n").unwrap();
    h.state_mut()
        .state
        .apply(Command::Open(DataSource::Files(vec![bad.clone()])));
    step_until(&mut h, "the error", |a| a.state.data().loading().is_none());
    let error = h
        .state()
        .state
        .log()
        .messages
        .iter()
        .rev()
        .find(|m| m.level == motion_atlas::app::log::Level::Error)
        .expect("an error message")
        .text
        .clone();
    assert!(
        error.contains("broken.bvh:5:1") && error.contains("OFFSET"),
        "{error}"
    );
    h.step();
    let _ = h
        .get_all_by_label_contains("broken.bvh")
        .next()
        .expect("the error is on screen");
    // The previous data stays loaded.
    assert_eq!(
        h.state().state.current_primitive().unwrap().num_clips(),
        clips
    );
}

#[test]
fn ui_keeps_drawing_while_sfpca_builds() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(12));
    h.step();
    h.get_by_label("Build").click();
    h.step();
    assert!(
        h.state().state.models().building().is_some(),
        "the build runs as a job"
    );
    let mut frames_during = 0;
    let mut iterations_seen = std::collections::BTreeSet::new();
    while h.state().state.models().building().is_some() {
        h.step();
        frames_during += 1;
        if let Some((_, job)) = h.state().state.models().building()
            && let Some((it, _)) = job.progress.optimizer()
        {
            iterations_seen.insert(it);
        }
        std::thread::sleep(Duration::from_millis(5));
        assert!(frames_during < 200_000, "the build never finished");
    }
    assert!(
        !h.state().state.models().is_empty(),
        "{:?}",
        h.state().state.log().messages
    );
    // Frames kept coming while the optimizer ran, and they showed its progress live.
    assert!(
        frames_during >= 5,
        "only {frames_during} frames during the build"
    );
    assert!(
        iterations_seen.len() >= 2,
        "the UI saw SFPCA iterations {iterations_seen:?}"
    );
    assert!(h.state().state.frames().during_jobs as usize >= frames_during);
}

#[test]
fn playback_keys_move_the_playhead() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.key_press(egui::Key::Space);
    h.step();
    let playing = h.state().state.playback().playing;
    h.key_press(egui::Key::End);
    h.step();
    let end = h.state().state.playback().last_frame();
    assert_eq!(h.state().state.playback().time, end);
    h.key_press(egui::Key::ArrowLeft);
    h.step();
    assert_eq!(h.state().state.playback().time, end - 1.0);
    h.key_press(egui::Key::Home);
    h.step();
    assert_eq!(h.state().state.playback().time, 0.0);
    assert!(!playing, "space pauses the initially playing clip");
}

#[test]
fn cancel_stops_an_sfpca_build() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(15));
    h.step();
    h.get_by_label("Build").click();
    h.step();
    h.step();
    assert!(h.state().state.models().building().is_some());
    h.get_by_label("Cancel").click();
    step_until(&mut h, "the cancelled job to end", |a| {
        a.state.models().building().is_none()
    });
    assert!(
        h.state().state.models().is_empty(),
        "a cancelled build must not leave a model"
    );
    let last = h.state().state.log().last().unwrap();
    assert!(last.text.contains("cancelled"), "{}", last.text);
}

#[test]
fn the_both_starts_switch_builds_a_separate_sfpca_model() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(3));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the one-start model", |a| {
        a.state.models().len() == 1
    });
    let single = h
        .state()
        .state
        .current_model()
        .expect("the one-start model");
    h.get_by_label("SFPCA from both starts").click();
    h.step();
    assert!(h.state().state.models().sfpca_both_starts());
    assert!(
        h.state().state.current_model().is_none(),
        "the switch is part of the model's settings"
    );
    h.get_by_label("Build").click();
    step_until(&mut h, "the both-starts model", |a| {
        a.state.models().len() == 2
    });
    let both = h
        .state()
        .state
        .current_model()
        .expect("the both-starts model");
    let sfpca = |m: &motion_atlas::stats::MotionModel| match &m.params.reduction.method {
        MethodParams::Sfpca(p) => p.both_starts,
        other => panic!("not SFPCA: {other:?}"),
    };
    assert!(!sfpca(&single) && sfpca(&both));
    let (r1, r2) = (single.sfpca_report().unwrap(), both.sfpca_report().unwrap());
    assert!(
        r2.iterations > r1.iterations,
        "{} vs {}",
        r2.iterations,
        r1.iterations
    );
    assert!(
        r2.objective <= r1.objective,
        "{} vs {}",
        r2.objective,
        r1.objective
    );
    // Other methods ignore the switch.
    h.state_mut().state.apply(Command::SetMethod(Method::Fpca));
    assert!(!h.state().state.model_key().sfpca_both_starts);
}

#[test]
fn researcher_views_show_weights_variance_and_mixture() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(4));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the SFPCA model", |a| !a.state.models().is_empty());
    let key = h.state().state.model_key();
    let model = h.state().state.current_model().unwrap();
    let insight = h.state().state.models().insight(&key).unwrap().clone();
    // The model panel says which weights the model uses: the eq. 7 optimum.
    h.step();
    h.get_by_label_contains("weights: optimum");
    // Weights: the SFPCA weights beside the normalization weights, one per feature.
    assert_eq!(
        insight.normalization_weights.len(),
        model.reduction.weights().unwrap().len()
    );
    h.get_by_label("Weights").click();
    h.step();
    h.get_by_label_contains("SFPCA weights: optimum");
    // Explained variance of every method at the model's dims, SFPCA's from the model.
    let methods: Vec<Method> = insight.explained.iter().map(|(m, _)| *m).collect();
    assert_eq!(
        methods,
        vec![Method::Fpca, Method::Nfpca, Method::Sfpca, Method::Pca]
    );
    for (m, ratios) in &insight.explained {
        assert_eq!(ratios.len(), 4, "{m:?}");
        assert!(ratios.windows(2).all(|w| w[0] >= w[1]), "{m:?} {ratios:?}");
        assert!(ratios.iter().sum::<f64>() < 1.0 + 1e-9);
    }
    h.get_by_label("Explained variance").click();
    h.step();
    assert_eq!(h.query_all_by_label_contains("% in 4 dims").count(), 4);
    // Mixture: the BIC / AIC table with the chosen count marked.
    h.get_by_label("Mixture").click();
    h.step();
    h.get_by_label(&format!("{} (chosen)", model.gmm.components()));
}

#[test]
fn path_mode_clicks_place_waypoints_and_a_walk_is_synthesized() {
    let mut h = demo_on_the_walk_tab();
    h.step();
    h.get_by_label("Path mode").click();
    h.step();
    assert!(h.state().state.walk().path_mode());
    h.step();
    // Click three ground points around the viewport's centre: three waypoints on the floor
    // (the visible ground, at the data's floor height).
    let rect = h
        .state()
        .viewport
        .last_rect
        .expect("the viewport was laid out");
    let c = rect.center();
    for dx in [-120.0, 0.0, 120.0] {
        click_at(&h, c + egui::vec2(dx, 60.0 - dx.abs() * 0.3));
        h.step();
        h.step();
    }
    let up = glam::DVec3::Y;
    let waypoints = h.state().state.walk().waypoints().to_vec();
    let floor = h.state().state.scene().shown().floor;
    assert_eq!(waypoints.len(), 3, "{waypoints:?}");
    assert!(
        waypoints.iter().all(|w| (w.dot(up) - floor).abs() < 1e-6),
        "on the ground at {floor}: {waypoints:?}"
    );
    // A right-click on a waypoint deletes it.
    let p = h.state().viewport.screen_of(waypoints[2]).unwrap();
    h.event(egui::Event::PointerMoved(p));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: p,
            button: egui::PointerButton::Secondary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
    }
    h.step();
    h.step();
    assert_eq!(h.state().state.walk().waypoints().len(), 2);
    // Make the path long enough to walk, then synthesize in the background.
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 300.0),
    ]));
    h.get_by_label("Synthesize scene").click();
    h.step();
    assert!(
        h.state().state.walk().running().is_some(),
        "the walk runs as a job"
    );
    step_until(&mut h, "the walk", |a| a.state.walk().running().is_none());
    let walk = h.state().state.walk().result().cloned().expect("a walk");
    assert!(walk.steps.len() >= 3, "{} steps", walk.steps.len());
    // It plays in the viewport with its footprints, on its own time axis.
    assert_eq!(h.state().state.playback().frames, walk.take.num_frames());
    step_until(&mut h, "the walk's scene", |a| !a.state.scene().pending());
    assert!(!h.state().state.scene().shown().footprints.is_empty());
    assert!(
        h.state().state.scene().shown().actors[0]
            .label
            .starts_with("walk")
    );
}

/// A solved walk follows a dragged waypoint: live re-solves arrive while the mouse is held,
/// and releasing it runs the full solve.
#[test]
fn dragging_a_waypoint_re_solves_the_walk_before_the_mouse_is_released() {
    let mut h = demo_on_the_walk_tab();
    h.step();
    h.get_by_label("Path mode").click();
    h.step();
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 300.0),
    ]));
    h.get_by_label("Synthesize scene").click();
    h.step();
    step_until(&mut h, "the walk", |a| a.state.walk().running().is_none());
    let first = h.state().state.walk().result().cloned().expect("a walk");
    let end = |w: &motion_atlas::stats::Walk| *w.take.root_translation.last().unwrap();
    step_until(&mut h, "the walk's scene", |a| !a.state.scene().pending());
    // The camera frames the new walk once; pick the waypoint in the framed view.
    for _ in 0..3 {
        h.step();
    }
    let p = h
        .state()
        .viewport
        .screen_of(glam::DVec3::new(0.0, 0.0, 300.0))
        .expect("the last waypoint is on screen");
    h.event(egui::Event::PointerMoved(p));
    h.event(egui::Event::PointerButton {
        pos: p,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    // Drag sideways over several frames, the button held.
    let mut changed_while_held = 0;
    let mut at = p;
    for _ in 0..60 {
        at += egui::vec2(3.0, 0.0);
        h.event(egui::Event::PointerMoved(at));
        h.step();
        std::thread::sleep(Duration::from_millis(15));
        let shown = h.state().state.walk().result().cloned().unwrap();
        if !Arc::ptr_eq(&shown, &first) && end(&shown).distance(end(&first)) > 1.0 {
            changed_while_held += 1;
        }
    }
    assert!(
        h.state().state.walk().waypoints()[1].x.abs() > 5.0,
        "the waypoint moved"
    );
    assert!(
        changed_while_held > 0,
        "no live walk arrived while the waypoint was dragged; log: {:?}",
        h.state().state.log().messages
    );
    h.event(egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.step();
    h.step();
    assert!(
        h.state().state.walk().running().is_some(),
        "releasing the mouse runs the full solve"
    );
    step_until(&mut h, "the full solve", |a| {
        a.state.walk().running().is_none()
    });
    let last = h.state().state.walk().result().cloned().unwrap();
    let target = h.state().state.walk().waypoints()[1];
    let miss = last
        .take
        .root_translation
        .iter()
        .map(|r| glam::DVec3::new(r.x - target.x, 0.0, r.z - target.z).length())
        .fold(f64::INFINITY, f64::min);
    assert!(
        miss < 10.0,
        "the full solve passes the moved waypoint at {miss} cm"
    );
}

/// The Scene tab: a walk, then a reach and a stand; ctrl-dragging the reach target re-solves
/// the scene live (the walk reused), and releasing runs the full solve.
#[test]
fn a_scene_with_a_reach_follows_its_dragged_target() {
    let mut h = demo_on_the_walk_tab();
    h.step();
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 300.0),
    ]));
    h.step();
    h.get_by_label("+ Reach").click();
    h.step();
    h.step();
    h.get_by_label("+ Stand").click();
    h.step();
    h.step();
    assert_eq!(
        h.state().state.walk().after().len(),
        2,
        "{:?}; log: {:?}",
        h.state().state.walk().after(),
        h.state().state.log().messages
    );
    let target = h
        .state()
        .state
        .walk()
        .reach_target()
        .expect("the new reach is selected");
    h.get_by_label("Synthesize scene").click();
    h.step();
    step_until(&mut h, "the scene", |a| a.state.walk().running().is_none());
    let first = h.state().state.walk().result().cloned().expect("a scene");
    let walk_frames = first.steps.last().unwrap().end_frame;
    assert!(
        first.take.num_frames() > walk_frames + 30,
        "the reach and the stand follow the walk"
    );
    // The camera frames the new scene once it is shown; take the marker in the framed view.
    step_until(&mut h, "the scene shown", |a| !a.state.scene().pending());
    for _ in 0..3 {
        h.step();
    }
    // Ctrl-drag the target marker upwards over several frames.
    let viewport = &h.state().viewport;
    let p = viewport.screen_of(target).expect("the target is in front");
    let rect = viewport.last_rect.expect("a drawn viewport");
    assert!(
        rect.contains(p),
        "the target at {p:?} is outside the viewport {rect:?}"
    );
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::COMMAND));
    h.event(egui::Event::PointerMoved(p));
    h.event(egui::Event::PointerButton {
        pos: p,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::COMMAND,
    });
    h.step();
    let mut changed_while_held = 0;
    let mut at = p;
    for _ in 0..40 {
        at += egui::vec2(0.0, -2.0);
        h.event(egui::Event::PointerMoved(at));
        h.step();
        std::thread::sleep(Duration::from_millis(15));
        let shown = h.state().state.walk().result().cloned().unwrap();
        if !Arc::ptr_eq(&shown, &first) {
            changed_while_held += 1;
        }
    }
    let moved = h.state().state.walk().reach_target().unwrap();
    assert!(
        moved.distance(target) > 1.0,
        "the target moved: {target} → {moved}"
    );
    assert!(
        changed_while_held > 0,
        "no live scene arrived while the target was dragged; log: {:?}",
        h.state().state.log().messages
    );
    h.event(egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::COMMAND,
    });
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    // Releasing the mouse runs the full solve (logged like the first one).
    let solves = |a: &MotionAtlasApp| {
        a.state
            .log()
            .messages
            .iter()
            .filter(|m| m.text.starts_with("walk: "))
            .count()
    };
    step_until(&mut h, "the full solve", |a| {
        solves(a) == 2 && a.state.walk().running().is_none()
    });
}

#[test]
fn file_operations_run_in_the_background_and_can_be_cancelled() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Fpca));
    h.state_mut().state.apply(Command::SetDims(4));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the model", |a| !a.state.models().is_empty());
    let out = tempfile::tempdir().unwrap();
    // 10,000 random samples: a job; the frame returns at once, and Cancel stops it.
    h.state_mut().state.apply(Command::SetSampleCount(10_000));
    h.state_mut()
        .state
        .apply(Command::ExportRandom(out.path().into()));
    assert!(
        h.state().state.files().running().is_some(),
        "the export is a job"
    );
    h.step();
    h.state_mut().state.apply(Command::CancelAll);
    step_until(&mut h, "the cancelled export", |a| {
        a.state.files().running().is_none()
    });
    let written = std::fs::read_dir(out.path()).unwrap().count();
    assert!(written < 10_000, "{written} files after cancelling");
    let last = h.state().state.log().last().unwrap().text.clone();
    assert!(last.contains("cancelled after"), "{last}");
    // Save and load a model file, both as jobs.
    let file = out.path().join("m.mamodel");
    h.state_mut().state.apply(Command::SaveModel(file.clone()));
    step_until(&mut h, "the save", |a| a.state.files().running().is_none());
    assert!(file.exists());
    let saved = h.state().state.current_model().unwrap();
    h.state_mut().state.apply(Command::SetDims(3));
    assert!(h.state().state.current_model().is_none());
    h.state_mut().state.apply(Command::LoadModel(file.clone()));
    assert!(h.state().state.files().running().is_some());
    step_until(&mut h, "the load", |a| a.state.files().running().is_none());
    // The file's model (a new copy, at its own dims) is the current model again.
    let loaded = h.state().state.current_model().expect("the loaded model");
    assert!(!std::sync::Arc::ptr_eq(&saved, &loaded));
    assert_eq!(
        loaded.spatial_dims(),
        4,
        "{:?}",
        h.state().state.log().messages
    );
}

#[test]
fn opened_files_cut_into_steps_give_both_stance_sides() {
    let toml = demo_toml();
    let files: Vec<PathBuf> = motion_atlas::fsio::find_bvh_files(toml.parent().unwrap())
        .into_iter()
        .filter(|p| p.to_string_lossy().contains("walk"))
        .take(3)
        .collect();
    assert!(!files.is_empty());
    let mut h = harness(DataSource::Files(files));
    step_until(&mut h, "the files", |a| a.state.data().db().is_some());
    h.state_mut()
        .state
        .apply(Command::SetRule(motion_atlas::database::Rule::Steps));
    step_until(&mut h, "the steps", |a| {
        a.state.data().loading().is_none()
            && a.state.data().db().is_some_and(|d| d.primitives.len() > 1)
    });
    let names: Vec<String> = h
        .state()
        .state
        .data()
        .db()
        .unwrap()
        .primitives
        .iter()
        .map(|p| p.name.clone())
        .collect();
    // The demo walks start and stop: cycle steps of both sides, start and end steps, standing.
    for expected in ["walk_leftStance", "walk_rightStance", "stand"] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing from {names:?}"
        );
    }
    assert!(
        names.iter().any(|n| n.starts_with("walkStart_")),
        "{names:?}"
    );
}

#[test]
fn an_opened_folder_of_two_skeletons_shows_both_groups_and_the_files_not_used() {
    let toml = demo_toml();
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("mixed");
    std::fs::create_dir_all(root.join("demo")).unwrap();
    std::fs::create_dir_all(root.join("other")).unwrap();
    for f in motion_atlas::fsio::find_bvh_files(toml.parent().unwrap())
        .into_iter()
        .filter(|p| p.to_string_lossy().contains("walk"))
        .take(2)
    {
        std::fs::copy(&f, root.join("demo").join(f.file_name().unwrap())).unwrap();
    }
    // A second skeleton: a two-joint rig.
    std::fs::write(
        root.join("other/tiny.bvh"),
        "HIERARCHY\nROOT Base\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Tip\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 5\nFrame Time: 0.033333\n0 0 0 0 0 0 0 0 0\n1 0 0 0 0 0 5 0 0\n2 0 0 0 0 0 10 0 0\n3 0 0 0 0 0 15 0 0\n4 0 0 0 0 0 20 0 0\n",
    )
    .unwrap();
    std::fs::write(
        root.join("broken.bvh"),
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n",
    )
    .unwrap();
    let mut h = harness(DataSource::Files(vec![root.clone()]));
    step_until(&mut h, "the folder", |a| {
        a.state.data().loading().is_none() && a.state.data().folder().is_some()
    });
    let folder = h.state().state.data().folder().cloned().unwrap();
    assert_eq!(
        folder.scan.groups.len(),
        2,
        "{:?}",
        h.state().state.log().messages
    );
    assert_eq!(folder.scan.unplaced.len(), 1);
    h.step();
    for g in &folder.scan.groups {
        let _ = h.get_by_label_contains(&format!("group {} ·", g.name));
    }
    let _ = h.get_by_label("1 file(s) not used");
    let _ = h.get_by_label_contains("other-clips");
}

#[test]
fn a_model_opened_without_its_database_is_browsable_sampled_and_exported() {
    use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
    use motion_atlas::stats::{ModelParams, MotionModel, save_model};
    let toml = demo_toml();
    let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
    let model = MotionModel::build(
        &db.primitives[2],
        &db.name,
        &ModelParams::new(Method::Fpca, 4),
        &NoProgress,
    )
    .unwrap();
    let out = tempfile::tempdir().unwrap();
    let file = out.path().join("reach.mamodel");
    save_model(&model, &file).unwrap();
    let mut h = harness(DataSource::Model(file.clone()));
    step_until(&mut h, "the model", |a| a.state.current_model().is_some());
    let state = &h.state().state;
    let p = state
        .current_primitive()
        .expect("a primitive made from the model");
    assert_eq!(p.name, model.name);
    assert_eq!(p.num_clips(), model.num_training_clips());
    assert!(model.mismatch(p).is_none());
    // Its clips are the model's reconstructions: equal to the database's reconstructions.
    let original = &db.primitives[2];
    let coefficients = original.clip_coefficients(1);
    let reconstructed = model.reduction.reconstruct(coefficients);
    let worst = reconstructed
        .iter()
        .zip(p.clip_coefficients(1))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "reconstruction differs by {worst}");
    // Sampling and export work on it.
    h.state_mut().state.apply(Command::RandomSample);
    h.step();
    assert!(h.state().state.sampling().sample().is_some());
    h.state_mut()
        .state
        .apply(Command::ExportSampleInto(out.path().into()));
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    let written: Vec<_> = std::fs::read_dir(out.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "bvh"))
        .collect();
    assert_eq!(written.len(), 1, "{:?}", h.state().state.log().messages);
    let _ = h.get_by_label_contains("model reach");
}

#[test]
fn cancel_all_stops_a_job_of_every_kind() {
    use motion_atlas::app::AppState;
    use motion_atlas::app::jobs::JobKind;
    use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
    use motion_atlas::stats::{ModelParams, MotionModel};
    let toml = demo_toml();
    let config = DatabaseConfig::from_path(&toml).unwrap();
    let db = build_database(&config, &NoProgress).unwrap();
    let mut state = AppState::new(None);
    state.show_loaded(DataSource::Database(toml.clone()), config, db);
    // An FPCA model to synthesize with (built here, not in a job).
    state.apply(Command::SetMethod(Method::Fpca));
    state.apply(Command::SetDims(10));
    let p = state.current_primitive().unwrap().clone();
    let fpca =
        MotionModel::build(&p, "demo", &ModelParams::new(Method::Fpca, 10), &NoProgress).unwrap();
    state.insert_model(state.model_key(), fpca);
    let models_before = state.models().len();
    let out = tempfile::tempdir().unwrap();
    state.apply_all([
        Command::Synthesize,
        Command::SetSampleCount(10_000),
        Command::ExportRandom(out.path().into()),
        Command::PlayTake,
        // The slow ones: an SFPCA build, curves, maps, a walk building its step models.
        Command::SetMethod(Method::Sfpca),
        Command::SetDims(15),
        Command::BuildModel,
        Command::ComputeCurves,
        Command::ComputeLatent,
        Command::SetWaypoints(vec![glam::DVec3::ZERO, glam::DVec3::new(0.0, 0.0, 400.0)]),
        Command::SynthesizeWalk,
        Command::Open(DataSource::Database(toml)),
    ]);
    let listed = state.jobs().list();
    for kind in JobKind::ALL {
        if kind == JobKind::Dialog {
            continue; // a native dialog cannot open headless
        }
        assert!(
            listed.iter().any(|s| s.kind == kind),
            "no {kind:?} job among {:?}; log {:?}",
            listed
                .iter()
                .map(|s| (s.kind, s.name.clone()))
                .collect::<Vec<_>>(),
            state.log().messages
        );
    }
    assert!(state.jobs().status_line().is_some());
    state.apply(Command::CancelAll);
    // Every job's thread returns and every job leaves the registry.
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    while state.any_job_running() {
        let left: Vec<_> = state.jobs().list().iter().map(|s| s.name.clone()).collect();
        assert!(
            std::time::Instant::now() < deadline,
            "still running two minutes after cancel-all: {left:?}"
        );
        state.tick(0.0);
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(listed.iter().all(|s| s.progress.thread_finished()));
    state.tick(0.0);
    assert_eq!(
        state.models().len(),
        models_before,
        "a cancelled build left a model"
    );
    assert!(!state.models().has_curves() && state.latent().is_empty());
    assert!(state.walk().result().is_none() && state.data().take().is_none());
    let written = std::fs::read_dir(out.path()).unwrap().count();
    assert!(written < 10_000, "{written} files after cancelling");
}

#[test]
fn a_walk_with_warnings_keeps_the_panels_still_and_the_camera_frames_it() {
    let mut h = demo_on_the_walk_tab();
    for _ in 0..3 {
        h.step();
    }
    let before = h.state().viewport.last_rect.unwrap();
    // Two sharp turns and a short leg: the demo's walks cannot follow it exactly, so the
    // result comes with warnings.
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 600.0),
        glam::DVec3::new(40.0, 0.0, 600.0),
        glam::DVec3::new(40.0, 0.0, 0.0),
    ]));
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the walk", |a| {
        a.state.walk().result().is_some() && !a.state.scene().pending()
    });
    for _ in 0..5 {
        h.step();
    }
    let walk = h.state().state.walk().result().cloned().unwrap();
    assert!(!walk.warnings.is_empty(), "this path should give warnings");
    let after = h.state().viewport.last_rect.unwrap();
    assert_eq!(
        before, after,
        "the viewport moved when the warnings appeared"
    );
    // The camera framed the walk: its whole path is on screen.
    let rect = after;
    for p in walk.take.root_translation.iter().step_by(10) {
        let on_floor = glam::DVec3::new(p.x, h.state().state.scene().shown().floor, p.z);
        let at = h.state().viewport.screen_of(on_floor).unwrap();
        assert!(rect.contains(at), "{p:?} at {at:?} is outside {rect:?}");
    }
}

/// A Mixamo-named character in a T-pose with longer legs than the demo's (cm).
fn mixamo_character(path: &std::path::Path) {
    let mut text = String::from("HIERARCHY\n");
    let mut channels = 6;
    let joint = |text: &mut String, depth: usize, name: &str, o: [f64; 3]| {
        let pad = " ".repeat(depth);
        text.push_str(&format!(
            "{pad}JOINT mixamorig:{name}\n{pad}{{\n{pad} OFFSET {} {} {}\n{pad} CHANNELS 3 Zrotation Xrotation Yrotation\n",
            o[0], o[1], o[2]
        ));
    };
    let close = |text: &mut String, depth: usize, tip: Option<[f64; 3]>| {
        let pad = " ".repeat(depth);
        if let Some(t) = tip {
            text.push_str(&format!(
                "{pad} End Site\n{pad} {{\n{pad}  OFFSET {} {} {}\n{pad} }}\n",
                t[0], t[1], t[2]
            ));
        }
        text.push_str(&format!("{pad}}}\n"));
    };
    text.push_str("ROOT mixamorig:Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    joint(&mut text, 1, "Spine", [0.0, 12.0, 0.0]);
    joint(&mut text, 2, "Spine1", [0.0, 14.0, 0.0]);
    joint(&mut text, 3, "Neck", [0.0, 22.0, 0.0]);
    joint(&mut text, 4, "Head", [0.0, 9.0, 1.0]);
    close(&mut text, 4, Some([0.0, 16.0, 0.0]));
    close(&mut text, 3, None);
    channels += 12;
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        joint(
            &mut text,
            3,
            &format!("{side}Shoulder"),
            [5.0 * x, 17.0, 0.0],
        );
        joint(&mut text, 4, &format!("{side}Arm"), [12.0 * x, 0.0, 0.0]);
        joint(
            &mut text,
            5,
            &format!("{side}ForeArm"),
            [28.0 * x, 0.0, 0.0],
        );
        joint(&mut text, 6, &format!("{side}Hand"), [25.0 * x, 0.0, 0.0]);
        close(&mut text, 6, Some([18.0 * x, 0.0, 0.0]));
        close(&mut text, 5, None);
        close(&mut text, 4, None);
        close(&mut text, 3, None);
        channels += 12;
    }
    close(&mut text, 2, None);
    close(&mut text, 1, None);
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        joint(&mut text, 1, &format!("{side}UpLeg"), [10.0 * x, -4.0, 0.0]);
        joint(&mut text, 2, &format!("{side}Leg"), [0.0, -50.0, 0.0]);
        joint(&mut text, 3, &format!("{side}Foot"), [0.0, -48.0, 0.0]);
        joint(&mut text, 4, &format!("{side}ToeBase"), [0.0, -7.0, 13.0]);
        close(&mut text, 4, Some([0.0, 0.0, 8.0]));
        close(&mut text, 3, None);
        close(&mut text, 2, None);
        close(&mut text, 1, None);
        channels += 12;
    }
    text.push_str("}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n");
    text.push_str(&vec!["0"; channels].join(" "));
    text.push('\n');
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_character_shows_the_walk_on_its_rig_and_every_export_is_on_it() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("mixamo.bvh");
    mixamo_character(&rig);
    let mut h = demo_on_the_walk_tab();
    h.step();
    h.state_mut()
        .state
        .apply(Command::LoadCharacter(rig.clone()));
    step_until(&mut h, "the character", |a| {
        a.state.files().character().is_some()
    });
    let joints = h
        .state()
        .state
        .files()
        .character()
        .unwrap()
        .1
        .skeleton
        .num_joints();
    assert_eq!(joints, 21);
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 300.0),
    ]));
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the walk", |a| {
        a.state.walk().running().is_none() && a.state.walk().result().is_some()
    });
    step_until(&mut h, "the walk on the character", |a| {
        !a.state.scene().pending()
            && a.state
                .scene()
                .shown()
                .actors
                .first()
                .is_some_and(|x| x.label.ends_with("on the character"))
    });
    let scene = h.state().state.scene().shown();
    assert_eq!(scene.skeleton.as_ref().unwrap().num_joints(), joints);
    assert!(!scene.footprints.is_empty(), "the walk's footprints stay");
    // The walk exported as glTF is on the character.
    let glb = dir.path().join("walk.glb");
    h.state_mut().state.apply(Command::ExportWalk(glb.clone()));
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    assert!(glb.exists(), "{:?}", h.state().state.log().messages);
    let poses = common::GlbPoses::read(&glb);
    assert_eq!(poses.names.len(), joints);
    assert!(poses.names.iter().all(|n| n.starts_with("mixamorig:")));
    common::assert_valid_gltf(&[&glb]);
    // Cleared, exports are on the demo's skeleton again.
    h.state_mut().state.apply(Command::ClearCharacter);
    let bvh = dir.path().join("walk.bvh");
    h.state_mut().state.apply(Command::ExportWalk(bvh.clone()));
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    let take =
        motion_atlas::motion::Take::from_bvh(&motion_atlas::bvh::Bvh::from_path(&bvh).unwrap())
            .unwrap();
    assert_eq!(take.skeleton.joints[0].name, "Hips");
}
