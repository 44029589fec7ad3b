//! Visibility in PMLS's meaning, and the extended hedgehogs built on it.
//!
//! A point is **visible** from a station when the segment from the station
//! to it stays inside the union of the turtles (PMLS's voxel test
//! approximates this; we follow the segment from turtle to turtle, each
//! time to the farthest point a turtle holding it carries it, with exact
//! crossings of the turtles' surfaces). Crossing from one turtle into an
//! overlapping one is not leaving the cave. The turtle of the splay's own
//! station is asked first, alone (it carries most sight lines to their
//! end); only when it does not are the turtles whose balls and boxes a
//! sight line meets listed and asked. The stations that may see a
//! station's splays, and the turtles that may carry their sight lines,
//! are found once per station, not once per splay.
//!
//! [`Extended`] lists every splay visible from stations other than its own:
//! the points each station's hedgehog gains. The functions here read the
//! field's solids and hedgehogs; they change nothing and do not decide
//! findings. No I/O.

use std::collections::BTreeMap;

use glam::DVec3;

use super::hedgehog::Hedgehogs;
use super::parallel::parallel_map;
use super::solid::{Solid, segment_meets_ball};
use crate::ids::ShotRowId;

/// A splay end that another station sees: it extends that station's
/// hedgehog (the PMLS extended hedgehog).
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

/// A turtle that may carry sight lines, with what a walk asks of every
/// such turtle before it asks the turtle itself laid out together: its
/// station, its ball's radius and its box.
#[derive(Clone, Copy)]
struct Carrier<'a> {
    centre: DVec3,
    reach: f64,
    bounds: (DVec3, DVec3),
    solid: &'a Solid,
}

impl<'a> Carrier<'a> {
    fn of(solid: &'a Solid) -> Carrier<'a> {
        Carrier {
            centre: solid.position(),
            reach: solid.reach,
            bounds: solid.bounds(),
            solid,
        }
    }

    /// Where segment `a`→`b` (direction `d`, `inv` its componentwise
    /// inverse) can be in this turtle: the last parameter (its ball's and
    /// its box's exit) and the first (its box's entry); `None` when
    /// nowhere. No point of the segment outside that range is inside the
    /// turtle, nor any crossing of its surface.
    fn meets(&self, a: DVec3, b: DVec3, d: DVec3, inv: DVec3) -> Option<(f64, f64)> {
        let (min, max) = self.bounds;
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..3 {
            if d[i] == 0.0 {
                if a[i] < min[i] || a[i] > max[i] {
                    return None;
                }
                continue;
            }
            let (t1, t2) = ((min[i] - a[i]) * inv[i], (max[i] - a[i]) * inv[i]);
            lo = lo.max(t1.min(t2));
            hi = hi.min(t1.max(t2));
        }
        if !(lo <= hi && hi >= 0.0 && lo <= 1.0) {
            return None;
        }
        // The box first: it needs no square root.
        let out = ball_exit(a - self.centre, b - self.centre, self.reach)?;
        Some((out.min(hi), lo))
    }
}

thread_local! {
    /// The turtles a sight line meets (last parameter, first parameter,
    /// index among the carriers): one list per thread, reused from sight
    /// line to sight line.
    static MEETS: std::cell::RefCell<Vec<(f64, f64, u32)>> = const {
        std::cell::RefCell::new(Vec::new())
    };
}

/// Whether segment `a`→`b` stays inside the union of the `carriers`' turtles from
/// parameter `t` on (the part before `t` is known to be inside). Greedy:
/// from the current point, the turtle holding it that carries the segment
/// farthest before leaving it; the union covers the segment when that
/// reaches `b`. The answer is that of the farthest any holder carries it
/// at each step, whatever order the turtles are asked in.
///
/// `lead` (the turtle likeliest to carry the segment to its end, when the
/// caller knows one) is asked first, alone: most sight lines it carries to
/// the end, and then nothing else is looked at. Otherwise only the
/// turtles whose balls and boxes the segment meets are asked, and only
/// where it is in their boxes: the lead first, then the others farthest
/// ball exit first; a turtle whose ball the segment leaves before the
/// farthest point reached so far cannot carry it farther, so it is not
/// asked (its exit would not change the answer); nor is one whose box the
/// segment leaves before it.
fn walk_union(
    carriers: &[Carrier],
    hints: &mut [u32],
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
    // The lead alone, at the first step.
    let mut first = t;
    if let Some(l) = lead {
        let probe = a + (b - a) * (t + STEP);
        if let Some(exit) = carriers[l]
            .solid
            .carries(a, b, t + STEP, probe, &mut hints[l])
        {
            first = first.max(exit);
            if ends(first, t, 0) {
                return true;
            }
        }
    }
    let d = b - a;
    let inv = DVec3::ONE / d;
    MEETS.with_borrow_mut(|meets| {
        meets.clear();
        meets.extend(carriers.iter().enumerate().filter_map(|(i, c)| {
            let (bound, from) = c.meets(a, b, d, inv)?;
            Some((bound, from, i as u32))
        }));
        meets.sort_unstable_by(|x, y| y.0.total_cmp(&x.0));
        let lead = lead.map(|l| l as u32);
        let lead_at = lead.and_then(|l| meets.iter().position(|m| m.2 == l));
        for step in 0..steps {
            if t >= 1.0 - STEP {
                return true;
            }
            let probe = a + d * (t + STEP);
            // At the first step the lead has been asked.
            let mut farthest = if step == 0 { first } else { t };
            let asked = lead_at
                .filter(|_| step > 0)
                .into_iter()
                .chain((0..meets.len()).filter(|&j| Some(j) != lead_at));
            for j in asked {
                let (bound, from, i) = meets[j];
                if bound <= farthest {
                    if Some(j) == lead_at {
                        continue;
                    }
                    break;
                }
                // The probe is outside its box: not in it.
                if t + STEP < from || t + STEP > bound {
                    continue;
                }
                if let Some(exit) = carriers[i as usize].solid.carries(
                    a,
                    b,
                    t + STEP,
                    probe,
                    &mut hints[i as usize],
                ) {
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
    })
}

/// Where segment `a`→`b` (relative to a ball's centre) last is in the ball
/// of radius `r` around the origin, as a parameter (beyond 1 when `b` is in
/// it; infinite for a segment of no length in it); `None` when no point of
/// the segment is. The radius is taken a little larger than `r`
/// (relatively 1e-9), so that rounding never puts a point of the ball
/// outside it: every point [`Solid::contains`] holds and every crossing of
/// its surface comes before the parameter given.
fn ball_exit(a: DVec3, b: DVec3, r: f64) -> Option<f64> {
    let r = r * (1.0 + 1e-9) + 1e-9;
    let d = b - a;
    let (dd, ad, c) = (d.length_squared(), a.dot(d), a.length_squared() - r * r);
    if dd == 0.0 {
        return (c <= 0.0).then_some(f64::INFINITY);
    }
    let disc = ad * ad - dd * c;
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let (lo, hi) = ((-ad - root) / dd, (-ad + root) / dd);
    (hi >= 0.0 && lo <= 1.0).then_some(hi)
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
        .map(Carrier::of)
        .collect();
    walk_union(&near, &mut vec![u32::MAX; near.len()], a, b, 0.0, None)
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
            let mut hints = vec![u32::MAX; near.len()];
            sees(s, &near, &mut hints, end, solids.get(owner))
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

/// The solids whose balls meet station `name`'s turtle's ball (itself
/// included).
fn ball_neighbours<'a>(solids: &'a BTreeMap<String, Solid>, name: &str) -> Vec<Carrier<'a>> {
    let Some(me) = solids.get(name) else {
        return Vec::new();
    };
    solids
        .values()
        .filter(|o| o.position().distance(me.position()) <= o.reach + me.reach)
        .map(Carrier::of)
        .collect()
}

/// Whether `end` is visible from the station of solid `s`, given the
/// solids that can carry its sight lines (`near`: those whose balls meet
/// its ball, which holds every sight line it is asked about). The caller
/// has checked that `end` is in its ball.
fn sees(s: &Solid, near: &[Carrier], hints: &mut [u32], end: DVec3, owner: Option<&Solid>) -> bool {
    // From its own station a turtle is star-shaped: the sight line is
    // inside it up to its surface that way.
    let rel = end - s.position();
    let len = rel.length();
    if len == 0.0 {
        return false;
    }
    let own = s.locator.radius(rel / len) / len;
    // Beyond it, other turtles must carry the sight line.
    // The owner's turtle holds `end` on its surface: it is asked first.
    own >= 1.0 || walk_union(near, hints, s.position(), end, own, owner)
}

/// Where a direction (any length) points, as a cell of a cube map of 32 ×
/// 32 cells a side: sight lines of one station looked at in this order
/// meet the same parts of the same turtles one after another, which keeps
/// those parts in the cache.
fn direction_key(d: DVec3) -> u32 {
    const N: f64 = 32.0;
    let a = d.abs();
    let (side, u, v, m) = if a.x >= a.y && a.x >= a.z {
        (u32::from(d.x < 0.0), d.y, d.z, a.x)
    } else if a.y >= a.z {
        (2 + u32::from(d.y < 0.0), d.x, d.z, a.y)
    } else {
        (4 + u32::from(d.z < 0.0), d.x, d.y, a.z)
    };
    if m == 0.0 {
        return 0;
    }
    let q = |x: f64| ((x / m + 1.0) * 0.5 * N).clamp(0.0, N - 1.0) as u32;
    (side * 32 + q(u)) * 32 + q(v)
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
        lines.sort_unstable_by_key(|l| l.0);
        // Per carrying turtle, the face its last probe was found in.
        let mut hints = vec![u32::MAX; near[v].len()];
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
    let extensions = splays
        .iter()
        .enumerate()
        .filter_map(|(i, &(o, shot, end))| {
            let v: Vec<String> = viewers_of[o]
                .iter()
                .enumerate()
                .filter(|&(rank, _)| visible[offset[i] + rank])
                .map(|(_, &n)| names[n].to_string())
                .collect();
            (!v.is_empty()).then(|| Extension {
                shot,
                station: names[o].to_string(),
                end,
                visible_from: v,
            })
        })
        .collect();
    Extended { extensions }
}
