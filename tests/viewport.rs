//! The shaded viewport rendered through wgpu (lavapipe on CI): bones are lit (many luminance
//! levels inside one bone), a foot's shadow darkens the ground, the skeleton pass is
//! instanced (a handful of draw calls for 50 skeletons), the gallery draws every clip and a
//! click in it selects the clip under the pointer.
//!
//! Renders land in `$CARGO_TARGET_TMPDIR/viewport/` for inspection.

mod common;

use std::path::PathBuf;
use std::time::Duration;

use egui_kittest::Harness;
use motion_atlas::app::scene::Pick;
use motion_atlas::app::viewport::camera::OrbitCamera;
use motion_atlas::app::{Command, Compare, DataSource, GallerySource, MotionAtlasApp};

/// The render tests run one at a time: the draw-call counter is one per process.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn harness() -> Harness<'static, MotionAtlasApp> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewport-demo");
    let toml = motion_atlas::demo::write_demo_database(&dir).unwrap();
    let source = DataSource::Database(toml);
    let mut h = Harness::builder()
        .with_size([1440.0, 900.0])
        .wgpu()
        .build_eframe(move |cc| MotionAtlasApp::new(cc, source));
    for _ in 0..30_000 {
        h.step();
        if h.state().state.data().db().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        h.state().state.data().db().is_some(),
        "the demo did not load"
    );
    assert!(
        h.state().viewport.wgpu,
        "the wgpu viewport must be installed"
    );
    let s = &mut h.state_mut().state;
    s.playback_mut().playing = false;
    s.apply(Command::SetCompare(Compare::Off));
    s.apply(Command::SetShowSample(false));
    s.settle();
    h.step();
    h
}

fn save(image: &image::RgbaImage, name: &str) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewport");
    std::fs::create_dir_all(&dir).unwrap();
    image.save(dir.join(name)).unwrap();
}

fn luminance(p: &image::Rgba<u8>) -> f64 {
    0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64
}

/// Steps a few frames so the scene and the camera settle, then renders.
fn render(h: &mut Harness<'_, MotionAtlasApp>) -> image::RgbaImage {
    h.state_mut().state.settle();
    for _ in 0..3 {
        h.step();
    }
    h.render().unwrap()
}

/// Looks at the first actor's pose from the front-left, close enough that a thigh is wide.
fn close_camera(h: &mut Harness<'_, MotionAtlasApp>, distance_in_heights: f64) {
    let app = h.state_mut();
    let sk = app.state.scene().shown().skeleton.clone().unwrap();
    let up = sk.up.vector();
    let mut camera = OrbitCamera::framing(sk.height, up);
    let mut pose = Vec::new();
    let fraction = app.state.playback().fraction();
    app.state.scene().shown().actors[0].pose_at(fraction, sk.num_joints(), &mut pose);
    let floor = app.state.scene().shown().floor;
    camera.target = pose[0] - up * (pose[0].dot(up) - floor - 0.45 * sk.height);
    camera.distance = distance_in_heights * sk.height;
    app.viewport.camera = Some(camera);
}

#[test]
fn bones_are_shaded_and_a_foot_in_contact_darkens_the_ground() {
    let _serial = serial();
    let mut h = harness();
    // A frame where the first clip has a foot in contact.
    let (frame, side) = {
        let a = &h.state().state.scene().shown().actors[0];
        let f = a
            .contacts
            .iter()
            .position(|c| c[0] || c[1])
            .expect("a walk step has a foot on the ground");
        (f, if a.contacts[f][0] { 0 } else { 1 })
    };
    {
        let s = &mut h.state_mut().state;
        let frames = s.scene().shown().actors[0].frames;
        s.playback_mut().time = frame as f64 * (s.playback().last_frame() / (frames - 1) as f64);
    }
    h.step();
    close_camera(&mut h, 1.6);
    let with = render(&mut h);
    save(&with, "shaded.png");

    let app = h.state();
    let scene = app.state.scene().shown();
    let sk = scene.skeleton.as_ref().unwrap();
    let (nj, up, height) = (sk.num_joints(), sk.up.vector(), sk.height);
    let mut pose = Vec::new();
    scene.actors[0].pose_at(app.state.playback().fraction(), nj, &mut pose);

    // The longest bone of the legs: the thigh or the shin of the stance side.
    let foot = scene.style.feet[side].unwrap();
    let knee = sk.joints[foot].parent.unwrap();
    let hip = sk.joints[knee].parent.unwrap();
    let (a, b) = if pose[hip].distance(pose[knee]) > pose[knee].distance(pose[foot]) {
        (pose[hip], pose[knee])
    } else {
        (pose[knee], pose[foot])
    };
    let view = app.viewport.camera.as_ref().unwrap().eye();
    let across = (b - a).cross(view - a).normalize();
    let mut levels = std::collections::BTreeSet::new();
    let mut samples = 0;
    for k in 0..=40 {
        let t = 0.25 + 0.5 * k as f64 / 40.0;
        let centre = a.lerp(b, t);
        // Inside the bone: up to half its (smaller) radius from the axis on screen.
        let radius = 0.5 * 0.6 * (0.022 * height).min(0.3 * a.distance(b));
        for s in -4..=4 {
            let p = centre + across * radius * s as f64 / 4.0;
            let Some(px) = app.viewport.screen_of(p) else {
                continue;
            };
            let pixel = with.get_pixel(px.x as u32, px.y as u32);
            levels.insert(luminance(pixel).round() as i64);
            samples += 1;
        }
    }
    assert!(
        levels.len() > 20,
        "{} distinct luminance levels among {samples} interior pixels of a bone: {levels:?}",
        levels.len()
    );

    // The ground just in front of the stance foot (towards the camera), with and without
    // the skeleton.
    let floor_point = pose[foot] - up * (pose[foot].dot(up) - scene.floor);
    let toward = {
        let d = view - floor_point;
        (d - up * d.dot(up)).normalize()
    };
    let spot = floor_point + toward * 0.04 * height;
    let px = app.viewport.screen_of(spot).unwrap();
    let window = |img: &image::RgbaImage| {
        let mut sum = 0.0;
        for dy in -2..=2 {
            for dx in -2..=2 {
                sum +=
                    luminance(img.get_pixel((px.x as i32 + dx) as u32, (px.y as i32 + dy) as u32));
            }
        }
        sum / 25.0
    };
    let shadowed = window(&with);
    h.state_mut().state.apply(Command::SelectClips(Vec::new()));
    let without = render(&mut h);
    save(&without, "ground.png");
    let bare = window(&without);
    assert!(
        shadowed < 0.8 * bare,
        "luminance under the foot {shadowed:.1} with the skeleton, {bare:.1} without"
    );
}

#[test]
fn fifty_skeletons_take_a_handful_of_draw_calls() {
    let _serial = serial();
    let mut h = harness();
    {
        let s = &mut h.state_mut().state;
        let clips = s.current_primitive().unwrap().num_clips();
        assert!(clips >= 50, "the demo has {clips} clips");
        s.apply(Command::SelectClips((0..50).collect()));
    }
    let image = render(&mut h);
    save(&image, "fifty.png");
    let app = h.state();
    let nj = app
        .state
        .scene()
        .shown()
        .skeleton
        .as_ref()
        .unwrap()
        .num_joints();
    assert_eq!(app.state.scene().shown().actors.len(), 50);
    let joints = app
        .viewport
        .batch()
        .capsules
        .iter()
        .filter(|c| c.a == c.b)
        .count();
    assert_eq!(
        joints,
        50 * nj,
        "every joint of every skeleton is an instance"
    );
    let calls = motion_atlas::app::viewport::render::last_draw_calls();
    assert!((1..=8).contains(&calls), "{calls} draw calls");
}

#[test]
fn the_gallery_draws_every_clip_and_a_click_selects_the_one_under_it() {
    let _serial = serial();
    let mut h = harness();
    h.state_mut().state.apply(Command::ShowGallery {
        source: GallerySource::Clips,
        count: 9,
    });
    h.state_mut().state.settle();
    h.step();
    {
        let app = h.state_mut();
        let scene = app.state.scene().shown().clone();
        let fraction = app.state.playback().fraction();
        app.viewport.frame_all(&scene, fraction, false);
    }
    let image = render(&mut h);
    save(&image, "gallery.png");
    let actors = h.state().state.scene().shown().actors.clone();
    assert_eq!(actors.len(), 9);
    // Every clip is drawn: the ground at its pelvis changes once the gallery is hidden.
    let sk = h.state().state.scene().shown().skeleton.clone().unwrap();
    let (nj, up) = (sk.num_joints(), sk.up.vector());
    let fraction = h.state().state.playback().fraction();
    let floor = h.state().state.scene().shown().floor;
    let centres: Vec<(Pick, egui::Pos2)> = actors
        .iter()
        .map(|a| {
            let mut pose = Vec::new();
            a.pose_at(fraction, nj, &mut pose);
            let root = pose[0];
            let mid = root - up * (root.dot(up) - floor) + up * 0.45 * sk.height;
            (a.pick.unwrap(), h.state().viewport.screen_of(mid).unwrap())
        })
        .collect();
    let pelvis: Vec<egui::Pos2> = actors
        .iter()
        .map(|a| {
            let mut pose = Vec::new();
            a.pose_at(fraction, nj, &mut pose);
            h.state().viewport.screen_of(pose[0]).unwrap()
        })
        .collect();
    h.state_mut().state.apply(Command::HideGallery);
    h.state_mut().state.apply(Command::SelectClips(Vec::new()));
    let empty = render(&mut h);
    for (n, p) in pelvis.iter().enumerate() {
        let (x, y) = (p.x as u32, p.y as u32);
        let (a, b) = (image.get_pixel(x, y), empty.get_pixel(x, y));
        let differs = (0..3).any(|c| a[c].abs_diff(b[c]) > 30);
        assert!(
            differs,
            "gallery clip {n} is not drawn at {p:?}: {a:?} vs {b:?}"
        );
    }
    // Back to the gallery; click the middle of the fifth clip's figure.
    h.state_mut().state.apply(Command::ShowGallery {
        source: GallerySource::Clips,
        count: 9,
    });
    h.state_mut().state.settle();
    render(&mut h);
    let (pick, at) = centres[4];
    let Pick::Clip(expected) = pick else {
        panic!("clip gallery picks clips")
    };
    h.event(egui::Event::PointerMoved(at));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
    }
    render(&mut h);
    let selected: Vec<usize> = h.state().state.data().selected().iter().copied().collect();
    assert_eq!(
        selected,
        vec![expected],
        "the click at {at:?} selected {selected:?}"
    );
}

#[test]
fn the_whole_take_plays_with_its_clips_marked() {
    use egui_kittest::kittest::Queryable;
    let _serial = serial();
    let mut h = harness();
    let clip_frames = h.state().state.scene().shown().actors[0].frames;
    h.get_by_label("play the whole take").click();
    for _ in 0..3000 {
        h.step();
        if h.state().state.data().take().is_some() && !h.state().state.scene().pending() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let app = h.state();
    let view = app.state.data().take().expect("the take loaded");
    let take_frames = view.take.num_frames();
    assert!(
        take_frames > 3 * clip_frames,
        "{take_frames} vs {clip_frames}"
    );
    assert_eq!(app.state.scene().shown().actors.len(), 1);
    assert_eq!(app.state.scene().shown().actors[0].frames, take_frames);
    assert_eq!(app.state.playback().frames, take_frames);
    h.get_by_label("back to the clips").click();
    h.step();
    h.state_mut().state.settle();
    assert!(h.state().state.data().take().is_none());
    assert_eq!(
        h.state().state.scene().shown().actors[0].frames,
        clip_frames
    );
}

#[test]
fn the_cmu_walks_stand_on_the_ground() {
    // Their floor is at y ≈ −99 cm (hips near the origin): the ground goes there.
    let Some(_) = common::shared_dir() else {
        return;
    };
    let toml = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/cmu-walk.toml");
    let config = motion_atlas::database::DatabaseConfig::from_path(&toml).unwrap();
    let db = motion_atlas::database::build_database(&config, &motion_atlas::database::NoProgress)
        .unwrap();
    let p = &db.primitives[0];
    let floor = p.floor_height();
    assert!((-110.0..-85.0).contains(&floor), "floor {floor}");
    // Nine clips in ten have their lowest toe or ankle point within 4 cm of that floor.
    let sk = &p.skeleton;
    let mut near = 0;
    for i in 0..p.num_clips() {
        let positions =
            motion_atlas::motion::features::clip_positions(sk, p.clip_features(i), p.frames);
        let lowest = motion_atlas::motion::lowest_foot_point(
            sk,
            std::iter::once((&positions[..], glam::DVec3::ZERO)),
        );
        if (lowest - floor).abs() < 4.0 {
            near += 1;
        } else {
            eprintln!("clip {i}: lowest foot point {lowest:.1}, floor {floor:.1}");
        }
    }
    assert!(
        near * 10 >= p.num_clips() * 9,
        "{near} of {} clips stand on the floor",
        p.num_clips()
    );
}

#[test]
fn trails_and_onion_skin_draw_over_the_clip() {
    let _serial = serial();
    let mut h = harness();
    h.state_mut().state.playback_mut().time = 0.5 * h.state().state.playback().last_frame();
    let plain = {
        render(&mut h);
        h.state().viewport.batch().clone()
    };
    assert!(plain.ghosts.is_empty());
    {
        let mut o = h.state().state.view().draw;
        o.trails = true;
        o.onion = true;
        h.state_mut().state.apply(Command::SetDrawOptions(o));
    }
    close_camera(&mut h, 2.2);
    let image = render(&mut h);
    save(&image, "trails-onion.png");
    let b = h.state().viewport.batch();
    let app = h.state();
    let actor = &app.state.scene().shown().actors[0];
    // Five trails (root, two hands, two feet) over every frame, two vertices per segment.
    let trail_vertices = 5 * 2 * (actor.frames - 1);
    assert!(
        b.lines.len() >= plain.lines.len() + trail_vertices,
        "{} line vertices with trails, {} without",
        b.lines.len(),
        plain.lines.len()
    );
    assert!(!b.ghosts.is_empty());
    assert!(
        b.ghosts
            .iter()
            .all(|g| g.color[3] > 0.0 && g.color[3] < 0.5)
    );
    assert_eq!(
        motion_atlas::app::viewport::render::last_draw_calls(),
        b.draw_calls().len()
    );
}

#[test]
fn the_contact_rings_of_a_bandai_walk_are_the_segmenters_contacts() {
    use motion_atlas::app::scene::{Actor, Stage};
    use motion_atlas::motion::{StepParams, Take, segment_steps};
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let bvh = motion_atlas::bvh::Bvh::from_path(&path).unwrap();
    let take = Take::from_bvh(&bvh).unwrap();
    let segmentation = segment_steps(&take, &StepParams::default()).unwrap();
    let mut scene = Stage::for_skeleton(take.skeleton.clone(), take.frame_time);
    scene
        .actors
        .push(Actor::from_take(&take, "walk".into(), egui::Color32::WHITE));
    scene.finish();
    let rings = &scene.actors[0].contacts;
    let n = take.num_frames();
    assert_eq!(rings.len(), n);
    let mut expected = vec![[false; 2]; n];
    for (side, intervals) in [&segmentation.left_contacts, &segmentation.right_contacts]
        .into_iter()
        .enumerate()
    {
        assert!(!intervals.is_empty(), "a walk has contacts");
        for &(s, e) in intervals {
            for frame in &mut expected[s..e] {
                frame[side] = true;
            }
        }
    }
    let differ: Vec<usize> = (0..n).filter(|&f| rings[f] != expected[f]).collect();
    assert!(
        differ.is_empty(),
        "rings differ from the segmenter at frames {differ:?}"
    );
    // Not a degenerate walk: some frames in contact, some in the air.
    let on = expected.iter().filter(|c| c[0] || c[1]).count();
    assert!(on > n / 4 && on < n, "{on} of {n} frames in contact");
}
