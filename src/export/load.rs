//! The cave as the export sees it: the station log read once, in the
//! store's one read transaction of the cave ([`crate::cave::CaveModel`],
//! `Cave::load`), each trip's shots
//! ([`TripData`], [`NamedShot`]), the stations a partial export must fix
//! ([`Fix`]), and which trips a [`Selection`] picks.
//!
//! It takes the survey model (snapshot, hedgehogs) of the whole cave from
//! the cave model and answers what the formats ask of it (shared stations, readings back from
//! vectors, the order survey tools read shots in). It renders nothing and
//! writes nothing.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use super::{ExportError, Selection, parse_date, quoted};
use crate::cave::CaveModel;
use crate::geometry::hedgehog::{Hedgehog, Hedgehogs};
use crate::store::{ShotRowId, StationId, Trip, TripId};
use crate::survey::snapshot::Snapshot;

/// What a shot is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ShotKind {
    /// A leg shot (between two stations).
    Leg,
    /// A splay.
    Splay,
    /// A shot from a station to itself.
    ZeroShot,
}

/// One shot to export, under its stations' names.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NamedShot {
    /// Row id in the station log.
    pub id: ShotRowId,
    /// The station the reading was taken at.
    pub from: String,
    /// The station it reaches (a leg or zero-shot).
    pub to: Option<String>,
    pub kind: ShotKind,
    pub distance_m: f64,
    /// Azimuth as read (no declination).
    pub azimuth_deg: f64,
    pub inclination_deg: f64,
}

/// A selected trip ready to write: its own shots, under the cave's
/// station names.
pub(crate) struct TripData {
    pub trip: Trip,
    /// Every shot not deleted and placed at a station, in the order stored.
    pub shots: Vec<NamedShot>,
}

impl TripData {
    /// Names of the stations the shots name, in order of first mention.
    pub fn station_names(&self) -> Vec<&str> {
        let mut seen = BTreeSet::new();
        let mut out = Vec::new();
        for s in &self.shots {
            for n in std::iter::once(s.from.as_str()).chain(s.to.as_deref()) {
                if seen.insert(n) {
                    out.push(n);
                }
            }
        }
        out
    }

    pub(super) fn splay_count(&self) -> usize {
        self.shots
            .iter()
            .filter(|s| s.kind == ShotKind::Splay)
            .count()
    }

    /// The trip's date as (year, month, day), if it reads as one.
    pub fn date(&self) -> Option<(i32, u32, u32)> {
        parse_date(&self.trip.details.date)
    }
}

/// Why a station is fixed in a survey tool's file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum FixReason {
    /// The cave's origin (a cave with no fixed point).
    Origin,
    /// A fixed point of the cave: known coordinates, from this source
    /// (`FILE:LINE` of an import, or `hedgehog station --fix`).
    Fixed(String),
    /// The first station of an untied piece of the cave's leg network (no
    /// leg to the origin's piece, no station shared with it): where it lies
    /// in the cave is unknown; at (0, 0, 0) of its piece's own frame.
    Piece,
    /// A station the selected trips share with these trips that are not
    /// exported: fixed where the whole cave places it.
    Joins(Vec<String>),
    /// A station with shots but no leg anywhere in the cave: Hedgehog
    /// cannot place it; fixed at the origin so the tools accept the file.
    Unplaced,
}

/// A station the tools must fix to place the exported shots where
/// Hedgehog places them.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fix {
    pub station: String,
    /// Cave coordinates: east, north, up in metres (for a station of an
    /// untied piece, its piece's own frame's).
    pub position: [f64; 3],
    pub why: FixReason,
    /// In an untied piece: its position in the cave is unknown, and
    /// `position` is in its piece's own frame.
    pub untied: bool,
}

impl Fix {
    /// Why, in words, for a comment.
    pub fn why_text(&self) -> String {
        match &self.why {
            FixReason::Origin => "the cave's origin".into(),
            FixReason::Fixed(source) => format!("a fixed point of the cave (from {source})"),
            FixReason::Piece => "the first station of an untied piece: no leg or shared station ties it to the cave, so where it lies in the cave is unknown; fixed at 0, 0, 0 only so that the file reads, not at its place".into(),
            FixReason::Joins(trips) if self.untied => format!(
                "shared with {} (not exported), in an untied piece: where that piece's own frame places it (its place in the cave is unknown)",
                quoted(trips)
            ),
            FixReason::Joins(trips) => format!(
                "shared with {} (not exported): where the whole cave places it",
                quoted(trips)
            ),
            FixReason::Unplaced => "no leg: Hedgehog cannot place it; fixed at the origin".into(),
        }
    }
}

/// The cave as exported: the survey model of the whole cave (every trip,
/// one network, one origin) and the selected trips' shots.
pub(crate) struct Cave {
    /// The whole cave's survey model (no trip in view).
    pub snapshot: Snapshot,
    /// The whole cave's hedgehogs.
    pub hedgehogs: Hedgehogs,
    /// The selected trips that have shots, in the station log's order.
    pub trips: Vec<TripData>,
    /// The stations the selected trips' shots name: the stations the
    /// per-station formats write.
    pub stations: BTreeSet<String>,
    /// What the survey tools must fix (see [`Cave::fixes`]).
    pub fixed: Vec<Fix>,
    /// Selected trips without shots (named in errors).
    pub empty: Vec<String>,
    /// Every trip's name, by id.
    pub all_trips: BTreeMap<TripId, String>,
}

impl Cave {
    /// One read of the cave: its trips, shots and stations, the survey
    /// model over all of them, and the selected trips' shots.
    #[cfg(test)]
    pub(super) fn load(
        store: &mut crate::store::Store,
        selected: &[Trip],
    ) -> Result<Cave, crate::store::StoreError> {
        Ok(Self::of_model(
            CaveModel::load(store, crate::cave::TripPick::Cave, None)?,
            selected,
        ))
    }

    /// The cave of a model (the whole cave, no trip in view) with the
    /// selected trips' shots.
    pub(super) fn of_model(model: CaveModel, selected: &[Trip]) -> Cave {
        let snapshot = model.snapshot().clone();
        let hedgehogs = model.hedgehogs().clone();
        let rows = &model.rows().shots;
        let all = &model.rows().trips;
        let fixes = &model.rows().fixes;
        let name = |id: Option<StationId>| id.and_then(|i| snapshot.stations.get(&i).cloned());
        let chosen: BTreeSet<TripId> = selected.iter().map(|t| t.id).collect();
        let mut by_trip: BTreeMap<TripId, Vec<NamedShot>> = BTreeMap::new();
        // Which unselected trips name each station.
        let mut others: BTreeMap<String, BTreeSet<TripId>> = BTreeMap::new();
        for r in rows {
            // As the survey model: deleted shots, and readings that are not
            // finite numbers, place nothing and are not written.
            let finite = [r.distance_m, r.azimuth_deg, r.inclination_deg]
                .iter()
                .all(|v| v.is_finite());
            if r.deleted || !finite {
                continue;
            }
            let Some(from) = name(r.from_station) else {
                continue;
            };
            let to = name(r.to_station);
            if !chosen.contains(&r.trip) {
                for n in std::iter::once(&from).chain(to.as_ref()) {
                    others.entry(n.clone()).or_default().insert(r.trip);
                }
                continue;
            }
            let (from, to, kind) = match to {
                Some(to) if to == from => (from, Some(to), ShotKind::ZeroShot),
                // A backsight was read at the to-station toward the from-station.
                Some(to) if r.backsight => (to, Some(from), ShotKind::Leg),
                Some(to) => (from, Some(to), ShotKind::Leg),
                None => (from, None, ShotKind::Splay),
            };
            by_trip.entry(r.trip).or_default().push(NamedShot {
                id: r.id,
                from,
                to,
                kind,
                distance_m: r.distance_m,
                azimuth_deg: r.azimuth_deg,
                inclination_deg: r.inclination_deg,
            });
        }
        let mut trips = Vec::new();
        let mut empty = Vec::new();
        for t in selected {
            match by_trip.remove(&t.id) {
                Some(shots) if !shots.is_empty() => trips.push(TripData {
                    trip: t.clone(),
                    shots,
                }),
                _ => empty.push(t.details.name.clone()),
            }
        }
        let trip_names: BTreeMap<TripId, String> =
            all.iter().map(|t| (t.id, t.details.name.clone())).collect();
        let fixed = Self::fixes(&snapshot, fixes, &trips, &others, &trip_names);
        let all_trips = trip_names;
        let stations = trips
            .iter()
            .flat_map(|t| t.station_names())
            .map(str::to_string)
            .collect();
        Cave {
            snapshot,
            hedgehogs,
            trips,
            stations,
            fixed,
            empty,
            all_trips,
        }
    }

    /// The stations to fix so that a survey tool reading only the selected
    /// trips' shots places them where the whole cave's adjustment does:
    /// the cave's fixed points when it has any (each at its fix), else the
    /// origin; the first station of each untied piece, as the survey model
    /// picks them; then every station the selected trips share
    /// with trips not exported, at its cave coordinates, then the stations
    /// with shots but no leg (at the origin). Only stations the selected
    /// shots name, each once, in that order (joins in order of first
    /// mention). With every station shared with another trip fixed where
    /// the whole network puts it, the least squares over the selected legs
    /// alone gives the other stations their whole-cave positions too.
    fn fixes(
        snap: &Snapshot,
        cave_fixes: &[crate::store::StationFix],
        trips: &[TripData],
        others: &BTreeMap<String, BTreeSet<TripId>>,
        trip_names: &BTreeMap<TripId, String>,
    ) -> Vec<Fix> {
        let mut named: Vec<&str> = Vec::new();
        let mut seen = BTreeSet::new();
        for t in trips {
            for n in t.station_names() {
                if seen.insert(n) {
                    named.push(n);
                }
            }
        }
        let positions = &snap.coordinates.positions;
        let untied = |n: &str| !snap.coordinates.pieces.is_tied(n);
        let mut out: Vec<Fix> = Vec::new();
        let mut done: BTreeSet<&str> = BTreeSet::new();
        let georeferenced = !snap.coordinates.fixes.is_empty();
        for f in cave_fixes {
            if seen.contains(f.name.as_str()) && done.insert(f.name.as_str()) {
                out.push(Fix {
                    station: f.name.clone(),
                    position: f.position,
                    why: FixReason::Fixed(f.source.clone()),
                    untied: false,
                });
            }
        }
        for (k, root) in snap.coordinates.roots.iter().enumerate() {
            // With fixed points the tied piece is placed by them, not from
            // its root.
            if georeferenced && k == 0 {
                continue;
            }
            if seen.contains(root.as_str()) && done.insert(root.as_str()) {
                out.push(Fix {
                    station: root.clone(),
                    position: positions.get(root).copied().unwrap_or([0.0; 3]),
                    why: if k == 0 && !georeferenced {
                        FixReason::Origin
                    } else {
                        FixReason::Piece
                    },
                    untied: untied(root),
                });
            }
        }
        for n in &named {
            let (Some(trips), Some(p)) = (others.get(*n), positions.get(*n)) else {
                continue;
            };
            if done.insert(n) {
                out.push(Fix {
                    station: n.to_string(),
                    position: *p,
                    why: FixReason::Joins(
                        trips
                            .iter()
                            .filter_map(|t| trip_names.get(t).cloned())
                            .collect(),
                    ),
                    untied: untied(n),
                });
            }
        }
        for n in &named {
            if !positions.contains_key(*n) && done.insert(n) {
                out.push(Fix {
                    station: n.to_string(),
                    position: [0.0; 3],
                    why: FixReason::Unplaced,
                    untied: true,
                });
            }
        }
        out
    }

    /// The untied pieces of the network that exported stations are in:
    /// each piece's first station and its stations the export writes.
    pub fn untied_pieces(&self) -> Vec<(&str, Vec<&str>)> {
        self.snapshot
            .coordinates
            .pieces
            .untied()
            .filter_map(|(_, p)| {
                let here: Vec<&str> = p
                    .stations
                    .iter()
                    .filter(|s| self.stations.contains(*s))
                    .map(String::as_str)
                    .collect();
                (!here.is_empty()).then_some((p.root.as_str(), here))
            })
            .collect()
    }

    /// The hedgehogs of the stations exported, in station order.
    pub fn exported_hedgehogs(&self) -> impl Iterator<Item = &Hedgehog> {
        self.hedgehogs
            .stations
            .values()
            .filter(|h| self.stations.contains(&h.station))
    }

    /// The trip name of each selected trip, for error messages.
    fn trip_names(&self) -> Vec<String> {
        self.trips
            .iter()
            .map(|t| t.trip.details.name.clone())
            .collect()
    }

    /// The selected trips' names, for the files' comments.
    pub fn what(&self) -> String {
        quoted(&self.trip_names())
    }
}

/// The stations several selected trips name, each with the trips (by
/// index into `trips`) that name it, in order of first mention: the
/// stations a per-trip survey block must share.
pub(crate) fn shared_stations(trips: &[TripData]) -> Vec<(String, Vec<usize>)> {
    let mut by: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    let mut order = Vec::new();
    for (k, t) in trips.iter().enumerate() {
        for n in t.station_names() {
            let v = by.entry(n).or_default();
            if v.is_empty() {
                order.push(n);
            }
            v.push(k);
        }
    }
    order
        .into_iter()
        .filter(|n| by[n].len() > 1)
        .map(|n| (n.to_string(), by[n].clone()))
        .collect()
}

/// The index of the first trip whose shots name the station.
pub(crate) fn first_trip_naming(trips: &[TripData], station: &str) -> usize {
    trips
        .iter()
        .position(|t| {
            t.shots
                .iter()
                .any(|s| s.from == station || s.to.as_deref() == Some(station))
        })
        .unwrap_or(0)
}

/// A vector (east, north, up) as a reading: distance, azimuth as read by a
/// trip of `declination_deg`, inclination (for the tie legs of the formats
/// that cannot fix a station).
pub(crate) fn vector_reading(v: [f64; 3], declination_deg: f64) -> (f64, f64, f64) {
    let h = v[0].hypot(v[1]);
    let d = h.hypot(v[2]);
    if d == 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let az = (v[0].atan2(v[1]).to_degrees() - declination_deg).rem_euclid(360.0);
    (d, az, v[2].atan2(h).to_degrees())
}

/// The trips `selection` picks of `all` (oldest first), or why none:
/// no trips, no trip of that name, a day not written `YYYY-MM-DD`, no
/// trip that day.
pub fn select(all: &[Trip], db: &Path, selection: &Selection) -> Result<Vec<Trip>, ExportError> {
    if all.is_empty() {
        return Err(ExportError::NoTrips(db.to_path_buf()));
    }
    match selection {
        Selection::All => Ok(all.to_vec()),
        Selection::Trip(name) => match all.iter().find(|t| &t.details.name == name) {
            Some(t) => Ok(vec![t.clone()]),
            None => Err(ExportError::NoSuchTrip {
                db: db.to_path_buf(),
                name: name.clone(),
                known: quoted(
                    &all.iter()
                        .map(|t| t.details.name.clone())
                        .collect::<Vec<_>>(),
                ),
            }),
        },
        Selection::Day(day) => {
            let want = match parse_date(day) {
                Some(d)
                    if day.len() == 10
                        && day.as_bytes()[4] == b'-'
                        && day.as_bytes()[7] == b'-' =>
                {
                    d
                }
                _ => return Err(ExportError::BadDay(day.clone())),
            };
            let on: Vec<Trip> = all
                .iter()
                .filter(|t| parse_date(&t.details.date) == Some(want))
                .cloned()
                .collect();
            if on.is_empty() {
                let dates: BTreeSet<String> = all.iter().map(|t| t.details.date.clone()).collect();
                return Err(ExportError::NoTripOnDay {
                    db: db.to_path_buf(),
                    day: day.clone(),
                    known: quoted(&dates.into_iter().collect::<Vec<_>>()),
                });
            }
            Ok(on)
        }
    }
}

/// The order survey tools should read a trip's shots in so that each leg
/// shot stays an observation of its own. Survex (and Therion, which uses
/// its engine) averages a leg repeated on consecutive lines into one leg
/// with the variance of a single shot, while Hedgehog's adjustment weighs
/// every shot; a repeated shot is therefore moved after the next shot that
/// is not the same leg (usually a splay), keeping the order taken
/// otherwise, or, with none left after it, between two earlier lines that
/// are not that leg. Only a trip holding nothing but one leg's shots keeps
/// them together (and then their average is Hedgehog's too). Zero-shots,
/// comments there, come last.
pub(crate) fn tool_order(shots: &[NamedShot]) -> Vec<&NamedShot> {
    fn pair(s: &NamedShot) -> Option<(&str, &str)> {
        match (s.kind, s.to.as_deref()) {
            (ShotKind::Leg, Some(t)) => Some((s.from.as_str(), t)),
            _ => None,
        }
    }
    let mut pending: std::collections::VecDeque<&NamedShot> = shots
        .iter()
        .filter(|s| s.kind != ShotKind::ZeroShot)
        .collect();
    let mut out: Vec<&NamedShot> = Vec::with_capacity(shots.len());
    while let Some(s) = pending.pop_front() {
        let p = pair(s);
        if p.is_some()
            && out.last().and_then(|l| pair(l)) == p
            && let Some(k) = pending.iter().position(|o| pair(o) != p)
            && let Some(breaker) = pending.remove(k)
        {
            pending.push_front(s);
            out.push(breaker);
            continue;
        }
        out.push(s);
    }
    // Runs left at the end: move each repeat between two other lines.
    let mut i = 1;
    while i < out.len() {
        let p = pair(out[i]);
        if p.is_none() || pair(out[i - 1]) != p {
            i += 1;
            continue;
        }
        let s = out.remove(i);
        let slot = (0..=out.len())
            .find(|&j| (j == 0 || pair(out[j - 1]) != p) && (j == out.len() || pair(out[j]) != p));
        match slot {
            Some(j) => out.insert(j, s),
            None => {
                out.insert(i, s);
                i += 1;
            }
        }
    }
    out.extend(shots.iter().filter(|s| s.kind == ShotKind::ZeroShot));
    out
}
