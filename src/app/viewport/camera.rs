//! An orbit camera: yaw and pitch about a target, distance for zoom, target shifts to pan.

use glam::{DMat4, DVec3};

/// Orbit camera state (world units of the data; Y or Z up handled by `up`).
#[derive(Clone, Debug, PartialEq)]
pub struct OrbitCamera {
    pub target: DVec3,
    /// Radians about the up axis.
    pub yaw: f64,
    /// Radians above the horizon.
    pub pitch: f64,
    pub distance: f64,
    pub up: DVec3,
    pub fov_y: f64,
}

impl OrbitCamera {
    /// A camera looking at a figure of `height` standing at the origin.
    pub fn framing(height: f64, up: DVec3) -> OrbitCamera {
        OrbitCamera {
            target: up * (0.5 * height),
            yaw: 0.7,
            pitch: 0.25,
            distance: 2.8 * height,
            up,
            fov_y: 40f64.to_radians(),
        }
    }

    /// A horizontal basis (forward0, side) perpendicular to `up`.
    fn basis(&self) -> (DVec3, DVec3) {
        let reference = if self.up.y.abs() > 0.5 {
            DVec3::Z
        } else {
            DVec3::Y
        };
        let a = (reference - self.up * reference.dot(self.up)).normalize();
        let b = self.up.cross(a);
        (a, b)
    }

    pub fn eye(&self) -> DVec3 {
        let (a, b) = self.basis();
        let horizontal = a * self.yaw.cos() + b * self.yaw.sin();
        self.target + self.distance * (horizontal * self.pitch.cos() + self.up * self.pitch.sin())
    }

    pub fn orbit(&mut self, dx: f64, dy: f64) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.45, 1.45);
    }

    /// Moves the target in the view plane by screen pixels.
    pub fn pan(&mut self, dx: f64, dy: f64, viewport_height: f64) {
        let view = self.view();
        let right = DVec3::new(view.x_axis.x, view.y_axis.x, view.z_axis.x);
        let up = DVec3::new(view.x_axis.y, view.y_axis.y, view.z_axis.y);
        let scale = 2.0 * self.distance * (self.fov_y / 2.0).tan() / viewport_height.max(1.0);
        self.target += (-dx * right + dy * up) * scale;
    }

    /// Zooms by a factor (< 1 moves closer).
    pub fn zoom(&mut self, factor: f64) {
        self.distance = (self.distance * factor).clamp(1e-3, 1e7);
    }

    pub fn view(&self) -> DMat4 {
        glam::dcamera::rh::view::look_at_mat4(self.eye(), self.target, self.up)
    }

    /// Projection × view, depth 0..1 (wgpu).
    pub fn view_projection(&self, aspect: f64) -> DMat4 {
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance * 50.0 + 1.0;
        glam::dcamera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far)
            * self.view()
    }
}
