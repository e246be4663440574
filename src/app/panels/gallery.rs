//! The gallery controls: what the grid shows (samples, clips, one latent cluster), how many,
//! and "export these".

use crate::app::dialogs::DialogAction;
use crate::app::state::Command;
use crate::app::state::{AppState, GallerySource};

/// Largest gallery (a 10 × 10 grid).
pub const MAX_GALLERY: usize = 100;

pub fn ui(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    ui.strong("Gallery");
    let current = state.sampling().gallery();
    let mut count = current.map_or(16, |g| g.count);
    let clusters = state
        .latent()
        .get(state.data().primitive_index(), state.models().dims())
        .map_or(0, |r| r.labels.iter().max().map_or(0, |m| m + 1));
    ui.horizontal_wrapped(|ui| {
        if ui.selectable_label(current.is_none(), "off").clicked() {
            out.push(Command::HideGallery);
        }
        let mut options = vec![(GallerySource::Clips, "clips".to_string())];
        if state.current_model().is_some() {
            options.insert(0, (GallerySource::Samples, "samples".to_string()));
        }
        options.extend((0..clusters).map(|k| (GallerySource::Cluster(k), format!("cluster {k}"))));
        for (source, name) in options {
            let on = current.is_some_and(|g| g.source == source);
            if ui.selectable_label(on, name).clicked() {
                out.push(Command::ShowGallery { source, count });
            }
        }
    });
    let Some(gallery) = current else {
        return;
    };
    if ui
        .add(egui::Slider::new(&mut count, 1..=MAX_GALLERY).text("clips"))
        .changed()
    {
        out.push(Command::ShowGallery {
            source: gallery.source,
            count,
        });
    }
    ui.horizontal(|ui| {
        let dir = state.files().export_dir();
        if ui
            .button("Export these")
            .on_hover_text(format!("into {dir}"))
            .clicked()
        {
            out.push(Command::ExportGallery(dir.into()));
        }
        if ui.button("Export these into…").clicked() {
            out.push(Command::OpenDialog(DialogAction::ExportGallery));
        }
    });
    ui.label("click a skeleton to select it");
}
