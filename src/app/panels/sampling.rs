//! The sampling panel: mixture component, one slider per latent dimension (±3 standard
//! deviations), random sample / reset, constrained synthesis, export and model files, and
//! the gallery. It reads the sampling part and pushes commands.

use crate::app::dialogs::DialogAction;
use crate::app::jobs::JobKind;
use crate::app::state::AppState;
use crate::app::state::Command;

pub fn ui(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    let Some(model) = state.current_model() else {
        ui.label("Build a model (Model tab) to sample it.");
        if ui.button("Load model file…").clicked() {
            out.push(Command::OpenDialog(DialogAction::LoadModel));
        }
        ui.separator();
        super::gallery::ui(ui, state, out);
        return;
    };
    let s = state.sampling();
    let mut units = s.units().to_vec();
    if units.len() != model.latent_dims() {
        units.resize(model.latent_dims(), 0.0);
        out.push(Command::SetLatent(units.clone()));
    }
    ui.horizontal(|ui| {
        ui.label("component");
        let text = match s.component() {
            None => "any (by weight)".to_string(),
            Some(c) => format!("{c} (weight {:.2})", model.gmm.weights[c]),
        };
        let mut component = s.component();
        egui::ComboBox::from_id_salt("component")
            .selected_text(text)
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut component, None, "any (by weight)");
                for (c, w) in model.gmm.weights.iter().enumerate() {
                    ui.selectable_value(&mut component, Some(c), format!("{c} (weight {w:.2})"));
                }
            });
        if component != s.component() {
            out.push(Command::SetComponent(component));
        }
    });
    ui.horizontal(|ui| {
        if ui.button("Random sample").clicked() {
            out.push(Command::RandomSample);
        }
        if ui.button("Reset to mean").clicked() {
            out.push(Command::ResetSample);
        }
        ui.label("seed");
        let mut seed = s.seed();
        if ui.add(egui::DragValue::new(&mut seed)).changed() {
            out.push(Command::SetSeed(seed));
        }
    });
    if let Some(sample) = s.sample() {
        ui.label(format!(
            "sample: {} frames, log-likelihood {:.2}",
            sample.num_frames,
            model.log_likelihood(&sample.latent)
        ));
    }
    let mut changed = false;
    let p = model.spatial_dims();
    egui::ScrollArea::vertical()
        .max_height((ui.available_height() - 230.0).max(120.0))
        .show(ui, |ui| {
            for (i, u) in units.iter_mut().enumerate() {
                let label = if i < p {
                    format!("latent {}", i + 1)
                } else {
                    format!("time {}", i - p + 1)
                };
                let r = ui.add(
                    egui::Slider::new(u, -3.0..=3.0)
                        .text(label)
                        .suffix(" σ")
                        .fixed_decimals(2),
                );
                changed |= r.changed();
            }
        });
    if changed {
        out.push(Command::SetLatent(units));
    }
    ui.separator();
    constraint(ui, state, &model, out);
    ui.separator();
    export(ui, state, out);
    ui.separator();
    super::gallery::ui(ui, state, out);
}

/// Constrained synthesis (eq. 8): joint, frame and target, and Synthesize.
fn constraint(
    ui: &mut egui::Ui,
    state: &AppState,
    model: &crate::stats::MotionModel,
    out: &mut Vec<Command>,
) {
    let s = state.sampling();
    let mut c = s.constraint();
    ui.strong("Constrained synthesis (eq. 8)");
    let joints: Vec<&str> = model
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    ui.horizontal(|ui| {
        ui.label("joint");
        egui::ComboBox::from_id_salt("constraint joint")
            .selected_text(joints.get(c.joint).copied().unwrap_or_default())
            .show_ui(ui, |ui| {
                for (j, n) in joints.iter().enumerate() {
                    ui.selectable_value(&mut c.joint, j, *n);
                }
            });
        ui.checkbox(&mut c.last_frame, "at the last frame");
        if !c.last_frame {
            ui.add(egui::DragValue::new(&mut c.frame).prefix("frame "));
        }
    });
    ui.horizontal(|ui| {
        ui.label("target");
        for (v, axis) in c.target.iter_mut().zip(["x", "y", "z"]) {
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
            && let Some(sample) = s.sample()
        {
            let d = model.reduction.feature_dims();
            let f = if c.last_frame {
                sample.num_frames - 1
            } else {
                c.frame.min(sample.num_frames - 1)
            };
            let mut pos = vec![glam::DVec3::ZERO; model.skeleton.num_joints()];
            crate::motion::features::frame_positions(
                &model.skeleton,
                &sample.features[f * d..(f + 1) * d],
                &mut pos,
            );
            c.target = pos[c.joint.min(pos.len() - 1)].to_array();
        }
    });
    if c != s.constraint() {
        out.push(Command::SetConstraint(c));
    }
    ui.horizontal(|ui| {
        let busy = s.synthesizing();
        if ui
            .add_enabled(!busy, egui::Button::new("Synthesize"))
            .clicked()
        {
            out.push(Command::Synthesize);
        }
        if busy {
            ui.spinner();
        }
    });
}

/// Exports of the sample and of N random samples, and model files.
fn export(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    let files = state.files();
    ui.strong("Export");
    ui.horizontal(|ui| {
        ui.label("folder");
        let mut dir = files.export_dir().to_string();
        if ui.text_edit_singleline(&mut dir).changed() {
            out.push(Command::SetExportDir(dir));
        }
    });
    let dir = std::path::PathBuf::from(files.export_dir());
    ui.horizontal(|ui| {
        if ui.button("Export sample to folder").clicked() {
            out.push(Command::ExportSampleInto(dir.clone()));
        }
        let mut count = state.sampling().count();
        if ui
            .add(
                egui::DragValue::new(&mut count)
                    .range(1..=10_000)
                    .prefix("N = "),
            )
            .changed()
        {
            out.push(Command::SetSampleCount(count));
        }
        if ui.button("Export N random").clicked() {
            out.push(Command::ExportRandom(dir.clone()));
        }
    });
    if let Some(job) = files.running() {
        super::job_row(
            ui,
            &job.progress,
            Some(job.name.clone()),
            JobKind::File,
            out,
        );
    }
    let dialogs = [
        ("Export sample as…", DialogAction::ExportSample),
        ("Export N random into…", DialogAction::ExportRandom),
        ("Save model…", DialogAction::SaveModel),
        ("Load model…", DialogAction::LoadModel),
    ];
    ui.horizontal_wrapped(|ui| super::dialog_buttons(ui, &dialogs, out));
}
