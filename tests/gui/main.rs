//! The desktop explorer driven headless through egui_kittest. The shared harness is here;
//! the tests are grouped by what a user does: the explorer's core loop (`explorer`), scenes in
//! the viewport (`scenes`), files, folders and jobs (`files`), their own character
//! (`character`).

#[path = "../common/mod.rs"]
mod common;

mod character;
mod explorer;
mod files;
mod scenes;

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

/// The first `n` walk takes of the demo database.
fn demo_walks(n: usize) -> Vec<PathBuf> {
    let toml = demo_toml();
    let walks: Vec<PathBuf> = motion_atlas::fsio::find_bvh_files(toml.parent().unwrap())
        .into_iter()
        .filter(|p| p.to_string_lossy().contains("walk"))
        .take(n)
        .collect();
    assert_eq!(walks.len(), n, "the demo has {n} walks");
    walks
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
