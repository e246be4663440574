//! The desktop explorer (eframe + egui, skeletons drawn by wgpu). Layers, after rerun's viewer:
//! [`state`] holds the data and the actions (no drawing), [`jobs`] runs heavy work off the UI
//! thread, [`scene`] turns state into what the viewport draws, and [`panels`] / [`viewport`]
//! only draw and forward clicks.

#[allow(clippy::module_inception)]
mod app;
pub mod bench;
pub mod dialogs;
pub mod jobs;
pub mod log;
pub mod panels;
pub mod playback;
pub mod scene;
pub mod state;
pub mod viewport;

pub use app::{MotionAtlasApp, Tab};
pub use state::{AppState, Compare, DataSource, Gallery, GallerySource};

/// Opens the explorer window on `source` (blocks until it is closed).
pub fn run(source: DataSource) -> Result<(), String> {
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
    .map_err(|e| format!("cannot open the window: {e}"))
}
