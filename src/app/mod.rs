//! The desktop explorer (eframe + egui, skeletons drawn by wgpu). Layers, after rerun's viewer,
//! each importing only those before it:
//! - [`jobs`], [`log`], [`playback`]: background work with one registry, messages, the playhead;
//! - [`scene`]: what the viewport draws, the [`scene::Stage`] (actors, skeleton style, the floor);
//! - [`state`]: one owned part per feature, changed only by [`state::Command`]s and finished
//!   jobs; it builds scenes on a worker thread and never draws;
//! - [`viewport`], [`panels`]: draw from the state and push commands;
//! - the app: lays the panels out and applies their commands once a frame.

#[allow(clippy::module_inception)]
mod app;
pub(crate) mod bench;
pub mod dialogs;
mod error;
pub mod jobs;
pub mod log;
pub mod panels;
pub mod playback;
pub mod scene;
pub mod state;
pub mod viewport;

pub use app::{MotionAtlasApp, Tab};
pub use error::{AppError, AppResult};
pub use state::{AppState, Command, Compare, DataSource, Gallery, GallerySource};

/// Opens the explorer window on `source` (blocks until it is closed).
pub fn run(source: DataSource) -> AppResult<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Motion Atlas")
            .with_inner_size([1440.0, 900.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "Motion Atlas",
        options,
        Box::new(move |cc| Ok(Box::new(MotionAtlasApp::new(cc, source)))),
    )
    .map_err(|e| AppError::Window(e.to_string()))
}
