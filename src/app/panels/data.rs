//! The left panel: the data source, primitives with their cutting rule, and clips. It reads
//! the data part and pushes commands.

use crate::app::state::Command;
use crate::app::state::{AppState, DataSource};
use crate::database::{FolderReport, PreparedDatabase, Rule};

fn primitive_row(
    ui: &mut egui::Ui,
    state: &AppState,
    db: &PreparedDatabase,
    i: usize,
    out: &mut Vec<Command>,
) {
    let p = &db.primitives[i];
    let text = format!(
        "{} ({} clips, T = {}, K = {})",
        p.name,
        p.num_clips(),
        p.frames,
        p.basis_size
    );
    if ui
        .selectable_label(state.data().primitive_index() == i, text)
        .clicked()
    {
        out.push(Command::SelectPrimitive(i));
    }
}

/// Opened files and folders: one section per skeleton group with its primitives and files,
/// then the files not used, each with its reason.
fn groups(
    ui: &mut egui::Ui,
    state: &AppState,
    db: &PreparedDatabase,
    folder: &FolderReport,
    out: &mut Vec<Command>,
) {
    for (g, group) in folder.scan.groups.iter().enumerate() {
        ui.label(
            egui::RichText::new(format!(
                "group {} · {} files · {} joints · {} · {} names · {} fps",
                group.name,
                group.files.len(),
                group.joints,
                group.units.short_name(),
                group.family,
                rate(group.fps)
            ))
            .color(ui.visuals().strong_text_color()),
        );
        ui.indent(("group", g), |ui| {
            for i in folder.group_primitives(g) {
                primitive_row(ui, state, db, i, out);
            }
            egui::CollapsingHeader::new(format!("files of {}", group.name))
                .id_salt(("group files", g))
                .show(ui, |ui| {
                    for ((f, clips), fps) in group
                        .files
                        .iter()
                        .zip(&folder.file_clips[g])
                        .zip(&group.file_fps)
                    {
                        let name = f.file_name().unwrap_or_default().to_string_lossy();
                        let resampled = if (fps - group.fps).abs() > 1e-6 * group.fps {
                            format!(", {} fps resampled", rate(*fps))
                        } else {
                            String::new()
                        };
                        ui.label(format!("{name}: {clips} clips{resampled}"))
                            .on_hover_text(f.display().to_string());
                    }
                });
        });
    }
    if !folder.scan.unplaced.is_empty() {
        egui::CollapsingHeader::new(format!("{} file(s) not used", folder.scan.unplaced.len()))
            .id_salt("unplaced files")
            .show(ui, |ui| {
                for u in &folder.scan.unplaced {
                    let name = u.file.file_name().unwrap_or_default().to_string_lossy();
                    ui.label(
                        egui::RichText::new(format!("{name}: {}", u.reason))
                            .color(ui.visuals().warn_fg_color),
                    )
                    .on_hover_text(u.file.display().to_string());
                }
            });
    }
}

pub fn ui(ui: &mut egui::Ui, state: &AppState, out: &mut Vec<Command>) {
    ui.heading("Data");
    let data = state.data();
    ui.label(format!("source: {}", data.source().describe()));
    if let Some(job) = data.loading() {
        ui.horizontal(|ui| {
            ui.spinner();
            // Truncated: a long stage (a file's name) must not widen the resizable panel and
            // push the viewport.
            ui.add(egui::Label::new(format!("{}: {}", job.name, job.progress.stage())).truncate());
        });
        ui.add(egui::ProgressBar::new(job.progress.fraction()).show_percentage());
    }
    let Some(db) = data.db() else {
        ui.label("No database loaded.");
        return;
    };
    ui.separator();
    ui.label(egui::RichText::new(format!("{} — primitives", db.name)).strong());
    match data.folder() {
        Some(folder) => groups(ui, state, db, folder, out),
        None => {
            for i in 0..db.primitives.len() {
                primitive_row(ui, state, db, i, out);
            }
        }
    }
    let Some(p) = data.current() else {
        return;
    };
    ui.separator();
    if let Some(pc) = data
        .config()
        .and_then(|c| c.primitives.get(data.primitive_index()))
    {
        let current = pc.rule;
        ui.horizontal(|ui| {
            ui.label("cutting rule");
            for (rule, name) in [
                (Rule::Whole, "whole"),
                (Rule::Segments, "segments"),
                (Rule::Steps, "steps"),
            ] {
                let enabled =
                    rule != Rule::Segments || pc.segments.is_some() || pc.annotations.is_some();
                if ui
                    .add_enabled(enabled, egui::Button::selectable(current == rule, name))
                    .on_disabled_hover_text("needs a segments CSV or annotation file")
                    .clicked()
                    && rule != current
                {
                    out.push(Command::SetRule(rule));
                }
            }
        });
    }
    timeline(ui, state, p, out);
    ui.separator();
    ui.horizontal(|ui| {
        ui.label("filter");
        let mut filter = data.filter().to_string();
        if ui.text_edit_singleline(&mut filter).changed() {
            out.push(Command::SetFilter(filter));
        }
    });
    let rows = data.filtered_clips();
    ui.horizontal(|ui| {
        ui.label(format!("{} of {} clips", rows.len(), p.num_clips()));
        if ui.button("show all (≤ 50)").clicked() {
            out.push(Command::SelectClips(
                rows.iter().copied().take(50).collect(),
            ));
        }
    });
    let fps = p.fps();
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show_rows(ui, 18.0, rows.len(), |ui, range| {
            ui.style_mut().wrap_mode = Some(egui::TextWrapMode::Truncate);
            for &i in &rows[range] {
                let c = &p.clips[i];
                let frames = c.end - c.start;
                let source = std::path::Path::new(&c.source)
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let text = format!(
                    "{}  {} f, {:.2} s  {source}",
                    c.name,
                    frames,
                    frames as f64 / fps.max(1e-9)
                );
                let r = ui.selectable_label(data.selected().contains(&i), text);
                if r.clicked() {
                    let add = ui.input(|i| i.modifiers.command || i.modifiers.shift);
                    out.push(Command::SelectClip { clip: i, add });
                }
            }
        });
}

/// The clips cut from the first selected clip's source take, on a timeline of that take.
fn timeline(
    ui: &mut egui::Ui,
    state: &AppState,
    p: &crate::database::Primitive,
    out: &mut Vec<Command>,
) {
    let data = state.data();
    let Some(&first) = data.selected().iter().next() else {
        return;
    };
    let source = &p.clips[first].source;
    ui.horizontal(|ui| {
        if data.take().is_some() {
            if ui.button("back to the clips").clicked() {
                out.push(Command::CloseTake);
            }
        } else if data.take_loading() {
            ui.spinner();
        } else if ui
            .button("play the whole take")
            .on_hover_text("the source file with its cut clips marked below")
            .clicked()
        {
            out.push(Command::PlayTake);
        }
    });
    let clips: Vec<(usize, &crate::database::ClipInfo)> = p
        .clips
        .iter()
        .enumerate()
        .filter(|(_, c)| &c.source == source)
        .collect();
    let end = clips.iter().map(|(_, c)| c.end).max().unwrap_or(1).max(1) as f32;
    let name = std::path::Path::new(source)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    ui.label(format!(
        "{name}: {} clips on the take's timeline",
        clips.len()
    ));
    if let Some(q) = data.take().and_then(|t| t.quality.as_ref()) {
        ui.add(egui::Label::new(q.line()).wrap()).on_hover_text(
            "the largest joint acceleration of each frame, from the take's forward kinematics; a \
             pop is a frame above 15,000 cm/s²",
        );
    }
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 16.0), egui::Sense::click());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, egui::Color32::from_gray(45));
    let mut clicked = None;
    for (i, c) in clips {
        let x0 = rect.left() + rect.width() * c.start as f32 / end;
        let x1 = rect.left() + rect.width() * c.end as f32 / end;
        let color = if data.selected().contains(&i) {
            egui::Color32::from_rgb(255, 180, 60)
        } else {
            egui::Color32::from_rgb(80, 140, 220)
        };
        painter.rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(x0 + 0.5, rect.top() + 2.0),
                egui::pos2(x1 - 0.5, rect.bottom() - 2.0),
            ),
            1.0,
            color,
        );
        if response.clicked()
            && response
                .interact_pointer_pos()
                .is_some_and(|at| (x0..x1).contains(&at.x))
        {
            clicked = Some(i);
        }
    }
    // The playhead of the whole take.
    if let Some(view) = data.take() {
        let frames = view.take.num_frames().max(1) as f32;
        let x = rect.left()
            + rect.width() * (state.playback().fraction() as f32 * (frames - 1.0)) / end;
        painter.vline(
            x,
            rect.y_range(),
            egui::Stroke::new(2.0, egui::Color32::WHITE),
        );
    }
    if let Some(i) = clicked {
        out.push(Command::CloseTake);
        out.push(Command::SelectClip {
            clip: i,
            add: false,
        });
    }
}

/// Opens paths dropped on the window.
pub fn handle_drops(ctx: &egui::Context, out: &mut Vec<Command>) {
    let dropped: Vec<std::path::PathBuf> = ctx.input(|i| {
        i.raw
            .dropped_files
            .iter()
            .map(|f| f.path().to_path_buf())
            .filter(|p| !p.as_os_str().is_empty())
            .collect()
    });
    if dropped.is_empty() {
        return;
    }
    out.push(Command::Open(DataSource::from_paths(&dropped)));
}

/// A frame rate for display: whole rates without decimals (`120`, `29.97`).
fn rate(fps: f64) -> String {
    if (fps - fps.round()).abs() < 0.005 {
        format!("{}", fps.round())
    } else {
        format!("{fps:.2}")
    }
}
