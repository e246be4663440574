//! The eframe application: lays out the panels around the viewport, gathers the commands they
//! push and applies them, and runs the per-frame bookkeeping (jobs, playback, scene).

use super::dialogs::DialogAction;
use super::panels;
use super::panels::latent::ScatterHits;
use super::panels::model::ModelPanel;
use super::state::Command;
use super::state::{AppState, DataSource};
use super::viewport::{Viewport, ViewportInput};

/// Which tab the right panel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tab {
    Model,
    Latent,
    Sampling,
    Scene,
}

/// The Motion Atlas explorer: the state, the viewport, and the panels' own view state.
pub struct MotionAtlasApp {
    pub state: AppState,
    pub viewport: Viewport,
    pub tab: Tab,
    pub scatter: ScatterHits,
    pub model_panel: ModelPanel,
    last_frame: Option<std::time::Instant>,
}

impl MotionAtlasApp {
    /// Creates the app (installing the wgpu viewport pipelines when there is a wgpu renderer) and
    /// starts loading `source`.
    pub fn new(cc: &eframe::CreationContext<'_>, source: DataSource) -> MotionAtlasApp {
        let wgpu = match cc.wgpu_render_state.as_ref() {
            Some(rs) => {
                super::viewport::install(rs);
                true
            }
            None => false,
        };
        let mut state = AppState::new(Some(cc.egui_ctx.clone()));
        state.apply(Command::Open(source));
        MotionAtlasApp::headless(state, wgpu)
    }

    /// An app around an existing state, without a window (benchmarks). `wgpu` says whether
    /// the viewport emits wgpu paint callbacks (as with a wgpu renderer) or painter lines.
    pub fn headless(state: AppState, wgpu: bool) -> MotionAtlasApp {
        MotionAtlasApp {
            state,
            viewport: Viewport::new(wgpu),
            tab: Tab::Model,
            scatter: ScatterHits::default(),
            model_panel: ModelPanel::default(),
            last_frame: None,
        }
    }

    fn menu(&mut self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        let state = &self.state;
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                let files = [
                    ("Open BVH files…", DialogAction::OpenFiles),
                    ("Open folder…", DialogAction::OpenFolder),
                    ("Open database (TOML)…", DialogAction::OpenDatabase),
                    ("Save database as…", DialogAction::SaveDatabase),
                ];
                panels::dialog_buttons(ui, &files, out);
                if ui.button("Open the demo").clicked() {
                    out.push(Command::Open(DataSource::Demo));
                }
                ui.separator();
                panels::dialog_buttons(ui, &[("Character…", DialogAction::OpenCharacter)], out);
                if let Some((path, _)) = state.files().character() {
                    let name = path.file_name().unwrap_or_default().to_string_lossy();
                    if ui
                        .button(format!("Clear the character ({name})"))
                        .on_hover_text("exports go back to the captures' skeleton")
                        .clicked()
                    {
                        out.push(Command::ClearCharacter);
                    }
                }
                ui.menu_button("Recent", |ui| {
                    for p in state.files().recent() {
                        if ui.button(p.display().to_string()).clicked() {
                            out.push(Command::Open(DataSource::from_paths(std::slice::from_ref(
                                p,
                            ))));
                        }
                    }
                });
            });
            ui.menu_button("View", |ui| {
                let mut follow = state.view().follow_root;
                if ui.checkbox(&mut follow, "follow root").changed() {
                    out.push(Command::SetFollowRoot(follow));
                }
                let mut shot = state.view().follow_shot;
                if ui
                    .checkbox(&mut shot, "follow walks and scenes")
                    .on_hover_text("the camera follows a walk's or a scene's root while it plays")
                    .changed()
                {
                    out.push(Command::SetFollowShot(shot));
                }
                let mut sample = state.view().show_sample;
                if ui.checkbox(&mut sample, "show the sample").changed() {
                    out.push(Command::SetShowSample(sample));
                }
                let mut log = state.view().show_log;
                if ui.checkbox(&mut log, "show the log").changed() {
                    out.push(Command::SetShowLog(log));
                }
                if ui.button("reset camera").clicked() {
                    self.viewport.camera = None;
                }
            });
            ui.separator();
            ui.label(format!(
                "Motion Atlas · {}",
                state.data().source().describe()
            ));
            if let Some(status) = state.jobs().status_line() {
                ui.spinner();
                ui.label(status);
                if ui
                    .small_button("cancel all")
                    .on_hover_text("cancel every background job")
                    .clicked()
                {
                    out.push(Command::CancelAll);
                }
            }
        });
    }
}

impl eframe::App for MotionAtlasApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.draw(ui);
    }
}

impl MotionAtlasApp {
    /// One frame of the whole UI: the panels draw from the state and push commands, which are
    /// applied once they have all drawn.
    pub fn draw(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let now = std::time::Instant::now();
        let dt = self
            .last_frame
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64().min(0.1));
        self.last_frame = Some(now);
        self.state.tick(dt);
        let mut out = Vec::new();
        panels::playback::shortcuts(&ctx, self.state.playback_mut());
        panels::data::handle_drops(&ctx, &mut out);
        egui::Panel::top("menu").show(ui, |ui| self.menu(ui, &mut out));
        let show_log = self.state.view().show_log;
        egui::Panel::bottom("playback")
            .resizable(true)
            .default_size(if show_log { 170.0 } else { 60.0 })
            .show(ui, |ui| {
                // The report is shared: the bar borrows the playhead while it draws the marks.
                let quality = self.state.shown_quality().cloned();
                let marks = quality.as_ref().map_or(&[][..], |q| &q.marks[..]);
                panels::playback::ui(ui, self.state.playback_mut(), marks);
                if show_log {
                    ui.separator();
                    panels::log::ui(ui, self.state.log());
                }
            });
        // Bounded panels: wide content (plots, long names) must not push the viewport away.
        let width = ctx.content_rect().width();
        egui::Panel::left("data")
            .resizable(true)
            .default_size(320.0)
            .size_range(200.0..=(0.3 * width).max(200.0))
            .show(ui, |ui| panels::data::ui(ui, &self.state, &mut out));
        egui::Panel::right("tools")
            .resizable(true)
            .default_size(440.0)
            .size_range(320.0..=(0.45 * width).max(320.0))
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    for (tab, name) in [
                        (Tab::Model, "Model"),
                        (Tab::Latent, "Latent"),
                        (Tab::Sampling, "Sampling"),
                        (Tab::Scene, "Scene"),
                    ] {
                        if ui.selectable_label(self.tab == tab, name).clicked() {
                            self.tab = tab;
                        }
                    }
                });
                ui.separator();
                let s = &self.state;
                match self.tab {
                    Tab::Model => panels::model::ui(ui, s, &mut self.model_panel, &mut out),
                    Tab::Latent => panels::latent::ui(ui, s, &mut self.scatter, &mut out),
                    Tab::Sampling => panels::sampling::ui(ui, s, &mut out),
                    Tab::Scene => panels::walk::ui(ui, s, &mut out),
                }
            });
        egui::CentralPanel::no_frame().show(ui, |ui| self.viewport_ui(ui, &mut out));
        panels::log::toasts(&ctx, self.state.log());
        self.state.apply_all(out);
        if self.state.playback().playing
            || self.state.any_job_running()
            || self.state.scene().pending()
        {
            ctx.request_repaint();
        }
    }

    fn viewport_ui(&mut self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        let state = &self.state;
        let fraction = state.playback().fraction();
        // On the Sampling tab the constraint target is shown and ctrl-drag moves it; on the
        // Scene tab the selected reach's target.
        let marker = match self.tab {
            Tab::Sampling if state.current_model().is_some() => Some(glam::DVec3::from_array(
                state.sampling().constraint().target,
            )),
            Tab::Scene => state.walk().reach_target(),
            _ => None,
        };
        let mut waypoints = state.walk().waypoints().to_vec();
        let targets = state.walk().reach_targets();
        let mut options = state.view().draw;
        let r = self.viewport.ui(
            ui,
            ViewportInput {
                scene: state.scene().shown(),
                fraction,
                follow_root: state.view().follow_root,
                follow_shot: state.view().follow_shot && state.walk().shown().is_some(),
                marker,
                targets: &targets,
                path: state.walk().path_mode().then_some(&mut waypoints),
                options: &mut options,
            },
        );
        if options != state.view().draw {
            out.push(Command::SetDrawOptions(options));
        }
        if let Some(p) = r.marker {
            out.push(if self.tab == Tab::Scene {
                Command::DragReachTarget(p)
            } else {
                Command::SetTarget(p.to_array())
            });
        }
        if r.path_changed {
            out.push(if r.path_dragging {
                Command::DragWaypoints(waypoints)
            } else {
                Command::SetWaypoints(waypoints)
            });
        }
        // A drag of a solved scene's waypoint or reach target ends with the full solve.
        let released = r.path_released || (r.marker_released && self.tab == Tab::Scene);
        if released && state.walk().result().is_some() && state.walk().running().is_none() {
            out.push(Command::SynthesizeWalk);
        }
        if let Some(pick) = r.picked {
            out.push(Command::Pick(pick));
        }
        if self.state.take_frame_request() {
            let targets = self.state.walk().reach_targets();
            self.viewport
                .frame_new_shot(self.state.scene().shown(), &targets);
        }
    }
}
