//! Point location on a turtle: which face's cone from the station holds a
//! direction, and where a sight line leaves the turtle. Built once per
//! turtle version; no I/O.

use glam::DVec3;

use super::*;

/// Fast point location on a turtle: which face's cone (from the station)
/// holds a direction, by walking the face adjacency from a guess found in a
/// small cube-map of directions. Built once per turtle version.
///
/// What a query reads of a face or of a cube-map cell lies side by side
/// (`Face`, `Cell`): a query asks many turtles one point each, so it
/// is bound by cache misses more than by arithmetic.
#[derive(Debug, Clone)]
pub struct Locator {
    dirs: Vec<DVec3>,
    faces: Vec<[usize; 3]>,
    /// Per face, what the walks read of it.
    face: Vec<Face>,
    /// Per cube-map cell: a face near that direction, and how far the
    /// faces whose cones meet the cell reach.
    cells: Vec<Cell>,
    /// The farthest vertex from the station.
    reach: f64,
}

/// What point location and the leaving walk read of one face, in two
/// cache lines.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Face {
    /// Which corner is a wall station's own point (3: none).
    station_corner: u8,
    /// Whether a corner is a wall station's own point (no cone).
    station_face: bool,
    /// Neighbour face across edge (`v[k]`, `v[k+1]`) (`u32::MAX`: none).
    adj: [u32; 3],
    /// The normals of its cone's sides (`dirs[v[k]] × dirs[v[k+1]]`).
    cone: [DVec3; 3],
    /// Its plane, relative to the station: the normal, and the normal's
    /// dot with a corner.
    normal: DVec3,
    offset: f64,
}

/// One cube-map cell of directions.
#[derive(Debug, Clone, Copy)]
struct Cell {
    /// No face whose cone meets the cell reaches farther from the station
    /// than this (a little more, for rounding), so a point farther that
    /// way is outside without looking for its face.
    reach: f64,
    /// A face near the cell's middle direction: where walks start.
    guess: u32,
}

/// No face across an edge.
const NONE: u32 = u32::MAX;

/// How far beyond a side of a face's cone a direction may be and still be
/// held by it (on the edge between two cones, in both): `1e-15` times its
/// length, told from its dot with the side's normal.
struct Margin;

impl Margin {
    /// For a unit direction.
    #[inline]
    fn unit() -> impl Fn(f64) -> bool + Copy {
        |dot| dot < -1e-15
    }

    /// For a direction of squared length `len2` (compared squared: no
    /// square root on the path of every point located).
    #[inline]
    fn of(len2: f64) -> impl Fn(f64) -> bool + Copy {
        let m2 = 1e-30 * len2;
        move |dot| dot < 0.0 && dot * dot > m2
    }
}

pub(super) const CELLS: usize = 12;

pub(super) fn cell_of(d: DVec3) -> usize {
    cube_cell::<CELLS>(d)
}

/// Which of the `6 × N × N` cells of a cube map of directions direction
/// `d` (not zero; any length) falls in: the cube's side the direction
/// leaves through (+x, −x, +y, −y, +z, −z), then the square of that side
/// across its other two axes (x before y before z), each cut in `N`. The
/// one cell numbering of the locator's cube map, the caps' sweep and the
/// sight lines' order.
#[inline]
pub(in crate::geometry) fn cube_cell<const N: usize>(d: DVec3) -> usize {
    let a = d.abs();
    let (side, u, v, m) = if a.x >= a.y && a.x >= a.z {
        (if d.x > 0.0 { 0 } else { 1 }, d.y, d.z, a.x)
    } else if a.y >= a.z {
        (if d.y > 0.0 { 2 } else { 3 }, d.x, d.z, a.y)
    } else {
        (if d.z > 0.0 { 4 } else { 5 }, d.x, d.y, a.z)
    };
    let q = |x: f64| (((x / m + 1.0) * 0.5 * N as f64) as usize).min(N - 1);
    (side * N + q(u)) * N + q(v)
}

/// Per cube-map cell, how far from the station the faces whose cones meet
/// the cell reach (their farthest corner; a triangle's farthest point is a
/// corner), widened for rounding. A face's cone meets a cell of one side of
/// the cube only where its corners' projections onto that side (from the
/// station: great circles become straight lines) bound it; a face with
/// corners on both sides of that side's plane counts for the whole side. A
/// face through a wall station's own point has no cone and counts nowhere.
pub(super) fn cell_reaches(dirs: &[DVec3], rel: &[DVec3], faces: &[[usize; 3]]) -> Vec<f64> {
    const PAD: f64 = 1e-9;
    let mut out = vec![0.0f64; 6 * CELLS * CELLS];
    // Per side: the farthest of the faces that count for all of it.
    let mut whole = [0.0f64; 6];
    let q = |x: f64| (((x.clamp(-1.0, 1.0) + 1.0) * 0.5 * CELLS as f64) as usize).min(CELLS - 1);
    for v in faces {
        let w = v.map(|i| dirs[i]);
        if w.contains(&DVec3::ZERO) {
            continue;
        }
        let far = v.iter().map(|&i| rel[i].length()).fold(0.0, f64::max) * (1.0 + 1e-9) + 1e-12;
        for (side, floor) in whole.iter_mut().enumerate() {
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
                *floor = floor.max(far);
                continue;
            };
            for a in lo.0..=hi.0 {
                for b in lo.1..=hi.1 {
                    let cell = (side * CELLS + a) * CELLS + b;
                    out[cell] = out[cell].max(far);
                }
            }
        }
    }
    for (cell, r) in out.iter_mut().enumerate() {
        *r = r.max(whole[cell / (CELLS * CELLS)]);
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
        // The face across each edge, as the hull keeps it.
        let adj = t.hull.face_neighbours();
        let face: Vec<Face> = faces
            .iter()
            .zip(adj)
            .map(|(v, adj): (&[usize; 3], [usize; 3])| {
                let (a, b, c) = (rel[v[0]], rel[v[1]], rel[v[2]]);
                let normal = (b - a).cross(c - a);
                Face {
                    station_corner: (0..3u8)
                        .find(|&k| dirs[v[k as usize]] == DVec3::ZERO)
                        .unwrap_or(3),
                    station_face: v.iter().any(|&i| dirs[i] == DVec3::ZERO),
                    adj: adj.map(|n| u32::try_from(n).unwrap_or(NONE)),
                    cone: [0, 1, 2].map(|k| dirs[v[k]].cross(dirs[v[(k + 1) % 3]])),
                    normal,
                    offset: normal.dot(a),
                }
            })
            .collect();
        let reach = rel.iter().map(|v| v.length()).fold(0.0, f64::max);
        let cell_reach = cell_reaches(&dirs, &rel, &faces);
        let mut loc = Locator {
            reach,
            face,
            dirs,
            faces,
            cells: Vec::new(),
        };
        // Each cell's guess: a face whose corners' mean direction falls in
        // it (no walk: a turtle has about as many faces as the cube map
        // has cells); a cell that no face's mean falls in takes the guess
        // of the cell before it. Any face is a right start for a walk; a
        // near one makes it short.
        let mut guesses = vec![NONE; 6 * CELLS * CELLS];
        for (f, v) in loc.faces.iter().enumerate() {
            let mean = loc.dirs[v[0]] + loc.dirs[v[1]] + loc.dirs[v[2]];
            if mean.length_squared() > 0.0 {
                guesses[cell_of(mean)] = f as u32;
            }
        }
        let mut guess = guesses.iter().copied().find(|&g| g != NONE).unwrap_or(0);
        let cells = cell_reach
            .into_iter()
            .zip(guesses)
            .map(|(reach, g)| {
                if g != NONE {
                    guess = g;
                }
                Cell { reach, guess }
            })
            .collect();
        loc.cells = cells;
        loc
    }

    /// Where a walk for unit direction `d` starts: its cube-map cell's
    /// guess.
    fn start(&self, d: DVec3) -> usize {
        self.cells[cell_of(d)].guess as usize
    }

    /// Which side of face `f`'s cone direction `d` (any length) is beyond
    /// by more than the margin, if any: `beyond` says it of `d`'s dot
    /// with the side's normal ([`Margin`]).
    #[inline]
    fn in_cone(&self, f: usize, d: DVec3, beyond: impl Fn(f64) -> bool) -> Option<usize> {
        // A face through the station (a wall station's origin vertex) has no
        // cone: no ray from the station leaves through it. Step across its
        // far edge.
        let face = &self.face[f];
        let z = face.station_corner as usize;
        if z < 3 {
            return Some((z + 1) % 3);
        }
        let sides = &face.cone;
        (0..3).find(|&k| beyond(d.dot(sides[k])))
    }

    /// The face whose cone holds direction `d`, starting at `start`;
    /// `beyond` says whether `d` is beyond a side of a cone by more than
    /// the margin within which a direction on the edge between two cones
    /// is in both ([`Margin`]).
    #[inline]
    fn face_of(
        &self,
        d: DVec3,
        start: usize,
        beyond: impl Fn(f64) -> bool + Copy,
    ) -> Option<usize> {
        let faces = &self.face[..];
        if faces.is_empty() {
            return None;
        }
        let mut f = start.min(faces.len() - 1);
        for _ in 0..faces.len().max(256) {
            let from_station_face = faces[f].station_face;
            match self.in_cone(f, d, beyond) {
                None => return Some(f),
                Some(k) => match faces[f].adj[k] {
                    NONE => break,
                    // Leaving the station's tangent cone: a wall station's
                    // faces with a cone make one convex cone bounded by the
                    // planes of the faces through the station, so a
                    // direction beyond one of them is held by no face.
                    n if faces[n as usize].station_face && !from_station_face => return None,
                    n => f = n as usize,
                },
            }
        }
        (0..faces.len()).find(|&f| self.in_cone(f, d, beyond).is_none())
    }

    /// How far the turtle reaches from the station along unit direction
    /// `d` (0 where no face's cone holds it, outside a wall station's reach).
    pub fn radius(&self, d: DVec3) -> f64 {
        match self.face_of(d, self.start(d), Margin::unit()) {
            Some(f) => self.radius_in(f, d),
            None => 0.0,
        }
    }

    /// [`Locator::radius`] with the walk to the direction's face started
    /// at face `hint` (one found for a direction near this one; none:
    /// `u32::MAX`, the cube map's guess) instead of the guess; `hint` is
    /// set to the face found. The same radius, but on the edge between two
    /// faces' cones, where their planes meet.
    pub(in crate::geometry) fn radius_near(&self, d: DVec3, hint: &mut u32) -> f64 {
        let start = match *hint {
            NONE => self.start(d),
            h => h as usize,
        };
        match self.face_of(d, start, Margin::unit()) {
            Some(f) => {
                *hint = f as u32;
                self.radius_in(f, d)
            }
            None => 0.0,
        }
    }

    /// Whether point `p` (relative to the station, not the station itself)
    /// in face `f`'s cone is inside the turtle: on the station's side of
    /// the face's plane (no farther that way than [`Locator::radius`]).
    fn plane_holds(&self, f: usize, p: DVec3) -> bool {
        let face = &self.face[f];
        let np = face.normal.dot(p);
        np > 0.0 && np <= face.offset
    }

    /// How far face `f`'s plane is from the station along unit direction
    /// `d` in its cone (0 where the plane faces away).
    fn radius_in(&self, f: usize, d: DVec3) -> f64 {
        let face = &self.face[f];
        let den = face.normal.dot(d);
        if den <= 0.0 {
            return 0.0;
        }
        (face.offset / den).max(0.0)
    }

    /// The solid angle (steradians, seen from the station) of the face
    /// whose cone holds unit direction `d`: how finely the turtle is
    /// sampled that way (0 where no face holds it).
    pub fn face_solid_angle(&self, d: DVec3) -> f64 {
        let Some(f) = self.face_of(d, self.start(d), Margin::unit()) else {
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
        self.cells[cell_of(d)].reach
    }

    /// Whether a point relative to the station is inside the turtle.
    pub fn contains_rel(&self, p: DVec3) -> bool {
        self.locate_rel(p).0
    }

    /// [`Locator::contains_rel`], with the face whose cone holds the point
    /// when it is inside (none for the station itself).
    pub(in crate::geometry) fn locate_rel(&self, p: DVec3) -> (bool, Option<usize>) {
        let len2 = p.length_squared();
        if len2 == 0.0 {
            return (true, None);
        }
        // The point's cell, for its reach and for where the walk starts
        // (a cell is one of directions: the point's is its direction's).
        let cell = &self.cells[cell_of(p)];
        let reach = self.reach.min(cell.reach);
        if len2 > reach * reach {
            return (false, None);
        }
        match self.face_of(p, cell.guess as usize, Margin::of(len2)) {
            Some(f) => (self.plane_holds(f, p), Some(f)),
            None => (false, None),
        }
    }

    /// [`Locator::locate_rel`] with the walk to the point's face started at
    /// face `hint` (one found for a point near this one: a few steps away,
    /// its data likely still in the cache) instead of at the cube map's
    /// guess. The face found may differ from `locate_rel`'s only for a
    /// direction on the edge between two faces' cones, where their planes
    /// meet.
    pub(in crate::geometry) fn locate_near(&self, p: DVec3, hint: usize) -> (bool, Option<usize>) {
        let len2 = p.length_squared();
        if len2 == 0.0 {
            return (true, None);
        }
        // No need to test the reach first: a point in a face's cone farther
        // than all its corners is beyond its plane.
        match self.face_of(p, hint, Margin::of(len2)) {
            Some(f) => (self.plane_holds(f, p), Some(f)),
            None => (false, None),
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
    pub(in crate::geometry) fn leaving(
        &self,
        a: DVec3,
        d: DVec3,
        t0: f64,
        mut f: usize,
    ) -> Leaving {
        let mut t = t0;
        for _ in 0..self.face.len() + 8 {
            let face = &self.face[f];
            if face.station_corner < 3 {
                return Leaving::Unknown;
            }
            // Where the segment leaves this face's cone, and across which
            // side.
            let (mut t_side, mut side) = (f64::INFINITY, 3);
            for (k, s) in face.cone.iter().enumerate() {
                let sd = s.dot(d);
                if sd < 0.0 {
                    let tk = -s.dot(a) / sd;
                    if tk < t_side {
                        (t_side, side) = (tk, k);
                    }
                }
            }
            let (n, off) = (face.normal, face.offset);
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
            match face.adj[side] {
                NONE => return Leaving::Unknown,
                next => f = next as usize,
            }
            t = t.max(t_side);
        }
        Leaving::Unknown
    }
}

/// Where a segment leaves a turtle ([`Locator::leaving`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(in crate::geometry) enum Leaving {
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
