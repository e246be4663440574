//! An orbit camera: yaw and pitch about a target, distance for zoom, target shifts to pan.

use glam::{DMat4, DVec3};

/// The camera presets: in front of the canonical facing (root-normalized clips face it), on
/// the figure's side, or from above.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraPreset {
    Front,
    Side,
    Top,
}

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

    /// Moves to a preset direction, keeping the target and the distance.
    pub fn preset(&mut self, preset: CameraPreset) {
        (self.yaw, self.pitch) = match preset {
            CameraPreset::Front => (0.0, 0.12),
            CameraPreset::Side => (std::f64::consts::FRAC_PI_2, 0.12),
            CameraPreset::Top => (self.yaw, 1.45),
        };
    }

    /// Looks at the box `lo`..`hi` from the current direction, at the distance that fits it
    /// (a figure of `height` at least) in a viewport of `aspect` (width / height).
    pub fn frame_box(&mut self, lo: DVec3, hi: DVec3, height: f64, aspect: f64) {
        self.target = 0.5 * (lo + hi);
        let radius = (0.5 * (hi - lo).length()).max(0.5 * height);
        let half_y = 0.5 * self.fov_y;
        let half_x = (half_y.tan() * aspect.max(1e-3)).atan();
        let half = half_y.min(half_x);
        self.distance = (1.1 * radius / half.sin()).clamp(1e-3, 1e7);
    }

    /// Moves the target towards `goal` with exponential smoothing (about 0.15 s to close
    /// two thirds of the gap), `dt` seconds after the last frame.
    pub fn follow(&mut self, goal: DVec3, dt: f64) {
        let t = if dt > 0.0 {
            1.0 - (-dt / 0.15).exp()
        } else {
            1.0
        };
        self.target = self.target.lerp(goal, t);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_a_box_keeps_it_in_view_and_following_converges() {
        let mut c = OrbitCamera::framing(170.0, DVec3::Y);
        let (lo, hi) = (
            DVec3::new(-400.0, 0.0, -50.0),
            DVec3::new(400.0, 170.0, 50.0),
        );
        c.frame_box(lo, hi, 170.0, 0.8);
        let vp = c.view_projection(0.8);
        for corner in [
            lo,
            hi,
            DVec3::new(lo.x, hi.y, hi.z),
            DVec3::new(hi.x, lo.y, lo.z),
        ] {
            let p = vp.project_point3(corner);
            assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0, "{corner} -> {p}");
        }
        let goal = DVec3::new(100.0, 85.0, 0.0);
        for _ in 0..120 {
            c.follow(goal, 1.0 / 60.0);
        }
        assert!(c.target.distance(goal) < 1e-3);
        c.preset(CameraPreset::Top);
        assert!(c.eye().y > c.target.y + 0.9 * c.distance);
    }
}
