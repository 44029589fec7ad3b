//! Outlier candidates among a station's splays.
//!
//! - **Spikes**: a reading much longer (the laser went through a water
//!   drop) or much shorter (it hit the surveyor, a rope) than the wall its
//!   neighbours on the sphere describe. The neighbours are the splay's
//!   neighbours in the turtle's triangulation (the hull of the unit
//!   directions, a spherical Delaunay triangulation, so it does not depend
//!   on the lengths being judged). The wall they describe is the fan of
//!   triangles from the centre of that ring of neighbour points; where the
//!   splay's ray meets the fan is the expected length. A splay is a spike
//!   when its length and the expected one differ both by a ratio and by an
//!   absolute margin (so centimetre noise on a near wall is not a spike).
//!   Judging against the local wall rather than against the neighbours'
//!   lengths keeps grazing shots along a passage wall, whose lengths change
//!   fast with the angle, from being flagged.
//! - **Inside another turtle** (PMLS Condition 4): a splay's end lying well
//!   inside another station's turtle is not on the cave's boundary, so it is
//!   an erroneous reading, or the other turtle cuts a corner it did not see.
//!   Both are worth a look; neither is deleted.
//!
//! Both can keep what they worked out in an [`OutlierMemo`] for the next
//! call on the same station ([`spikes_with`], [`inside_other_turtles_with`]):
//! a point's expected length is kept while the points around it are the
//! same (their directions and places, compared bit for bit), a splay's
//! depth in another turtle while that turtle's version is the same. What
//! a memo keeps is what the same call without one works out, so the answer
//! is the same with or without it.
//!
//! Candidates only: nothing here removes a shot. No I/O.

use std::collections::HashMap;

use glam::DVec3;

use super::hedgehog::Hedgehog;
use super::turtle::{Locator, Turtle};
use crate::ids::ShotRowId;

/// When a splay counts as a spike.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpikeRules {
    /// Longer than `ratio` × expected, or shorter than expected / `ratio`.
    pub ratio: f64,
    /// And differing from the expected length by at least this, metres.
    pub min_diff_m: f64,
    /// A long reading ending within this of another turtle is explained.
    pub explained_m: f64,
}

impl Default for SpikeRules {
    fn default() -> Self {
        SpikeRules {
            ratio: 1.5,
            min_diff_m: 0.5,
            explained_m: 0.3,
        }
    }
}

/// A splay that stands out from its neighbours on the sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spike {
    /// The shot.
    pub shot: ShotRowId,
    /// Its distance reading, metres.
    pub distance_m: f64,
    /// What its neighbours say the wall's distance is that way, metres.
    pub expected_m: f64,
}

impl Spike {
    /// Longer than its neighbours (a water drop), else shorter (an
    /// obstacle).
    pub fn is_long(&self) -> bool {
        self.distance_m > self.expected_m
    }
}

/// The turtle's triangulation seen from each vertex: its neighbours, with
/// the lengths and directions of every hull point.
struct Rings {
    dirs: Vec<DVec3>,
    rel: Vec<DVec3>,
    /// Every point's neighbours, in the order they first appear in the
    /// faces: point `i`'s are `adj[start[i]..start[i] + len[i]]`.
    adj: Vec<usize>,
    start: Vec<usize>,
    len: Vec<usize>,
}

impl Rings {
    fn new(t: &Turtle) -> Rings {
        let hull = t.hull();
        let n = hull.vertices().len();
        let rel: Vec<DVec3> = (0..n).map(|i| t.world_vertex(i) - t.position).collect();
        // A point has as many neighbours as it has faces (a closed hull);
        // room for that many, in one list.
        let mut start = vec![0; n + 1];
        for f in hull.faces() {
            for a in f {
                start[a + 1] += 1;
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut rings = Rings {
            dirs: hull.vertices().to_vec(),
            rel,
            adj: vec![0; start[n]],
            start,
            len: vec![0; n],
        };
        for [x, y, z] in hull.faces() {
            for (a, b) in [(x, y), (y, z), (z, x)] {
                if !rings.link(a, b) {
                    return rings.linked_without_room(hull);
                }
            }
        }
        rings
    }

    /// Makes `a` and `b` neighbours of each other unless they are; false
    /// when there is no room for it (never in a closed hull). Points are
    /// only ever linked both ways at once, so `b` is among `a`'s neighbours
    /// just when `a` is among `b`'s, and one of the two lists is looked in.
    fn link(&mut self, a: usize, b: usize) -> bool {
        if self.ring(a).contains(&b) {
            return true;
        }
        self.push(a, b) && (a == b || self.push(b, a))
    }

    /// Adds `b` to `a`'s neighbours; false when there is no room for it.
    fn push(&mut self, a: usize, b: usize) -> bool {
        let (s, l) = (self.start[a], self.len[a]);
        if s + l >= self.start[a + 1] {
            return false;
        }
        self.adj[s + l] = b;
        self.len[a] += 1;
        true
    }

    /// The neighbours as [`Rings::new`] lists them, without counting room
    /// first.
    fn linked_without_room(mut self, hull: &super::hull::Hull) -> Rings {
        let mut lists: Vec<Vec<usize>> = vec![Vec::new(); self.dirs.len()];
        for [x, y, z] in hull.faces() {
            for (a, b) in [(x, y), (y, z), (z, x)] {
                if !lists[a].contains(&b) {
                    lists[a].push(b);
                }
                if !lists[b].contains(&a) {
                    lists[b].push(a);
                }
            }
        }
        self.adj.clear();
        for (i, l) in lists.iter().enumerate() {
            self.start[i] = self.adj.len();
            self.len[i] = l.len();
            self.adj.extend(l);
        }
        self.start[lists.len()] = self.adj.len();
        self
    }

    /// Point `i`'s neighbours.
    fn ring(&self, i: usize) -> &[usize] {
        &self.adj[self.start[i]..self.start[i] + self.len[i]]
    }

    /// The station's own point (radius 0): not a wall sample.
    fn is_station(&self, i: usize) -> bool {
        self.rel[i] == DVec3::ZERO
    }

    /// [`Rings::expected`] with no vertex excluded (`none`: all false), as
    /// `memo` holds it when the points around `i` are the ones it was
    /// worked out from.
    fn first_expected(
        &self,
        i: usize,
        none: &[bool],
        memo: &mut Vec<Option<(Vec<DVec3>, Option<f64>)>>,
        scratch: &mut Scratch,
    ) -> Option<f64> {
        // With nothing excluded, the points around `i` are its neighbours
        // but the station, and `expected` reads only their directions and
        // places and `i`'s direction.
        let key = &mut scratch.key;
        key.clear();
        key.push(self.dirs[i]);
        for &n in self.ring(i) {
            if !self.is_station(n) {
                key.push(self.dirs[n]);
                key.push(self.rel[n]);
            }
        }
        if memo.len() <= i {
            memo.resize(i + 1, None);
        }
        if let Some((k, e)) = &memo[i]
            && same_bits(k, key)
        {
            return *e;
        }
        let key = key.clone();
        let e = self.expected(i, none, scratch);
        memo[i] = Some((key, e));
        e
    }

    /// The length the turtle would have along vertex `i`'s direction
    /// without `i` and without the `excluded` vertices: the hole they leave
    /// is closed again the way the hull would close it (the cap faces of
    /// the hull of the points around it), and the face the direction
    /// crosses gives the length. `None` where there are too few points.
    fn expected(&self, i: usize, excluded: &[bool], scratch: &mut Scratch) -> Option<f64> {
        let Scratch {
            hole,
            around,
            dirs: p,
            cross,
            side,
            ..
        } = scratch;
        // The points around the hole: walk from i through excluded points.
        hole.clear();
        hole.push(i);
        around.clear();
        let mut k = 0;
        while k < hole.len() && hole.len() < 64 {
            for &n in self.ring(hole[k]) {
                if hole.contains(&n) || around.contains(&n) {
                    continue;
                }
                if excluded[n] {
                    hole.push(n);
                } else if !self.is_station(n) {
                    around.push(n);
                }
            }
            k += 1;
        }
        if around.len() < 3 || around.len() > 40 {
            return None;
        }
        let d = self.dirs[i];
        let m = around.len();
        p.clear();
        p.extend(around.iter().map(|&q| self.dirs[q]));
        // Per pair of points around (`a` before `b`): their cross product,
        // and its dot with the direction (what the test of whether the
        // direction is within a triple's spherical triangle reads). The
        // pair the other way round has the negated values, bit for bit
        // (each is a difference of two products), so these are the values
        // worked out triple by triple.
        cross.clear();
        cross.resize(m * m, DVec3::ZERO);
        side.clear();
        side.resize(m * m, 0.0);
        let (p, cross, side) = (&p[..], &mut cross[..], &mut side[..]);
        for a in 0..m {
            let pa = p[a];
            for b in a + 1..m {
                let ab = pa.cross(p[b]);
                cross[a * m + b] = ab;
                side[a * m + b] = ab.dot(d);
            }
        }
        let (cross, side) = (&*cross, &*side);
        let mut best: Option<f64> = None;
        let mut last_above = 0;
        for a in 0..m {
            let (pa, side_a) = (p[a], &side[a * m..(a + 1) * m]);
            for b in a + 1..m {
                let (pb, side_b) = (p[b], &side[b * m..(b + 1) * m]);
                let cross_b = &cross[b * m..(b + 1) * m];
                for c in b + 1..m {
                    let pc = p[c];
                    // The direction must be within the triple's spherical
                    // triangle (tested first: the cheapest test, and the
                    // one most triples fail; the tests all have to pass,
                    // so their order does not change the answer)...
                    let sign = pa.dot(cross_b[c]);
                    let s = [side_a[b], side_b[c], -side_a[c]];
                    if s.iter().any(|e| e * sign < -1e-15) {
                        continue;
                    }
                    let mut n = (pb - pa).cross(pc - pa);
                    let len = n.length();
                    if len < 1e-18 {
                        continue;
                    }
                    n /= len;
                    if n.dot(pa) < 0.0 {
                        n = -n;
                    }
                    // ...cross this face...
                    if n.dot(d) <= 0.0 {
                        continue;
                    }
                    // ...and it must be a face of the hull of the points
                    // around.
                    // (The point that showed the last triple was none is
                    // asked first: it often shows the next one too.)
                    let off = n.dot(pa);
                    let above = |q: DVec3| n.dot(q) > off + 1e-12;
                    if above(p[last_above]) {
                        continue;
                    }
                    if let Some(q) = p.iter().position(|&q| above(q)) {
                        last_above = q;
                        continue;
                    }
                    let (ra, rb, rc) = (
                        self.rel[around[a]],
                        self.rel[around[b]],
                        self.rel[around[c]],
                    );
                    let plane = (rb - ra).cross(rc - ra);
                    let den = plane.dot(d);
                    if den.abs() < 1e-18 {
                        continue;
                    }
                    let t = plane.dot(ra) / den;
                    if t > 0.0 {
                        best = Some(best.map_or(t, |b: f64| b.min(t)));
                    }
                }
            }
        }
        best
    }
}

/// What [`Rings::expected`] works in, kept from call to call so that its
/// lists are not made anew for every point.
#[derive(Default)]
struct Scratch {
    /// What [`Rings::first_expected`] compares with its memo.
    key: Vec<DVec3>,
    /// The points of the hole and the points around it.
    hole: Vec<usize>,
    around: Vec<usize>,
    /// The directions of the points around; per pair of them, their cross
    /// product and its dot with the direction judged.
    dirs: Vec<DVec3>,
    cross: Vec<DVec3>,
    side: Vec<f64>,
}

/// The spikes among a hedgehog's splays, given its turtle.
///
/// Worst first: the splay that differs most from what its neighbours
/// expect is judged first, and once it is a spike it no longer speaks for
/// its neighbours (a rope shot does not make the wall beside it look far).
///
/// A long reading whose end another station's turtle explains (the end
/// lies inside it or within `rules.explained_m` beyond its surface: a view
/// down the passage to a wall the next station saw close up) is not a
/// spike: only one that ends behind every wall the survey knows of is.
/// `others` are the turtles near this one (this station's own is skipped).
pub fn spikes(
    h: &Hedgehog,
    t: &Turtle,
    others: &[(&Turtle, &Locator)],
    rules: &SpikeRules,
) -> Vec<Spike> {
    spikes_with(h, t, others, rules, &mut OutlierMemo::default())
}

/// [`spikes`], keeping in `memo` (this station's) each point's expected
/// length for the next call, and taking from it those whose surroundings
/// did not change since.
pub fn spikes_with(
    h: &Hedgehog,
    t: &Turtle,
    others: &[(&Turtle, &Locator)],
    rules: &SpikeRules,
    memo: &mut OutlierMemo,
) -> Vec<Spike> {
    let explained = |l: f64, shot: ShotRowId| {
        let Some(s) = h.splays.iter().find(|s| s.shot == shot) else {
            return false;
        };
        let end = h.position + s.vector * (l / s.vector.length());
        others.iter().any(|(o, lo)| {
            if o.station == h.station {
                return false;
            }
            let rel = end - o.position;
            let dist = rel.length();
            dist == 0.0 || dist <= lo.radius(rel / dist) + rules.explained_m.max(0.1 * dist)
        })
    };
    let rings = Rings::new(t);
    let n = rings.dirs.len();
    let mut excluded = vec![false; n];
    // Every splay's length by shot (of splays with one shot id, the last).
    let mut length: Vec<(ShotRowId, f64)> = h
        .splays
        .iter()
        .map(|s| (s.shot, s.vector.length()))
        .collect();
    length.sort_by_key(|&(shot, _)| shot);
    let length_of = |shot: ShotRowId| {
        let end = length.partition_point(|&(s, _)| s <= shot);
        (end > 0 && length[end - 1].0 == shot).then(|| length[end - 1].1)
    };
    // Every splay at each hull point (duplicates share one), in the
    // turtle's order: point `p`'s are `at_list[at_start[p]..at_start[p + 1]]`.
    let mut at_start = vec![0; n + 1];
    let mut at_list: Vec<(usize, ShotRowId, f64)> = Vec::with_capacity(t.splay_vertices().len());
    for &(shot, p) in t.splay_vertices() {
        if let Some(l) = length_of(shot) {
            at_list.push((p, shot, l));
            at_start[p + 1] += 1;
        }
    }
    for p in 0..n {
        at_start[p + 1] += at_start[p];
    }
    at_list.sort_by_key(|&(p, _, _)| p);
    let at_list: Vec<(ShotRowId, f64)> = at_list.into_iter().map(|(_, s, l)| (s, l)).collect();
    let at = |p: usize| &at_list[at_start[p]..at_start[p + 1]];
    let deviation = |l: f64, e: f64| {
        let far = l > rules.ratio * e && l - e >= rules.min_diff_m;
        let near = l * rules.ratio < e && e - l >= rules.min_diff_m;
        (far || near).then(|| (l / e).max(e / l))
    };
    // Candidates: hull vertices with a splay that deviates, worst first.
    let mut candidates: Vec<(f64, usize, f64)> = Vec::new();
    let mut scratch = Scratch::default();
    for p in 0..n {
        if at(p).is_empty() || rings.is_station(p) || !t.hull().is_vertex(p) {
            continue;
        }
        // Nothing is excluded yet.
        let Some(e) = rings.first_expected(p, &excluded, &mut memo.expected, &mut scratch) else {
            continue;
        };
        let worst = at(p)
            .iter()
            .filter_map(|&(_, l)| deviation(l, e))
            .fold(0.0, f64::max);
        if worst > 0.0 {
            candidates.push((worst, p, e));
        }
    }
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut out = Vec::new();
    for (_, p, first) in candidates {
        // Judged again without the spikes already found beside it.
        let near_spike = rings.ring(p).iter().any(|&q| excluded[q]);
        let e = if near_spike {
            match rings.expected(p, &excluded, &mut scratch) {
                Some(e) => e,
                None => continue,
            }
        } else {
            first
        };
        let mut spike_here = false;
        for &(shot, l) in at(p) {
            if deviation(l, e).is_some() && !(l > e && explained(l, shot)) {
                out.push(Spike {
                    shot,
                    distance_m: l,
                    expected_m: e,
                });
                spike_here = true;
            }
        }
        // The point no longer speaks for its neighbours when the reading
        // that shapes it (the longest) is a spike.
        if spike_here && at(p).iter().all(|&(_, l)| deviation(l, e).is_some()) {
            excluded[p] = true;
        }
    }
    out.sort_by_key(|s| s.shot);
    out
}

/// A splay whose end lies inside another station's turtle.
#[derive(Debug, Clone, PartialEq)]
pub struct Inside {
    /// The shot.
    pub shot: ShotRowId,
    /// Its distance reading, metres.
    pub distance_m: f64,
    /// The station whose turtle holds it.
    pub within: String,
    /// How deep inside, metres (along the ray from that station).
    pub depth_m: f64,
}

/// The splays of `h` whose ends lie deeper than `margin_m` (and deeper than
/// `margin_ratio` of the way from the other station) inside one of
/// `others`' turtles, where that turtle's face is no larger than
/// `max_face_sr` steradians seen from its station.
pub fn inside_other_turtles(
    h: &Hedgehog,
    others: &[(&Turtle, &Locator)],
    margin_m: f64,
    margin_ratio: f64,
    max_face_sr: f64,
) -> Vec<Inside> {
    let versions = vec![0; others.len()];
    let mut memo = OutlierMemo::default();
    let limits = (margin_m, margin_ratio, max_face_sr);
    inside_other_turtles_with(h, others, &versions, limits, &mut memo)
}

/// [`inside_other_turtles`], keeping in `memo` (this station's), per other
/// turtle, which of `h`'s splays lie deep inside it: a turtle whose version
/// (`versions`, one per `others`, changed by the caller whenever that
/// turtle changes) is the one it was judged at is asked only about the
/// splays added since. `limits` are `margin_m`, `margin_ratio` and
/// `max_face_sr`, the same at every call with one memo.
pub fn inside_other_turtles_with(
    h: &Hedgehog,
    others: &[(&Turtle, &Locator)],
    versions: &[u64],
    limits: (f64, f64, f64),
    memo: &mut OutlierMemo,
) -> Vec<Inside> {
    let n = h.splays.len();
    // Per splay: the deepest so far, and in which of `others` (the first
    // of equal depths).
    let mut best: Vec<Option<(f64, usize)>> = vec![None; n];
    for (k, ((t, l), &version)) in others.iter().zip(versions).enumerate() {
        if t.station == h.station {
            continue;
        }
        if !memo.inside.contains_key(&t.station) {
            memo.inside.insert(t.station.clone(), Against::default());
        }
        let Some(a) = memo.inside.get_mut(&t.station) else {
            continue;
        };
        if a.version != version || a.judged > n {
            *a = Against {
                version,
                ..Against::default()
            };
        }
        for (i, s) in h.splays.iter().enumerate().skip(a.judged) {
            if let Some(depth) = depth_inside(h.position + s.vector, t, l, limits) {
                a.deep.push((i, depth));
            }
        }
        a.judged = n;
        for &(i, depth) in &a.deep {
            if best[i].is_none_or(|b| depth > b.0) {
                best[i] = Some((depth, k));
            }
        }
    }
    h.splays
        .iter()
        .zip(best)
        .filter_map(|(s, b)| {
            let (depth_m, k) = b?;
            Some(Inside {
                shot: s.shot,
                distance_m: s.vector.length(),
                within: others[k].0.station.clone(),
                depth_m,
            })
        })
        .collect()
}

/// How deep world point `end` lies inside turtle `t` (along the ray from
/// its station), when deeper than the margins of `limits` (`margin_m`,
/// `margin_ratio`) where `t`'s face is no larger than its `max_face_sr`.
fn depth_inside(end: DVec3, t: &Turtle, l: &Locator, limits: (f64, f64, f64)) -> Option<f64> {
    let (margin_m, margin_ratio, max_face_sr) = limits;
    let rel = end - t.position;
    let dist = rel.length();
    if dist == 0.0 || dist + margin_m >= l.reach() {
        return None;
    }
    // Not deeper than the margins anywhere that way: the radius there is
    // at most the reach toward it, so the depth is at most `room` (the
    // rounding of a difference keeps its order).
    let toward = l.reach_toward(rel);
    let room = toward - dist;
    if dist + margin_m >= toward || room <= margin_ratio * dist {
        return None;
    }
    let u = rel / dist;
    let depth = l.radius(u) - dist;
    // Only where the other turtle was itself sampled finely: a big face is
    // its guess across a gap, not a wall it saw.
    (depth > margin_m && depth > margin_ratio * dist && l.face_solid_angle(u) <= max_face_sr)
        .then_some(depth)
}

/// What [`spikes_with`] and [`inside_other_turtles_with`] keep of one
/// station between calls (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct OutlierMemo {
    /// Per hull point: what its expected length was worked out from (its
    /// direction, then each point around it: direction and place), and
    /// that length.
    expected: Vec<Option<(Vec<DVec3>, Option<f64>)>>,
    /// Per other turtle, by station.
    inside: HashMap<String, Against>,
}

/// The splays of one station judged against one other turtle.
#[derive(Debug, Clone, Default)]
struct Against {
    /// The other turtle's version they were judged at.
    version: u64,
    /// How many of the station's splays (the first ones) were judged.
    judged: usize,
    /// Those lying deep inside it: splay index and depth.
    deep: Vec<(usize, f64)>,
}

/// Whether two lists of vectors are the same bit for bit.
fn same_bits(a: &[DVec3], b: &[DVec3]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            x.x.to_bits() == y.x.to_bits()
                && x.y.to_bits() == y.y.to_bits()
                && x.z.to_bits() == y.z.to_bits()
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::hedgehog::SplayVector;
    use crate::geometry::turtle::sphere_directions;

    fn ball(r: f64, n: usize) -> Hedgehog {
        Hedgehog {
            station: "1".into(),
            position: DVec3::new(5.0, 5.0, 0.0),
            zero_shot: None,
            splays: sphere_directions(n)
                .into_iter()
                .enumerate()
                .map(|(i, d)| SplayVector {
                    shot: ShotRowId(i as i64),
                    vector: d * r,
                })
                .collect(),
        }
    }

    #[test]
    fn a_round_chamber_has_no_spikes_until_a_water_drop_and_a_rope() {
        let mut h = ball(4.0, 300);
        let t = Turtle::new(&h).unwrap();
        assert!(spikes(&h, &t, &[], &SpikeRules::default()).is_empty());
        h.splays[10].vector *= 2.5; // through a water drop
        h.splays[200].vector = h.splays[200].vector.normalize() * 0.4; // a rope
        let t = Turtle::new(&h).unwrap();
        let found = spikes(&h, &t, &[], &SpikeRules::default());
        let ids: Vec<i64> = found.iter().map(|s| s.shot.0).collect();
        assert_eq!(ids.len(), 2, "{found:?}");
        assert!(ids.contains(&10) && ids.contains(&200), "{found:?}");
        let long = found.iter().find(|s| s.shot.0 == 10).unwrap();
        assert!(
            long.is_long() && (long.expected_m - 4.0).abs() < 0.2,
            "{long:?}"
        );
        let short = found.iter().find(|s| s.shot.0 == 200).unwrap();
        assert!(!short.is_long() && (short.distance_m - 0.4).abs() < 1e-9);
    }

    #[test]
    fn grazing_shots_along_a_box_passage_are_not_spikes() {
        // A station in a box passage 6 m wide and 3 m high, 1 m above the
        // floor, closed 25 m ahead and behind: lengths change fast where
        // shots graze the walls.
        let mut h = ball(1.0, 600);
        for s in &mut h.splays {
            let d = s.vector.normalize();
            let hit = |lo: f64, hi: f64, c: f64| {
                if c > 1e-12 {
                    hi / c
                } else if c < -1e-12 {
                    lo / c
                } else {
                    f64::INFINITY
                }
            };
            let r = hit(-3.0, 3.0, d.x)
                .min(hit(-25.0, 25.0, d.y))
                .min(hit(-1.0, 2.0, d.z));
            s.vector = d * r;
        }
        let t = Turtle::new(&h).unwrap();
        let found = spikes(&h, &t, &[], &SpikeRules::default());
        assert!(
            found.len() * 100 <= h.splays.len() * 2,
            "{} of {} flagged: {found:?}",
            found.len(),
            h.splays.len()
        );
    }

    #[test]
    fn a_splay_deep_inside_a_neighbouring_turtle_is_a_candidate() {
        // Two stations in one round chamber of radius 3 m around `1`.
        let a = ball(3.0, 200);
        let mut b = ball(1.0, 200);
        b.station = "2".into();
        let off = DVec3::new(2.0, 0.0, 0.0);
        b.position += off;
        for s in &mut b.splays {
            // Where the ray from b meets the chamber's wall.
            let d = s.vector.normalize();
            let (p, q) = (off.dot(d), off.length_squared() - 9.0);
            s.vector = d * (-p + (p * p - q).sqrt());
        }
        let ta = Turtle::new(&a).unwrap();
        let la = Locator::new(&ta);
        assert!(inside_other_turtles(&b, &[(&ta, &la)], 0.3, 0.1, 0.1).is_empty());
        // One of b's shots stopped at 0.3 m (a rope), well inside a's turtle.
        b.splays[5].vector = b.splays[5].vector.normalize() * 0.3;
        let ta = Turtle::new(&a).unwrap();
        let la = Locator::new(&ta);
        let found = inside_other_turtles(&b, &[(&ta, &la)], 0.3, 0.1, 0.1);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].shot, ShotRowId(5));
        assert_eq!(found[0].within, "1");
    }
}
