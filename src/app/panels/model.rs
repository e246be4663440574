//! The model panel: method, dims and K; Build / Cancel with live progress; the Fig. 3 error
//! curves as plots.

use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints};

use crate::analysis::Split;
use crate::app::state::{AppState, Compare};
use crate::reduce::Method;

pub const METHODS: [Method; 3] = [Method::Fpca, Method::Nfpca, Method::Sfpca];

pub fn ui(ui: &mut egui::Ui, state: &mut AppState) {
    let Some(p) = state.current_primitive() else {
        ui.label("Load data first.");
        return;
    };
    let (clips, k, frames, name) = (p.num_clips(), p.basis_size, p.frames, p.name.clone());
    ui.label(format!(
        "{name}: {clips} clips, T = {frames}, K = {k} basis functions"
    ));
    ui.horizontal(|ui| {
        ui.label("method");
        for m in METHODS {
            if ui.selectable_label(state.method == m, m.label()).clicked() {
                state.method = m;
                state.invalidate();
                state.update_sample();
            }
        }
    });
    let max = clips.saturating_sub(1).clamp(1, 40);
    let r = ui.add(egui::Slider::new(&mut state.dims, 1..=max).text("dims"));
    if r.changed() {
        state.invalidate();
        state.update_sample();
    }
    let key = state.model_key();
    ui.horizontal(|ui| {
        let built = state.models.contains_key(&key);
        let busy = state.model_job.is_some();
        if ui
            .add_enabled(!built && !busy, egui::Button::new("Build"))
            .on_hover_text(
                "fit the reduction, the temporal model and the mixture in the background",
            )
            .clicked()
        {
            state.build_model();
        }
        if busy && ui.button("Cancel").clicked() {
            state.cancel_jobs();
        }
        if built {
            ui.label("built (cached for these settings)");
        }
    });
    if let Some((_, job)) = &state.model_job {
        let p = &job.progress;
        let mut text = format!("{} — {}", job.name, p.stage());
        if let Some((it, f)) = p.optimizer() {
            text.push_str(&format!(" · SFPCA iteration {it}, objective {f:.5}"));
        }
        ui.add(
            egui::ProgressBar::new(p.fraction().max(0.02))
                .text(text)
                .animate(true),
        );
    }
    if let Some(model) = state.current_model() {
        let report = model
            .sfpca_report
            .as_ref()
            .map(|r| {
                format!(
                    ", SFPCA {} iterations, objective {:.4} -> {:.4}",
                    r.iterations, r.objective_initial, r.objective
                )
            })
            .unwrap_or_default();
        ui.label(format!(
            "latent {} + {} temporal dims, {} mixture components{report}",
            model.spatial_dims(),
            model.temporal.dims(),
            model.gmm.components()
        ));
    }
    ui.separator();
    ui.horizontal(|ui| {
        ui.label("original vs reconstruction");
        for (c, n) in [
            (Compare::Off, "off"),
            (Compare::Overlay, "overlay"),
            (Compare::SideBySide, "side by side"),
        ] {
            if ui.selectable_label(state.view.compare == c, n).clicked() {
                state.view.compare = c;
                state.invalidate();
            }
        }
    });
    if ui
        .checkbox(
            &mut state.view.color_by_error,
            "colour joints by reconstruction error",
        )
        .changed()
    {
        state.invalidate();
    }
    ui.separator();
    curves(ui, state);
}

fn curves(ui: &mut egui::Ui, state: &mut AppState) {
    let index = state.primitive;
    ui.horizontal(|ui| {
        ui.strong("Error vs dims (Fig. 3)");
        let busy = state.curves_job.is_some();
        if ui
            .add_enabled(!busy, egui::Button::new("Compute error curves"))
            .on_hover_text("80 / 20 split, dims 1..15, each method fitted on the training clips")
            .clicked()
        {
            state.compute_curves();
        }
        if let Some((_, job)) = &state.curves_job {
            let progress = job.progress.clone();
            ui.add(egui::ProgressBar::new(progress.fraction()).show_percentage());
            if ui.button("Cancel").clicked() {
                progress.cancel();
            }
        }
    });
    let Some(rows) = state.curves.get(&index) else {
        return;
    };
    let cm = state
        .current_primitive()
        .and_then(|p| p.skeleton.units.cm_per_unit());
    let colors = [
        egui::Color32::from_rgb(90, 170, 255),
        egui::Color32::from_rgb(255, 160, 60),
        egui::Color32::from_rgb(110, 220, 120),
    ];
    let height = ((ui.available_height() - 40.0) / 2.0).clamp(120.0, 260.0);
    for (joint, title) in [(false, "feature space"), (true, "joint space")] {
        ui.label(if joint {
            format!(
                "{title} ({})",
                if cm.is_some() { "cm" } else { "file units" }
            )
        } else {
            title.to_string()
        });
        Plot::new(("curves", joint))
            .height(height)
            .legend(Legend::default())
            .x_axis_label("dims")
            .show(ui, |plot| {
                for (m, method) in METHODS.iter().enumerate() {
                    for split in [Split::Train, Split::Test] {
                        let pts: Vec<[f64; 2]> = rows
                            .iter()
                            .filter(|r| r.method == *method && r.split == split)
                            .map(|r| {
                                let v = if joint {
                                    r.errors.euclidean_error * cm.unwrap_or(1.0)
                                } else {
                                    r.errors.feature_error
                                };
                                [r.dims as f64, v]
                            })
                            .collect();
                        let style = if split == Split::Train {
                            LineStyle::Solid
                        } else {
                            LineStyle::dashed_loose()
                        };
                        plot.line(
                            Line::new(
                                format!("{} {}", method.label(), split.name()),
                                PlotPoints::from(pts),
                            )
                            .color(colors[m])
                            .style(style),
                        );
                    }
                }
            });
    }
}
