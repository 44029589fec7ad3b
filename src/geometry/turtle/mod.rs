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

mod caps;
mod locator;
mod overlap;

pub use caps::*;
pub(in crate::geometry) use locator::Leaving;
pub use locator::*;
pub use overlap::*;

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
    fn no_direction_reaches_farther_than_its_cells_reach() {
        // Lengths that change from splay to splay, and a wall station, so
        // that faces straddle the cube map's sides.
        let dirs = sphere_directions(300);
        let mut v: Vec<DVec3> = dirs
            .iter()
            .enumerate()
            .map(|(i, d)| *d * (1.0 + (i % 5) as f64))
            .collect();
        for wall in [false, true] {
            if wall {
                v.retain(|d| d.z > -0.2);
            }
            let t = Turtle::new(&hedgehog(&v)).unwrap();
            let loc = Locator::new(&t);
            for d in sphere_directions(4000) {
                assert!(loc.radius(d) <= loc.reach_toward(d), "{d}");
            }
        }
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
