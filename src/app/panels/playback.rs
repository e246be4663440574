//! The playback bar: play/pause, scrubber, frame steps, speed, loop; keyboard space, ←/→,
//! Home/End; the pops of what is played marked on the scrubber, each a button to its frame.

use crate::app::playback::Playback;
use crate::app::state::TimelineMark;

/// At most this many pop buttons are listed (all are marked on the scrubber).
const LISTED_MARKS: usize = 12;

/// The playback bar; the playhead is its own part, so the bar changes it directly.
pub fn ui(ui: &mut egui::Ui, pb: &mut Playback, marks: &[TimelineMark]) {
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
        paint_marks(ui, &r, pb, marks);
    });
    // Always one row, so the viewport keeps its size when marks come and go.
    ui.horizontal(|ui| {
        if marks.is_empty() {
            ui.label(" ");
            return;
        }
        ui.label(egui::RichText::new("pops:").color(MARK_COLOR));
        for m in marks.iter().take(LISTED_MARKS) {
            if ui
                .small_button(format!("pop {}", m.frame))
                .on_hover_text(&m.label)
                .clicked()
            {
                pb.playing = false;
                pb.time = (m.frame as f64).min(pb.last_frame());
            }
        }
        if marks.len() > LISTED_MARKS {
            ui.label(format!(
                "and {} more on the scrubber",
                marks.len() - LISTED_MARKS
            ));
        }
    });
}

const MARK_COLOR: egui::Color32 = egui::Color32::from_rgb(235, 90, 70);

/// A tick on the scrubber's rail at each mark's frame (the rail spans the slider's width less
/// its handle).
fn paint_marks(ui: &egui::Ui, slider: &egui::Response, pb: &Playback, marks: &[TimelineMark]) {
    if marks.is_empty() || pb.frames < 2 {
        return;
    }
    let rect = slider.rect;
    let rail = ui.spacing().slider_width.min(rect.width());
    let handle = rect.height() / 2.5;
    let (left, right) = (rect.left() + handle, rect.left() + rail - handle);
    let painter = ui.painter();
    for m in marks {
        let t = (m.frame as f32 / pb.last_frame() as f32).clamp(0.0, 1.0);
        let x = left + t * (right - left);
        painter.line_segment(
            [egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())],
            egui::Stroke::new(2.0, MARK_COLOR),
        );
    }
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
