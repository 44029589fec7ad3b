//! The 3D view's camera: orbits its target or stands at a station looking
//! out, turned by drag and touch, and framing a set of points (a trip, a
//! finding) with a margin. Persisted with the window's state; draws
//! nothing.

use egui::{Pos2, Rect, Vec2};
use glam::{Mat4, Vec3, Vec4};
use serde::{Deserialize, Serialize};

/// The camera: orbits its target, or stands at it looking out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// What the camera looks at (east, north, up).
    pub target: [f32; 3],
    /// Azimuth of the eye seen from the target, degrees from north.
    pub yaw_deg: f32,
    /// Elevation of the eye seen from the target (90: plan view).
    pub pitch_deg: f32,
    /// Eye to target, metres.
    pub distance_m: f32,
    /// Stand at the target and look out (the "look from the station" view).
    pub from_station: bool,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            target: [0.0; 3],
            yaw_deg: 200.0,
            pitch_deg: 35.0,
            distance_m: 40.0,
            from_station: false,
        }
    }
}

const FOV_Y: f32 = 50.0;

impl Camera {
    /// From target toward the eye.
    fn back(&self) -> Vec3 {
        let (y, p) = (self.yaw_deg.to_radians(), self.pitch_deg.to_radians());
        Vec3::new(y.sin() * p.cos(), y.cos() * p.cos(), p.sin())
    }

    /// Screen right, in world coordinates.
    fn right(&self) -> Vec3 {
        let y = self.yaw_deg.to_radians();
        Vec3::new(-y.cos(), y.sin(), 0.0)
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let t = Vec3::from_array(self.target);
        if self.from_station {
            t
        } else {
            t + self.back() * self.distance_m
        }
    }

    /// World to camera space.
    pub fn view_from_world(&self) -> Mat4 {
        let forward = -self.back();
        let up = self.right().cross(forward);
        glam::camera::rh::view::look_to_mat4(self.eye(), forward, up)
    }

    /// World to clip space for a viewport of this aspect ratio.
    pub fn clip_from_world(&self, aspect: f32, scene_radius: f32) -> Mat4 {
        let (near, far) = if self.from_station {
            (0.05, (scene_radius * 4.0).max(100.0))
        } else {
            (
                (self.distance_m * 0.01).max(0.02),
                self.distance_m * 4.0 + scene_radius * 4.0 + 10.0,
            )
        };
        glam::camera::rh::proj::opengl::perspective(FOV_Y.to_radians(), aspect.max(0.01), near, far)
            * self.view_from_world()
    }

    /// Turns the camera (drag).
    pub fn orbit(&mut self, delta: Vec2) {
        let s = if self.from_station { -0.25 } else { 0.4 };
        self.yaw_deg = (self.yaw_deg - delta.x * s).rem_euclid(360.0);
        self.pitch_deg = (self.pitch_deg + delta.y * s).clamp(-90.0, 90.0);
    }

    /// Moves the target in the screen plane (drag with the right button or
    /// two fingers); `delta` in points, `height` the viewport's.
    pub fn pan(&mut self, delta: Vec2, height: f32) {
        let per_point = if self.from_station {
            0.01
        } else {
            2.0 * self.distance_m * (FOV_Y.to_radians() / 2.0).tan() / height.max(1.0)
        };
        let forward = -self.back();
        let up = self.right().cross(forward);
        let t = Vec3::from_array(self.target) - self.right() * delta.x * per_point
            + up * delta.y * per_point;
        self.target = t.to_array();
    }

    /// Zooms by a factor (> 1 nearer).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m / factor).clamp(0.2, 100_000.0);
        }
    }

    /// Frames a box: looks at its centre from far enough to see all of it.
    pub fn fit(&mut self, lo: [f64; 3], hi: [f64; 3]) {
        let (lo, hi) = (
            Vec3::new(lo[0] as f32, lo[1] as f32, lo[2] as f32),
            Vec3::new(hi[0] as f32, hi[1] as f32, hi[2] as f32),
        );
        let r = ((hi - lo).length() / 2.0).max(2.0);
        self.target = ((lo + hi) / 2.0).to_array();
        self.distance_m = r / (FOV_Y.to_radians() / 2.0).sin() * 1.1;
        self.from_station = false;
    }

    /// Plan view, north up.
    pub fn top(&mut self) {
        self.yaw_deg = 180.0;
        self.pitch_deg = 90.0;
        self.from_station = false;
    }

    /// Profile view, across the trip's longer horizontal extent.
    pub fn side(&mut self, bounds: Option<([f64; 3], [f64; 3])>) {
        let along_east = bounds.is_none_or(|(lo, hi)| hi[0] - lo[0] >= hi[1] - lo[1]);
        self.yaw_deg = if along_east { 180.0 } else { 90.0 };
        self.pitch_deg = 0.0;
        self.from_station = false;
    }

    /// Stands at a station.
    pub fn look_from(&mut self, p: [f64; 3]) {
        self.target = [p[0] as f32, p[1] as f32, p[2] as f32];
        self.from_station = true;
    }

    /// Where a world point lands in `rect`, if in front of the camera.
    pub fn project(&self, clip_from_world: &Mat4, rect: Rect, p: [f64; 3]) -> Option<Pos2> {
        let c = *clip_from_world * Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, 1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let n = c.truncate() / c.w;
        if n.z < -1.0 || n.z > 1.0 {
            return None;
        }
        Some(Pos2::new(
            rect.left() + (n.x + 1.0) / 2.0 * rect.width(),
            rect.top() + (1.0 - n.y) / 2.0 * rect.height(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_view_puts_north_up_and_east_right() {
        let mut c = Camera::default();
        c.top();
        let m = c.clip_from_world(1.0, 10.0);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::splat(100.0));
        let centre = c.project(&m, rect, [0.0, 0.0, 0.0]).unwrap();
        let north = c.project(&m, rect, [0.0, 5.0, 0.0]).unwrap();
        let east = c.project(&m, rect, [5.0, 0.0, 0.0]).unwrap();
        assert!(north.y < centre.y - 1.0, "{north:?} {centre:?}");
        assert!(east.x > centre.x + 1.0, "{east:?} {centre:?}");
    }

    #[test]
    fn fit_frames_the_whole_box() {
        let mut c = Camera::default();
        c.fit([-50.0, -10.0, -5.0], [150.0, 30.0, 5.0]);
        let m = c.clip_from_world(1.5, 100.0);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(150.0, 100.0));
        for p in [
            [-50.0, -10.0, -5.0],
            [150.0, 30.0, 5.0],
            [150.0, -10.0, 5.0],
        ] {
            let s = c.project(&m, rect, p).expect("in front");
            assert!(rect.contains(s), "{p:?} at {s:?}");
        }
    }
}
