//! Fig. 3 in the model panel: error vs dims per method, mean over folds with a ±1 sd band,
//! training solid and held-out dashed, and a table of both at the current dims.

use egui_plot::{FilledArea, Line, LineStyle, Plot, PlotPoints};

use crate::analysis::{CurveSummary, MeanSd, Split};
use crate::app::jobs::JobKind;
use crate::app::state::Command;
use crate::app::state::{AppState, CURVE_FOLDS};

use super::methods::CURVE_METHODS;
use crate::app::scene::method_color;

pub fn ui(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    let index = state.data().primitive_index();
    ui.horizontal(|ui| {
        ui.strong("Error vs dims (Fig. 3)");
        let busy = state.models().curves_running().is_some();
        if ui
            .add_enabled(!busy, egui::Button::new("Compute error curves"))
            .on_hover_text(format!(
                "{CURVE_FOLDS}-fold cross-validation, dims 1..{}, each method (SFPCA weights \
                 too) fitted on the training folds",
                state.models().curves_max_dims()
            ))
            .clicked()
        {
            out.push(Command::ComputeCurves);
        }
        let mut gplvm = state.models().curves_gplvm();
        if ui
            .add_enabled(!busy, egui::Checkbox::new(&mut gplvm, "DP-BGPLVM"))
            .on_hover_text("Include the DP-Bayesian GPLVM (the slowest method to fit)")
            .changed()
        {
            out.push(Command::SetCurvesGplvm(gplvm));
        }
    });
    if let Some(job) = state.models().curves_running() {
        super::job_row(ui, &job.progress, None, JobKind::Curves, out);
    }
    let Some(rows) = state.models().curves(index) else {
        return;
    };
    let cm = state
        .current_primitive()
        .and_then(|p| p.skeleton.units.cm_per_unit());
    held_out_table(ui, rows, state.models().dims(), cm);
    legend(ui, rows);
    let height = ((ui.available_height() - 40.0) / 2.0).clamp(120.0, 260.0);
    for (joint, title) in [(false, "feature space"), (true, "joint space")] {
        ui.label(if joint {
            format!(
                "{title} ({}), mean ± sd over folds; train solid, held-out dashed",
                if cm.is_some() { "cm" } else { "file units" }
            )
        } else {
            title.to_string()
        });
        let value = |r: &CurveSummary| -> MeanSd {
            if joint {
                let c = cm.unwrap_or(1.0);
                MeanSd {
                    mean: r.euclidean_error.mean * c,
                    sd: r.euclidean_error.sd * c,
                }
            } else {
                r.feature_error
            }
        };
        // The legend is drawn above the plots (one row per method), not over them.
        Plot::new(("curves", joint))
            .height(height)
            .x_axis_label("dims")
            .show(ui, |plot| {
                for (method, color) in CURVE_METHODS.iter().map(|m| (m, method_color(*m))) {
                    for split in [Split::Train, Split::Test] {
                        let mine: Vec<(f64, MeanSd)> = rows
                            .iter()
                            .filter(|r| r.method == *method && r.split == split)
                            .map(|r| (r.dims as f64, value(r)))
                            .collect();
                        if mine.is_empty() {
                            continue;
                        }
                        let name = format!("{} {}", method.label(), split.name());
                        let xs: Vec<f64> = mine.iter().map(|m| m.0).collect();
                        let lo: Vec<f64> =
                            mine.iter().map(|m| (m.1.mean - m.1.sd).max(0.0)).collect();
                        let hi: Vec<f64> = mine.iter().map(|m| m.1.mean + m.1.sd).collect();
                        plot.add(
                            FilledArea::new(name.clone(), &xs, &lo, &hi)
                                .fill_color(color.gamma_multiply(0.15)),
                        );
                        let style = if split == Split::Train {
                            LineStyle::Solid
                        } else {
                            LineStyle::dashed_loose()
                        };
                        let pts: Vec<[f64; 2]> = mine.iter().map(|m| [m.0, m.1.mean]).collect();
                        plot.line(
                            Line::new(name, PlotPoints::from(pts))
                                .color(color)
                                .style(style),
                        );
                    }
                }
            });
    }
}

/// One entry per method shown (its colour), and what solid and dashed mean, in one wrapped
/// row above the plots so that no curve is hidden under it.
fn legend(ui: &mut egui::Ui, rows: &[CurveSummary]) {
    ui.horizontal_wrapped(|ui| {
        for (method, color) in CURVE_METHODS.iter().map(|m| (m, method_color(*m))) {
            if !rows.iter().any(|r| r.method == *method) {
                continue;
            }
            let (rect, _) = ui.allocate_exact_size(egui::vec2(18.0, 10.0), egui::Sense::hover());
            ui.painter()
                .line_segment([rect.left_center(), rect.right_center()], (2.5, color));
            ui.label(method.label());
        }
        ui.weak("· train solid, held-out dashed, band ±1 sd");
    });
}

/// Training and held-out joint error (mean ± sd) of every method at `dims`.
fn held_out_table(ui: &mut egui::Ui, rows: &[CurveSummary], dims: usize, cm: Option<f64>) {
    let at: Vec<&CurveSummary> = rows.iter().filter(|r| r.dims == dims).collect();
    if at.is_empty() {
        return;
    }
    let (scale, units) = cm.map_or((1.0, "file units"), |c| (c, "cm"));
    egui::Grid::new("held-out")
        .striped(true)
        .num_columns(4)
        .show(ui, |ui| {
            ui.strong(format!("{dims} dims, joint error ({units})"));
            ui.strong("weights");
            ui.strong("training");
            ui.strong("held-out");
            ui.end_row();
            for method in CURVE_METHODS {
                let get = |split| {
                    at.iter()
                        .find(|r| r.method == method && r.split == split)
                        .copied()
                };
                let (Some(train), test) = (get(Split::Train), get(Split::Test)) else {
                    continue;
                };
                let cell = |r: &CurveSummary| {
                    format!(
                        "{:.3} ± {:.3}",
                        r.euclidean_error.mean * scale,
                        r.euclidean_error.sd * scale
                    )
                };
                ui.label(method.label());
                ui.label(&train.weights);
                ui.label(cell(train));
                ui.label(test.map_or("-".into(), cell));
                ui.end_row();
            }
        });
}
