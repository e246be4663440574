//! Scenes in the viewport: waypoints placed by clicks, walks re-solved while a waypoint or a
//! reach target is dragged, and a walk with warnings framed by the camera.

use super::*;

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
    // Its quality line: measured against the demo takes its steps were cut from.
    let quality = h
        .state()
        .state
        .walk()
        .quality()
        .cloned()
        .expect("the walk's quality");
    assert!(quality.captures > 0, "{quality:?}");
    let ratios = quality
        .report
        .ratios
        .as_ref()
        .expect("ratios to the captures");
    assert!(ratios.acceleration_p99.is_finite() && ratios.acceleration_p99 > 0.0);
    h.step();
    let _ = h.get_by_label_contains("motion: acceleration p99");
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
fn a_walk_with_warnings_keeps_the_panels_still_and_the_camera_frames_it() {
    let mut h = demo_on_the_walk_tab();
    for _ in 0..3 {
        h.step();
    }
    let before = h.state().viewport.last_rect.unwrap();
    // A square of 40 cm legs, shorter than a step: the demo's walks miss its corners rather
    // than leave their data, so the result comes with warnings.
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 40.0),
        glam::DVec3::new(40.0, 0.0, 40.0),
        glam::DVec3::new(40.0, 0.0, 0.0),
        glam::DVec3::new(80.0, 0.0, 0.0),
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

/// A demo scene (a walk, a reach, a stand) solved and shown, framed tight on its first pose
/// ("frame", F), as a newcomer would after a click.
fn a_scene_framed_on_its_first_pose() -> Harness<'static, MotionAtlasApp> {
    let mut h = demo_on_the_walk_tab();
    h.step();
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 400.0),
        glam::DVec3::new(300.0, 0.0, 400.0),
    ]));
    h.step();
    h.get_by_label("+ Reach").click();
    h.step();
    h.step();
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the scene", |a| {
        a.state.walk().result().is_some()
            && a.state.walk().running().is_none()
            && !a.state.scene().pending()
    });
    {
        let playback = h.state_mut().state.playback_mut();
        playback.playing = false;
        playback.time = 0.0;
    }
    for _ in 0..3 {
        h.step();
    }
    press_in_viewport(&mut h, egui::Modifiers::NONE);
    h
}

/// Presses F over the viewport: "frame" (the current pose) with no modifier, "frame all" with
/// shift.
fn press_in_viewport(h: &mut Harness<'static, MotionAtlasApp>, modifiers: egui::Modifiers) {
    let c = h.state().viewport.last_rect.unwrap().center();
    h.event(egui::Event::PointerMoved(c));
    h.event(egui::Event::ModifiersChanged(modifiers));
    h.step();
    h.event(egui::Event::Key {
        key: egui::Key::F,
        physical_key: None,
        pressed: true,
        repeat: false,
        modifiers,
    });
    h.step();
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    for _ in 0..3 {
        h.step();
    }
}

/// The frames (every `every`-th) at which the scene's root projects outside the viewport,
/// stepping the paused playhead through the scene.
fn frames_with_the_root_outside(
    h: &mut Harness<'static, MotionAtlasApp>,
    every: usize,
) -> Vec<usize> {
    let walk = h.state().state.walk().result().cloned().unwrap();
    let frames = walk.take.num_frames();
    assert_eq!(
        h.state().state.playback().frames,
        frames,
        "the playhead runs over the scene"
    );
    let mut outside = Vec::new();
    for f in (0..frames).step_by(every) {
        h.state_mut().state.playback_mut().time = f as f64;
        h.step();
        let viewport = &h.state().viewport;
        let rect = viewport.last_rect.unwrap();
        let root = walk.take.root_translation[f];
        if !viewport.screen_of(root).is_some_and(|p| rect.contains(p)) {
            outside.push(f);
        }
    }
    outside
}

/// While a scene plays the camera follows its root (View ▸ follow walks and scenes, on by
/// default): the root stays inside the viewport on every frame, from a view framed tight on
/// the first pose. Without following it leaves that view.
#[test]
fn a_playing_scene_keeps_its_root_in_the_viewport() {
    let mut h = a_scene_framed_on_its_first_pose();
    assert!(h.state().state.view().follow_shot, "on by default");
    let outside = frames_with_the_root_outside(&mut h, 1);
    assert!(
        outside.is_empty(),
        "the root left the view at frames {outside:?}"
    );
    // The same from the same tight view with the following switched off.
    h.state_mut().state.apply(Command::SetFollowShot(false));
    h.state_mut().state.playback_mut().time = 0.0;
    h.step();
    press_in_viewport(&mut h, egui::Modifiers::NONE);
    let outside = frames_with_the_root_outside(&mut h, 10);
    assert!(
        !outside.is_empty(),
        "a fixed tight view should lose the walking root"
    );
}

/// "frame all" frames the whole scene: every waypoint and every reach target projects inside
/// the viewport, from a view framed tight on the first pose; following waits until the user
/// frames the pose again.
#[test]
fn frame_all_shows_every_waypoint_and_target() {
    let mut h = a_scene_framed_on_its_first_pose();
    let inside = |h: &Harness<'static, MotionAtlasApp>| {
        let (viewport, state) = (&h.state().viewport, &h.state().state);
        let rect = viewport.last_rect.unwrap();
        let floor = state.scene().shown().floor;
        let waypoints = state
            .walk()
            .waypoints()
            .iter()
            .map(|w| glam::DVec3::new(w.x, floor, w.z));
        let points: Vec<glam::DVec3> = waypoints.chain(state.walk().reach_targets()).collect();
        assert_eq!(points.len(), 4, "three waypoints and a target");
        points
            .iter()
            .filter(|p| viewport.screen_of(**p).is_some_and(|s| rect.contains(s)))
            .count()
    };
    assert!(
        inside(&h) < 4,
        "the tight view does not show the whole scene"
    );
    h.get_by_label("frame all").click();
    for _ in 0..5 {
        h.step();
    }
    assert_eq!(inside(&h), 4, "frame all shows every waypoint and target");
    // Shift+F does the same from the tight view.
    press_in_viewport(&mut h, egui::Modifiers::NONE);
    assert!(inside(&h) < 4, "F frames the pose again");
    press_in_viewport(&mut h, egui::Modifiers::SHIFT);
    assert_eq!(inside(&h), 4, "shift+F shows every waypoint and target");
    // Playing on does not pull the camera back to the root.
    h.state_mut().state.playback_mut().time = 100.0;
    for _ in 0..20 {
        h.step();
    }
    assert_eq!(inside(&h), 4, "the whole scene stays framed");
}
