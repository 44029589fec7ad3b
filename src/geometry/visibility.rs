//! Visibility in PMLS's meaning, and the extended hedgehogs built on it.
//!
//! A point is **visible** from a station when the segment from the station
//! to it stays inside the union of the turtles (PMLS's voxel test
//! approximates this; we follow the segment's exact crossings with every
//! turtle surface and test each piece between them). Crossing from one
//! turtle into an overlapping one is not leaving the cave.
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

/// A station's position (the origin for a station not known).
pub(super) fn position_of(hh: &Hedgehogs, station: &str) -> DVec3 {
    hh.stations.get(station).map_or(DVec3::ZERO, |h| h.position)
}

/// Whether the segment between two world points stays inside the union
/// of the turtles.
pub(super) fn inside_union(solids: &BTreeMap<String, Solid>, a: DVec3, b: DVec3) -> bool {
    let near: Vec<&Solid> = solids
        .values()
        .filter(|s| segment_meets_ball(a - s.position(), b - s.position(), s.reach))
        .collect();
    walk_union(&near, a, b, 0.0)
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
    // The sight lines' turtles, for the stations that may see `end`.
    let reach_owner = solids.get(owner).map_or(0.0, |s| s.reach);
    let origin = position_of(hh, owner);
    let near: BTreeMap<&str, Vec<&Solid>> = solids
        .iter()
        .filter(|(_, s)| {
            s.position().distance(origin) <= s.reach + reach_owner
                && s.position().distance(end) <= s.reach
        })
        .map(|(n, _)| (n.as_str(), ball_neighbours(solids, n)))
        .collect();
    visible_with(solids, hh, owner, end, &near)
}

/// The solids whose balls meet station `name`'s turtle's ball (itself
/// included).
fn ball_neighbours<'a>(solids: &'a BTreeMap<String, Solid>, name: &str) -> Vec<&'a Solid> {
    let Some(me) = solids.get(name) else {
        return Vec::new();
    };
    solids
        .values()
        .filter(|o| o.position().distance(me.position()) <= o.reach + me.reach)
        .collect()
}

/// [`visible_from`], given each candidate station's sight-line turtles.
fn visible_with(
    solids: &BTreeMap<String, Solid>,
    hh: &Hedgehogs,
    owner: &str,
    end: DVec3,
    near_of: &BTreeMap<&str, Vec<&Solid>>,
) -> Vec<String> {
    let reach_owner = solids.get(owner).map_or(0.0, |s| s.reach);
    let origin = position_of(hh, owner);
    let mut out = Vec::new();
    for (n, s) in solids {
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
pub(super) fn extended(solids: &BTreeMap<String, Solid>, hh: &Hedgehogs) -> Extended {
    let splays: Vec<(&str, ShotRowId, DVec3)> = solids
        .keys()
        .filter_map(|n| hh.stations.get(n))
        .flat_map(|h| {
            h.splays
                .iter()
                .map(move |s| (h.station.as_str(), s.shot, h.position + s.vector))
        })
        .collect();
    let near: BTreeMap<&str, Vec<&Solid>> = solids
        .keys()
        .map(|n| (n.as_str(), ball_neighbours(solids, n)))
        .collect();
    let seen = parallel_map(&splays, |(station, shot, end)| {
        let v = visible_with(solids, hh, station, *end, &near);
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
