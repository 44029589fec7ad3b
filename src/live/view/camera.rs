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

/// The part of the view's width and height left free at each edge when
/// the camera frames something.
pub const FIT_MARGIN: f32 = 0.06;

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

    /// Frames a box in a view of this aspect ratio (width / height), with
    /// [`FIT_MARGIN`] left free at each edge; keeps the direction of view.
    pub fn fit(&mut self, lo: [f64; 3], hi: [f64; 3], aspect: f32) {
        let corners = (0..8).map(|k| {
            [
                if k & 1 == 0 { lo[0] } else { hi[0] },
                if k & 2 == 0 { lo[1] } else { hi[1] },
                if k & 4 == 0 { lo[2] } else { hi[2] },
            ]
        });
        self.fit_points(corners, aspect);
    }

    /// Frames points (east, north, up) in a view of this aspect ratio
    /// (width / height): keeps the direction of view, looks at the middle
    /// of what it sees and stands back just far enough that every point is
    /// inside the view with [`FIT_MARGIN`] left free at each edge. Nothing
    /// happens without a point.
    pub fn fit_points<I>(&mut self, points: I, aspect: f32)
    where
        I: Iterator<Item = [f64; 3]> + Clone,
    {
        self.from_station = false;
        let (r, u, f) = {
            let f = -self.back();
            let r = self.right();
            (r, r.cross(f), f)
        };
        let along = |p: [f64; 3]| {
            let p = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            (p.dot(r), p.dot(u), p.dot(f))
        };
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in points.clone() {
            let (x, y, z) = along(p);
            let v = Vec3::new(x, y, z);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if !lo.is_finite() {
            return;
        }
        let mid = (lo + hi) / 2.0;
        self.target = (r * mid.x + u * mid.y + f * mid.z).to_array();
        // A point at `dz` beyond the target and `dx` to the side is in
        // view when dx / (distance + dz) ≤ tan(half the field of view).
        let tan_y = (FOV_Y.to_radians() / 2.0).tan() * (1.0 - 2.0 * FIT_MARGIN);
        let tan_x = tan_y * aspect.max(0.05);
        let mut distance: f32 = 2.0;
        for p in points {
            let (x, y, z) = along(p);
            let need = ((x - mid.x).abs() / tan_x).max((y - mid.y).abs() / tan_y) - (z - mid.z);
            if need.is_finite() {
                distance = distance.max(need);
            }
        }
        self.distance_m = distance.clamp(0.2, 100_000.0);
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
        c.fit([-50.0, -10.0, -5.0], [150.0, 30.0, 5.0], 1.5);
        let m = c.clip_from_world(1.5, 100.0);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(150.0, 100.0));
        let inner = rect.shrink2(rect.size() * (FIT_MARGIN - 0.01));
        let mut seen = Rect::NOTHING;
        for k in 0..8 {
            let p = [
                if k & 1 == 0 { -50.0 } else { 150.0 },
                if k & 2 == 0 { -10.0 } else { 30.0 },
                if k & 4 == 0 { -5.0 } else { 5.0 },
            ];
            let s = c.project(&m, rect, p).expect("in front");
            assert!(inner.contains(s), "{p:?} at {s:?}, inside {inner:?}");
            seen = seen.union(Rect::from_min_max(s, s));
        }
        // Snug: the box fills the view to its margin on one side at least.
        let fill = (seen.width() / rect.width()).max(seen.height() / rect.height());
        assert!(fill > 0.8, "the box fills {fill} of the view");
    }
}
