//! The gallery controls: what the grid shows (samples, clips, one latent cluster), how many,
//! and "export these".

use crate::app::dialogs::DialogAction;
use crate::app::state::{AppState, GallerySource};

/// Largest gallery (a 10 × 10 grid).
pub const MAX_GALLERY: usize = 100;

pub fn ui(ui: &mut egui::Ui, state: &mut AppState, dialog: &mut Option<DialogAction>) {
    ui.strong("Gallery");
    let current = state.view.gallery;
    let mut count = current.map_or(16, |g| g.count);
    let clusters = state
        .latent
        .get(&(state.primitive, state.dims))
        .map_or(0, |r| r.labels.iter().max().map_or(0, |m| m + 1));
    ui.horizontal_wrapped(|ui| {
        if ui.selectable_label(current.is_none(), "off").clicked() {
            state.view.gallery = None;
            state.invalidate();
        }
        let has_model = state.current_model().is_some();
        let mut options = vec![(GallerySource::Clips, "clips".to_string())];
        if has_model {
            options.insert(0, (GallerySource::Samples, "samples".to_string()));
        }
        options.extend((0..clusters).map(|k| (GallerySource::Cluster(k), format!("cluster {k}"))));
        for (source, name) in options {
            let on = current.is_some_and(|g| g.source == source);
            if ui.selectable_label(on, name).clicked() {
                state.show_gallery(source, count);
            }
        }
    });
    if current.is_some() {
        ui.horizontal(|ui| {
            if ui
                .add(egui::Slider::new(&mut count, 1..=MAX_GALLERY).text("clips"))
                .changed()
                && let Some(g) = &mut state.view.gallery
            {
                g.count = count;
                state.invalidate();
            }
        });
        ui.horizontal(|ui| {
            if ui
                .button("Export these")
                .on_hover_text(format!("into {}", state.export_dir))
                .clicked()
            {
                let dir = std::path::PathBuf::from(&state.export_dir);
                state.export_gallery(&dir);
            }
            if ui.button("Export these into…").clicked() {
                *dialog = Some(DialogAction::ExportGallery);
            }
        });
        ui.label("click a skeleton to select it");
    }
}
