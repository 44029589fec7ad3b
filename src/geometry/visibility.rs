//! Visibility in PMLS's meaning, and the extended hedgehogs built on it.
//!
//! A point is **visible** from a station when the segment from the station
//! to it stays inside the union of the turtles (PMLS's voxel test
//! approximates this; we follow the segment from turtle to turtle, each
//! time to the farthest point a turtle holding it carries it, with exact
//! crossings of the turtles' surfaces). Crossing from one turtle into an
//! overlapping one is not leaving the cave. The turtle of the splay's own
//! station is asked first, alone (it carries most sight lines to their
//! end), then the one that carried the viewer's last sight line farthest;
//! only when neither does are the others asked, each where its box and
//! ball hold the step's probe. The stations that may see a station's
//! splays, and the turtles that may carry their sight lines (laid out
//! relative to the viewer's station; the viewer's own turtle is none of
//! them, as a sight line never comes back into it), are found once per
//! station, not once per splay.
//!
//! [`Extended`] lists every splay visible from stations other than its own:
//! the points each station's hedgehog gains. The functions here read the
//! field's solids and hedgehogs; they change nothing and do not decide
//! findings. No I/O.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::DVec3;

use super::buckets::by_key;
use super::hedgehog::Hedgehogs;
use super::parallel::{parallel_map, parallel_map_with};
use super::solid::{Solid, segment_meets_ball};
use crate::ids::ShotRowId;

/// A splay end that another station sees: it extends that station's
/// hedgehog (the PMLS extended hedgehog).
#[derive(Debug, Clone, PartialEq)]
pub struct Extension {
    /// The shot.
    pub shot: ShotRowId,
    /// The station it was shot from (one name shared by all its
    /// entries).
    pub station: Arc<str>,
    /// Its end, world coordinates.
    pub end: DVec3,
    /// The other stations it is visible from (names shared, not copied:
    /// a trip's extended hedgehogs hold hundreds of thousands).
    pub visible_from: Vec<Arc<str>>,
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
                out.entry(s.to_string()).or_default().push((e.shot, e.end));
            }
        }
        out
    }

    /// Points added in all.
    pub fn added(&self) -> usize {
        self.extensions.iter().map(|e| e.visible_from.len()).sum()
    }
}

/// A turtle that may carry sight lines from one point (the viewer's
/// station, for a viewer's sight lines), with what a walk reads of every
/// such turtle before it asks the turtle itself kept together (a walk
/// reads it of every carrier; the solid's own fields are spread over
/// several cache lines): its box, laid out relative to that point, its
/// station and its reach. Every segment asked of it must start at that
/// point.
#[derive(Clone, Copy)]
struct Carrier<'a> {
    /// The box's corners, minus the point.
    lo: DVec3,
    hi: DVec3,
    /// The turtle's station (world).
    position: DVec3,
    /// [`Solid::reach_squared`].
    reach_squared: f64,
    solid: &'a Solid,
}

impl<'a> Carrier<'a> {
    /// `solid` as a carrier of segments that start at `origin`.
    fn of(solid: &'a Solid, origin: DVec3) -> Carrier<'a> {
        let (min, max) = solid.bounds();
        Carrier {
            lo: min - origin,
            hi: max - origin,
            position: solid.position(),
            reach_squared: solid.reach_squared(),
            solid,
        }
    }

    /// Whether point `p` (relative to the carrier's point) is in the
    /// turtle's box: a point outside it is outside the turtle.
    #[inline]
    fn boxes(&self, p: DVec3) -> bool {
        p.x >= self.lo.x
            && p.x <= self.hi.x
            && p.y >= self.lo.y
            && p.y <= self.hi.y
            && p.z >= self.lo.z
            && p.z <= self.hi.z
    }

    /// [`Solid::carries`] for world point `probe` (outside the turtle's
    /// ball: `None` without asking it).
    #[inline]
    fn carries(&self, a: DVec3, b: DVec3, t0: f64, probe: DVec3, hint: &mut u32) -> Option<f64> {
        let rel = probe - self.position;
        if rel.length_squared() > self.reach_squared {
            return None;
        }
        self.solid.carries(a, b, t0, rel, hint)
    }
}

/// Where the point-location walks of a viewer's sight lines start: the
/// face found for the last direction asked of the viewer's own turtle,
/// and per carrying turtle the face its last probe was found in, one for
/// the first step of a walk (probes just past the viewer's own wall) and
/// one for the later steps (probes farther out), so that the two kinds
/// of probe do not pull one start back and forth. `u32::MAX`: none yet.
struct Hints {
    own: u32,
    first: Vec<u32>,
    later: Vec<u32>,
    /// The carrier that took the last walk farthest at its first step.
    second: u32,
}

impl Hints {
    fn new(carriers: usize) -> Hints {
        Hints {
            own: u32::MAX,
            first: vec![u32::MAX; carriers],
            later: vec![u32::MAX; carriers],
            second: u32::MAX,
        }
    }
}

/// Whether segment `a`→`b` stays inside the union of the `carriers`'
/// turtles from parameter `t` on (the part before `t` is known to be
/// inside); the carriers are laid out from `a` ([`Carrier::of`]). Greedy:
/// from the current point, the turtle holding it that carries the segment
/// farthest before leaving it; the union covers the segment when that
/// reaches `b`. The answer is that of the farthest any holder carries it
/// at each step, whatever order the turtles are asked in.
///
/// `lead` (the turtle likeliest to carry the segment to its end, when the
/// caller knows one) is asked first, alone: most sight lines it carries to
/// the end, and then nothing else is looked at. Then, at the first step,
/// the turtle that carried the last segment farthest there. Otherwise
/// every turtle whose box holds the step's probe is asked (the lead
/// first), and only those: a point outside a turtle's box is outside it.
/// (Listing first the turtles whose balls and boxes the segment meets,
/// and asking only those that could carry it farther than the farthest
/// so far, asked a tenth fewer but cost more than it saved: the list was
/// made for every walk and most walks take one step after the first.)
fn walk_union(
    carriers: &[Carrier],
    hints: &mut Hints,
    a: DVec3,
    b: DVec3,
    mut t: f64,
    lead: Option<&Solid>,
) -> bool {
    const STEP: f64 = 1e-7;
    let steps = carriers.len() * 4 + 8;
    if t >= 1.0 - STEP {
        return true;
    }
    // Whether a holder's exit ends the walk at this step: at the end, or
    // within a step of it and on (the next step would start there and find
    // the segment covered, farthest only grows, whatever else holds the
    // probe).
    let ends = |farthest: f64, t: f64, step: usize| {
        farthest >= 1.0 || (farthest >= 1.0 - STEP && farthest > t + STEP && step + 1 < steps)
    };
    let lead = lead.and_then(|l| carriers.iter().position(|c| std::ptr::eq(c.solid, l)));
    let d = b - a;
    // The lead alone, at the first step; then, alone too, the turtle that
    // carried the viewer's last sight line farthest at its first step (the
    // lead apart): sight lines near each other leave the viewer's turtle
    // into the same one.
    let second = Some(hints.second as usize).filter(|&c| c < carriers.len() && Some(c) != lead);
    let mut farthest = t;
    let (at, probe) = (t + STEP, a + d * (t + STEP));
    let rel = d * at;
    for k in [lead, second].into_iter().flatten() {
        if !carriers[k].boxes(rel) {
            continue;
        }
        let held = carriers[k].carries(a, b, at, probe, &mut hints.first[k]);
        if let Some(exit) = held {
            farthest = farthest.max(exit);
            if ends(farthest, t, 0) {
                return true;
            }
        }
    }
    // The first step: every other turtle whose box holds the probe.
    for (i, c) in carriers.iter().enumerate() {
        if Some(i) == lead || Some(i) == second || !c.boxes(rel) {
            continue;
        }
        if let Some(exit) = c.carries(a, b, at, probe, &mut hints.first[i]) {
            if exit > farthest {
                hints.second = i as u32;
            }
            farthest = farthest.max(exit);
            if ends(farthest, t, 0) {
                return true;
            }
        }
    }
    if farthest <= t + STEP {
        return false;
    }
    t = farthest;
    for step in 1..steps {
        if t >= 1.0 - STEP {
            return true;
        }
        let (at, probe) = (t + STEP, a + d * (t + STEP));
        let rel = d * at;
        let mut farthest = t;
        // The lead first, then the others.
        let asked = lead
            .into_iter()
            .chain((0..carriers.len()).filter(|&i| Some(i) != lead));
        for i in asked {
            let c = &carriers[i];
            if !c.boxes(rel) {
                continue;
            }
            if let Some(exit) = c.carries(a, b, at, probe, &mut hints.later[i]) {
                farthest = farthest.max(exit);
                if ends(farthest, t, step) {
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

/// A station's position (the origin for a station not known).
pub(super) fn position_of(hh: &Hedgehogs, station: &str) -> DVec3 {
    hh.stations.get(station).map_or(DVec3::ZERO, |h| h.position)
}

/// Whether the segment between two world points stays inside the union
/// of the turtles.
pub(super) fn inside_union(solids: &BTreeMap<String, Solid>, a: DVec3, b: DVec3) -> bool {
    let near: Vec<Carrier> = solids
        .values()
        .filter(|s| segment_meets_ball(a - s.position(), b - s.position(), s.reach))
        .map(|s| Carrier::of(s, a))
        .collect();
    walk_union(&near, &mut Hints::new(near.len()), a, b, 0.0, None)
}

/// The stations other than `owner` from which world point `end` is
/// visible: among the stations whose turtles can touch `owner`'s, those
/// whose own shots reach that far (`end` within their turtle's ball),
/// where the segment to `end` stays in the union of the turtles.
pub(super) fn visible_from(
    solids: &BTreeMap<String, Solid>,
    hh: &Hedgehogs,
    owner: &str,
    end: DVec3,
) -> Vec<String> {
    viewers(solids, hh, owner)
        .into_iter()
        .filter(|(_, s)| s.position().distance(end) <= s.reach)
        .filter(|(n, s)| {
            let near = ball_neighbours(solids, n);
            sees(
                s,
                &near,
                &mut Hints::new(near.len()),
                end,
                solids.get(owner),
            )
        })
        .map(|(n, _)| n.to_string())
        .collect()
}

/// The stations whose turtles can touch `owner`'s (balls that meet; the
/// owner's own left out), in name order: the stations that may see its
/// splay ends.
fn viewers<'a>(
    solids: &'a BTreeMap<String, Solid>,
    hh: &Hedgehogs,
    owner: &str,
) -> Vec<(&'a str, &'a Solid)> {
    let reach_owner = solids.get(owner).map_or(0.0, |s| s.reach);
    let origin = position_of(hh, owner);
    solids
        .iter()
        .filter(|(n, s)| {
            n.as_str() != owner && s.position().distance(origin) <= s.reach + reach_owner
        })
        .map(|(n, s)| (n.as_str(), s))
        .collect()
}

/// The solids whose balls meet station `name`'s turtle's ball, but its
/// own, as carriers of its sight lines. Its own turtle carries none of
/// them past where it leaves it: every point of a sight line has the
/// line's direction from the station, so the line is inside the turtle
/// from the station up to the turtle's radius that way and nowhere
/// beyond.
fn ball_neighbours<'a>(solids: &'a BTreeMap<String, Solid>, name: &str) -> Vec<Carrier<'a>> {
    let Some(me) = solids.get(name) else {
        return Vec::new();
    };
    solids
        .values()
        .filter(|o| !std::ptr::eq(*o, me))
        .filter(|o| o.position().distance(me.position()) <= o.reach + me.reach)
        .map(|o| Carrier::of(o, me.position()))
        .collect()
}

/// Whether `end` is visible from the station of solid `s`, given the
/// solids that can carry its sight lines (`near`: those whose balls meet
/// its ball, which holds every sight line it is asked about, its own left
/// out: [`ball_neighbours`]). The caller has checked that `end` is in its
/// ball.
fn sees(s: &Solid, near: &[Carrier], hints: &mut Hints, end: DVec3, owner: Option<&Solid>) -> bool {
    // From its own station a turtle is star-shaped: the sight line is
    // inside it up to its surface that way.
    let rel = end - s.position();
    let len = rel.length();
    if len == 0.0 {
        return false;
    }
    let own = s.locator.radius_near(rel / len, &mut hints.own) / len;
    // Beyond it, other turtles must carry the sight line.
    // The owner's turtle holds `end` on its surface: it is asked first.
    own >= 1.0 || walk_union(near, hints, s.position(), end, own, owner)
}

/// How many [`direction_key`]s there are.
const DIRECTION_KEYS: usize = 6 * 32 * 32;

/// Where a direction (any length) points, as a cell of a cube map of 32 ×
/// 32 cells a side: sight lines of one station looked at in this order
/// meet the same parts of the same turtles one after another, which keeps
/// those parts in the cache.
fn direction_key(d: DVec3) -> u32 {
    if d == DVec3::ZERO {
        return 0;
    }
    super::turtle::cube_cell::<32>(d) as u32
}

/// The extended hedgehogs: every splay of every station with a turtle,
/// and the other stations it is visible from (on all cores).
///
/// The work is split by viewer, not by splay: each station's sight lines
/// (to every splay end it may see) are walked together, in the order of
/// their directions ([`direction_key`]), and the answers are put back in
/// the splays' order, each splay's viewers in name order.
pub(super) fn extended(solids: &BTreeMap<String, Solid>, hh: &Hedgehogs) -> Extended {
    let names: Vec<&str> = solids.keys().map(String::as_str).collect();
    let list: Vec<&Solid> = solids.values().collect();
    let index: BTreeMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    // Every splay (owner, shot, end), the owners' splays one range each.
    let mut splays: Vec<(usize, ShotRowId, DVec3)> = Vec::new();
    let mut ranges = Vec::with_capacity(names.len());
    for (o, n) in names.iter().enumerate() {
        let start = splays.len();
        if let Some(h) = hh.stations.get(*n) {
            splays.extend(h.splays.iter().map(|s| (o, s.shot, h.position + s.vector)));
        }
        ranges.push(start..splays.len());
    }
    // Per station, the turtles that can carry its sight lines.
    let near: Vec<Vec<Carrier>> = names.iter().map(|n| ball_neighbours(solids, n)).collect();
    // Per owner, the stations that may see its splays (the same for every
    // splay of it), in name order.
    let viewers_of: Vec<Vec<usize>> = names
        .iter()
        .map(|o| {
            viewers(solids, hh, o)
                .into_iter()
                .filter_map(|(n, _)| index.get(n).copied())
                .collect()
        })
        .collect();
    // One answer per splay and station that may see it: where it is kept.
    let mut offset = Vec::with_capacity(splays.len() + 1);
    offset.push(0usize);
    for (o, _, _) in &splays {
        offset.push(offset[offset.len() - 1] + viewers_of[*o].len());
    }
    // Per station, the owners it may see the splays of, with its rank
    // among each one's viewers.
    let mut looks: Vec<Vec<(usize, usize)>> = vec![Vec::new(); names.len()];
    for (o, vs) in viewers_of.iter().enumerate() {
        for (rank, &v) in vs.iter().enumerate() {
            looks[v].push((o, rank));
        }
    }
    let stations: Vec<usize> = (0..names.len()).collect();
    let seen = parallel_map(&stations, |&v| {
        let s = list[v];
        let mut lines: Vec<(u32, usize, usize)> = Vec::new();
        for &(o, rank) in &looks[v] {
            for i in ranges[o].clone() {
                let end = splays[i].2;
                if s.position().distance(end) <= s.reach {
                    lines.push((direction_key(end - s.position()), i, offset[i] + rank));
                }
            }
        }
        // In direction order, those of one direction key as they came.
        let (lines, _) = by_key(&lines, DIRECTION_KEYS, |l| l.0 as usize);
        let mut hints = Hints::new(near[v].len());
        lines
            .into_iter()
            .filter(|&(_, i, _)| {
                sees(
                    s,
                    &near[v],
                    &mut hints,
                    splays[i].2,
                    Some(list[splays[i].0]),
                )
            })
            .map(|(_, _, slot)| slot)
            .collect::<Vec<usize>>()
    });
    let mut visible = vec![false; offset[splays.len()]];
    for slot in seen.into_iter().flatten() {
        visible[slot] = true;
    }
    // The entries, an owner's splays at a time (on all cores), in the
    // splays' order. Each thread shares its own copy of the names among
    // its entries: a name's count of owners is then changed by one core
    // only, not passed back and forth between them.
    let names_of_thread = || -> Vec<Arc<str>> { names.iter().map(|&n| Arc::from(n)).collect() };
    let per_owner = parallel_map_with(&stations, names_of_thread, |shared, &o| {
        ranges[o]
            .clone()
            .filter_map(|i| {
                let (_, shot, end) = splays[i];
                // Its answers, one per station that may see it: the list
                // of those that do is made at its length.
                let seen_by = &visible[offset[i]..offset[i + 1]];
                let count = seen_by.iter().filter(|&&v| v).count();
                if count == 0 {
                    return None;
                }
                let mut v: Vec<Arc<str>> = Vec::with_capacity(count);
                for (&n, _) in viewers_of[o].iter().zip(seen_by).filter(|(_, s)| **s) {
                    v.push(Arc::clone(&shared[n]));
                }
                Some(Extension {
                    shot,
                    station: Arc::clone(&shared[o]),
                    end,
                    visible_from: v,
                })
            })
            .collect::<Vec<Extension>>()
    });
    let extensions = per_owner.into_iter().flatten().collect();
    Extended { extensions }
}
