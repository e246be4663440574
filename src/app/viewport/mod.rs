//! The 3-D viewport: shaded skeletons over a ground with grid and contact shadows, trails,
//! onion skin, an orbit / pan / zoom camera with framing and presets, and picking. The
//! frame is built on the CPU as batches ([`batch`]) and drawn by wgpu ([`render`]) through an
//! egui-wgpu paint callback, or, without a wgpu renderer, by egui's painter with the same
//! projection.

pub mod batch;
pub mod camera;
mod overlay;
mod pipelines;
mod projection;
pub mod render;

pub use pipelines::install;
pub use projection::grid_spacing;
use projection::{distance_to_segment, project, unproject_on, unproject_on_plane};

use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Sense};
use glam::DVec3;

use crate::motion::Skeleton;

use super::scene::{Pick, Stage};
use super::state::{BodyShown, DrawOptions};
use batch::FrameBatch;
use camera::{CameraPreset, OrbitCamera};
use overlay::paint_batch;

/// Background of the viewport (gamma space).
pub const BACKGROUND: Color32 = Color32::from_rgb(24, 26, 30);

/// Viewport state kept between frames.
pub struct Viewport {
    pub camera: Option<OrbitCamera>,
    /// Whether the wgpu pipeline was installed (else the painter draws).
    pub wgpu: bool,
    /// Where the viewport was drawn last frame.
    pub last_rect: Option<Rect>,
    batch: Arc<FrameBatch>,
    /// The waypoint being dragged in path mode.
    dragging: Option<usize>,
    /// Whether the marker was being dragged last frame.
    marker_dragging: bool,
    /// The projection of the last frame (for picking).
    last_view_proj: Option<(glam::DMat4, DVec3)>,
    /// The floor height of the last frame.
    last_floor: f64,
    /// The user took the camera (a pan, or "frame all"): a walk or scene is no longer
    /// followed until F, a reset or the next new walk.
    shot_follow_paused: bool,
    /// The camera is catching up with a walk's root that neared the edge of the view.
    shot_catching_up: bool,
}

/// Where a followed walk's root starts pulling the camera: its larger normalized screen
/// coordinate (0 the centre, 1 the edge) beyond this.
const CATCH_UP_FROM: f64 = 0.7;
/// Where the camera stops catching up: the root back within this of the centre.
const CAUGHT_UP_AT: f64 = 0.15;

/// How far from the centre `p` projects: the larger of |x| and |y| in normalized device
/// coordinates, `None` behind the camera.
fn root_offset(view_proj: glam::DMat4, p: DVec3) -> Option<f64> {
    let c = view_proj * p.extend(1.0);
    (c.w > 1e-9).then(|| (c.x / c.w).abs().max((c.y / c.w).abs()))
}

/// What the user did in the viewport this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewportResponse {
    /// The constraint marker's new position, when it was moved.
    pub marker: Option<DVec3>,
    /// Whether a waypoint was added, moved or deleted.
    pub path_changed: bool,
    /// Whether the change is a waypoint being dragged (a live edit).
    pub path_dragging: bool,
    /// Whether a waypoint drag ended this frame.
    pub path_released: bool,
    /// Whether the marker is being dragged (ctrl-drag), and whether that drag ended.
    pub marker_dragging: bool,
    pub marker_released: bool,
    /// The actor a click picked (gallery clips and samples, compared clips).
    pub picked: Option<Pick>,
}

/// Pixels within which a click picks a waypoint.
const PICK_PIXELS: f32 = 12.0;

/// What the viewport is asked to draw and edit this frame.
pub struct ViewportInput<'a> {
    pub scene: &'a Stage,
    pub fraction: f64,
    /// The camera follows the first actor's root (smoothed): View ▸ follow root.
    pub follow_root: bool,
    /// The same while a walk or scene is shown (View ▸ follow walks and scenes), unless the
    /// user took the camera.
    pub follow_shot: bool,
    /// Points beside the actors and the path that "frame all" includes (a scene's reach
    /// targets).
    pub targets: &'a [DVec3],
    /// A constraint target, drawn as a cross; ctrl-click or ctrl-drag moves it.
    pub marker: Option<DVec3>,
    /// Path mode: the waypoints to edit.
    pub path: Option<&'a mut Vec<DVec3>>,
    pub options: &'a mut DrawOptions,
}

impl Viewport {
    pub fn new(wgpu: bool) -> Viewport {
        Viewport {
            camera: None,
            wgpu,
            last_rect: None,
            batch: Arc::new(FrameBatch::default()),
            dragging: None,
            marker_dragging: false,
            last_view_proj: None,
            last_floor: 0.0,
            shot_follow_paused: false,
            shot_catching_up: false,
        }
    }

    /// The screen position of a world point in the last drawn frame.
    pub fn screen_of(&self, p: DVec3) -> Option<Pos2> {
        let (rect, (vp, _)) = (self.last_rect?, self.last_view_proj?);
        project(vp, rect, p)
    }

    /// The ground point (on the floor of the last frame) under a screen position.
    pub fn ground_at(&self, at: Pos2, up: DVec3) -> Option<DVec3> {
        let (rect, (vp, eye)) = (self.last_rect?, self.last_view_proj?);
        unproject_on(vp, rect, at, eye, up * self.last_floor, up)
    }

    /// The batches built in the last frame.
    pub fn batch(&self) -> &FrameBatch {
        &self.batch
    }

    /// Line vertices built in the last frame.
    pub fn vertex_count(&self) -> usize {
        self.batch.lines.len()
    }

    /// Camera presets, framing and display toggles, drawn above the viewport.
    fn toolbar(
        &mut self,
        ui: &mut egui::Ui,
        scene: &Stage,
        fraction: f64,
        targets: &[DVec3],
        o: &mut DrawOptions,
    ) {
        let frame = egui::Frame::new()
            .fill(ui.visuals().panel_fill)
            .inner_margin(egui::Margin::symmetric(6, 3));
        frame.show(ui, |ui| {
            ui.set_width(ui.available_width());
            ui.horizontal_wrapped(|ui| self.toolbar_row(ui, scene, fraction, targets, o));
        });
    }

    fn toolbar_row(
        &mut self,
        ui: &mut egui::Ui,
        scene: &Stage,
        fraction: f64,
        targets: &[DVec3],
        o: &mut DrawOptions,
    ) {
        {
            if ui
                .button("frame")
                .on_hover_text("frame the skeletons (F)")
                .clicked()
            {
                self.frame_all(scene, fraction, o.in_place);
                self.shot_follow_paused = false;
            }
            if ui
                .button("frame all")
                .on_hover_text("frame the whole clip, walk or scene: every frame, the path and the targets (shift+F)")
                .clicked()
            {
                self.frame_whole(scene, targets);
                self.shot_follow_paused = true;
            }
            for (preset, name) in [
                (CameraPreset::Front, "front"),
                (CameraPreset::Side, "side"),
                (CameraPreset::Top, "top"),
            ] {
                if ui.button(name).clicked()
                    && let Some(c) = &mut self.camera
                {
                    c.preset(preset);
                }
            }
            ui.separator();
            ui.toggle_value(&mut o.wireframe, "wireframe");
            ui.toggle_value(&mut o.trails, "trails");
            ui.toggle_value(&mut o.onion, "onion skin");
            ui.toggle_value(&mut o.in_place, "in place");
            ui.toggle_value(&mut o.contacts, "contacts");
            if scene.actors.iter().any(|a| a.skin.is_some()) {
                ui.separator();
                for (body, name, hover) in [
                    (BodyShown::Mesh, "mesh", "the character's own skinned mesh"),
                    (
                        BodyShown::Bones,
                        "bones",
                        "the skeleton's bones, as for a capture",
                    ),
                    (BodyShown::Both, "both", "the mesh with the bones inside it"),
                ] {
                    ui.selectable_value(&mut o.body, body, name)
                        .on_hover_text(hover);
                }
            }
        }
    }

    /// Points the camera at everything the scene shows over its whole time: every actor at
    /// every frame, the path and `targets` (a new walk, which leaves the view of its first
    /// pose; "frame all", shift+F).
    pub fn frame_whole(&mut self, scene: &Stage, targets: &[DVec3]) {
        self.frame_box_of(scene, targets);
    }

    /// [`Self::frame_whole`] for a new walk or scene, which is then followed as it plays.
    pub fn frame_new_shot(&mut self, scene: &Stage, targets: &[DVec3]) {
        self.frame_box_of(scene, targets);
        self.shot_follow_paused = false;
    }

    fn frame_box_of(&mut self, scene: &Stage, targets: &[DVec3]) {
        let (Some(sk), Some(camera)) = (&scene.skeleton, &mut self.camera) else {
            return;
        };
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let points = scene
            .actors
            .iter()
            .flat_map(|a| a.positions.iter().map(move |p| *p + a.offset))
            .chain(scene.path.iter().map(|p| scene.on_floor(*p)))
            .chain(targets.iter().copied());
        for p in points {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let aspect = self
            .last_rect
            .map_or(1.6, |r| (r.width() / r.height().max(1.0)) as f64);
        if lo.x.is_finite() {
            camera.frame_box(lo, hi, sk.height, aspect);
        }
    }

    /// Points the camera at every actor's current pose.
    pub fn frame_all(&mut self, scene: &Stage, fraction: f64, in_place: bool) {
        let (Some(sk), Some(camera)) = (&scene.skeleton, &mut self.camera) else {
            return;
        };
        let (nj, up) = (sk.num_joints(), sk.up.vector());
        let mut pose = Vec::new();
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for a in &scene.actors {
            a.shown_pose_at(fraction, nj, up, in_place, &mut pose);
            for p in &pose {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
        let aspect = self
            .last_rect
            .map_or(1.6, |r| (r.width() / r.height().max(1.0)) as f64);
        if lo.x.is_finite() {
            camera.frame_box(lo, hi, sk.height, aspect);
        }
    }

    /// Draws the scene into the remaining space of `ui`.
    ///
    /// With a marker, ctrl-click or ctrl-drag moves it in the plane through it facing the
    /// camera, and the new position is returned. With a path (path mode), a click on the
    /// ground adds a waypoint, dragging one moves it and a right-click deletes it; orbiting
    /// then needs no primary drag. Otherwise a click on a pickable actor picks it.
    pub fn ui(&mut self, ui: &mut egui::Ui, input: ViewportInput<'_>) -> ViewportResponse {
        let ViewportInput {
            scene,
            fraction,
            follow_root,
            follow_shot,
            targets,
            marker,
            path,
            options,
        } = input;
        ui.painter()
            .rect_filled(ui.max_rect(), 0.0, ui.visuals().panel_fill);
        if scene.skeleton.is_some() {
            self.toolbar(ui, scene, fraction, targets, options);
        }
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        self.last_rect = Some(rect);
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, BACKGROUND);
        let Some(sk) = &scene.skeleton else {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no data loaded",
                egui::FontId::proportional(16.0),
                Color32::GRAY,
            );
            return ViewportResponse::default();
        };
        let up = sk.up.vector();
        self.last_floor = scene.floor;
        let path_mode = path.is_some();
        let was_dragging = self.dragging.is_some();
        let path_changed = match path {
            Some(waypoints) => self.edit_path(&response, waypoints, up),
            None => false,
        };
        let path_dragging = path_changed && self.dragging.is_some();
        let path_released = was_dragging && self.dragging.is_none();
        if self.camera.is_none() {
            // A new camera looks at what is shown.
            let mut camera = OrbitCamera::framing(sk.height.max(1e-6), up);
            camera.target += up * scene.floor;
            self.camera = Some(camera);
            self.frame_all(scene, fraction, options.in_place);
        }
        let ctrl = ui.input(|i| i.modifiers.command);
        let primary_orbits = !(ctrl && marker.is_some() || path_mode);
        self.navigate(ui, &response, rect, sk, scene.floor, primary_orbits);
        let shot = follow_shot && !self.shot_follow_paused;
        if follow_root || shot {
            self.follow_first_root(ui, rect, scene, fraction, options.in_place, follow_root);
        }
        self.frame_keys(ui, &response, scene, fraction, targets, options.in_place);
        let camera = self.camera.as_mut().expect("set above");
        let grid = grid_spacing(sk);
        let target = camera.target;
        let batch = Arc::make_mut(&mut self.batch);
        batch::build(scene, fraction, options, grid, target, batch);
        let aspect = (rect.width() / rect.height().max(1.0)) as f64;
        let view_proj = camera.view_projection(aspect);
        let eye = camera.eye();
        self.last_view_proj = Some((view_proj, eye));
        let mut moved = None;
        let was_marker_dragging = self.marker_dragging;
        self.marker_dragging = false;
        if let Some(m) = marker {
            if ctrl
                && (response.clicked() || response.dragged_by(egui::PointerButton::Primary))
                && let Some(at) = response.interact_pointer_pos()
            {
                moved = unproject_on_plane(view_proj, rect, at, m, eye);
                self.marker_dragging = response.dragged_by(egui::PointerButton::Primary);
            }
            let m = moved.unwrap_or(m);
            let r = 0.04 * sk.height.max(1e-9);
            let color = [1.0, 0.3, 0.9, 1.0];
            for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
                for p in [m - axis * r, m + axis * r] {
                    batch.lines.push(batch::LineVertex {
                        position: p.as_vec3().to_array(),
                        color,
                    });
                }
            }
        }
        let picked = if !path_mode && !ctrl && response.clicked() {
            response
                .interact_pointer_pos()
                .and_then(|at| self.pick(scene, fraction, options.in_place, at))
        } else {
            None
        };
        if self.wgpu {
            let uniform = frame_uniform(
                self.camera.as_ref().expect("set above"),
                view_proj,
                &self.batch,
            );
            painter.add(eframe::egui_wgpu::Callback::new_paint_callback(
                rect,
                render::ViewportCallback {
                    batch: self.batch.clone(),
                    uniform,
                    size: rect.size(),
                },
            ));
        } else {
            paint_batch(&painter, rect, view_proj, &self.batch);
        }
        self.overlay(&painter, rect, scene, grid, fraction, options.in_place);
        ViewportResponse {
            marker: moved,
            path_changed,
            path_dragging,
            path_released,
            marker_dragging: self.marker_dragging,
            marker_released: was_marker_dragging && !self.marker_dragging,
            picked,
        }
    }

    /// Orbit (primary drag, where it orbits), pan (secondary or middle drag, shift-drag;
    /// the user then has the camera and following a shot pauses), zoom (scroll) and reset
    /// (double-click).
    fn navigate(
        &mut self,
        ui: &egui::Ui,
        response: &egui::Response,
        rect: Rect,
        sk: &Skeleton,
        floor: f64,
        primary_orbits: bool,
    ) {
        let up = sk.up.vector();
        let camera = self.camera.as_mut().expect("set by ui");
        camera.up = up;
        let shift = ui.input(|i| i.modifiers.shift);
        if response.dragged_by(egui::PointerButton::Primary) && !shift && primary_orbits {
            let d = response.drag_delta();
            camera.orbit(d.x as f64, d.y as f64);
        }
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
            || (response.dragged_by(egui::PointerButton::Primary) && shift)
        {
            let d = response.drag_delta();
            camera.pan(d.x as f64, d.y as f64, rect.height() as f64);
            self.shot_follow_paused = true;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                camera.zoom((-scroll as f64 * 0.002).exp());
            }
        }
        if response.double_clicked() {
            *camera = OrbitCamera::framing(sk.height.max(1e-6), up);
            camera.target += up * floor;
            self.shot_follow_paused = false;
        }
    }

    /// Moves the camera after the first actor's root (smoothed): always centred with
    /// `always` (View ▸ follow root), else (a walk or scene) only once the root nears the
    /// edge, until it is near the centre again, so that a view showing the whole shot stays
    /// still.
    fn follow_first_root(
        &mut self,
        ui: &egui::Ui,
        rect: Rect,
        scene: &Stage,
        fraction: f64,
        in_place: bool,
        always: bool,
    ) {
        let (Some(sk), Some(a)) = (&scene.skeleton, scene.actors.first()) else {
            return;
        };
        let up = sk.up.vector();
        let camera = self.camera.as_mut().expect("set by ui");
        let mut pose = Vec::new();
        a.shown_pose_at(fraction, sk.num_joints(), up, in_place, &mut pose);
        let r = pose[0];
        let aspect = (rect.width() / rect.height().max(1.0)) as f64;
        let offset = root_offset(camera.view_projection(aspect), r);
        self.shot_catching_up = match (self.shot_catching_up, offset) {
            (_, None) => true,
            (false, Some(o)) => o > CATCH_UP_FROM,
            (true, Some(o)) => o > CAUGHT_UP_AT,
        };
        if always || self.shot_catching_up {
            let height = camera.target.dot(up);
            let goal = sk.up.on_ground(r) + up * height;
            let dt = ui.input(|i| i.stable_dt).min(0.1) as f64;
            camera.follow(goal, dt);
            if camera.target.distance(goal) > 1e-3 * sk.height {
                ui.ctx().request_repaint();
            }
        }
    }

    /// F frames the pose shown (and resumes following the shot); shift+F frames the whole
    /// walk or scene, path and targets included.
    fn frame_keys(
        &mut self,
        ui: &egui::Ui,
        response: &egui::Response,
        scene: &Stage,
        fraction: f64,
        targets: &[DVec3],
        in_place: bool,
    ) {
        if !(response.hovered() || response.has_focus()) {
            return;
        }
        if ui.input(|i| i.key_pressed(egui::Key::F) && i.modifiers.is_none()) {
            self.frame_all(scene, fraction, in_place);
            self.shot_follow_paused = false;
        }
        if ui.input(|i| {
            i.key_pressed(egui::Key::F) && i.modifiers.matches_exact(egui::Modifiers::SHIFT)
        }) {
            self.frame_whole(scene, targets);
            self.shot_follow_paused = true;
        }
    }

    /// The pickable actor nearest a click (within a quarter of a figure's projected height
    /// of the line from its root down to the floor).
    fn pick(&self, scene: &Stage, fraction: f64, in_place: bool, at: Pos2) -> Option<Pick> {
        let sk = scene.skeleton.as_ref()?;
        let (nj, up, h) = (sk.num_joints(), sk.up.vector(), sk.height);
        let mut pose = Vec::new();
        let mut best: Option<(f32, Pick)> = None;
        for a in scene.actors.iter().filter(|a| a.pick.is_some()) {
            a.shown_pose_at(fraction, nj, up, in_place, &mut pose);
            let foot = scene.on_floor(pose[0]);
            let head = foot + up * h;
            let (Some(p), Some(q)) = (self.screen_of(foot), self.screen_of(head)) else {
                continue;
            };
            let d = distance_to_segment(at, p, q);
            let reach = 0.25 * p.distance(q);
            if d <= reach && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, a.pick?));
            }
        }
        best.map(|(_, p)| p)
    }

    /// Path mode: click adds, drag moves, right-click deletes a waypoint. Returns whether the
    /// path changed.
    fn edit_path(
        &mut self,
        response: &egui::Response,
        waypoints: &mut Vec<DVec3>,
        up: DVec3,
    ) -> bool {
        let Some(at) = response.interact_pointer_pos().or(response.hover_pos()) else {
            return false;
        };
        let nearest = waypoints
            .iter()
            .enumerate()
            .filter_map(|(i, w)| Some((i, self.screen_of(*w)?.distance(at))))
            .filter(|(_, d)| *d <= PICK_PIXELS)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i);
        if response.drag_started_by(egui::PointerButton::Primary) {
            self.dragging = nearest;
        }
        if !response.dragged() {
            self.dragging = None;
        }
        if let Some(i) = self.dragging
            && let Some(g) = self.ground_at(at, up)
        {
            waypoints[i] = g;
            return true;
        }
        if response.secondary_clicked() {
            if let Some(i) = nearest {
                waypoints.remove(i);
                return true;
            }
            return false;
        }
        if response.clicked()
            && nearest.is_none()
            && let Some(g) = self.ground_at(at, up)
        {
            waypoints.push(g);
            return true;
        }
        false
    }
}

/// The uniforms of one frame: the camera, a key light from above and behind the camera's
/// left shoulder, and the ground.
fn frame_uniform(
    camera: &OrbitCamera,
    view_proj: glam::DMat4,
    batch: &FrameBatch,
) -> render::FrameUniform {
    let eye = camera.eye();
    let up = camera.up;
    let toward_eye = (eye - camera.target).normalize_or_zero();
    let right = toward_eye.cross(up).normalize_or_zero() * -1.0;
    let light = (up * 1.2 + toward_eye * 0.7 - right * 0.5).normalize_or_zero();
    let v4 = |v: DVec3, w: f64| [v.x as f32, v.y as f32, v.z as f32, w as f32];
    let [r, g, b, _] = BACKGROUND.to_normalized_gamma_f32();
    let ground = batch.ground;
    render::FrameUniform {
        view_proj: view_proj.as_mat4().to_cols_array_2d(),
        eye: v4(eye, 1.0),
        up: v4(up, 0.0),
        light: v4(light, 0.0),
        ground_centre: ground.map_or([0.0; 4], |g| v4(g.centre, g.extent)),
        ground_a: ground.map_or([1.0, 0.0, 0.0, 1.0], |g| v4(g.a, g.spacing)),
        ground_b: ground.map_or([0.0, 0.0, 1.0, 0.0], |g| v4(g.b, 0.0)),
        background: [r, g, b, 1.0],
    }
}
