//! The playback bar: play/pause, scrubber, frame steps, speed, loop; keyboard space, ←/→,
//! Home/End.

use crate::app::playback::Playback;

/// The playback bar; the playhead is its own part, so the bar changes it directly.
pub fn ui(ui: &mut egui::Ui, pb: &mut Playback) {
    ui.horizontal(|ui| {
        if ui
            .button("|<")
            .on_hover_text("first frame (Home)")
            .clicked()
        {
            pb.home();
        }
        if ui
            .button("<")
            .on_hover_text("previous frame (Left)")
            .clicked()
        {
            pb.step(-1);
        }
        let label = if pb.playing { "pause" } else { "play" };
        if ui.button(label).on_hover_text("space").clicked() {
            pb.playing = !pb.playing;
        }
        if ui.button(">").on_hover_text("next frame (Right)").clicked() {
            pb.step(1);
        }
        if ui.button(">|").on_hover_text("last frame (End)").clicked() {
            pb.end();
        }
        ui.checkbox(&mut pb.looping, "loop");
        ui.label("speed");
        ui.add(
            egui::DragValue::new(&mut pb.speed)
                .range(0.05..=4.0)
                .speed(0.01)
                .suffix("×"),
        );
        let last = pb.last_frame();
        ui.spacing_mut().slider_width = (ui.available_width() - 160.0).max(80.0);
        let r = ui.add(
            egui::Slider::new(&mut pb.time, 0.0..=last.max(1e-9))
                .text("frame")
                .fixed_decimals(1),
        );
        if r.dragged() {
            pb.playing = false;
        }
    });
}

/// Keyboard shortcuts (ignored while a text field has focus).
pub fn shortcuts(ctx: &egui::Context, pb: &mut Playback) {
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    ctx.input(|i| {
        if i.key_pressed(egui::Key::Space) {
            pb.playing = !pb.playing;
        }
        if i.key_pressed(egui::Key::ArrowLeft) {
            pb.step(-1);
        }
        if i.key_pressed(egui::Key::ArrowRight) {
            pb.step(1);
        }
        if i.key_pressed(egui::Key::Home) {
            pb.home();
        }
        if i.key_pressed(egui::Key::End) {
            pb.end();
        }
    });
}
