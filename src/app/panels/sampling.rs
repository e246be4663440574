//! The sampling panel: mixture component, one slider per latent dimension (±3 standard
//! deviations), random sample / reset, constrained synthesis, export and model files, and
//! the gallery.

use crate::app::dialogs::DialogAction;
use crate::app::state::AppState;

pub fn ui(ui: &mut egui::Ui, state: &mut AppState, dialog: &mut Option<DialogAction>) {
    let Some(model) = state.current_model() else {
        ui.label("Build a model (Model tab) to sample it.");
        if ui.button("Load model file…").clicked() {
            *dialog = Some(DialogAction::LoadModel);
        }
        ui.separator();
        super::gallery::ui(ui, state, dialog);
        return;
    };
    if state.sampler.units.len() != model.latent_dims() {
        state.update_sample();
    }
    ui.horizontal(|ui| {
        ui.label("component");
        let text = match state.sampler.component {
            None => "any (by weight)".to_string(),
            Some(c) => format!("{c} (weight {:.2})", model.gmm.weights[c]),
        };
        egui::ComboBox::from_id_salt("component")
            .selected_text(text)
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut state.sampler.component, None, "any (by weight)");
                for (c, w) in model.gmm.weights.iter().enumerate() {
                    ui.selectable_value(
                        &mut state.sampler.component,
                        Some(c),
                        format!("{c} (weight {w:.2})"),
                    );
                }
            });
    });
    ui.horizontal(|ui| {
        if ui.button("Random sample").clicked() {
            state.random_sample();
        }
        if ui.button("Reset to mean").clicked() {
            state.reset_sample();
        }
        ui.label("seed");
        ui.add(egui::DragValue::new(&mut state.sampler.seed));
    });
    if let Some(s) = &state.sampler.sample {
        ui.label(format!(
            "sample: {} frames, log-likelihood {:.2}",
            s.num_frames,
            model.log_likelihood(&s.latent)
        ));
    }
    let mut changed = false;
    let p = model.spatial_dims();
    egui::ScrollArea::vertical()
        .max_height((ui.available_height() - 230.0).max(120.0))
        .show(ui, |ui| {
            for i in 0..state.sampler.units.len() {
                let label = if i < p {
                    format!("latent {}", i + 1)
                } else {
                    format!("time {}", i - p + 1)
                };
                let r = ui.add(
                    egui::Slider::new(&mut state.sampler.units[i], -3.0..=3.0)
                        .text(label)
                        .suffix(" σ")
                        .fixed_decimals(2),
                );
                changed |= r.changed();
            }
        });
    if changed {
        state.update_sample();
    }
    ui.separator();
    ui.strong("Constrained synthesis (eq. 8)");
    let joints: Vec<String> = model
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.clone())
        .collect();
    ui.horizontal(|ui| {
        ui.label("joint");
        egui::ComboBox::from_id_salt("constraint joint")
            .selected_text(joints.get(state.sampler.joint).cloned().unwrap_or_default())
            .show_ui(ui, |ui| {
                for (j, n) in joints.iter().enumerate() {
                    ui.selectable_value(&mut state.sampler.joint, j, n);
                }
            });
        ui.checkbox(&mut state.sampler.last_frame, "at the last frame");
        if !state.sampler.last_frame {
            ui.add(egui::DragValue::new(&mut state.sampler.frame).prefix("frame "));
        }
    });
    ui.horizontal(|ui| {
        ui.label("target");
        for (v, axis) in state.sampler.target.iter_mut().zip(["x", "y", "z"]) {
            ui.add(
                egui::DragValue::new(v)
                    .speed(0.5)
                    .prefix(format!("{axis} ")),
            );
        }
        if ui
            .button("use current pose")
            .on_hover_text("the joint's position in the sample at that frame")
            .clicked()
            && let Some(s) = &state.sampler.sample
        {
            let d = model.reduction.feature_dims();
            let f = if state.sampler.last_frame {
                s.num_frames - 1
            } else {
                state.sampler.frame.min(s.num_frames - 1)
            };
            let mut pos = vec![glam::DVec3::ZERO; model.skeleton.num_joints()];
            crate::motion::features::frame_positions(
                &model.skeleton,
                &s.features[f * d..(f + 1) * d],
                &mut pos,
            );
            state.sampler.target = pos[state.sampler.joint.min(pos.len() - 1)].to_array();
        }
    });
    ui.horizontal(|ui| {
        let busy = state.synth_job.is_some();
        if ui
            .add_enabled(!busy, egui::Button::new("Synthesize"))
            .clicked()
        {
            state.synthesize();
        }
        if busy {
            ui.spinner();
        }
    });
    ui.separator();
    ui.strong("Export");
    ui.horizontal(|ui| {
        ui.label("folder");
        ui.text_edit_singleline(&mut state.export_dir);
    });
    ui.horizontal(|ui| {
        if ui.button("Export sample to folder").clicked() {
            let dir = std::path::PathBuf::from(&state.export_dir);
            state.export_sample(&dir);
        }
        ui.add(
            egui::DragValue::new(&mut state.sampler.count)
                .range(1..=10_000)
                .prefix("N = "),
        );
        if ui.button("Export N random").clicked() {
            let dir = std::path::PathBuf::from(&state.export_dir);
            let n = state.sampler.count;
            state.export_random(&dir, n);
        }
    });
    if let Some(job) = &state.file_job {
        let progress = job.progress.clone();
        ui.horizontal(|ui| {
            ui.add(
                egui::ProgressBar::new(progress.fraction().max(0.02))
                    .text(job.name.clone())
                    .animate(true),
            );
            if ui.button("Cancel").clicked() {
                progress.cancel();
            }
        });
    }
    ui.horizontal(|ui| {
        if ui.button("Export sample as…").clicked() {
            *dialog = Some(DialogAction::ExportSample);
        }
        if ui.button("Export N random into…").clicked() {
            *dialog = Some(DialogAction::ExportRandom);
        }
    });
    ui.horizontal(|ui| {
        if ui.button("Save model…").clicked() {
            *dialog = Some(DialogAction::SaveModel);
        }
        if ui.button("Load model…").clicked() {
            *dialog = Some(DialogAction::LoadModel);
        }
    });
    ui.separator();
    super::gallery::ui(ui, state, dialog);
}
