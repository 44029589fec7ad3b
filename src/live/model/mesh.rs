//! The turtles as drawing data: each station's turtle as flat-shaded
//! triangles, cached by its splays so a new shot rebuilds only its own
//! station's mesh, and the whole scene's [`SceneGeometry`] (turtles, splay ends,
//! legs, bounds) packed for the GPU. Pure computation: no log, no GL.

use std::collections::{BTreeSet, HashMap};
use std::hash::{Hash, Hasher};

use glam::DVec3;

use super::scene::{SceneGeometry, StationView};
use crate::geometry::hedgehog::{Hedgehog, Hedgehogs};
use crate::geometry::turtle::Turtle;

/// A turtle mesh relative to its station, cached by its splays.
struct TurtleMesh {
    key: u64,
    /// Position + normal per vertex, relative to the station.
    vertices: Vec<[f32; 6]>,
    closed: bool,
    wall: bool,
    volume_m3: f64,
}

/// The turtle meshes of the last scene, by station name.
#[derive(Default)]
pub(super) struct MeshCache {
    meshes: HashMap<String, TurtleMesh>,
}

impl MeshCache {
    /// Builds the drawing data, reusing the turtle meshes of stations whose
    /// splays did not change; fills in each station's turtle, wall and
    /// volume. Stations with fewer than `min_splays` splays get no turtle.
    pub(super) fn geometry(
        &mut self,
        generation: u64,
        hh: &Hedgehogs,
        stations: &mut [StationView],
        min_splays: usize,
    ) -> SceneGeometry {
        let mut g = SceneGeometry {
            generation,
            ..Default::default()
        };
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        let (mut trip_lo, mut trip_hi) = (lo, hi);
        let mut seen = BTreeSet::new();
        for (i, st) in stations.iter_mut().enumerate() {
            let Some(h) = hh.stations.get(&st.name) else {
                continue;
            };
            seen.insert(st.name.clone());
            lo = lo.min(h.position);
            hi = hi.max(h.position);
            if st.in_trip {
                trip_lo = trip_lo.min(h.position);
                trip_hi = trip_hi.max(h.position);
            }
            let first = (g.splay_points.len() / 3) as u32;
            for e in h.endpoints() {
                lo = lo.min(e);
                hi = hi.max(e);
                if st.in_trip {
                    trip_lo = trip_lo.min(e);
                    trip_hi = trip_hi.max(e);
                }
                g.splay_points
                    .extend_from_slice(&[e.x as f32, e.y as f32, e.z as f32]);
            }
            g.splay_ranges
                .push((i, first, (g.splay_points.len() / 3) as u32 - first));
            if h.splays.len() < min_splays {
                self.meshes.remove(&st.name);
                continue;
            }
            let key = splay_key(h);
            let fresh = self.meshes.get(&st.name).is_none_or(|m| m.key != key);
            if fresh && let Some(m) = turtle_mesh(h, key) {
                self.meshes.insert(st.name.clone(), m);
            }
            let Some(m) = self.meshes.get(&st.name) else {
                continue;
            };
            st.turtle = m.closed;
            st.wall = m.wall;
            st.volume_m3 = m.volume_m3;
            if !m.closed {
                continue;
            }
            let first = (g.turtle_vertices.len() / 6) as u32;
            let p = h.position;
            for v in &m.vertices {
                g.turtle_vertices.extend_from_slice(&[
                    (v[0] as f64 + p.x) as f32,
                    (v[1] as f64 + p.y) as f32,
                    (v[2] as f64 + p.z) as f32,
                    v[3],
                    v[4],
                    v[5],
                ]);
            }
            g.turtle_ranges
                .push((i, first, (g.turtle_vertices.len() / 6) as u32 - first));
        }
        self.meshes.retain(|k, _| seen.contains(k));
        for (a, bs) in &hh.legs {
            for b in bs {
                if a < b
                    && let (Some(pa), Some(pb)) = (hh.stations.get(a), hh.stations.get(b))
                {
                    for p in [pa.position, pb.position] {
                        g.leg_lines
                            .extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
                    }
                }
            }
        }
        if lo.x.is_finite() {
            g.bounds = Some((lo.to_array(), hi.to_array()));
        }
        if trip_lo.x.is_finite() {
            g.trip_bounds = Some((trip_lo.to_array(), trip_hi.to_array()));
        }
        g
    }
}

/// A hash of a hedgehog's splays, relative to its station.
fn splay_key(h: &Hedgehog) -> u64 {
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

/// The turtle of a hedgehog as flat-shaded triangles around its station.
fn turtle_mesh(h: &Hedgehog, key: u64) -> Option<TurtleMesh> {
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
