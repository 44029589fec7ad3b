//! The cave as the survey model sees it, built from the station log's
//! rows (`crate::store::CaveRows`, read by the store in one read
//! transaction):
//! stations with coordinates (every station with a shot, and every fixed
//! station; placed by the cave's fixed points when it has any, see
//! [`super::coords::adjust_fixed`]; each piece of the network in its own
//! frame, the untied ones said to be untied, see
//! [`super::coords::Pieces`]), legs, and the splays of each station, over
//! every trip (station names belong to the cave, so day 2's shots from `4`
//! are more splays of day 1's `4`), each shot turned by its own trip's
//! declination. A snapshot also names the trip in view and the stations it
//! uses. This is what the geometry, the live view and the exports read; it
//! is rebuilt from the log and never written back.
//!
//! It does not read the log (the store does; `crate::cave` keeps a
//! snapshot current), decide which stations a check looks at (see
//! `crate::geometry::scope`) nor store anything.

use std::collections::{BTreeMap, BTreeSet};

use super::coords::{Coordinates, FixedStation, LegObservation, adjust_fixed};
use super::legs::LegReading;
use crate::ids::{ShotRowId, StationId, TripId};
use crate::store::{CaveRows, ShotRow, StationFix, Trip, TripRows};

/// A splay of a station.
#[derive(Debug, Clone, PartialEq)]
pub struct Splay {
    /// The shot's row id.
    pub shot: ShotRowId,
    /// The trip it was shot in.
    pub trip: TripId,
    /// Distance.
    pub distance_m: f64,
    /// Azimuth as read.
    pub azimuth_deg: f64,
    /// Inclination.
    pub inclination_deg: f64,
    /// Its trip's declination (degrees east), applied to directions.
    pub declination_deg: f64,
    /// Scan run, if any.
    pub scan_run: Option<i64>,
}

/// The cave's survey, ready to draw and check.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// The trip in view, if any.
    pub trip: Option<TripId>,
    /// The declination of the trip in view (0 without one).
    pub declination_deg: f64,
    /// Every trip's declination.
    pub declinations: BTreeMap<TripId, f64>,
    /// Every trip's name.
    pub trip_names: BTreeMap<TripId, String>,
    /// Station names by id: every station of the cave.
    pub stations: BTreeMap<StationId, String>,
    /// The stations the trip in view uses (its shots' ends and its current
    /// station); every station when no trip is in view.
    pub trip_stations: BTreeSet<String>,
    /// Splays by station name, from every trip (deleted shots left out).
    pub splays: BTreeMap<String, Vec<Splay>>,
    /// Zero-shots (from == to: the wall normal at a wall station) by station.
    pub zero_shots: BTreeMap<String, Vec<Splay>>,
    /// One observation per leg shot, from every trip (deleted ones left out).
    pub legs: Vec<LegObservation>,
    /// The trip of each leg in `legs`.
    pub leg_trips: Vec<TripId>,
    /// The adjusted coordinates of every station with a shot, and the
    /// pieces of the network: the cave's (the origin's) and the untied ones,
    /// each piece named with the trips that shot in it.
    pub coordinates: Coordinates,
    /// The station at the origin.
    pub origin: String,
    /// The highest shot id read.
    pub last_shot: ShotRowId,
    /// The trips with shots (not deleted, finite) at each station: what
    /// names the pieces' trips.
    pub station_trips: BTreeMap<String, BTreeSet<TripId>>,
}

impl Snapshot {
    /// Builds the snapshot of the cave's rows, with the trip of
    /// `rows.trip` in view (its stations: those its shots start from or
    /// reach, deleted ones too, those it named first, and its current
    /// station), or none.
    pub fn from_cave(rows: &CaveRows) -> Snapshot {
        let fixes = fixed_stations(&rows.fixes);
        let mut snap = Self::from_rows(
            None,
            &rows.trips,
            rows.stations.clone(),
            rows.origin.as_deref(),
            &rows.shots,
            &fixes,
        );
        if let Some(t) = &rows.trip {
            let used = trip_stations(t, &rows.shots, &rows.stations);
            snap.view_trip(t.trip, used);
        }
        snap
    }

    /// Puts `trip` in view: `used` are the stations it uses.
    pub fn view_trip(&mut self, trip: TripId, used: BTreeSet<String>) {
        self.trip = Some(trip);
        self.declination_deg = self.declinations.get(&trip).copied().unwrap_or(0.0);
        self.trip_stations = used;
    }

    /// Builds a snapshot from rows already read: `shots` of any of
    /// `trips`, `stations` of the cave, and the cave's origin (`None`: the
    /// station named `0`, else the first). Every station with a shot is
    /// placed: a station with splays and no leg is a piece of its own.
    /// `fixes` are the cave's fixed points ([`fixed_stations`]): with any,
    /// the pieces holding one are placed by them and tied, the others
    /// untied (see [`adjust_fixed`]); a fixed station with no shot is
    /// placed at its fix.
    pub fn from_rows(
        trip: Option<TripId>,
        trips: &[Trip],
        stations: BTreeMap<StationId, String>,
        origin: Option<&str>,
        shots: &[ShotRow],
        fixes: &[FixedStation],
    ) -> Snapshot {
        let declinations: BTreeMap<TripId, f64> = trips
            .iter()
            .map(|t| (t.id, t.details.declination_deg))
            .collect();
        let trip_names: BTreeMap<TripId, String> = trips
            .iter()
            .map(|t| (t.id, t.details.name.clone()))
            .collect();
        // The trips with shots at each station (for the pieces' words).
        let mut shot_trips: BTreeMap<String, BTreeSet<TripId>> = BTreeMap::new();
        let mut splays: BTreeMap<String, Vec<Splay>> = BTreeMap::new();
        let mut zero_shots: BTreeMap<String, Vec<Splay>> = BTreeMap::new();
        let mut legs = Vec::new();
        let mut leg_trips = Vec::new();
        let mut trip_stations = BTreeSet::new();
        let name = |id: Option<StationId>| id.and_then(|i| stations.get(&i).cloned());
        let mut last_shot = ShotRowId(0);
        for s in shots {
            last_shot = last_shot.max(s.id);
            // A reading that is not a finite number (kept in the log,
            // flagged suspect) places nothing and shapes no turtle.
            let finite = [s.distance_m, s.azimuth_deg, s.inclination_deg]
                .iter()
                .all(|v| v.is_finite());
            if s.deleted || !finite {
                continue;
            }
            let declination_deg = declinations.get(&s.trip).copied().unwrap_or(0.0);
            let (from, to) = (name(s.from_station), name(s.to_station));
            for n in from.iter().chain(to.iter()) {
                shot_trips.entry(n.clone()).or_default().insert(s.trip);
            }
            if trip.is_none_or(|t| t == s.trip) {
                trip_stations.extend(from.iter().chain(to.iter()).cloned());
            }
            let splay = || Splay {
                shot: s.id,
                trip: s.trip,
                distance_m: s.distance_m,
                azimuth_deg: s.azimuth_deg,
                inclination_deg: s.inclination_deg,
                declination_deg,
                scan_run: s.scan_run,
            };
            match (from, to) {
                (Some(from), Some(to)) if from != to => {
                    legs.push(LegObservation {
                        from,
                        to,
                        reading: LegReading {
                            distance_m: s.distance_m,
                            azimuth_deg: s.azimuth_deg,
                            inclination_deg: s.inclination_deg,
                        },
                        backsight: s.backsight,
                        declination_deg,
                    });
                    leg_trips.push(s.trip);
                }
                (Some(from), Some(_)) => zero_shots.entry(from).or_default().push(splay()),
                (Some(from), None) => splays.entry(from).or_default().push(splay()),
                _ => {}
            }
        }
        if trip.is_none() {
            trip_stations.extend(stations.values().cloned());
        }
        let origin = origin
            .map(str::to_string)
            .or_else(|| stations.values().find(|n| *n == "0").cloned())
            .or_else(|| stations.values().next().cloned())
            .unwrap_or_else(|| "0".into());
        // Stations with shots but perhaps no leg: each such is a piece of
        // its own (an untied one unless it is the origin).
        let lone: Vec<String> = splays
            .keys()
            .chain(zero_shots.keys())
            .cloned()
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        let mut coordinates = adjust_fixed(&legs, &lone, &origin, fixes);
        coordinates.pieces.name_trips(|station| {
            shot_trips
                .get(station)
                .into_iter()
                .flatten()
                .filter_map(|t| trip_names.get(t).map(String::as_str))
                .collect()
        });
        Snapshot {
            trip,
            declination_deg: trip
                .and_then(|t| declinations.get(&t).copied())
                .unwrap_or(0.0),
            declinations,
            trip_names,
            stations,
            trip_stations,
            splays,
            zero_shots,
            legs,
            leg_trips,
            coordinates,
            origin,
            last_shot,
            station_trips: shot_trips,
        }
    }
}

/// The cave's fixed points as the survey model takes them, in the order
/// they were made.
pub fn fixed_stations(fixes: &[StationFix]) -> Vec<FixedStation> {
    fixes
        .iter()
        .map(|f| FixedStation {
            station: f.name.clone(),
            position: f.position,
        })
        .collect()
}

/// The stations trip `t` uses: those its shots (deleted ones too) start
/// from or reach, those it named first, and its current station.
pub fn trip_stations(
    t: &TripRows,
    shots: &[ShotRow],
    stations: &BTreeMap<StationId, String>,
) -> BTreeSet<String> {
    let ids = shots
        .iter()
        .filter(|s| s.trip == t.trip)
        .flat_map(|s| [s.from_station, s.to_station])
        .chain(t.first_named.iter().copied().map(Some))
        .chain([t.current]);
    ids.flatten()
        .filter_map(|id| stations.get(&id).cloned())
        .collect()
}
