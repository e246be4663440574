//! The 3-D viewport: skeletons as bones and joints over a ground grid with axes, an orbit /
//! pan / zoom camera, drawn by wgpu through an egui-wgpu paint callback (or, without a wgpu
//! renderer, by egui's painter with the same projection).

pub mod camera;
pub mod lines;

use egui::{Color32, Pos2, Rect, Sense, Stroke};
use glam::DVec3;

use super::scene::{Scene, build_lines, error_color};
use camera::OrbitCamera;
use lines::{LineVertex, LinesCallback};

/// Viewport state kept between frames.
pub struct Viewport {
    pub camera: Option<OrbitCamera>,
    /// Whether the wgpu pipeline was installed (else the painter draws).
    pub wgpu: bool,
    /// Where the viewport was drawn last frame.
    pub last_rect: Option<Rect>,
    vertices: Vec<LineVertex>,
    /// The waypoint being dragged in path mode.
    dragging: Option<usize>,
    /// The projection of the last frame (for picking).
    last_view_proj: Option<(glam::DMat4, DVec3)>,
}

/// What the user did in the viewport this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewportResponse {
    /// The constraint marker's new position, when it was moved.
    pub marker: Option<DVec3>,
    /// Whether a waypoint was added, moved or deleted.
    pub path_changed: bool,
}

/// Pixels within which a click picks a waypoint.
const PICK_PIXELS: f32 = 12.0;

impl Viewport {
    pub fn new(wgpu: bool) -> Viewport {
        Viewport {
            camera: None,
            wgpu,
            last_rect: None,
            vertices: Vec::new(),
            dragging: None,
            last_view_proj: None,
        }
    }

    /// The screen position of a world point in the last drawn frame.
    pub fn screen_of(&self, p: DVec3) -> Option<Pos2> {
        let (rect, (vp, _)) = (self.last_rect?, self.last_view_proj?);
        project(vp, rect, p)
    }

    /// The ground point (height 0 on the up axis) under a screen position in the last frame.
    pub fn ground_at(&self, at: Pos2, up: DVec3) -> Option<DVec3> {
        let (rect, (vp, eye)) = (self.last_rect?, self.last_view_proj?);
        unproject_on_ground(vp, rect, at, eye, up)
    }

    /// Line vertices built in the last frame.
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// Draws `scene` at `fraction` of the clip into the remaining space of `ui`.
    ///
    /// `marker` (a constraint target) is drawn as a cross; when given, ctrl-click or ctrl-drag
    /// moves it in the plane through it facing the camera, and the new position is returned.
    /// With `path` (path mode), a click on the ground adds a waypoint, dragging one moves it
    /// and a right-click deletes it; orbiting then needs no primary drag.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        scene: &Scene,
        fraction: f64,
        follow_root: bool,
        marker: Option<DVec3>,
        path: Option<&mut Vec<DVec3>>,
    ) -> ViewportResponse {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        self.last_rect = Some(rect);
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_rgb(24, 26, 30));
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
        let path_mode = path.is_some();
        let path_changed = match path {
            Some(waypoints) => self.edit_path(&response, waypoints, up),
            None => false,
        };
        let camera = self
            .camera
            .get_or_insert_with(|| OrbitCamera::framing(sk.height.max(1e-6), up));
        camera.up = up;
        let ctrl = ui.input(|i| i.modifiers.command);
        if response.dragged_by(egui::PointerButton::Primary)
            && !ui.input(|i| i.modifiers.shift)
            && !(ctrl && marker.is_some() || path_mode)
        {
            let d = response.drag_delta();
            camera.orbit(d.x as f64, d.y as f64);
        }
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
            || (response.dragged_by(egui::PointerButton::Primary)
                && ui.input(|i| i.modifiers.shift))
        {
            let d = response.drag_delta();
            camera.pan(d.x as f64, d.y as f64, rect.height() as f64);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                camera.zoom((-scroll as f64 * 0.002).exp());
            }
        }
        if response.double_clicked() {
            *camera = OrbitCamera::framing(sk.height.max(1e-6), up);
        }
        if follow_root && let Some(a) = scene.actors.first() {
            let mut pose = Vec::new();
            a.pose_at(fraction, sk.num_joints(), &mut pose);
            let r = pose[0];
            let height = camera.target.dot(up);
            camera.target = r - up * r.dot(up) + up * height;
        }
        let grid = grid_spacing(sk);
        build_lines(scene, fraction, grid, camera.target, &mut self.vertices);
        let aspect = (rect.width() / rect.height().max(1.0)) as f64;
        let view_proj = camera.view_projection(aspect);
        self.last_view_proj = Some((view_proj, camera.eye()));
        let mut moved = None;
        if let Some(m) = marker {
            if ctrl
                && (response.clicked() || response.dragged_by(egui::PointerButton::Primary))
                && let Some(at) = response.interact_pointer_pos()
            {
                moved = unproject_on_plane(view_proj, rect, at, m, camera.eye());
            }
            let m = moved.unwrap_or(m);
            let r = 0.04 * sk.height.max(1e-9);
            let color = [1.0, 0.3, 0.9, 1.0];
            for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
                for p in [m - axis * r, m + axis * r] {
                    self.vertices.push(LineVertex {
                        position: p.as_vec3().to_array(),
                        color,
                    });
                }
            }
        }
        if self.wgpu {
            painter.add(eframe::egui_wgpu::Callback::new_paint_callback(
                rect,
                LinesCallback {
                    view_proj: view_proj.as_mat4().to_cols_array_2d(),
                    vertices: self.vertices.clone(),
                },
            ));
        } else {
            paint_lines(&painter, rect, view_proj, &self.vertices);
        }
        self.overlay(&painter, rect, scene, sk, grid);
        ViewportResponse {
            marker: moved,
            path_changed,
        }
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

    fn overlay(
        &self,
        painter: &egui::Painter,
        rect: Rect,
        scene: &Scene,
        sk: &crate::motion::Skeleton,
        grid: f64,
    ) {
        let font = egui::FontId::proportional(12.0);
        let units = sk.units.cm_per_unit();
        let grid_label = match units {
            Some(c) => format!("grid {:.0} cm", grid * c),
            None => format!("grid {grid:.3} units"),
        };
        painter.text(
            rect.left_bottom() + egui::vec2(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            format!("{grid_label} · drag: orbit · shift/right-drag: pan · wheel: zoom · ctrl-drag: move the target"),
            font.clone(),
            Color32::GRAY,
        );
        for (i, a) in scene.actors.iter().take(12).enumerate() {
            painter.text(
                rect.left_top() + egui::vec2(8.0, 8.0 + 15.0 * i as f32),
                egui::Align2::LEFT_TOP,
                &a.label,
                font.clone(),
                if a.joint_error.is_some() {
                    Color32::from_gray(220)
                } else {
                    a.color
                },
            );
        }
        if scene.actors.iter().any(|a| a.joint_error.is_some()) {
            // Legend of the error colours.
            let w = 140.0;
            let origin = rect.right_top() + egui::vec2(-w - 12.0, 12.0);
            for k in 0..28 {
                let t = k as f64 / 27.0;
                let x = origin.x + w * k as f32 / 28.0;
                painter.rect_filled(
                    Rect::from_min_size(Pos2::new(x, origin.y), egui::vec2(w / 28.0 + 0.5, 10.0)),
                    0.0,
                    error_color(t * scene.max_error, scene.max_error),
                );
            }
            let max = match units {
                Some(c) => format!("{:.1} cm", scene.max_error * c),
                None => format!("{:.3}", scene.max_error),
            };
            painter.text(
                origin + egui::vec2(0.0, 12.0),
                egui::Align2::LEFT_TOP,
                "joint error 0",
                font.clone(),
                Color32::GRAY,
            );
            painter.text(
                origin + egui::vec2(w, 12.0),
                egui::Align2::RIGHT_TOP,
                format!("≥ {max}"),
                font,
                Color32::GRAY,
            );
        }
    }
}

/// The point under `at` (screen) on the plane through `point` with `normal`, seen from the
/// camera at `eye`.
fn unproject_on(
    view_proj: glam::DMat4,
    rect: Rect,
    at: Pos2,
    eye: DVec3,
    point: DVec3,
    normal: DVec3,
) -> Option<DVec3> {
    let x = 2.0 * ((at.x - rect.left()) / rect.width()) as f64 - 1.0;
    let y = 1.0 - 2.0 * ((at.y - rect.top()) / rect.height()) as f64;
    let far = view_proj.inverse().project_point3(DVec3::new(x, y, 1.0));
    let dir = (far - eye).normalize_or_zero();
    let denom = dir.dot(normal);
    if denom.abs() < 1e-9 {
        return None;
    }
    let t = (point - eye).dot(normal) / denom;
    (t > 0.0).then(|| eye + dir * t)
}

/// The point under `at` on the plane through `anchor` facing the camera at `eye`.
fn unproject_on_plane(
    view_proj: glam::DMat4,
    rect: Rect,
    at: Pos2,
    anchor: DVec3,
    eye: DVec3,
) -> Option<DVec3> {
    unproject_on(
        view_proj,
        rect,
        at,
        eye,
        anchor,
        (anchor - eye).normalize_or_zero(),
    )
}

/// The point under `at` on the ground plane (through the origin, normal `up`).
fn unproject_on_ground(
    view_proj: glam::DMat4,
    rect: Rect,
    at: Pos2,
    eye: DVec3,
    up: DVec3,
) -> Option<DVec3> {
    unproject_on(view_proj, rect, at, eye, DVec3::ZERO, up)
}

/// The screen position of a world point.
fn project(view_proj: glam::DMat4, rect: Rect, p: DVec3) -> Option<Pos2> {
    let c = view_proj * p.extend(1.0);
    if c.w <= 1e-9 {
        return None;
    }
    let (x, y) = (c.x / c.w, c.y / c.w);
    Some(Pos2::new(
        rect.left() + (x as f32 + 1.0) * 0.5 * rect.width(),
        rect.top() + (1.0 - y as f32) * 0.5 * rect.height(),
    ))
}

/// Grid spacing: 50 cm where the units are known, else a quarter of the height.
pub fn grid_spacing(sk: &crate::motion::Skeleton) -> f64 {
    sk.units
        .cm_per_unit()
        .map_or(sk.height.max(1e-6) / 4.0, |c| 50.0 / c)
}

/// The painter fallback: projects each line and draws it as a segment.
fn paint_lines(
    painter: &egui::Painter,
    rect: Rect,
    view_proj: glam::DMat4,
    vertices: &[LineVertex],
) {
    let project = |p: [f32; 3]| {
        project(
            view_proj,
            rect,
            DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64),
        )
    };
    for pair in vertices.chunks_exact(2) {
        if let (Some(a), Some(b)) = (project(pair[0].position), project(pair[1].position)) {
            let [r, g, bl, al] = pair[0].color;
            let color = Color32::from_rgba_unmultiplied(
                (r * 255.0) as u8,
                (g * 255.0) as u8,
                (bl * 255.0) as u8,
                (al * 255.0) as u8,
            );
            painter.line_segment([a, b], Stroke::new(1.5, color));
        }
    }
}
