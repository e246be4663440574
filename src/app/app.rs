//! The eframe application: lays out the panels around the viewport and runs the per-frame
//! bookkeeping (jobs, playback, scene).

use std::path::PathBuf;

use super::dialogs::{self, DialogAction};
use super::jobs::{Job, poll};
use super::panels;
use super::panels::latent::ScatterHits;
use super::panels::model::ModelPanel;
use super::state::{AppState, DataSource};
use super::viewport::{Viewport, ViewportInput};

/// Which tab the right panel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tab {
    Model,
    Latent,
    Sampling,
    Walk,
}

/// The Motion Atlas explorer.
pub struct MotionAtlasApp {
    pub state: AppState,
    pub viewport: Viewport,
    pub tab: Tab,
    pub scatter: ScatterHits,
    pub model_panel: ModelPanel,
    dialog: Option<(DialogAction, Job<Vec<PathBuf>>)>,
    last_frame: Option<std::time::Instant>,
    show_log: bool,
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
        state.open(source);
        MotionAtlasApp::headless(state, wgpu)
    }

    fn handle_dialog(&mut self, ctx: &egui::Context, request: Option<DialogAction>) {
        if let Some(action) = request
            && self.dialog.is_none()
        {
            self.dialog = Some((action, dialogs::open(action, ctx)));
        }
        let Some((action, job)) = &self.dialog else {
            return;
        };
        if !job.is_finished() {
            return;
        }
        let action = *action;
        let mut slot = self.dialog.take().map(|(_, j)| j);
        let Some((_, _, Ok(paths))) = poll(&mut slot) else {
            return;
        };
        let Some(first) = paths.first().cloned() else {
            return;
        };
        let s = &mut self.state;
        match action {
            DialogAction::OpenFiles | DialogAction::OpenFolder => s.open(DataSource::Files(paths)),
            DialogAction::OpenDatabase => s.open(DataSource::Database(first)),
            DialogAction::SaveDatabase => s.save_config(&first),
            DialogAction::ExportSample => s.export_sample_to(&first),
            DialogAction::ExportRandom => {
                let n = s.sampler.count;
                s.export_random(&first, n);
            }
            DialogAction::ExportGallery => s.export_gallery(&first),
            DialogAction::ExportWalk => s.export_walk(&first),
            DialogAction::SaveModel => s.save_model_file(&first),
            DialogAction::LoadModel => s.load_model_file(&first),
        }
    }

    fn menu(&mut self, ui: &mut egui::Ui, request: &mut Option<DialogAction>) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open BVH files…").clicked() {
                    *request = Some(DialogAction::OpenFiles);
                }
                if ui.button("Open folder…").clicked() {
                    *request = Some(DialogAction::OpenFolder);
                }
                if ui.button("Open database (TOML)…").clicked() {
                    *request = Some(DialogAction::OpenDatabase);
                }
                if ui.button("Save database as…").clicked() {
                    *request = Some(DialogAction::SaveDatabase);
                }
                if ui.button("Open the demo").clicked() {
                    self.state.open(DataSource::Demo);
                }
                ui.menu_button("Recent", |ui| {
                    for p in self.state.recent.clone() {
                        if ui.button(p.display().to_string()).clicked() {
                            self.state.open(DataSource::from_paths(&[p]));
                        }
                    }
                });
            });
            ui.menu_button("View", |ui| {
                ui.checkbox(&mut self.state.view.follow_root, "follow root");
                if ui
                    .checkbox(&mut self.state.view.show_sample, "show the sample")
                    .changed()
                {
                    self.state.invalidate();
                }
                ui.checkbox(&mut self.show_log, "show the log");
                if ui.button("reset camera").clicked() {
                    self.viewport.camera = None;
                }
            });
            ui.separator();
            ui.label(format!("Motion Atlas · {}", self.state.source.describe()));
            if self.state.any_job_running() {
                ui.spinner();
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
    /// An app around an existing state, without a window (benchmarks). `wgpu` says whether
    /// the viewport emits wgpu paint callbacks (as with a wgpu renderer) or painter lines.
    pub fn headless(state: AppState, wgpu: bool) -> MotionAtlasApp {
        MotionAtlasApp {
            state,
            viewport: Viewport::new(wgpu),
            tab: Tab::Model,
            scatter: ScatterHits::default(),
            model_panel: ModelPanel::default(),
            dialog: None,
            last_frame: None,
            show_log: true,
        }
    }

    /// One frame of the whole UI.
    pub fn draw(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let now = std::time::Instant::now();
        let dt = self
            .last_frame
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64().min(0.1));
        self.last_frame = Some(now);
        self.state.tick(dt);
        panels::playback::shortcuts(&ctx, &mut self.state);
        panels::data::handle_drops(&ctx, &mut self.state);
        let mut request = None;
        egui::Panel::top("menu").show(ui, |ui| self.menu(ui, &mut request));
        egui::Panel::bottom("playback")
            .resizable(true)
            .default_size(if self.show_log { 150.0 } else { 40.0 })
            .show(ui, |ui| {
                panels::playback::ui(ui, &mut self.state);
                if self.show_log {
                    ui.separator();
                    panels::log::ui(ui, &self.state);
                }
            });
        // Bounded panels: wide content (plots, long names) must not push the viewport away.
        let width = ctx.content_rect().width();
        egui::Panel::left("data")
            .resizable(true)
            .default_size(320.0)
            .size_range(200.0..=(0.3 * width).max(200.0))
            .show(ui, |ui| panels::data::ui(ui, &mut self.state));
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
                        (Tab::Walk, "Walk"),
                    ] {
                        if ui.selectable_label(self.tab == tab, name).clicked() {
                            self.tab = tab;
                        }
                    }
                });
                ui.separator();
                match self.tab {
                    Tab::Model => panels::model::ui(ui, &mut self.state, &mut self.model_panel),
                    Tab::Latent => panels::latent::ui(ui, &mut self.state, &mut self.scatter),
                    Tab::Sampling => panels::sampling::ui(ui, &mut self.state, &mut request),
                    Tab::Walk => panels::walk::ui(ui, &mut self.state, &mut request),
                }
            });
        egui::CentralPanel::no_frame().show(ui, |ui| {
            let fraction = self.state.playback.fraction();
            // On the Sampling tab the constraint target is shown and ctrl-drag moves it.
            let marker = (self.tab == Tab::Sampling && self.state.current_model().is_some())
                .then(|| glam::DVec3::from_array(self.state.sampler.target));
            let state = &mut self.state;
            let r = self.viewport.ui(
                ui,
                ViewportInput {
                    scene: &state.scene,
                    fraction,
                    follow_root: state.view.follow_root,
                    marker,
                    path: state.walk.path_mode.then_some(&mut state.walk.waypoints),
                    options: &mut state.view.draw,
                },
            );
            if let Some(p) = r.marker {
                state.sampler.target = p.to_array();
            }
            if r.path_changed {
                state.invalidate();
            }
            if let Some(pick) = r.picked {
                state.pick(pick);
            }
        });
        panels::log::toasts(&ctx, &self.state);
        self.handle_dialog(&ctx, request);
        if self.state.playback.playing || self.state.any_job_running() {
            ctx.request_repaint();
        }
    }
}
