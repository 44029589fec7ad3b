//! A station's turtle made ready for queries ([`Solid`]), and the exact
//! segment maths those queries use.
//!
//! A [`Solid`] holds a closed turtle, its point locator, the radius of the
//! ball around its station that holds it, a box that holds it, and a BVH
//! (`obvhs`, `f32`) over its triangles in station-local coordinates, built
//! the first time a query needs the triangles. The BVH only finds
//! candidates: every hit is tested again exactly in `f64`
//! (`segment_triangle`). Where a segment leaves the turtle is walked from
//! cone to cone of the locator's faces first (`Solid::carries`); the
//! triangles are asked only where that walk cannot say.
//!
//! It answers for one turtle only (contains, crossings, exit, segment
//! inside); the union of several turtles is [`super::visibility`]'s, their
//! overlaps `overlap`'s. A solid is rebuilt whole when its turtle
//! changes. No I/O.

use std::time::Duration;

use glam::DVec3;
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;

use super::turtle::{Locator, Turtle};

/// A turtle with its query structures (rebuilt when the turtle changes).
#[derive(Clone)]
pub struct Solid {
    /// The turtle.
    pub turtle: Turtle,
    /// Point location from the station.
    pub locator: Locator,
    /// Radius of the ball around the station that holds the turtle.
    pub reach: f64,
    /// A box (world, axis-aligned, a little larger than it need be) that
    /// holds the turtle and its station: no point of the turtle is outside
    /// it, nor any crossing of its surface.
    bounds: (DVec3, DVec3),
    /// Faces relative to the station.
    faces: Vec<[DVec3; 3]>,
    /// Built at the first query that needs the triangles (most sight lines
    /// never do: [`Solid::carries`] walks the locator's cones).
    bvh: std::sync::OnceLock<Bvh2>,
}

impl std::fmt::Debug for Solid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solid")
            .field("station", &self.turtle.station)
            .field("faces", &self.faces.len())
            .field("reach", &self.reach)
            .finish()
    }
}

impl Solid {
    /// The query structures of a closed turtle.
    pub fn new(turtle: Turtle) -> Solid {
        turtle.prepare_caps();
        let locator = Locator::new(&turtle);
        let (v, f) = turtle.mesh();
        let faces: Vec<[DVec3; 3]> = f
            .iter()
            .map(|t| t.map(|i| v[i] - turtle.position))
            .collect();
        let reach = faces
            .iter()
            .flatten()
            .map(|p| p.length())
            .fold(0.0, f64::max);
        let (lo, hi) = faces
            .iter()
            .flatten()
            .fold((DVec3::ZERO, DVec3::ZERO), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        // Rounding must never put a point the turtle holds outside.
        let pad = DVec3::splat(1e-9 * reach + 1e-7);
        let bounds = (turtle.position + lo - pad, turtle.position + hi + pad);
        Solid {
            turtle,
            locator,
            reach,
            bounds,
            faces,
            bvh: std::sync::OnceLock::new(),
        }
    }

    /// The BVH over the faces (built the first time it is asked for).
    fn bvh(&self) -> &Bvh2 {
        self.bvh.get_or_init(|| {
            let tris: Vec<Triangle> = self
                .faces
                .iter()
                .map(|t| Triangle {
                    v0: t[0].as_vec3a(),
                    v1: t[1].as_vec3a(),
                    v2: t[2].as_vec3a(),
                })
                .collect();
            build_bvh2_from_tris(
                &tris,
                BvhBuildParams::fast_build(),
                &mut Duration::default(),
            )
        })
    }

    /// A box (world, axis-aligned, a little larger than it need be) that
    /// holds the turtle and its station: no point of the turtle is outside
    /// it, nor any crossing of its surface.
    pub(super) fn bounds(&self) -> (DVec3, DVec3) {
        self.bounds
    }

    /// The station.
    pub fn position(&self) -> DVec3 {
        self.turtle.position
    }

    /// Whether a world point is inside the turtle (or on it).
    pub fn contains(&self, p: DVec3) -> bool {
        let rel = p - self.turtle.position;
        rel.length_squared() <= self.reach * self.reach * (1.0 + 1e-12)
            && self.locator.contains_rel(rel)
    }

    /// Where the segment `a`→`b` (world) crosses the turtle's surface, as
    /// parameters in `[0, 1]`, appended to `out`.
    pub fn crossings(&self, a: DVec3, b: DVec3, out: &mut Vec<f64>) {
        let (la, lb) = (a - self.turtle.position, b - self.turtle.position);
        let d = lb - la;
        let len = d.length();
        if len == 0.0 || !segment_meets_ball(la, lb, self.reach) {
            return;
        }
        let dir = d / len;
        // A little longer than the segment, so f32 rounding cannot cut off
        // a hit at its end; the exact test below decides.
        let ray = Ray::new(
            la.as_vec3a(),
            dir.as_vec3a(),
            0.0,
            (len * 1.001 + 1e-3) as f32,
        );
        let bvh = self.bvh();
        bvh.ray_traverse_anyhit(ray, |_, id| {
            let f = self.faces[bvh.primitive_indices[id] as usize];
            if let Some(t) = segment_triangle(la, d, f) {
                out.push(t);
            }
        });
    }

    /// The first place after parameter `t0` where segment `a`→`b` (world)
    /// crosses this turtle's surface, as a parameter in `(t0, 1]`; `None`
    /// if it does not before `b`.
    pub fn exit_after(&self, a: DVec3, b: DVec3, t0: f64) -> Option<f64> {
        let (la, lb) = (a - self.turtle.position, b - self.turtle.position);
        let d = lb - la;
        let len = d.length();
        if len == 0.0 {
            return None;
        }
        let q = la + d * t0;
        let ray = Ray::new(
            q.as_vec3a(),
            (d / len).as_vec3a(),
            0.0,
            ((1.0 - t0) * len * 1.001 + 1e-3) as f32,
        );
        let mut best: Option<f64> = None;
        let mut hit = RayHit::none();
        let bvh = self.bvh();
        bvh.ray_traverse(ray, &mut hit, |_, id| {
            let f = self.faces[bvh.primitive_indices[id] as usize];
            match segment_triangle(la, d, f) {
                Some(t) if t > t0 + 1e-9 => {
                    if best.is_none_or(|b| t < b) {
                        best = Some(t);
                    }
                    ((t - t0) * len) as f32
                }
                _ => f32::INFINITY,
            }
        });
        best
    }

    /// The square of the radius within which [`Solid::carries`] asks a
    /// point's face: a point farther from the station is outside the
    /// turtle.
    pub(super) fn reach_squared(&self) -> f64 {
        self.reach * self.reach * (1.0 + 1e-12)
    }

    /// Whether the point of segment `a`→`b` (world) at parameter `t0`,
    /// `rel` from the station and within [`Solid::reach_squared`] of it
    /// (the caller has checked), is inside the turtle, as
    /// [`Solid::contains`] says, and if so where the segment leaves it
    /// after `t0`, as [`Solid::exit_after`] says (1 when it does not
    /// before `b`). The leaving point is walked cone by cone from the
    /// station, the triangles asked only where that walk cannot say.
    ///
    /// `hint` is the face found for an earlier probe near this one (none:
    /// `u32::MAX`), where the search for the probe's face starts; it is
    /// set to the face found.
    pub(super) fn carries(
        &self,
        a: DVec3,
        b: DVec3,
        t0: f64,
        rel: DVec3,
        hint: &mut u32,
    ) -> Option<f64> {
        let (inside, face) = match *hint {
            u32::MAX => self.locator.locate_rel(rel),
            h => self.locator.locate_near(rel, h as usize),
        };
        if let Some(f) = face {
            *hint = f as u32;
        }
        if !inside {
            return None;
        }
        let la = a - self.turtle.position;
        let d = (b - self.turtle.position) - la;
        let walked = face.map_or(super::turtle::Leaving::Unknown, |f| {
            self.locator.leaving(la, d, t0, f)
        });
        Some(match walked {
            super::turtle::Leaving::Exit(t) => t,
            super::turtle::Leaving::Stays => 1.0,
            super::turtle::Leaving::Unknown => self.exit_after(a, b, t0).unwrap_or(1.0),
        })
    }

    /// Whether the segment between two world points stays inside this
    /// turtle (turtles are star-shaped, not convex: both ends inside is not
    /// enough).
    pub fn segment_inside(&self, a: DVec3, b: DVec3) -> bool {
        let mut ts = vec![0.0, 1.0];
        self.crossings(a, b, &mut ts);
        pieces(&mut ts).all(|t| self.contains(a + (b - a) * t))
    }
}

/// The middles of the pieces between sorted crossing parameters.
fn pieces(ts: &mut [f64]) -> impl Iterator<Item = f64> + '_ {
    ts.sort_by(f64::total_cmp);
    ts.windows(2)
        .filter(|w| w[1] - w[0] > 1e-9)
        .map(|w| 0.5 * (w[0] + w[1]))
}

/// Whether segment `a`→`b` meets the ball of radius `r` around the origin.
pub(super) fn segment_meets_ball(a: DVec3, b: DVec3, r: f64) -> bool {
    let d = b - a;
    let l2 = d.length_squared();
    let t = if l2 > 0.0 {
        (-a.dot(d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * t).length_squared() <= r * r * (1.0 + 1e-9) + 1e-12
}

/// Segment `a + t·d`, t in [0, 1], against a triangle: the parameter of
/// the crossing.
fn segment_triangle(a: DVec3, d: DVec3, f: [DVec3; 3]) -> Option<f64> {
    let (e1, e2) = (f[1] - f[0], f[2] - f[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-18 {
        return None;
    }
    let inv = 1.0 / det;
    let s = a - f[0];
    let u = s.dot(p) * inv;
    if !(-1e-12..=1.0 + 1e-12).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < -1e-12 || u + v > 1.0 + 1e-12 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (-1e-12..=1.0 + 1e-12)
        .contains(&t)
        .then_some(t.clamp(0.0, 1.0))
}
