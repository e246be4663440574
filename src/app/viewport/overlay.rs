//! What the viewport draws over the 3-D image with egui's painter: labels (the actor list,
//! floating labels over heads with their mean joint error), the error legend and the help
//! line; and the painter fallback that draws the batches without a wgpu renderer.

use egui::{Color32, Pos2, Rect, Stroke};
use glam::DVec3;

use super::Viewport;
use super::batch::FrameBatch;
use super::projection::project;
use crate::app::scene::{Stage, error_color};

impl Viewport {
    /// Labels over the heads of the actors that ask for one (with their mean joint error).
    fn floating_labels(
        &self,
        painter: &egui::Painter,
        scene: &Stage,
        sk: &crate::motion::Skeleton,
        fraction: f64,
        in_place: bool,
    ) {
        let (nj, up) = (sk.num_joints(), sk.up.vector());
        let font = egui::FontId::proportional(12.0);
        let mut pose = Vec::new();
        for a in scene.actors.iter().filter(|a| a.floating_label).take(120) {
            a.shown_pose_at(fraction, nj, up, in_place, &mut pose);
            let top = scene.on_floor(pose[0]) + up * (1.08 * sk.height);
            let Some(at) = self.screen_of(top) else {
                continue;
            };
            let text = match (a.mean_error, sk.units.cm_per_unit()) {
                (Some(e), Some(c)) => format!("{}\n{:.2} cm", a.label, e * c),
                (Some(e), None) => format!("{}\n{e:.3}", a.label),
                (None, _) => a.label.clone(),
            };
            painter.text(at, egui::Align2::CENTER_BOTTOM, text, font.clone(), a.color);
        }
    }

    /// The labels over the actors, the grid's spacing and the legend (nothing without a
    /// skeleton).
    pub(super) fn overlay(
        &self,
        painter: &egui::Painter,
        rect: Rect,
        scene: &Stage,
        grid: f64,
        fraction: f64,
        in_place: bool,
    ) {
        let Some(sk) = &scene.skeleton else {
            return;
        };
        self.floating_labels(painter, scene, sk, fraction, in_place);
        let font = egui::FontId::proportional(12.0);
        let units = sk.units.cm_per_unit();
        let grid_label = match units {
            Some(c) => format!("grid {:.0} cm", grid * c),
            None => format!("grid {grid:.3} units"),
        };
        painter.text(
            rect.left_bottom() + egui::vec2(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            format!("{grid_label} · drag: orbit · shift/right-drag: pan · wheel: zoom · F: frame · ctrl-drag: move the target"),
            font.clone(),
            Color32::GRAY,
        );
        let titles = scene
            .title
            .iter()
            .map(|t| (t.clone(), Color32::from_gray(220)));
        let labels = scene.actors.iter().filter(|a| !a.floating_label).map(|a| {
            let color = if a.joint_error.is_some() {
                Color32::from_gray(220)
            } else {
                a.color
            };
            (a.label.clone(), color)
        });
        for (i, (label, color)) in titles.chain(labels).take(12).enumerate() {
            painter.text(
                rect.left_top() + egui::vec2(8.0, 8.0 + 15.0 * i as f32),
                egui::Align2::LEFT_TOP,
                label,
                font.clone(),
                color,
            );
        }
        if scene.actors.iter().any(|a| a.joint_error.is_some()) {
            // Legend of the error colours.
            let w = 140.0;
            let origin = rect.right_bottom() + egui::vec2(-w - 12.0, -52.0);
            for k in 0..28 {
                let t = k as f64 / 27.0;
                let x = origin.x + w * k as f32 / 28.0;
                painter.rect_filled(
                    Rect::from_min_size(Pos2::new(x, origin.y), egui::vec2(w / 28.0 + 0.5, 10.0)),
                    0.0,
                    error_color(t * scene.max_error, scene.max_error),
                );
            }
            let max = match units {
                Some(c) => format!("{:.1} cm", scene.max_error * c),
                None => format!("{:.3}", scene.max_error),
            };
            painter.text(
                origin + egui::vec2(0.0, 12.0),
                egui::Align2::LEFT_TOP,
                "joint error 0",
                font.clone(),
                Color32::GRAY,
            );
            painter.text(
                origin + egui::vec2(w, 12.0),
                egui::Align2::RIGHT_TOP,
                format!("≥ {max}"),
                font,
                Color32::GRAY,
            );
        }
    }
}

/// The painter fallback: bones as thick segments, joints as dots, and the lines.
pub(super) fn paint_batch(
    painter: &egui::Painter,
    rect: Rect,
    view_proj: glam::DMat4,
    batch: &FrameBatch,
) {
    let project = |p: [f32; 3]| {
        project(
            view_proj,
            rect,
            DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64),
        )
    };
    let color = |c: [f32; 4]| {
        let [r, g, b, a] = c.map(|x| (x.clamp(0.0, 1.0) * 255.0) as u8);
        Color32::from_rgba_unmultiplied(r, g, b, a)
    };
    for pair in batch.lines.chunks_exact(2) {
        if let (Some(a), Some(b)) = (project(pair[0].position), project(pair[1].position)) {
            painter.line_segment([a, b], Stroke::new(1.5, color(pair[0].color)));
        }
    }
    for c in &batch.capsules {
        let (Some(a), Some(b)) = (project(c.a), project(c.b)) else {
            continue;
        };
        if c.a == c.b {
            painter.circle_filled(a, 2.5, color(c.color));
        } else {
            painter.line_segment([a, b], Stroke::new(3.0, color(c.color)));
        }
    }
}
