//! How PMLS places the stations of its input, so that the export can write
//! a centreline PMLS places where Hedgehog does and the checks can say
//! where a `--legs measured` export would not.
//!
//! **PMLS's placement rule**, as the issue that asked for this module
//! describes it (issue 35, read from the behaviour of pmls4matlab's input
//! reader `getinputmain` on Hedgehog's export): station `0` is at the
//! origin before anything is read; `main.csv`'s trips are read in order and
//! each trip file row by row ([`place`]):
//!
//! - a shot from a placed station to an unplaced one places the new one at
//!   the first plus the shot's vector (azimuth plus the trip's
//!   declination);
//! - a shot from an unplaced station to a placed one places the first at
//!   the second minus the vector;
//! - a shot between two placed stations only joins them: no loop is
//!   closed, nothing moves;
//! - a row PMLS cannot place (its from-station unplaced and its to-station
//!   unplaced or empty) stops that reader with an error, so the export
//!   never writes one where a later row would make it readable
//!   ([`reading_order`]).
//!
//! So on a survey with loops the placement depends on which legs come
//! first, and differs from Hedgehog's least squares by up to the loops'
//! misclosures. (pmls4matlab's other reader, `getinputmainblind`, which its
//! `plgetinput` uses, collects the legs first and solves one least-squares
//! system with one equation per station pair, its shots' readings
//! averaged; a centreline whose legs are all the vectors between the
//! stations as Hedgehog places them gives both readers Hedgehog's
//! coordinates.)
//!
//! No I/O: [`measured_placement`] works on a
//! [`Snapshot`] already read.

use std::collections::{BTreeMap, BTreeSet};

use super::coords::{Coordinates, reading_vector};
use super::snapshot::Snapshot;

/// A row of a PMLS trip file as PMLS's placement reads it: a leg
/// (`to` set, another station), a splay (`to` empty) or a zero-shot
/// (`to` the station itself).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Row<'a> {
    /// The station the reading was taken at.
    pub from: &'a str,
    /// The station it reaches; `None` for a splay.
    pub to: Option<&'a str>,
}

impl Row<'_> {
    /// Whether PMLS can read the row with `placed` placed: its
    /// from-station is placed, or it is a leg to a placed station.
    fn readable(&self, placed: &BTreeSet<String>) -> bool {
        placed.contains(self.from) || self.to.is_some_and(|t| placed.contains(t))
    }

    /// The station a readable row places, if any.
    fn places(&self, placed: &BTreeSet<String>) -> Option<&str> {
        let to = self.to?;
        match (placed.contains(self.from), placed.contains(to)) {
            (true, false) => Some(to),
            (false, true) => Some(self.from),
            _ => None,
        }
    }
}

/// The order to write a trip's `rows` in so that PMLS can read each one
/// when it reaches it: the order given, except that a row PMLS cannot read
/// yet (see [`place`]) waits until a row before it has placed a station
/// that makes it readable, then comes at once (the waiting rows in the
/// order given). Returns the readable rows' indices in that order, and
/// the indices of the rows nothing places a station for (an untied piece
/// of the network, a station only a later trip reaches), in the order
/// given. `placed` holds the stations placed before the trip (station
/// `0`, earlier trips', the ties') and gains the ones the rows place.
pub fn reading_order(rows: &[Row<'_>], placed: &mut BTreeSet<String>) -> (Vec<usize>, Vec<usize>) {
    let mut out = Vec::with_capacity(rows.len());
    let mut waiting: Vec<usize> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        if !r.readable(placed) {
            waiting.push(i);
            continue;
        }
        let mut grew = emit(rows, i, placed, &mut out);
        // Each station placed may make waiting rows readable.
        while grew && !waiting.is_empty() {
            grew = false;
            let mut k = 0;
            while k < waiting.len() {
                if rows[waiting[k]].readable(placed) {
                    let j = waiting.remove(k);
                    grew |= emit(rows, j, placed, &mut out);
                    // The rows before k may be readable now: start again.
                    k = 0;
                } else {
                    k += 1;
                }
            }
        }
    }
    (out, waiting)
}

/// Writes row `i` (readable) and places what it places; says whether it
/// placed a station.
fn emit(rows: &[Row<'_>], i: usize, placed: &mut BTreeSet<String>, out: &mut Vec<usize>) -> bool {
    out.push(i);
    match rows[i].places(placed).map(str::to_string) {
        Some(s) => placed.insert(s),
        None => false,
    }
}

/// PMLS's placement (see the module docs): station `0` at the origin, then
/// each row in order, its vector east, north, up with the trip's
/// declination applied. A row it cannot read places nothing (PMLS stops
/// there). Returns every station placed, in PMLS's frame.
pub fn place<'a>(
    rows: impl IntoIterator<Item = (Row<'a>, [f64; 3])>,
) -> BTreeMap<String, [f64; 3]> {
    let mut at: BTreeMap<String, [f64; 3]> = BTreeMap::from([("0".to_string(), [0.0; 3])]);
    for (r, v) in rows {
        let Some(to) = r.to else { continue };
        match (at.get(r.from).copied(), at.get(to).copied()) {
            (Some(p), None) => {
                at.insert(to.to_string(), [p[0] + v[0], p[1] + v[1], p[2] + v[2]]);
            }
            (None, Some(q)) => {
                at.insert(r.from.to_string(), [q[0] - v[0], q[1] - v[1], q[2] - v[2]]);
            }
            _ => {}
        }
    }
    at
}

/// Where PMLS's origin (station `0`) is in the cave's coordinates, for an
/// export that moves the cave so that `0` is there: station `0` when it is
/// a station of the cave's (tied) piece, else the cave's first fixed
/// station's fix (which `0` then stands at), else the cave's origin.
pub fn origin_offset(c: &Coordinates) -> [f64; 3] {
    match c.positions.get("0") {
        Some(p) if c.pieces.is_tied("0") => *p,
        _ => c.fixes.first().map_or([0.0; 3], |f| f.position),
    }
}

/// The stations the export ties to `0` by a leg of their coordinates, of
/// a whole-cave export: the cave's fixed points (or, with none, its
/// origin), other than `0`, among the stations with shots.
fn whole_cave_ties(snap: &Snapshot, named: &BTreeSet<&str>) -> Vec<(String, [f64; 3])> {
    let c = &snap.coordinates;
    let tied: Vec<(String, [f64; 3])> = if c.fixes.is_empty() {
        c.positions
            .get(&snap.origin)
            .map(|p| (snap.origin.clone(), *p))
            .into_iter()
            .collect()
    } else {
        c.fixes
            .iter()
            .map(|f| (f.station.clone(), f.position))
            .collect()
    };
    tied.into_iter()
        .filter(|(s, _)| s != "0" && named.contains(s.as_str()) && c.pieces.is_tied(s))
        .collect()
}

/// Where PMLS places the stations of the cave's whole-cave PMLS export
/// written with `--legs measured` (every leg shot as read, the ties of the
/// fixed stations to `0`, each trip's rows in [`reading_order`]), in the
/// cave's coordinates (PMLS's frame moved back by [`origin_offset`]). Only
/// the stations PMLS places; splays place nothing, so only the legs are
/// read.
pub fn measured_placement(snap: &Snapshot) -> BTreeMap<String, [f64; 3]> {
    let offset = origin_offset(&snap.coordinates);
    let named: BTreeSet<&str> = snap
        .legs
        .iter()
        .flat_map(|l| [l.from.as_str(), l.to.as_str()])
        .collect();
    let ties = whole_cave_ties(snap, &named);
    // Each tie is written at the top of the first trip naming its station.
    let mut tie_at: BTreeMap<&str, usize> = BTreeMap::new();
    let trips: Vec<_> = snap.trip_names.keys().copied().collect();
    let mut by_trip: Vec<Vec<(Row<'_>, [f64; 3])>> = vec![Vec::new(); trips.len()];
    for (l, t) in snap.legs.iter().zip(&snap.leg_trips) {
        let Ok(k) = trips.binary_search(t) else {
            continue;
        };
        let v = reading_vector(
            l.reading.distance_m,
            l.reading.azimuth_deg,
            l.reading.inclination_deg,
            l.declination_deg,
        );
        // A backsight is written from the station it was read at.
        let (from, to) = if l.backsight {
            (l.to.as_str(), l.from.as_str())
        } else {
            (l.from.as_str(), l.to.as_str())
        };
        for s in [from, to] {
            tie_at.entry(s).or_insert(k);
        }
        by_trip[k].push((Row { from, to: Some(to) }, v));
    }
    let mut placed = BTreeSet::from(["0".to_string()]);
    let mut rows: Vec<(Row<'_>, [f64; 3])> = Vec::new();
    for (k, legs) in by_trip.iter().enumerate() {
        let mut these: Vec<(Row<'_>, [f64; 3])> = ties
            .iter()
            .filter(|(s, _)| tie_at.get(s.as_str()) == Some(&k))
            .map(|(s, p)| {
                let row = Row {
                    from: "0",
                    to: Some(s.as_str()),
                };
                (row, [0, 1, 2].map(|i| p[i] - offset[i]))
            })
            .collect();
        these.extend(legs.iter().copied());
        let names: Vec<Row<'_>> = these.iter().map(|(r, _)| *r).collect();
        let (order, _) = reading_order(&names, &mut placed);
        rows.extend(order.into_iter().map(|i| these[i]));
    }
    place(rows)
        .into_iter()
        .filter(|(s, _)| named.contains(s.as_str()))
        .map(|(s, p)| (s, [0, 1, 2].map(|i| p[i] + offset[i])))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row<'a>(from: &'a str, to: Option<&'a str>) -> Row<'a> {
        Row { from, to }
    }

    #[test]
    fn rows_wait_until_a_station_makes_them_readable() {
        // 1.2 -> 1.1 before 1.1 is placed (as ferenc starts), a splay at
        // 1.2, then 1.1 -> 0 which places 1.1; an untied leg never reads.
        let rows = [
            row("1.2", Some("1.1")),
            row("1.2", None),
            row("1.1", Some("0")),
            row("X", Some("Y")),
            row("0", None),
        ];
        let mut placed = BTreeSet::from(["0".to_string()]);
        let (order, never) = reading_order(&rows, &mut placed);
        assert_eq!(order, [2, 0, 1, 4]);
        assert_eq!(never, [3]);
        assert_eq!(
            placed,
            ["0", "1.1", "1.2"].map(String::from).into_iter().collect()
        );
    }

    #[test]
    fn placement_follows_the_first_leg_and_closes_no_loop() {
        let rows = [
            (row("0", Some("A")), [1.0, 0.0, 0.0]),
            (row("B", Some("A")), [0.0, -1.0, 0.0]),
            // Closes the loop 0-A-B-0 with a misclosure of 0.1 m: ignored.
            (row("B", Some("0")), [-1.1, -1.0, 0.0]),
            (row("C", None), [5.0, 5.0, 5.0]),
        ];
        let at = place(rows);
        assert_eq!(at["A"], [1.0, 0.0, 0.0]);
        assert_eq!(at["B"], [1.0, 1.0, 0.0]);
        assert_eq!(at.len(), 3, "{at:?}");
    }
}
