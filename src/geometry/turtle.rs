//! Turtles: a station's hull. The triangulation is the convex hull of the
//! unit splay directions plus the station itself (the origin of the unit
//! sphere, so a wall station whose splays all lie in one half-space still
//! gets a closed hull with the station on its surface); then each vertex is
//! put back at its measured length, the station's vertex at the station.
//!
//! A new splay updates the turtle incrementally ([`Turtle::add_splay`]).
//! Every splay stays mapped to its vertex: exact duplicate directions share
//! one vertex (the longest reading wins, the others are listed), and a
//! direction that falls inside the hull of the others is reported.
//! No I/O; no drawing.

use glam::DVec3;

use super::hedgehog::{Hedgehog, SplayVector};
use super::hull::{Hull, HullError, Insertion, PointStatus};
use crate::ids::ShotRowId;

/// The hull id of the station point.
const STATION_ID: u32 = u32::MAX;

/// A station's turtle.
#[derive(Debug, Clone)]
pub struct Turtle {
    /// Station name.
    pub station: String,
    /// Station position (world).
    pub position: DVec3,
    hull: Hull,
    /// The zero-shot's direction (the wall normal), if the station has one.
    zero_shot: Option<DVec3>,
    /// Per hull point: the radius to put it back at (0 for the station).
    radius: Vec<f64>,
    /// Per hull point: the splay that owns it (the longest of duplicates).
    owner: Vec<Option<ShotRowId>>,
    /// Every splay, with the hull point it maps to.
    splays: Vec<(ShotRowId, usize)>,
    /// What [`Turtle::empty_caps`] sweeps, once it has been asked for.
    cap_nearest: std::sync::OnceLock<Vec<f64>>,
}

impl Turtle {
    /// The turtle of a hedgehog (none for fewer than 3 splays: no volume).
    pub fn new(h: &Hedgehog) -> Result<Turtle, HullError> {
        let mut pts: Vec<(DVec3, u32)> = Vec::with_capacity(h.splays.len() + 1);
        // The station: the origin of the unit sphere, or the direction of its
        // zero-shot (the wall normal), put back at the station (radius 0).
        pts.push((h.zero_shot.unwrap_or(DVec3::ZERO), STATION_ID));
        for (i, s) in h.splays.iter().enumerate() {
            if let Some(d) = s.vector.try_normalize() {
                pts.push((d, i as u32));
            }
        }
        let hull = Hull::from_points(&pts)?;
        let mut t = Turtle {
            station: h.station.clone(),
            position: h.position,
            radius: vec![0.0; hull.vertices().len()],
            owner: vec![None; hull.vertices().len()],
            splays: Vec::with_capacity(h.splays.len()),
            zero_shot: h.zero_shot,
            hull,
            cap_nearest: std::sync::OnceLock::new(),
        };
        let inputs: Vec<(u32, usize)> = t.hull.inputs().collect();
        for (id, p) in inputs {
            if id != STATION_ID {
                let s = h.splays[id as usize];
                t.record(s, p);
            }
        }
        Ok(t)
    }

    fn record(&mut self, s: SplayVector, p: usize) {
        if self.radius.len() <= p {
            self.radius.resize(p + 1, 0.0);
            self.owner.resize(p + 1, None);
        }
        let len = s.vector.length();
        if self.owner[p].is_none() || len > self.radius[p] {
            self.radius[p] = len;
            self.owner[p] = Some(s.shot);
        }
        self.splays.push((s.shot, p));
    }

    /// Adds one splay without rebuilding. Returns what the hull did.
    pub fn add_splay(&mut self, s: SplayVector) -> Result<Insertion, HullError> {
        let Some(d) = s.vector.try_normalize() else {
            return Err(HullError::NonFinite { id: 0 });
        };
        let ins = self.hull.insert(d, self.splays.len() as u32)?;
        let p = match ins {
            Insertion::Vertex(p)
            | Insertion::Duplicate(p)
            | Insertion::Interior(p)
            | Insertion::Flat(p) => p,
        };
        self.record(s, p);
        if let Some(nearest) = self.cap_nearest.get_mut() {
            nearest_with(nearest, self.hull.vertices()[p]);
        }
        Ok(ins)
    }

    /// Whether the turtle encloses a volume yet.
    pub fn is_closed(&self) -> bool {
        self.hull.is_3d()
    }

    /// Whether the station is on the turtle's surface (a wall station: all
    /// splays in one half-space).
    pub fn is_wall_station(&self) -> bool {
        self.hull.status(0) == Some(PointStatus::Vertex)
    }

    /// Splays whose direction lies strictly inside the hull of the others
    /// (they do not shape the turtle).
    pub fn interior_splays(&self) -> Vec<ShotRowId> {
        self.splays
            .iter()
            .filter(|(_, p)| self.hull.status(*p) == Some(PointStatus::Interior))
            .map(|(s, _)| *s)
            .collect()
    }

    /// Every splay with the hull point it maps to.
    pub fn splay_vertices(&self) -> &[(ShotRowId, usize)] {
        &self.splays
    }

    /// The unit-direction hull (for checks).
    pub fn hull(&self) -> &Hull {
        &self.hull
    }

    /// Vertex `i` in world coordinates.
    pub fn world_vertex(&self, i: usize) -> DVec3 {
        self.position + self.hull.vertices()[i] * self.radius.get(i).copied().unwrap_or(0.0)
    }

    /// The mesh in world coordinates: all hull points (interior ones unused
    /// by faces) and the faces, counter-clockwise seen from outside.
    pub fn mesh(&self) -> (Vec<DVec3>, Vec<[usize; 3]>) {
        let v = (0..self.hull.vertices().len())
            .map(|i| self.world_vertex(i))
            .collect();
        (v, self.hull.faces().collect())
    }

    /// Enclosed volume, m³ (the scaled mesh is star-shaped from the station).
    pub fn volume(&self) -> f64 {
        let (v, f) = self.mesh();
        f.iter()
            .map(|t| {
                let (a, b, c) = (
                    v[t[0]] - self.position,
                    v[t[1]] - self.position,
                    v[t[2]] - self.position,
                );
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Surface area, m².
    pub fn surface_area(&self) -> f64 {
        let (v, f) = self.mesh();
        f.iter()
            .map(|t| (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).length() / 2.0)
            .sum()
    }

    /// Whether a world point lies inside the turtle: the face whose cone
    /// from the station holds the direction, and the point's distance
    /// against that face's plane.
    pub fn contains(&self, point: DVec3) -> bool {
        if !self.is_closed() {
            return false;
        }
        let rel = point - self.position;
        if rel.length_squared() == 0.0 {
            return true;
        }
        let (v, faces) = self.mesh();
        for f in &faces {
            let (a, b, c) = (
                v[f[0]] - self.position,
                v[f[1]] - self.position,
                v[f[2]] - self.position,
            );
            // The ray from the station along `rel` through triangle abc?
            let n = (b - a).cross(c - a);
            let denom = n.dot(rel);
            if denom <= 0.0 {
                continue;
            }
            let t = n.dot(a) / denom; // rel * t is on the plane
            let hit = rel * t;
            let inside_tri = (b - a).cross(hit - a).dot(n) >= -1e-12
                && (c - b).cross(hit - b).dot(n) >= -1e-12
                && (a - c).cross(hit - c).dot(n) >= -1e-12;
            if inside_tri {
                return t >= 1.0;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hedgehog(vectors: &[DVec3]) -> Hedgehog {
        Hedgehog {
            zero_shot: None,
            station: "1".into(),
            position: DVec3::new(10.0, 0.0, 0.0),
            splays: vectors
                .iter()
                .enumerate()
                .map(|(i, v)| SplayVector {
                    shot: ShotRowId(i as i64 + 1),
                    vector: *v,
                })
                .collect(),
        }
    }

    fn octahedron(r: f64) -> Vec<DVec3> {
        vec![
            DVec3::X * r,
            -DVec3::X * r,
            DVec3::Y * r,
            -DVec3::Y * r,
            DVec3::Z * r,
            -DVec3::Z * r,
        ]
    }

    #[test]
    fn octahedron_turtle_has_the_right_volume_and_contains_its_middle() {
        let t = Turtle::new(&hedgehog(&octahedron(2.0))).unwrap();
        assert!(t.is_closed() && !t.is_wall_station());
        assert!(
            (t.volume() - 4.0 / 3.0 * 8.0).abs() < 1e-9,
            "{}",
            t.volume()
        );
        assert!(t.contains(DVec3::new(10.5, 0.5, 0.5)));
        assert!(!t.contains(DVec3::new(11.5, 1.0, 0.5)));
        t.hull().check_invariants().unwrap();
    }

    /// Four splays into the upper half only: a wall station.
    fn upper_half() -> Vec<DVec3> {
        vec![
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(-1.0, 0.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
            DVec3::new(0.0, -1.0, 1.0),
        ]
    }

    #[test]
    fn wall_station_is_on_its_turtle() {
        let upper = upper_half();
        let t = Turtle::new(&hedgehog(&upper)).unwrap();
        assert!(t.is_closed() && t.is_wall_station());
        assert!(t.volume() > 0.0);
    }

    #[test]
    fn zero_shot_direction_stands_for_the_station() {
        // A wall station: splays into the upper half, zero-shot straight down.
        let upper = upper_half();
        let mut h = hedgehog(&upper);
        h.zero_shot = Some(-DVec3::Z);
        let t = Turtle::new(&h).unwrap();
        assert!(t.is_wall_station(), "the zero-shot's point is on the hull");
        assert_eq!(t.world_vertex(0), h.position, "mapped to the station");
        t.hull().check_invariants().unwrap();
    }

    #[test]
    fn locator_agrees_with_the_brute_force_inside_test() {
        let dirs = sphere_directions(300);
        let mut v: Vec<DVec3> = dirs
            .iter()
            .enumerate()
            .map(|(i, d)| *d * (1.0 + (i % 7) as f64 * 0.3))
            .collect();
        let t = Turtle::new(&hedgehog(&v)).unwrap();
        let loc = Locator::new(&t);
        for (k, d) in sphere_directions(500).iter().enumerate() {
            let p = t.position + *d * (0.5 + (k % 10) as f64 * 0.25);
            assert_eq!(loc.contains_rel(p - t.position), t.contains(p), "{p}");
        }
        // A wall station: only the upper half.
        v.retain(|d| d.z > 0.1);
        let t = Turtle::new(&hedgehog(&v)).unwrap();
        assert!(t.is_wall_station());
        let loc = Locator::new(&t);
        assert_eq!(loc.radius(-DVec3::Z), 0.0);
        assert!(loc.radius(DVec3::Z) > 0.5);
    }

    #[test]
    fn overlap_of_two_balls_is_about_their_lens() {
        let dirs = sphere_directions(400);
        let ball: Vec<DVec3> = dirs.iter().map(|d| *d * 2.0).collect();
        let a = Turtle::new(&hedgehog(&ball)).unwrap();
        let mut hb = hedgehog(&ball);
        hb.position += DVec3::new(2.0, 0.0, 0.0);
        let b = Turtle::new(&hb).unwrap();
        let (la, lb) = (Locator::new(&a), Locator::new(&b));
        let lens = std::f64::consts::PI * (4.0 * 2.0 + 2.0) * (4.0 - 2.0f64).powi(2) / 12.0; // two r=2 balls 2 apart
        let got = overlap_volume(&a, &la, &b, &lb, 2000);
        assert!((got - lens).abs() / lens < 0.1, "{got} vs {lens}");
        let mut hc = hedgehog(&ball);
        hc.position += DVec3::new(5.0, 0.0, 0.0);
        let c = Turtle::new(&hc).unwrap();
        assert_eq!(overlap_volume(&a, &la, &c, &Locator::new(&c), 400), 0.0);
    }

    #[test]
    fn solid_angles_of_an_octahedron_are_an_eighth_of_the_sphere() {
        let o = octahedron(1.0);
        let sr = solid_angle(o[0], o[2], o[4]);
        assert!((sr - std::f64::consts::PI / 2.0).abs() < 1e-9, "{sr}");
    }

    #[test]
    fn an_unsampled_hemisphere_is_the_largest_empty_cap() {
        let lower: Vec<DVec3> = sphere_directions(200)
            .into_iter()
            .filter(|d| d.z < 0.0)
            .collect();
        let t = Turtle::new(&hedgehog(&lower)).unwrap();
        let caps = t.empty_caps(3);
        let (sr, centre) = caps[0];
        assert!(centre.z > 0.95, "{centre}");
        assert!(sr > 5.0, "about a hemisphere (2π): {sr}");
        let full = Turtle::new(&hedgehog(&sphere_directions(200))).unwrap();
        assert!(full.empty_caps(1)[0].0 < 0.3);
    }

    #[test]
    fn adding_splays_matches_building_at_once_and_duplicates_keep_the_longest() {
        let mut v = octahedron(1.0);
        let extra = [
            DVec3::new(1.0, 1.0, 1.0) * 2.0,
            DVec3::new(-1.0, 1.0, 0.5),
            DVec3::X * 3.0,
        ];
        let mut inc = Turtle::new(&hedgehog(&v)).unwrap();
        for (k, e) in extra.iter().enumerate() {
            inc.add_splay(SplayVector {
                shot: ShotRowId(100 + k as i64),
                vector: *e,
            })
            .unwrap();
        }
        v.extend(extra);
        let batch = Turtle::new(&hedgehog(&v)).unwrap();
        assert!((inc.volume() - batch.volume()).abs() < 1e-9);
        // +X was shot at 1 m and again at 3 m: one vertex, at 3 m.
        let x = inc.world_vertex(inc.splay_vertices()[0].1);
        assert!((x - DVec3::new(13.0, 0.0, 0.0)).length() < 1e-9);
        assert_eq!(inc.splay_vertices().len(), 9, "every splay mapped");
    }
}

/// Fast point location on a turtle: which face's cone (from the station)
/// holds a direction, by walking the face adjacency from a guess found in a
/// small cube-map of directions. Built once per turtle version.
#[derive(Debug, Clone)]
pub struct Locator {
    dirs: Vec<DVec3>,
    faces: Vec<[usize; 3]>,
    /// Neighbour face across edge (v[k], v[k+1]).
    adj: Vec<[usize; 3]>,
    /// Cube-map cells → a face near that direction.
    cells: Vec<usize>,
    /// Faces through a wall station's own point (no cone).
    station_face: Vec<bool>,
    /// Per face: the normals of its cone's sides (`dirs[v[k]] ×
    /// dirs[v[k+1]]`), worked out once for every query.
    cone: Vec<[DVec3; 3]>,
    /// Per face: which corner is a wall station's own point (3: none).
    station_corner: Vec<u8>,
    /// Per face: its plane (normal, and the normal's dot with a corner),
    /// relative to the station.
    plane: Vec<(DVec3, f64)>,
    /// Per cube-map cell: no face whose cone meets the cell reaches farther
    /// from the station than this (a little more, for rounding), so a point
    /// farther that way is outside without looking for its face.
    cell_reach: Vec<f64>,
    /// The farthest vertex from the station.
    reach: f64,
}

const CELLS: usize = 12;

fn cell_of(d: DVec3) -> usize {
    let a = d.abs();
    let (face, u, v, m) = if a.x >= a.y && a.x >= a.z {
        (if d.x > 0.0 { 0 } else { 1 }, d.y, d.z, a.x)
    } else if a.y >= a.z {
        (if d.y > 0.0 { 2 } else { 3 }, d.x, d.z, a.y)
    } else {
        (if d.z > 0.0 { 4 } else { 5 }, d.x, d.y, a.z)
    };
    let q = |x: f64| (((x / m + 1.0) * 0.5 * CELLS as f64) as usize).min(CELLS - 1);
    (face * CELLS + q(u)) * CELLS + q(v)
}

/// Per cube-map cell, how far from the station the faces whose cones meet
/// the cell reach (their farthest corner; a triangle's farthest point is a
/// corner), widened for rounding. A face's cone meets a cell of one side of
/// the cube only where its corners' projections onto that side (from the
/// station: great circles become straight lines) bound it; a face with
/// corners on both sides of that side's plane counts for the whole side. A
/// face through a wall station's own point has no cone and counts nowhere.
fn cell_reaches(dirs: &[DVec3], rel: &[DVec3], faces: &[[usize; 3]]) -> Vec<f64> {
    const PAD: f64 = 1e-9;
    let mut out = vec![0.0f64; 6 * CELLS * CELLS];
    let q = |x: f64| (((x.clamp(-1.0, 1.0) + 1.0) * 0.5 * CELLS as f64) as usize).min(CELLS - 1);
    for v in faces {
        let w = v.map(|i| dirs[i]);
        if w.contains(&DVec3::ZERO) {
            continue;
        }
        let far = v.iter().map(|&i| rel[i].length()).fold(0.0, f64::max) * (1.0 + 1e-9) + 1e-12;
        for side in 0..6 {
            // The side's axis and sign, and its other two axes in the
            // order `cell_of` uses.
            let (axis, sign) = (side / 2, if side % 2 == 0 { 1.0 } else { -1.0 });
            let (ua, va) = match axis {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            let c = w.map(|d| sign * d[axis]);
            if c.iter().all(|&x| x <= 0.0) {
                continue;
            }
            let (lo, hi) = if c.iter().all(|&x| x > 0.0) {
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for (d, ck) in w.iter().zip(c) {
                    for (k, a) in [ua, va].into_iter().enumerate() {
                        let x = d[a] / ck;
                        lo[k] = lo[k].min(x - PAD);
                        hi[k] = hi[k].max(x + PAD);
                    }
                }
                if lo[0] > 1.0 || lo[1] > 1.0 || hi[0] < -1.0 || hi[1] < -1.0 {
                    continue;
                }
                ((q(lo[0]), q(lo[1])), (q(hi[0]), q(hi[1])))
            } else {
                ((0, 0), (CELLS - 1, CELLS - 1))
            };
            for a in lo.0..=hi.0 {
                for b in lo.1..=hi.1 {
                    let cell = (side * CELLS + a) * CELLS + b;
                    out[cell] = out[cell].max(far);
                }
            }
        }
    }
    out
}

impl Locator {
    /// Builds the locator of a turtle.
    pub fn new(t: &Turtle) -> Locator {
        let dirs = t.hull.vertices().to_vec();
        let faces: Vec<[usize; 3]> = t.hull.faces().collect();
        let rel: Vec<DVec3> = (0..dirs.len())
            .map(|i| t.world_vertex(i) - t.position)
            .collect();
        // Directed edges, sorted: the face across an edge is the one that
        // has it the other way round.
        let mut edge: Vec<((usize, usize), usize)> = Vec::with_capacity(faces.len() * 3);
        for (f, v) in faces.iter().enumerate() {
            for k in 0..3 {
                edge.push(((v[k], v[(k + 1) % 3]), f));
            }
        }
        edge.sort_unstable();
        let across = |e: (usize, usize)| {
            edge.binary_search_by(|(k, _)| k.cmp(&e))
                .map_or(usize::MAX, |i| edge[i].1)
        };
        let adj = faces
            .iter()
            .map(|v| [0, 1, 2].map(|k| across((v[(k + 1) % 3], v[k]))))
            .collect();
        let station_face = faces
            .iter()
            .map(|v| v.iter().any(|&i| dirs[i] == DVec3::ZERO))
            .collect();
        let cone = faces
            .iter()
            .map(|v| [0, 1, 2].map(|k| dirs[v[k]].cross(dirs[v[(k + 1) % 3]])))
            .collect();
        let station_corner = faces
            .iter()
            .map(|v| {
                (0..3u8)
                    .find(|&k| dirs[v[k as usize]] == DVec3::ZERO)
                    .unwrap_or(3)
            })
            .collect();
        let plane = faces
            .iter()
            .map(|v| {
                let (a, b, c) = (rel[v[0]], rel[v[1]], rel[v[2]]);
                let n = (b - a).cross(c - a);
                (n, n.dot(a))
            })
            .collect();
        let reach = rel.iter().map(|v| v.length()).fold(0.0, f64::max);
        let cell_reach = cell_reaches(&dirs, &rel, &faces);
        let mut loc = Locator {
            reach,
            cell_reach,
            station_face,
            cone,
            station_corner,
            plane,
            dirs,
            faces,
            adj,
            cells: Vec::new(),
        };
        let mut cells = vec![0usize; 6 * CELLS * CELLS];
        let mut guess = 0;
        for (i, c) in cells.iter_mut().enumerate() {
            let (face, rest) = (i / (CELLS * CELLS), i % (CELLS * CELLS));
            let (a, b) = (rest / CELLS, rest % CELLS);
            let u = (a as f64 + 0.5) / CELLS as f64 * 2.0 - 1.0;
            let v = (b as f64 + 0.5) / CELLS as f64 * 2.0 - 1.0;
            let d = match face {
                0 => DVec3::new(1.0, u, v),
                1 => DVec3::new(-1.0, u, v),
                2 => DVec3::new(u, 1.0, v),
                3 => DVec3::new(u, -1.0, v),
                4 => DVec3::new(u, v, 1.0),
                _ => DVec3::new(u, v, -1.0),
            }
            .normalize();
            guess = loc.face_of(d, guess).unwrap_or(guess);
            *c = guess;
        }
        loc.cells = cells;
        loc
    }

    fn in_cone(&self, f: usize, d: DVec3) -> Option<usize> {
        // A face through the station (a wall station's origin vertex) has no
        // cone: no ray from the station leaves through it. Step across its
        // far edge.
        let z = self.station_corner[f] as usize;
        if z < 3 {
            return Some((z + 1) % 3);
        }
        let sides = &self.cone[f];
        (0..3).find(|&k| d.dot(sides[k]) < -1e-15)
    }

    /// The face whose cone holds direction `d` (unit), starting at `start`.
    fn face_of(&self, d: DVec3, start: usize) -> Option<usize> {
        if self.faces.is_empty() {
            return None;
        }
        let mut f = start.min(self.faces.len() - 1);
        for _ in 0..self.faces.len().max(256) {
            let from_station_face = self.station_face[f];
            match self.in_cone(f, d) {
                None => return Some(f),
                Some(k) => match self.adj[f][k] {
                    usize::MAX => break,
                    // Leaving the station's tangent cone: a wall station's
                    // faces with a cone make one convex cone bounded by the
                    // planes of the faces through the station, so a
                    // direction beyond one of them is held by no face.
                    n if self.station_face[n] && !from_station_face => return None,
                    n => f = n,
                },
            }
        }
        (0..self.faces.len()).find(|&f| self.in_cone(f, d).is_none())
    }

    /// How far the turtle reaches from the station along unit direction
    /// `d` (0 where no face's cone holds it, outside a wall station's reach).
    pub fn radius(&self, d: DVec3) -> f64 {
        match self.face_of(d, self.cells[cell_of(d)]) {
            Some(f) => self.radius_in(f, d),
            None => 0.0,
        }
    }

    /// How far face `f`'s plane is from the station along unit direction
    /// `d` in its cone (0 where the plane faces away).
    fn radius_in(&self, f: usize, d: DVec3) -> f64 {
        let (n, off) = self.plane[f];
        let den = n.dot(d);
        if den <= 0.0 {
            return 0.0;
        }
        (off / den).max(0.0)
    }

    /// The solid angle (steradians, seen from the station) of the face
    /// whose cone holds unit direction `d`: how finely the turtle is
    /// sampled that way (0 where no face holds it).
    pub fn face_solid_angle(&self, d: DVec3) -> f64 {
        let Some(f) = self.face_of(d, self.cells[cell_of(d)]) else {
            return 0.0;
        };
        let v = self.faces[f];
        solid_angle(self.dirs[v[0]], self.dirs[v[1]], self.dirs[v[2]])
    }

    /// The solid angle of every face, steradians (they sum to 4π for a
    /// turtle whose station is inside it).
    pub fn face_solid_angles(&self) -> Vec<f64> {
        self.faces
            .iter()
            .map(|v| solid_angle(self.dirs[v[0]], self.dirs[v[1]], self.dirs[v[2]]))
            .collect()
    }

    /// The radius of the ball around the station that holds the turtle.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// At least as far as the turtle reaches from the station along any
    /// direction near `d` (any length; its cube-map cell's reach): never
    /// less than [`Locator::radius`] there.
    pub fn reach_toward(&self, d: DVec3) -> f64 {
        self.cell_reach[cell_of(d)]
    }

    /// Whether a point relative to the station is inside the turtle.
    pub fn contains_rel(&self, p: DVec3) -> bool {
        self.locate_rel(p).0
    }

    /// [`Locator::contains_rel`], with the face whose cone holds the point
    /// when it is inside (none for the station itself).
    pub(super) fn locate_rel(&self, p: DVec3) -> (bool, Option<usize>) {
        let len = p.length();
        if len == 0.0 {
            return (true, None);
        }
        if len > self.reach || len > self.cell_reach[cell_of(p)] {
            return (false, None);
        }
        let d = p / len;
        match self.face_of(d, self.cells[cell_of(d)]) {
            Some(f) => (len <= self.radius_in(f, d), Some(f)),
            None => (len <= 0.0, None),
        }
    }

    /// Where segment `a + t·d` (relative to the station), inside the turtle
    /// at parameter `t0` in the cone of face `f`, first leaves the turtle
    /// after `t0`: walked from cone to cone of the faces along it, each
    /// face's plane tested where the segment is in its cone.
    /// [`Leaving::Unknown`] wherever the walk cannot say for sure (a face
    /// through a wall station's own point, an edge with no face across, a
    /// crossing within 1e-9 of `t0`, a step that does not add up), for the
    /// caller to ask the triangles themselves.
    pub(super) fn leaving(&self, a: DVec3, d: DVec3, t0: f64, mut f: usize) -> Leaving {
        let mut t = t0;
        for _ in 0..self.faces.len() + 8 {
            if self.station_corner[f] < 3 {
                return Leaving::Unknown;
            }
            // Where the segment leaves this face's cone, and across which
            // side.
            let (mut t_side, mut side) = (f64::INFINITY, 3);
            for (k, s) in self.cone[f].iter().enumerate() {
                let sd = s.dot(d);
                if sd < 0.0 {
                    let tk = -s.dot(a) / sd;
                    if tk < t_side {
                        (t_side, side) = (tk, k);
                    }
                }
            }
            let (n, off) = self.plane[f];
            let nd = n.dot(d);
            if nd > 0.0 {
                let tp = (off - n.dot(a)) / nd;
                if tp <= t_side {
                    return if tp < t - 1e-12 || tp <= t0 + 1e-9 {
                        Leaving::Unknown
                    } else if tp > 1.0 {
                        Leaving::Stays
                    } else {
                        Leaving::Exit(tp)
                    };
                }
            }
            if t_side >= 1.0 {
                return Leaving::Stays;
            }
            match self.adj[f][side] {
                usize::MAX => return Leaving::Unknown,
                next => f = next,
            }
            t = t.max(t_side);
        }
        Leaving::Unknown
    }
}

/// Where a segment leaves a turtle ([`Locator::leaving`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Leaving {
    /// It crosses the surface here (a parameter of the segment).
    Exit(f64),
    /// It does not leave before its end.
    Stays,
    /// The walk cannot say; ask the triangles.
    Unknown,
}

/// The solid angle (steradians) of the spherical triangle of unit vectors
/// `a`, `b`, `c` (Van Oosterom and Strackee).
pub fn solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let num = a.dot(b.cross(c)).abs();
    let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
    2.0 * num.atan2(den)
}

impl Turtle {
    /// Gaps in the sampling: the largest empty spherical caps among the
    /// splay directions (no splay within the cap), largest first, as (solid
    /// angle in steradians, direction of the cap's centre); at most `max`,
    /// not overlapping. A cap holding the zero-shot direction is the wall,
    /// not a gap, and is left out.
    pub fn empty_caps(&self, max: usize) -> Vec<(f64, DVec3)> {
        if !self
            .splays
            .iter()
            .any(|(_, p)| self.hull.vertices()[*p] != DVec3::ZERO)
        {
            return Vec::new();
        }
        // The nearest splay's angle (as a cosine) for a fixed spread of
        // probe directions.
        let probes = cap_probes();
        let mut nearest: Vec<(f64, DVec3)> = self
            .cap_nearest()
            .iter()
            .zip(&probes.dirs)
            .map(|(&c, &p)| (c, p))
            .collect();
        let mut out = Vec::new();
        while out.len() < max {
            let Some(&(cos, centre)) = nearest.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
                break;
            };
            let cos = cos.clamp(-1.0, 1.0);
            if cos >= 0.9999 {
                break;
            }
            let sr = 2.0 * std::f64::consts::PI * (1.0 - cos);
            let wall = self.zero_shot.is_some_and(|z| z.dot(centre) >= cos);
            if !wall {
                out.push((sr, centre));
            }
            // Probes inside this cap cannot centre another.
            nearest.retain(|(_, p)| p.dot(centre) < cos);
        }
        out
    }

    /// Per probe of [`cap_probes`]: the cosine of the angle to the nearest
    /// splay direction (−1 with none), worked out once and then kept up to
    /// date splay by splay ([`Turtle::add_splay`]).
    fn cap_nearest(&self) -> &[f64] {
        self.cap_nearest.get_or_init(|| {
            let mut nearest = vec![-1.0; cap_probes().dirs.len()];
            for (_, p) in &self.splays {
                nearest_with(&mut nearest, self.hull.vertices()[*p]);
            }
            nearest
        })
    }

    /// Works out what [`Turtle::empty_caps`] needs now rather than at its
    /// first call (a solid does, so that the first shot after a field is
    /// built costs what the others do).
    pub(super) fn prepare_caps(&self) {
        self.cap_nearest();
    }
}

/// The probe directions of [`Turtle::empty_caps`], made once, by
/// coordinate so that the nearest-splay sweep runs on whole lanes.
struct CapProbes {
    dirs: Vec<DVec3>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

fn cap_probes() -> &'static CapProbes {
    static PROBES: std::sync::OnceLock<CapProbes> = std::sync::OnceLock::new();
    PROBES.get_or_init(|| {
        let dirs = sphere_directions(1500);
        CapProbes {
            x: dirs.iter().map(|d| d.x).collect(),
            y: dirs.iter().map(|d| d.y).collect(),
            z: dirs.iter().map(|d| d.z).collect(),
            dirs,
        }
    })
}

/// Takes splay direction `d` into every probe's nearest cosine (the
/// station's own point, the zero vector, is no splay direction). The dot
/// product is `DVec3::dot`'s, term by term in its order, and the maximum
/// `f64::max`, so the result is the same bit for bit in whatever order
/// the splays come.
fn nearest_with(nearest: &mut [f64], d: DVec3) {
    if d == DVec3::ZERO {
        return;
    }
    let p = cap_probes();
    for (((n, x), y), z) in nearest.iter_mut().zip(&p.x).zip(&p.y).zip(&p.z) {
        *n = n.max((d.x * x) + (d.y * y) + (d.z * z));
    }
}

/// A fixed spread of unit directions (a Fibonacci sphere).
pub fn sphere_directions(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// Whether turtle `a` has a sample point inside `b`: the same samples as
/// [`overlap_volume`], stopping at the first shared one.
pub fn overlaps(a: &Turtle, la: &Locator, b: &Turtle, lb: &Locator, samples: usize) -> bool {
    overlap_samples(a, la, b, lb, samples, true) > 0.0
}

/// Estimates the volume two turtles share, m³. Only the part of `a` that
/// can meet `b` is sampled: directions from `a`'s station in the cone that
/// holds `b`'s bounding ball (equal solid angles), at equal-volume shells out
/// to `a`'s surface, each point tested against `b`. `samples` directions.
pub fn overlap_volume(a: &Turtle, la: &Locator, b: &Turtle, lb: &Locator, samples: usize) -> f64 {
    overlap_samples(a, la, b, lb, samples, false)
}

fn overlap_samples(
    a: &Turtle,
    la: &Locator,
    b: &Turtle,
    lb: &Locator,
    samples: usize,
    first: bool,
) -> f64 {
    const SHELLS: usize = 8;
    let ra = la.reach;
    let rb = lb.reach;
    let axis = b.position - a.position;
    let d = axis.length();
    if d > ra + rb || samples == 0 {
        return 0.0;
    }
    // The cap of directions toward b's ball (the whole sphere when a's
    // station is inside it).
    let cos_cap = if d > rb {
        (1.0 - (rb / d).powi(2)).max(0.0).sqrt()
    } else {
        -1.0
    };
    let z_axis = if d > 0.0 { axis / d } else { DVec3::Z };
    let x_axis = z_axis.any_orthonormal_vector();
    let y_axis = z_axis.cross(x_axis);
    let solid = 2.0 * std::f64::consts::PI * (1.0 - cos_cap) / samples as f64;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut shared = 0.0;
    for i in 0..samples {
        let z = 1.0 - (1.0 - cos_cap) * (i as f64 + 0.5) / samples as f64;
        let r_xy = (1.0 - z * z).max(0.0).sqrt();
        let phi = golden * i as f64;
        let u = x_axis * (r_xy * phi.cos()) + y_axis * (r_xy * phi.sin()) + z_axis * z;
        let r = la.radius(u);
        if r <= 0.0 {
            continue;
        }
        let w = r * r * r * solid / 3.0 / SHELLS as f64;
        for j in 0..SHELLS {
            let t = r * ((j as f64 + 0.5) / SHELLS as f64).cbrt();
            if lb.contains_rel(a.position + u * t - b.position) {
                shared += w;
                if first {
                    return shared;
                }
            }
        }
    }
    shared
}
