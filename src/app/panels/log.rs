//! The log in the bottom panel, and error toasts over the viewport.

use crate::app::log::{Level, Log};

pub fn ui(ui: &mut egui::Ui, log: &Log) {
    egui::ScrollArea::vertical()
        .stick_to_bottom(true)
        .auto_shrink([false, false])
        .max_height(ui.available_height())
        .show(ui, |ui| {
            for m in &log.messages {
                let color = match m.level {
                    Level::Info => ui.visuals().text_color(),
                    Level::Error => egui::Color32::from_rgb(255, 110, 100),
                };
                ui.label(egui::RichText::new(&m.text).color(color).monospace());
            }
        });
}

/// Recent errors as toasts in the top-right corner.
pub fn toasts(ctx: &egui::Context, log: &Log) {
    let errors: Vec<&str> = log.recent_errors(10.0).map(|m| m.text.as_str()).collect();
    if errors.is_empty() {
        return;
    }
    egui::Area::new(egui::Id::unique("error toasts"))
        .anchor(egui::Align2::RIGHT_TOP, egui::vec2(-12.0, 40.0))
        .order(egui::Order::Foreground)
        .show(ctx, |ui| {
            for e in errors.iter().rev().take(3) {
                egui::Frame::popup(ui.style())
                    .fill(egui::Color32::from_rgb(70, 20, 20))
                    .show(ui, |ui| {
                        ui.set_max_width(420.0);
                        ui.label(
                            egui::RichText::new(format!("error: {e}")).color(egui::Color32::WHITE),
                        );
                    });
            }
        });
    ctx.request_repaint_after(std::time::Duration::from_millis(500));
}
