//! The Scene panel: a walk along waypoints (Path mode: placed and dragged on the ground in the
//! viewport, a solved scene following live), then reaches and stands in order; Synthesize
//! scene in the background with progress and Cancel, the result's figures, foot lock, and
//! export.

use crate::app::dialogs::DialogAction;
use crate::app::jobs::JobKind;
use crate::app::state::{AfterWalk, AppState, Command};

pub fn ui(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    let Some(db) = state.data().db() else {
        ui.label("Load data first.");
        return;
    };
    let names: Vec<&str> = state
        .walk_primitives()
        .into_iter()
        .filter(|&i| db.primitives[i].steps.is_some())
        .map(|i| db.primitives[i].name.as_str())
        .collect();
    if names.is_empty() {
        ui.label(
            "This database has no stance-step primitives (rule = \"steps\"); a walk chains them.",
        );
        return;
    }
    let walk = state.walk();
    ui.label(format!(
        "chains {} ({} models at {} dims, built on the way when missing)",
        names.join(" / "),
        state.models().method().label(),
        state.models().dims()
    ));
    ui.horizontal(|ui| {
        let mut path_mode = walk.path_mode();
        if ui
            .toggle_value(&mut path_mode, "Path mode")
            .on_hover_text(
                "click the ground to add a waypoint, drag one to move it (a solved walk follows \
                 live), right-click deletes it",
            )
            .changed()
        {
            out.push(Command::SetPathMode(path_mode));
        }
        ui.label(format!("{} waypoints", walk.waypoints().len()));
        if ui.button("Clear").clicked() {
            out.push(Command::SetWaypoints(Vec::new()));
        }
    });
    after_walk_ui(ui, state, out);
    let mut foot_lock = state.sampling().foot_lock();
    if ui
        .checkbox(&mut foot_lock, "foot lock (samples and walks)")
        .on_hover_text("pin the stance foot with two-bone IK while it is on the ground")
        .changed()
    {
        out.push(Command::SetFootLock(foot_lock));
    }
    ui.horizontal(|ui| {
        let busy = walk.running().is_some();
        let ready = walk.waypoints().len() >= 2;
        if ui
            .add_enabled(!busy && ready, egui::Button::new("Synthesize scene"))
            .clicked()
        {
            out.push(Command::SynthesizeWalk);
        }
    });
    if let Some(job) = walk.running() {
        let stage = job.progress.stage();
        super::job_row(ui, &job.progress, Some(stage), JobKind::Walk, out);
    }
    let Some(result) = walk.result() else {
        return;
    };
    let cm = result.take.skeleton.units.cm_per_unit();
    let (scale, units) = cm.map_or((1.0, "file units"), |c| (c, "cm"));
    ui.separator();
    ui.label(format!(
        "scene: {} steps, {} frames ({:.1} s), synthesized in {:.2} s",
        result.steps.len(),
        result.take.num_frames(),
        result.take.num_frames() as f64 * result.take.frame_time,
        result.seconds
    ));
    ui.label(format!(
        "waypoint errors ({units}): {}",
        result
            .waypoint_errors
            .iter()
            .map(|e| format!("{:.1}", e * scale))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if let Some(q) = state.walk().quality() {
        ui.add(egui::Label::new(q.line()).wrap()).on_hover_text(
            "the largest joint acceleration of each frame against the takes the primitives were \
             cut from (pooled); a pop is a frame above the captures' largest",
        );
    }
    // The first few warnings, the rest folded: a walk far off its models can have one per
    // step.
    const SHOWN: usize = 3;
    for w in result.warnings.iter().take(SHOWN) {
        warning(ui, w);
    }
    if result.warnings.len() > SHOWN {
        egui::CollapsingHeader::new(format!("{} more warnings", result.warnings.len() - SHOWN))
            .id_salt("more walk warnings")
            .show(ui, |ui| {
                for w in &result.warnings[SHOWN..] {
                    warning(ui, w);
                }
            });
    }
    ui.horizontal(|ui| {
        let mut show = walk.shown().is_some();
        if ui.checkbox(&mut show, "show the scene").changed() {
            out.push(Command::ShowWalk(show));
        }
        if ui
            .button("Export scene…")
            .on_hover_text("as BVH or binary glTF (.glb), on the character when one is loaded")
            .clicked()
        {
            out.push(Command::OpenDialog(DialogAction::ExportWalk));
        }
    });
}

/// The actions after the walk: each reach (selected: ctrl-drag moves its target) and stand,
/// with move-up and delete; buttons to add them.
fn after_walk_ui(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    let walk = state.walk();
    ui.label("then:");
    for (i, action) in walk.after().iter().enumerate() {
        ui.horizontal(|ui| {
            match action {
                AfterWalk::Reach { target } => {
                    let selected = walk.selected_reach() == Some(i);
                    if ui
                        .radio(selected, format!("reach {}", i + 1))
                        .on_hover_text("the right hand to the target; ctrl-drag moves it")
                        .clicked()
                    {
                        out.push(Command::SelectReach(Some(i)));
                    }
                    ui.label(format!(
                        "target {:.0}, {:.0}, {:.0}",
                        target.x, target.y, target.z
                    ));
                }
                AfterWalk::Stand { seconds } => {
                    ui.label(format!("stand {}", i + 1));
                    let mut s = *seconds;
                    if ui
                        .add(
                            egui::DragValue::new(&mut s)
                                .speed(0.05)
                                .range(0.1..=30.0)
                                .suffix(" s"),
                        )
                        .changed()
                    {
                        out.push(Command::SetStandSeconds(i, s));
                    }
                }
            }
            if ui
                .add_enabled(i > 0, egui::Button::new("Up"))
                .on_hover_text("one place earlier")
                .clicked()
            {
                out.push(Command::MoveAfterWalkUp(i));
            }
            if ui.button("Delete").clicked() {
                out.push(Command::RemoveAfterWalk(i));
            }
        });
    }
    ui.horizontal(|ui| {
        if ui
            .button("+ Reach")
            .on_hover_text("the right hand to a target after the walk (ctrl-drag moves it)")
            .clicked()
        {
            out.push(Command::AddReach);
        }
        if ui.button("+ Stand").clicked() {
            out.push(Command::AddStand);
        }
    });
}

/// A warning, wrapped to the panel's width.
fn warning(ui: &mut egui::Ui, text: &str) {
    ui.add(
        egui::Label::new(
            egui::RichText::new(format!("warning: {text}"))
                .color(egui::Color32::from_rgb(240, 190, 80)),
        )
        .wrap(),
    );
}
