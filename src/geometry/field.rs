//! The field model of a trip: every station's turtle, kept up to date shot
//! by shot, with what the checks and the visibility queries need.
//!
//! [`Field`] owns the hedgehogs and, for each station with enough splays, a
//! [`Solid`]: its turtle, a locator for point queries, and a BVH (`obvhs`)
//! over its triangles in station-local coordinates for segment queries. A
//! new splay ([`Field::add_splay`]) updates its station's turtle without
//! rebuilding it, rebuilds only that station's locator and BVH, refreshes
//! the overlaps of that turtle with the turtles it can touch, and answers
//! for the station and its neighbours: the findings, and from which other
//! stations the new splay's end is visible. [`Field::report`] gives the
//! findings for the whole trip; [`Field::extended`] the extended hedgehogs.
//!
//! **Visible** is PMLS's meaning: the segment from the station to the point
//! stays inside the union of the turtles (their voxel test approximates
//! this; we follow the segment's exact crossings with every turtle surface
//! and test each piece between crossings). Crossing from one turtle into an
//! overlapping one is not leaving the cave.
//!
//! The BVHs are `f32` (what `obvhs` builds); every hit is then tested again
//! exactly in `f64`. No I/O; no drawing.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use glam::DVec3;
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;

use super::checks::{Aim, CheckOptions, CheckReport, Finding};
use super::hedgehog::{Hedgehog, Hedgehogs, SplayVector};
use super::outliers::{inside_other_turtles, spikes};
use super::turtle::{Locator, Turtle, overlap_volume, overlaps};
use crate::store::ShotRowId;

/// A turtle with its query structures (rebuilt when the turtle changes).
#[derive(Clone)]
pub struct Solid {
    /// The turtle.
    pub turtle: Turtle,
    /// Point location from the station.
    pub locator: Locator,
    /// Radius of the ball around the station that holds the turtle.
    pub reach: f64,
    /// Faces relative to the station.
    faces: Vec<[DVec3; 3]>,
    bvh: Bvh2,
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
        let locator = Locator::new(&turtle);
        let (v, f) = turtle.mesh();
        let faces: Vec<[DVec3; 3]> = f
            .iter()
            .map(|t| t.map(|i| v[i] - turtle.position))
            .collect();
        let tris: Vec<Triangle> = faces
            .iter()
            .map(|t| Triangle {
                v0: t[0].as_vec3a(),
                v1: t[1].as_vec3a(),
                v2: t[2].as_vec3a(),
            })
            .collect();
        let bvh = build_bvh2_from_tris(
            &tris,
            BvhBuildParams::fast_build(),
            &mut Duration::default(),
        );
        let reach = faces
            .iter()
            .flatten()
            .map(|p| p.length())
            .fold(0.0, f64::max);
        Solid {
            turtle,
            locator,
            reach,
            faces,
            bvh,
        }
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
        self.bvh.ray_traverse_anyhit(ray, |_, id| {
            let f = self.faces[self.bvh.primitive_indices[id] as usize];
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
        self.bvh.ray_traverse(ray, &mut hit, |_, id| {
            let f = self.faces[self.bvh.primitive_indices[id] as usize];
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

    /// Whether the segment between two world points stays inside this
    /// turtle (turtles are star-shaped, not convex: both ends inside is not
    /// enough).
    pub fn segment_inside(&self, a: DVec3, b: DVec3) -> bool {
        let mut ts = vec![0.0, 1.0];
        self.crossings(a, b, &mut ts);
        pieces(&mut ts).all(|t| self.contains(a + (b - a) * t))
    }
}

/// Whether segment `a`→`b` stays inside the union of `solids` from
/// parameter `t` on (the part before `t` is known to be inside). Greedy:
/// from the current point, the turtle holding it that carries the segment
/// farthest before leaving it; the union covers the segment when that
/// reaches `b`.
fn walk_union(solids: &[&Solid], a: DVec3, b: DVec3, mut t: f64) -> bool {
    const STEP: f64 = 1e-7;
    for _ in 0..solids.len() * 4 + 8 {
        if t >= 1.0 - STEP {
            return true;
        }
        let probe = a + (b - a) * (t + STEP);
        let mut farthest = t;
        for s in solids {
            if s.contains(probe) {
                let exit = s.exit_after(a, b, t + STEP).unwrap_or(1.0);
                farthest = farthest.max(exit);
                if farthest >= 1.0 {
                    return true;
                }
            }
        }
        if farthest <= t + STEP {
            return false;
        }
        t = farthest;
    }
    false
}

/// Union-find over turtles, joined by the pairs known to share volume.
struct UnionFind {
    parent: Vec<usize>,
    pieces: usize,
}

impl UnionFind {
    fn new(names: &[String], touching: &BTreeMap<(String, String), bool>) -> UnionFind {
        let index: BTreeMap<&str, usize> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), i))
            .collect();
        let mut uf = UnionFind {
            parent: (0..names.len()).collect(),
            pieces: names.len(),
        };
        for ((a, b), shared) in touching {
            if let (true, Some(&i), Some(&j)) =
                (*shared, index.get(a.as_str()), index.get(b.as_str()))
            {
                uf.join(i, j);
            }
        }
        uf
    }

    fn root(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    fn same(&mut self, i: usize, j: usize) -> bool {
        self.root(i) == self.root(j)
    }

    fn join(&mut self, i: usize, j: usize) {
        let (ri, rj) = (self.root(i), self.root(j));
        if ri != rj {
            self.parent[ri] = rj;
            self.pieces -= 1;
        }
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
fn segment_meets_ball(a: DVec3, b: DVec3, r: f64) -> bool {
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

/// What one new splay changed.
#[derive(Debug, Clone, PartialEq)]
pub struct ShotUpdate {
    /// The station's turtle changed shape (or was made).
    pub turtle_changed: bool,
    /// The findings for the station and its neighbours, as they now stand.
    pub findings: Vec<Finding>,
    /// Other stations the new splay's end is visible from (its extended
    /// hedgehogs).
    pub visible_from: Vec<String>,
}

/// A splay seen from other stations than its own.
#[derive(Debug, Clone, PartialEq)]
pub struct Extension {
    /// The shot.
    pub shot: ShotRowId,
    /// The station it was shot from.
    pub station: String,
    /// Its end, world coordinates.
    pub end: DVec3,
    /// The other stations it is visible from.
    pub visible_from: Vec<String>,
}

/// The extended hedgehogs of a trip: every splay visible from another
/// station than its own.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Extended {
    /// One entry per such splay.
    pub extensions: Vec<Extension>,
}

impl Extended {
    /// The points each station's hedgehog gains.
    pub fn by_station(&self) -> BTreeMap<String, Vec<(ShotRowId, DVec3)>> {
        let mut out: BTreeMap<String, Vec<(ShotRowId, DVec3)>> = BTreeMap::new();
        for e in &self.extensions {
            for s in &e.visible_from {
                out.entry(s.clone()).or_default().push((e.shot, e.end));
            }
        }
        out
    }

    /// Points added in all.
    pub fn added(&self) -> usize {
        self.extensions.iter().map(|e| e.visible_from.len()).sum()
    }
}

/// The field model of one trip. See the module docs.
#[derive(Debug, Clone)]
pub struct Field {
    opts: CheckOptions,
    hh: Hedgehogs,
    solids: BTreeMap<String, Solid>,
    /// Turtle pairs (name order) whose balls meet, and whether they share
    /// volume.
    touching: BTreeMap<(String, String), bool>,
}

impl Field {
    /// Builds every turtle of the hedgehogs (on all cores).
    pub fn new(hh: Hedgehogs, opts: CheckOptions) -> Field {
        let eligible: Vec<&Hedgehog> = hh
            .stations
            .values()
            .filter(|h| h.splays.len() >= opts.min_splays.max(3))
            .collect();
        let solids = parallel_map(&eligible, |h| {
            Turtle::new(h)
                .ok()
                .filter(Turtle::is_closed)
                .map(|t| (h.station.clone(), Solid::new(t)))
        });
        let mut field = Field {
            solids: solids.into_iter().flatten().collect(),
            hh,
            opts,
            touching: BTreeMap::new(),
        };
        // The pairs of neighbouring turtles, on all cores; then whatever
        // else the overlap graph needs.
        let pairs: Vec<(String, String)> = field.neighbour_pairs();
        let shared = parallel_map(&pairs, |(a, b)| field.share_volume(a, b));
        field.touching = pairs.into_iter().zip(shared).collect();
        field.complete_graph();
        field
    }

    /// Neighbouring turtle pairs (joined by legs, through stations without
    /// a turtle), in name order.
    fn neighbour_pairs(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for a in self.solids.keys() {
            for b in self.turtle_neighbours(a) {
                if *a < b {
                    out.push((a.clone(), b));
                }
            }
        }
        out
    }

    /// Tests the pairs the overlap graph needs and has not tested yet: every
    /// neighbouring pair, and, while the graph is in several pieces, every
    /// pair of turtles in different pieces whose balls meet. Pairs within
    /// one piece need no test: they change nothing.
    fn complete_graph(&mut self) {
        let pairs = self.neighbour_pairs();
        self.complete_graph_with(pairs);
    }

    /// [`Self::complete_graph`], given the neighbouring pairs that may be
    /// untested (the others are known).
    fn complete_graph_with(&mut self, pairs: Vec<(String, String)>) {
        for (a, b) in pairs {
            if !self.touching.contains_key(&(a.clone(), b.clone())) {
                let shared = self.share_volume(&a, &b);
                self.touching.insert((a, b), shared);
            }
        }
        let names: Vec<String> = self.solids.keys().cloned().collect();
        let mut uf = UnionFind::new(&names, &self.touching);
        if uf.pieces == 1 {
            return;
        }
        for i in 0..names.len() {
            for j in i + 1..names.len() {
                if uf.pieces == 1 {
                    return;
                }
                let (a, b) = (&names[i], &names[j]);
                if uf.same(i, j) || !self.balls_meet(a, b) {
                    continue;
                }
                let key = (a.clone(), b.clone());
                let shared = match self.touching.get(&key) {
                    Some(v) => *v,
                    None => {
                        let v = self.share_volume(a, b);
                        self.touching.insert(key, v);
                        v
                    }
                };
                if shared {
                    uf.join(i, j);
                }
            }
        }
    }

    /// The settings.
    pub fn options(&self) -> &CheckOptions {
        &self.opts
    }

    /// The hedgehogs.
    pub fn hedgehogs(&self) -> &Hedgehogs {
        &self.hh
    }

    /// A station's turtle and its query structures.
    pub fn solid(&self, station: &str) -> Option<&Solid> {
        self.solids.get(station)
    }

    /// Every station with a turtle.
    pub fn solids(&self) -> impl Iterator<Item = (&str, &Solid)> {
        self.solids.iter().map(|(k, v)| (k.as_str(), v))
    }

    fn balls_meet(&self, a: &str, b: &str) -> bool {
        let (Some(x), Some(y)) = (self.solids.get(a), self.solids.get(b)) else {
            return false;
        };
        x.position().distance(y.position()) <= x.reach + y.reach
    }

    fn share_volume(&self, a: &str, b: &str) -> bool {
        let (Some(x), Some(y)) = (self.solids.get(a), self.solids.get(b)) else {
            return false;
        };
        let n = self.opts.samples.max(16);
        overlaps(&x.turtle, &x.locator, &y.turtle, &y.locator, n)
            || overlaps(&y.turtle, &y.locator, &x.turtle, &x.locator, n)
    }

    fn key(a: &str, b: &str) -> (String, String) {
        if a < b {
            (a.to_string(), b.to_string())
        } else {
            (b.to_string(), a.to_string())
        }
    }

    /// Whether two stations' turtles share volume.
    pub fn touch(&self, a: &str, b: &str) -> bool {
        self.touching
            .get(&Self::key(a, b))
            .copied()
            .unwrap_or(false)
    }

    /// The turtles whose balls meet station `name`'s.
    fn near(&self, name: &str) -> Vec<(&Turtle, &Locator)> {
        let Some(me) = self.solids.get(name) else {
            return Vec::new();
        };
        self.solids
            .iter()
            .filter(|(n, s)| {
                n.as_str() != name && s.position().distance(me.position()) <= s.reach + me.reach
            })
            .map(|(_, s)| (&s.turtle, &s.locator))
            .collect()
    }

    /// Adds one splay to a station (a new station is made at `position` if
    /// the station is not known yet) and answers for that station.
    pub fn add_splay(&mut self, station: &str, position: DVec3, splay: SplayVector) -> ShotUpdate {
        let h = self
            .hh
            .stations
            .entry(station.to_string())
            .or_insert_with(|| Hedgehog {
                station: station.to_string(),
                position,
                splays: Vec::new(),
                zero_shot: None,
            });
        h.splays.push(splay);
        let enough = h.splays.len() >= self.opts.min_splays.max(3);
        let mut changed = false;
        if enough {
            let turtle = match self.solids.remove(station) {
                Some(solid) => {
                    let mut t = solid.turtle;
                    match t.add_splay(splay) {
                        Ok(super::hull::Insertion::Vertex(_)) => changed = true,
                        Ok(_) => {}
                        Err(_) => {
                            // Rebuild from scratch (a degenerate insertion).
                            t = Turtle::new(h).unwrap_or(t);
                            changed = true;
                        }
                    }
                    // A longer duplicate moves its vertex out too.
                    changed |= t.splay_vertices().last().is_some_and(|&(_, p)| {
                        (t.world_vertex(p) - t.position).length() == splay.vector.length()
                    });
                    Some(t)
                }
                None => {
                    changed = true;
                    Turtle::new(h).ok().filter(Turtle::is_closed)
                }
            };
            if let Some(t) = turtle {
                self.solids.insert(station.to_string(), Solid::new(t));
            }
        }
        if changed {
            self.refresh_pairs(station);
        }
        let end = position_of(&self.hh, station) + splay.vector;
        ShotUpdate {
            turtle_changed: changed,
            findings: self.station_findings(station),
            visible_from: self.visible_from(station, end),
        }
    }

    /// Forgets what was known of `station`'s turtle's overlaps, and tests
    /// again what the overlap graph needs.
    fn refresh_pairs(&mut self, station: &str) {
        self.touching
            .retain(|(a, b), _| a.as_str() != station && b.as_str() != station);
        // Only this station's pairs were forgotten; the neighbour relation
        // is symmetric, so they are its own neighbours.
        let pairs = self
            .turtle_neighbours(station)
            .into_iter()
            .map(|n| Self::key(station, &n))
            .collect();
        self.complete_graph_with(pairs);
    }

    /// Whether the segment between two world points stays inside the union
    /// of the turtles.
    pub fn inside_union(&self, a: DVec3, b: DVec3) -> bool {
        let near: Vec<&Solid> = self
            .solids
            .values()
            .filter(|s| segment_meets_ball(a - s.position(), b - s.position(), s.reach))
            .collect();
        walk_union(&near, a, b, 0.0)
    }

    /// The stations other than `owner` from which world point `end` is
    /// visible: among the stations whose turtles can touch `owner`'s, those
    /// whose own shots reach that far (`end` within their turtle's ball),
    /// where the segment to `end` stays in the union of the turtles.
    pub fn visible_from(&self, owner: &str, end: DVec3) -> Vec<String> {
        // The sight lines' turtles, for the stations that may see `end`.
        let reach_owner = self.solids.get(owner).map_or(0.0, |s| s.reach);
        let origin = position_of(&self.hh, owner);
        let near: BTreeMap<&str, Vec<&Solid>> = self
            .solids
            .iter()
            .filter(|(_, s)| {
                s.position().distance(origin) <= s.reach + reach_owner
                    && s.position().distance(end) <= s.reach
            })
            .map(|(n, _)| (n.as_str(), self.ball_neighbours(n)))
            .collect();
        self.visible_with(owner, end, &near)
    }

    /// The solids whose balls meet station `name`'s turtle's ball (itself
    /// included).
    fn ball_neighbours(&self, name: &str) -> Vec<&Solid> {
        let Some(me) = self.solids.get(name) else {
            return Vec::new();
        };
        self.solids
            .values()
            .filter(|o| o.position().distance(me.position()) <= o.reach + me.reach)
            .collect()
    }

    fn visible_with(
        &self,
        owner: &str,
        end: DVec3,
        near_of: &BTreeMap<&str, Vec<&Solid>>,
    ) -> Vec<String> {
        let reach_owner = self.solids.get(owner).map_or(0.0, |s| s.reach);
        let origin = position_of(&self.hh, owner);
        let mut out = Vec::new();
        for (n, s) in &self.solids {
            if n.as_str() == owner
                || s.position().distance(origin) > s.reach + reach_owner
                || s.position().distance(end) > s.reach
            {
                continue;
            }
            // From its own station a turtle is star-shaped: the sight line
            // is inside it up to its surface that way.
            let rel = end - s.position();
            let len = rel.length();
            if len == 0.0 {
                continue;
            }
            let own = s.locator.radius(rel / len) / len;
            if own >= 1.0 {
                out.push(n.clone());
                continue;
            }
            // Beyond it, other turtles must carry the sight line: those
            // whose balls meet this station's ball (which holds the line).
            let near = near_of.get(n.as_str()).map_or(&[][..], |v| v.as_slice());
            if walk_union(near, s.position(), end, own) {
                out.push(n.clone());
            }
        }
        out
    }

    /// The extended hedgehogs: every splay of every station with a turtle,
    /// and the other stations it is visible from (on all cores).
    pub fn extended(&self) -> Extended {
        let splays: Vec<(&str, ShotRowId, DVec3)> = self
            .solids
            .keys()
            .filter_map(|n| self.hh.stations.get(n))
            .flat_map(|h| {
                h.splays
                    .iter()
                    .map(move |s| (h.station.as_str(), s.shot, h.position + s.vector))
            })
            .collect();
        let near: BTreeMap<&str, Vec<&Solid>> = self
            .solids
            .keys()
            .map(|n| (n.as_str(), self.ball_neighbours(n)))
            .collect();
        let seen = parallel_map(&splays, |(station, shot, end)| {
            let v = self.visible_with(station, *end, &near);
            (!v.is_empty()).then(|| Extension {
                shot: *shot,
                station: station.to_string(),
                end: *end,
                visible_from: v,
            })
        });
        Extended {
            extensions: seen.into_iter().flatten().collect(),
        }
    }

    /// The components of the overlap graph (turtles joined when they share
    /// volume), each sorted, in name order.
    pub fn components(&self) -> Vec<Vec<String>> {
        let names: Vec<String> = self.solids.keys().cloned().collect();
        let mut uf = UnionFind::new(&names, &self.touching);
        let mut parts: BTreeMap<usize, Vec<String>> = BTreeMap::new();
        for (i, n) in names.iter().enumerate() {
            let r = uf.root(i);
            parts.entry(r).or_default().push(n.clone());
        }
        parts.into_values().collect()
    }

    /// Neighbours of a station that have turtles.
    fn turtle_neighbours(&self, name: &str) -> Vec<String> {
        self.hh
            .neighbours(name, self.opts.min_splays)
            .into_iter()
            .filter(|n| self.solids.contains_key(n))
            .collect()
    }

    fn isolated_finding(&self, name: &str) -> Option<Finding> {
        let me = self.solids.get(name)?;
        let neighbours = self.turtle_neighbours(name);
        if neighbours.is_empty() || neighbours.iter().any(|n| self.touch(name, n)) {
            return None;
        }
        Some(Finding {
            aim: neighbours
                .first()
                .and_then(|n| self.solids.get(n))
                .map(|n| Aim::along(n.position() - me.position())),
            kind: "isolated",
            stations: std::iter::once(name.to_string())
                .chain(neighbours.iter().cloned())
                .collect(),
            message: format!(
                "station {name}: its turtle does not reach the turtle of {} — shoot splays toward {}",
                neighbours.join(", "),
                if neighbours.len() == 1 { "it" } else { "them" }
            ),
            ..Finding::default()
        })
    }

    fn split_finding(&self) -> Option<Finding> {
        let parts = self.components();
        if parts.len() < 2 {
            return None;
        }
        let text: Vec<String> = parts.iter().map(|p| format!("[{}]", p.join(" "))).collect();
        Some(Finding {
            kind: "split",
            stations: parts.iter().flatten().cloned().collect(),
            message: format!(
                "the turtles fall into {} separate pieces: {} — the model will not be one cave",
                parts.len(),
                text.join(" ")
            ),
            ..Finding::default()
        })
    }

    fn reach_findings(&self, name: &str) -> Vec<Finding> {
        let Some(me) = self.solids.get(name) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for nb in self.hh.neighbours(name, self.opts.min_splays) {
            let Some(other) = self.hh.stations.get(&nb) else {
                continue;
            };
            let to = other.position - me.position();
            let dist = to.length();
            if dist == 0.0 {
                continue;
            }
            let reach = me.locator.radius(to / dist);
            if reach < dist {
                let aim = Aim::along(to);
                out.push(Finding {
                    kind: "reach",
                    stations: vec![name.to_string(), nb.clone()],
                    message: format!(
                        "station {name}: the turtle reaches {reach:.1} m of the {dist:.1} m toward {nb}; aim at {:.0}° {:+.0}° to reach it",
                        aim.azimuth_deg, aim.inclination_deg
                    ),
                    aim: Some(aim),
                    shortfall_m: Some(dist - reach),
                    ..Finding::default()
                });
            }
        }
        out
    }

    fn hole_findings(&self, name: &str) -> Vec<Finding> {
        let Some(me) = self.solids.get(name) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (sr, dir) in me.turtle.empty_caps(3) {
            if sr < self.opts.hole_sr {
                break;
            }
            let aim = Aim::along(dir);
            out.push(Finding {
                kind: "hole",
                stations: vec![name.to_string()],
                message: format!(
                    "station {name}: no shot over {sr:.2} sr ({:.0}% of the sphere) around {:.0}° {:+.0}°; aim there",
                    100.0 * sr / (4.0 * std::f64::consts::PI),
                    aim.azimuth_deg,
                    aim.inclination_deg
                ),
                aim: Some(aim),
                ..Finding::default()
            });
        }
        out
    }

    fn outlier_findings(&self, name: &str) -> Vec<Finding> {
        let (Some(me), Some(h)) = (self.solids.get(name), self.hh.stations.get(name)) else {
            return Vec::new();
        };
        let near = self.near(name);
        let mut out = Vec::new();
        let mut named = BTreeSet::new();
        let aim_of = |shot: ShotRowId| {
            h.splays
                .iter()
                .find(|x| x.shot == shot)
                .map(|x| Aim::along(x.vector))
        };
        for s in spikes(h, &me.turtle, &near, &self.opts.spikes) {
            named.insert(s.shot);
            let what = if s.is_long() {
                "longer than the wall around it (a water drop?)"
            } else {
                "shorter than the wall around it (a rope, a person?)"
            };
            out.push(Finding {
                kind: "outlier",
                stations: vec![name.to_string()],
                message: format!(
                    "station {name}: shot {} reads {:.2} m, {what}; the wall there is about {:.2} m",
                    s.shot.0, s.distance_m, s.expected_m
                ),
                aim: aim_of(s.shot),
                shot: Some(s.shot.0),
                distance_m: Some(s.distance_m),
                ..Finding::default()
            });
        }
        for s in inside_other_turtles(
            h,
            &near,
            self.opts.inside_margin_m,
            self.opts.inside_ratio,
            self.opts.inside_face_sr,
        ) {
            if named.contains(&s.shot) {
                continue;
            }
            out.push(Finding {
                kind: "outlier",
                stations: vec![name.to_string(), s.within.clone()],
                message: format!(
                    "station {name}: shot {} ({:.2} m) ends {:.2} m inside the turtle of {}, not on the cave wall; check it",
                    s.shot.0, s.distance_m, s.depth_m, s.within
                ),
                aim: aim_of(s.shot),
                shot: Some(s.shot.0),
                distance_m: Some(s.distance_m),
                ..Finding::default()
            });
        }
        out
    }

    fn sparse_finding(&self, name: &str) -> Option<Finding> {
        let h = self.hh.stations.get(name)?;
        let n = h.splays.len();
        if n == 0 || self.solids.contains_key(name) {
            return None;
        }
        Some(Finding {
            kind: "sparse",
            stations: vec![name.to_string()],
            message: format!(
                "station {name}: only {n} splays, fewer than the {} a turtle needs; shoot more or it is left out",
                self.opts.min_splays
            ),
            ..Finding::default()
        })
    }

    /// The findings for one station and its neighbours: whether the station
    /// or a neighbour is isolated, whether the trip is split, and the
    /// station's reach, holes, outliers and sparseness. Alarms first.
    pub fn station_findings(&self, name: &str) -> Vec<Finding> {
        let mut out = Vec::new();
        let mut around = vec![name.to_string()];
        around.extend(self.hh.neighbours(name, self.opts.min_splays));
        for s in &around {
            out.extend(self.isolated_finding(s));
        }
        out.extend(self.split_finding());
        out.extend(self.reach_findings(name));
        out.extend(self.hole_findings(name));
        out.extend(self.outlier_findings(name));
        out.extend(self.sparse_finding(name));
        out
    }

    /// The findings for the whole trip: alarms (isolated, split), then
    /// guidance (reach, hole), then notes (outlier, sparse).
    pub fn report(&self) -> CheckReport {
        let names: Vec<&str> = self.solids.keys().map(String::as_str).collect();
        let mut findings: Vec<Finding> = names
            .iter()
            .filter_map(|n| self.isolated_finding(n))
            .collect();
        findings.extend(self.split_finding());
        let per_station = parallel_map(&names, |n| {
            let mut v = self.reach_findings(n);
            v.extend(self.hole_findings(n));
            (v, self.outlier_findings(n))
        });
        let (guidance, notes): (Vec<_>, Vec<_>) = per_station.into_iter().unzip();
        findings.extend(guidance.into_iter().flatten());
        findings.extend(notes.into_iter().flatten());
        findings.extend(
            self.hh
                .stations
                .keys()
                .filter_map(|n| self.sparse_finding(n)),
        );
        // Neighbouring turtle pairs and their shared volume.
        let mut overlaps_list = Vec::new();
        let samples = self.opts.samples.max(16);
        for a in &names {
            for b in self.turtle_neighbours(a) {
                if *a >= b.as_str() {
                    continue;
                }
                let (x, y) = (&self.solids[*a], &self.solids[&b]);
                let v = if self.touch(a, &b) {
                    overlap_volume(&x.turtle, &x.locator, &y.turtle, &y.locator, samples).max(
                        overlap_volume(&y.turtle, &y.locator, &x.turtle, &x.locator, samples),
                    )
                } else {
                    0.0
                };
                overlaps_list.push((a.to_string(), b, v));
            }
        }
        CheckReport {
            findings,
            turtles: self.solids.len(),
            overlap_components: self.components().len(),
            overlaps: overlaps_list,
        }
    }
}

fn position_of(hh: &Hedgehogs, station: &str) -> DVec3 {
    hh.stations.get(station).map_or(DVec3::ZERO, |h| h.position)
}

/// Maps `f` over `items` on the machine's cores, keeping the order.
fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len().max(1));
    if threads <= 1 || items.len() < 2 {
        return items.iter().map(f).collect();
    }
    // Interleaved, so stations of every size are spread over the threads.
    let f = &f;
    let mut slots: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                scope.spawn(move || {
                    (k..items.len())
                        .step_by(threads)
                        .map(|i| (i, f(&items[i])))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            // A worker's panic is a bug: pass it on rather than answer for
            // fewer items.
            let done = h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
            for (i, r) in done {
                slots[i] = Some(r);
            }
        }
    });
    slots.into_iter().flatten().collect()
}
