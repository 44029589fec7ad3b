//! The turtles as drawing data: a station's turtle as flat-shaded
//! triangles around its station ([`TurtleMesh`], keyed by its splays so
//! that a model read again keeps the meshes of stations whose splays did
//! not change), and a station's drawing data where it is drawn
//! ([`placed`]). Pure computation: no log, no GL.

use std::hash::{Hash, Hasher};

use glam::DVec3;

use super::scene::StationGeometry;
use crate::geometry::hedgehog::Hedgehog;
use crate::geometry::turtle::Turtle;

/// A turtle mesh relative to its station, keyed by its splays.
#[derive(Debug)]
pub(super) struct TurtleMesh {
    /// [`splay_key`] of the hedgehog it was made of.
    pub key: u64,
    /// Position + normal per vertex, relative to the station.
    pub vertices: Vec<[f32; 6]>,
    /// The turtle is closed.
    pub closed: bool,
    /// A wall station (the turtle does not enclose it).
    pub wall: bool,
    /// Its volume, m³ (0 when not closed).
    pub volume_m3: f64,
}

/// A hash of a hedgehog's splays, relative to its station.
pub(super) fn splay_key(h: &Hedgehog) -> u64 {
    let mut s = std::collections::hash_map::DefaultHasher::new();
    for sp in &h.splays {
        sp.shot.0.hash(&mut s);
        for c in sp.vector.to_array() {
            c.to_bits().hash(&mut s);
        }
    }
    h.zero_shot
        .map(|z| z.to_array().map(f64::to_bits))
        .hash(&mut s);
    s.finish()
}

/// The turtle of a hedgehog as flat-shaded triangles around its station
/// (none when it has no turtle).
pub(super) fn turtle_mesh(h: &Hedgehog, key: u64) -> Option<TurtleMesh> {
    let t = Turtle::new(h).ok()?;
    let closed = t.is_closed();
    let (verts, faces) = t.mesh();
    let p = h.position;
    let mut vertices = Vec::with_capacity(faces.len() * 3);
    for f in &faces {
        let [a, b, c] = f.map(|i| verts[i] - p);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for v in [a, b, c] {
            vertices.push([
                v.x as f32, v.y as f32, v.z as f32, n.x as f32, n.y as f32, n.z as f32,
            ]);
        }
    }
    Some(TurtleMesh {
        key,
        vertices,
        closed,
        wall: closed && t.is_wall_station(),
        volume_m3: if closed { t.volume() } else { 0.0 },
    })
}

/// A station's drawing data with the station drawn at `at`: its closed
/// turtle's triangles (`mesh`) and its splay ends (`h`'s splays from
/// `at`).
pub(super) fn placed(h: &Hedgehog, mesh: Option<&TurtleMesh>, at: DVec3) -> StationGeometry {
    let mut g = StationGeometry {
        turtle_vertices: Vec::new(),
        splay_points: Vec::with_capacity(h.splays.len() * 3),
    };
    for s in &h.splays {
        let e = at + s.vector;
        g.splay_points
            .extend_from_slice(&[e.x as f32, e.y as f32, e.z as f32]);
    }
    if let Some(m) = mesh.filter(|m| m.closed) {
        g.turtle_vertices.reserve(m.vertices.len() * 6);
        for v in &m.vertices {
            g.turtle_vertices.extend_from_slice(&[
                (v[0] as f64 + at.x) as f32,
                (v[1] as f64 + at.y) as f32,
                (v[2] as f64 + at.z) as f32,
                v[3],
                v[4],
                v[5],
            ]);
        }
    }
    g
}
