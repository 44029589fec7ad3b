//! Which stations a check of one trip looks at.
//!
//! A trip continues a cave: day 2 starts at a station of day 1, and day 2's
//! first turtle must be checked against the turtles of day 1 around it. The
//! scope of a trip is its own stations, their leg neighbours, and every
//! station of the cave whose turtle can meet one of the trip's turtles:
//! the ball around a station that holds all its splay ends (its reach)
//! overlaps the ball of a trip station. A turtle lies inside its ball, so
//! two turtles whose balls are apart cannot overlap; the test never leaves
//! out a turtle that could. Only stations of the trip's own pieces of the
//! network are taken in: a station of another piece has its position in
//! another frame (see `crate::survey::coords::Pieces`), so its turtle is
//! never said to meet the trip's.
//!
//! No I/O; it only chooses stations. [`Hedgehogs::scoped`] then keeps those.

use std::collections::BTreeSet;

use super::hedgehog::Hedgehogs;

/// The stations a check of the trip whose stations are `trip_stations`
/// looks at (see the module docs). `min_splays` is the checks' own: leg
/// neighbours are found as the checks find them.
pub fn trip_scope(
    hh: &Hedgehogs,
    trip_stations: &BTreeSet<String>,
    min_splays: usize,
) -> BTreeSet<String> {
    let mut scope: BTreeSet<String> = trip_stations
        .iter()
        .filter(|s| hh.stations.contains_key(*s))
        .cloned()
        .collect();
    for s in trip_stations {
        scope.extend(hh.neighbours(s, min_splays));
    }
    let balls: Vec<_> = trip_stations
        .iter()
        .filter_map(|s| hh.stations.get(s))
        .filter(|h| !h.splays.is_empty())
        .map(|h| (hh.pieces.of(&h.station), h.position, h.reach_m()))
        .collect();
    for (name, h) in &hh.stations {
        if scope.contains(name) || h.splays.is_empty() {
            continue;
        }
        let (piece, r) = (hh.pieces.of(name), h.reach_m());
        if balls
            .iter()
            .any(|(q, p, rt)| *q == piece && p.distance(h.position) <= r + rt)
        {
            scope.insert(name.clone());
        }
    }
    scope
}

impl Hedgehogs {
    /// These hedgehogs with only the stations in `keep` (and the stations
    /// without splays, which leg neighbours are found through); legs to a
    /// station left out are left out too, so no neighbour is found through
    /// a turtle the check does not look at.
    pub fn scoped(&self, keep: &BTreeSet<String>) -> Hedgehogs {
        let kept = |s: &String| {
            keep.contains(s) || self.stations.get(s).is_none_or(|h| h.splays.is_empty())
        };
        Hedgehogs {
            stations: self
                .stations
                .iter()
                .filter(|(n, _)| kept(n))
                .map(|(n, h)| (n.clone(), h.clone()))
                .collect(),
            legs: self
                .legs
                .iter()
                .filter(|(n, _)| kept(n))
                .map(|(n, to)| (n.clone(), to.iter().filter(|t| kept(t)).cloned().collect()))
                .collect(),
            pieces: self.pieces.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::hedgehog::{Hedgehog, SplayVector};
    use crate::ids::ShotRowId;
    use glam::DVec3;

    fn hedgehog(name: &str, x: f64, r: f64) -> (String, Hedgehog) {
        let splays = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z]
            .iter()
            .enumerate()
            .map(|(i, d)| SplayVector {
                shot: ShotRowId(i as i64),
                vector: *d * r,
            })
            .collect();
        (
            name.to_string(),
            Hedgehog {
                station: name.into(),
                position: DVec3::new(x, 0.0, 0.0),
                splays,
                zero_shot: None,
            },
        )
    }

    /// A passage along x: day 1 has A (0 m), B (4 m), C (8 m), far F
    /// (40 m); day 2 starts at C and goes on to D (12 m).
    fn cave() -> Hedgehogs {
        let mut hh = Hedgehogs::default();
        for (n, x) in [("A", 0.0), ("B", 4.0), ("C", 8.0), ("D", 12.0), ("F", 40.0)] {
            let (k, h) = hedgehog(n, x, 2.5);
            hh.stations.insert(k, h);
        }
        for (a, b) in [("A", "B"), ("B", "C"), ("C", "D"), ("A", "F")] {
            hh.legs.entry(a.into()).or_default().insert(b.into());
            hh.legs.entry(b.into()).or_default().insert(a.into());
        }
        hh
    }

    #[test]
    fn a_trip_is_checked_with_the_earlier_turtles_its_turtles_can_meet() {
        let hh = cave();
        let day2: BTreeSet<String> = ["C", "D"].map(String::from).into();
        let scope = trip_scope(&hh, &day2, 3);
        // B is C's leg neighbour and within reach; A is 8 m from C with
        // 2.5 m reaches on both: out; F is far.
        assert_eq!(scope, ["B", "C", "D"].map(String::from).into());
        let scoped = hh.scoped(&scope);
        assert_eq!(scoped.stations.len(), 3);
        assert!(!scoped.legs.contains_key("A"));
        assert_eq!(scoped.neighbours("B", 3), vec!["C".to_string()]);
    }

    #[test]
    fn a_long_reach_brings_a_station_in_without_a_leg() {
        let mut hh = cave();
        // F's splays reach 30 m back toward D: its turtle can meet D's.
        let (_, f) = hedgehog("F", 40.0, 27.0);
        hh.stations.insert("F".into(), f);
        let day2: BTreeSet<String> = ["C", "D"].map(String::from).into();
        assert!(trip_scope(&hh, &day2, 3).contains("F"));
    }
}
