//! The walk panel: Path mode (waypoints on the ground in the viewport), Synthesize walk in the
//! background with progress and Cancel, the result's figures, foot lock, and export.

use crate::app::dialogs::DialogAction;
use crate::app::state::AppState;

pub fn ui(ui: &mut egui::Ui, state: &mut AppState, dialog: &mut Option<DialogAction>) {
    if state.db.is_none() {
        ui.label("Load data first.");
        return;
    }
    let steps = state.step_primitives();
    let names: Vec<String> = state
        .db
        .as_ref()
        .map(|db| {
            steps
                .iter()
                .map(|&i| db.primitives[i].name.clone())
                .collect()
        })
        .unwrap_or_default();
    if names.is_empty() {
        ui.label(
            "This database has no stance-step primitives (rule = \"steps\"); a walk chains them.",
        );
        return;
    }
    ui.label(format!(
        "chains {} ({} models at {} dims, built on the way when missing)",
        names.join(" / "),
        state.method.label(),
        state.dims
    ));
    ui.horizontal(|ui| {
        if ui
            .toggle_value(&mut state.walk.path_mode, "Path mode")
            .on_hover_text(
                "click the ground to add a waypoint, drag one to move it, right-click deletes it",
            )
            .changed()
        {
            state.invalidate();
        }
        ui.label(format!("{} waypoints", state.walk.waypoints.len()));
        if ui.button("Clear").clicked() {
            state.walk.waypoints.clear();
            state.invalidate();
        }
    });
    if ui
        .checkbox(
            &mut state.sampler.foot_lock,
            "foot lock (samples and walks)",
        )
        .on_hover_text("pin the stance foot with two-bone IK while it is on the ground")
        .changed()
    {
        state.invalidate();
    }
    ui.horizontal(|ui| {
        let busy = state.walk.job.is_some();
        let ready = state.walk.waypoints.len() >= 2;
        if ui
            .add_enabled(!busy && ready, egui::Button::new("Synthesize walk"))
            .clicked()
        {
            state.synthesize_walk();
        }
        if let Some(job) = &state.walk.job {
            let progress = job.progress.clone();
            ui.add(
                egui::ProgressBar::new(progress.fraction().max(0.02))
                    .text(progress.stage())
                    .animate(true),
            );
            if ui.button("Cancel").clicked() {
                progress.cancel();
            }
        }
    });
    let Some(walk) = state.walk.result.clone() else {
        return;
    };
    let cm = walk.take.skeleton.units.cm_per_unit();
    let (scale, units) = cm.map_or((1.0, "file units"), |c| (c, "cm"));
    ui.separator();
    ui.label(format!(
        "walk: {} steps, {} frames ({:.1} s), synthesized in {:.2} s",
        walk.steps.len(),
        walk.take.num_frames(),
        walk.take.num_frames() as f64 * walk.take.frame_time,
        walk.seconds
    ));
    ui.label(format!(
        "waypoint errors ({units}): {}",
        walk.waypoint_errors
            .iter()
            .map(|e| format!("{:.1}", e * scale))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    for w in &walk.warnings {
        ui.colored_label(
            egui::Color32::from_rgb(240, 190, 80),
            format!("warning: {w}"),
        );
    }
    ui.horizontal(|ui| {
        let mut show = state.walk.show;
        if ui.checkbox(&mut show, "show the walk").changed() {
            if show {
                let fps = 1.0 / walk.take.frame_time;
                state.playback.set_frames(walk.take.num_frames(), fps);
                state.walk.show = true;
                state.invalidate();
            } else {
                state.hide_walk();
            }
        }
        if ui.button("Export walk as BVH…").clicked() {
            *dialog = Some(DialogAction::ExportWalk);
        }
    });
}
