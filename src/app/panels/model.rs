//! The model panel: method, dims and K; Build / Cancel with live progress; then the
//! researcher's views of the model shown: Fig. 3 error curves, feature weights, explained
//! variance and the mixture's BIC / AIC table.

use crate::app::jobs::JobKind;
use crate::app::state::Command;
use crate::app::state::{AppState, Compare};
use crate::reduce::{Method, SfpcaStart};

use super::methods::METHODS;
use super::{curves, research};

/// Which researcher's view the panel shows below the model controls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ModelView {
    /// Fig. 3: error vs dims, mean ± sd over folds, training and held-out.
    #[default]
    Curves,
    /// SFPCA weights beside the normalization weights, grouped by joint.
    Weights,
    /// Explained variance per component, per method.
    Variance,
    /// The mixture's BIC / AIC table.
    Mixture,
}

/// The panel's own state.
#[derive(Clone, Debug, Default)]
pub struct ModelPanel {
    pub view: ModelView,
}

pub fn ui(ui: &mut egui::Ui, state: &AppState, panel: &mut ModelPanel, out: &mut Vec<Command>) {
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
        // The linear methods, then the GPLVM (not in the error curves: a fit takes seconds).
        for m in METHODS.into_iter().chain([Method::Gplvm]) {
            if ui
                .selectable_label(state.models().method() == m, m.label())
                .clicked()
            {
                out.push(Command::SetMethod(m));
            }
        }
    });
    let max = clips.saturating_sub(1).clamp(1, 40);
    let mut dims = state.models().dims();
    if ui
        .add(egui::Slider::new(&mut dims, 1..=max).text("dims"))
        .changed()
    {
        out.push(Command::SetDims(dims));
    }
    if state.models().method() == Method::Sfpca {
        sfpca_start_choice(ui, state.models().sfpca_start(), out);
    }
    build_controls(ui, state, out);
    ui.separator();
    view_controls(ui, state, out);
    ui.separator();
    ui.horizontal(|ui| {
        for (view, label) in [
            (ModelView::Curves, "Error vs dims"),
            (ModelView::Weights, "Weights"),
            (ModelView::Variance, "Explained variance"),
            (ModelView::Mixture, "Mixture"),
        ] {
            if ui.selectable_label(panel.view == view, label).clicked() {
                panel.view = view;
            }
        }
    });
    match panel.view {
        ModelView::Curves => curves::ui(ui, state, out),
        // The weights of a large rig are taller than the panel: they scroll.
        ModelView::Weights => {
            egui::ScrollArea::vertical()
                .auto_shrink([false, false])
                .show(ui, |ui| research::weights(ui, state));
        }
        ModelView::Variance => research::explained_variance(ui, state),
        ModelView::Mixture => research::mixture(ui, state),
    }
}

fn build_controls(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    let key = state.model_key();
    ui.horizontal(|ui| {
        let built = state.models().contains(&key);
        let busy = state.models().building().is_some();
        if ui
            .add_enabled(!built && !busy, egui::Button::new("Build"))
            .on_hover_text(
                "fit the reduction, the temporal model and the mixture in the background",
            )
            .clicked()
        {
            out.push(Command::BuildModel);
        }
        if busy && ui.button("Cancel").clicked() {
            out.push(Command::Cancel(JobKind::Model));
        }
        if built {
            ui.label("built (cached for these settings)");
        }
    });
    if let Some((_, job)) = state.models().building() {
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
            .sfpca_report()
            .map(|r| {
                format!(
                    ", {} iterations from the {} weights, objective {:.4} -> {:.4}",
                    r.iterations,
                    r.start.name(),
                    r.objective_initial,
                    r.objective
                )
            })
            .unwrap_or_default();
        let weights = match model.reduction.method() {
            Method::Gplvm => "none (a GPLVM has no feature weights)",
            _ => model.reduction.weight_source().name(),
        };
        ui.label(format!(
            "latent {} + {} temporal dims, {} mixture components; weights: {weights}{report}",
            model.spatial_dims(),
            model.temporal.dims(),
            model.gmm.components(),
        ));
    }
}

fn view_controls(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    ui.horizontal(|ui| {
        ui.label("original vs reconstruction");
        for (c, n) in [
            (Compare::Off, "off"),
            (Compare::Overlay, "overlay"),
            (Compare::SideBySide, "side by side"),
            (Compare::Methods, "every method"),
        ] {
            if ui.selectable_label(state.view().compare == c, n).clicked() {
                out.push(Command::SetCompare(c));
            }
        }
    });
    let mut by_error = state.view().color_by_error;
    if ui
        .checkbox(&mut by_error, "colour joints by reconstruction error")
        .changed()
    {
        out.push(Command::SetColorByError(by_error));
    }
}

/// The SFPCA start choice (`--sfpca-start`); each entry's hover text says what it costs.
fn sfpca_start_choice(ui: &mut egui::Ui, current: SfpcaStart, out: &mut Vec<Command>) {
    ui.horizontal(|ui| {
        ui.label("SFPCA start").on_hover_text(
            "where the eq. 7 weight fit starts; more starts land in a poor basin less often",
        );
        for start in [SfpcaStart::Default, SfpcaStart::Both, SfpcaStart::Oracle] {
            if ui
                .selectable_label(current == start, start.name())
                .on_hover_text(start.cost())
                .clicked()
                && start != current
            {
                out.push(Command::SetSfpcaStart(start));
            }
        }
    });
}
