//! The explorer's panels: each draws from a read-only [`AppState`](super::AppState) and pushes
//! [`Command`](super::state::Command)s, which the app applies after every panel has drawn.
//! Only the playback bar changes its own part (the playhead) directly.

pub mod curves;
pub mod data;
pub mod gallery;
pub mod latent;
pub mod log;
pub mod methods;
pub mod model;
pub mod playback;
pub mod research;
pub mod sampling;
pub mod walk;

use super::dialogs::DialogAction;
use super::jobs::{JobKind, JobProgress};
use super::state::Command;

/// One button per dialog; a click opens it.
pub fn dialog_buttons(ui: &mut egui::Ui, buttons: &[(&str, DialogAction)], out: &mut Vec<Command>) {
    for (label, action) in buttons {
        if ui.button(*label).clicked() {
            out.push(Command::OpenDialog(*action));
        }
    }
}

/// A job's progress bar and its Cancel button on a row of their own. The bar is sized to
/// leave room for the button: a bar that fills the row pushes the button past the panel's
/// edge, and a resizable panel then widens by the button every frame.
pub fn job_row(
    ui: &mut egui::Ui,
    progress: &JobProgress,
    text: Option<String>,
    kind: JobKind,
    out: &mut Vec<Command>,
) {
    ui.horizontal(|ui| {
        let cancel_width = 70.0;
        let width = (ui.available_width() - cancel_width).max(60.0);
        let bar = egui::ProgressBar::new(progress.fraction().max(0.02))
            .desired_width(width)
            .animate(true);
        ui.add(match text {
            Some(t) => bar.text(t),
            None => bar.show_percentage(),
        });
        if ui.button("Cancel").clicked() {
            out.push(Command::Cancel(kind));
        }
    });
}
