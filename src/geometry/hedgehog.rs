//! Hedgehogs: a station's position and its splays as vectors in survey
//! coordinates (east, north, up in metres, declination applied), and the
//! neighbour relation between stations.
//!
//! Deleted shots and shots under 0.1 m are left out, as PMLS does. A
//! zero-shot (a shot from a station to itself, marking the wall normal) is
//! kept apart as the station's own direction on the unit sphere. Neighbours are stations joined by legs, walking through
//! stations that have no splays of their own. Built from a
//! [`crate::survey::snapshot::Snapshot`], or from plain stations and legs
//! ([`Hedgehogs::from_stations`]: a simulated cave's true walls, in the
//! tests and benchmarks); no I/O here.
//!
//! The hedgehogs keep the snapshot's [`Pieces`]: a station of an untied
//! piece has its position in its piece's own frame, so two stations'
//! positions relate only when [`Pieces::same`] says so.
//! [`Hedgehogs::by_piece`] splits them, so that each piece is checked
//! alone.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use glam::DVec3;

use crate::ids::ShotRowId;
use crate::survey::coords::{Pieces, reading_vector};
use crate::survey::snapshot::Snapshot;

/// Splays shorter than this are left out (PMLS does the same).
pub const MIN_SPLAY_M: f64 = 0.1;

/// One splay as a vector from its station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplayVector {
    /// The shot.
    pub shot: ShotRowId,
    /// From the station to the splay's end, metres (E, N, up).
    pub vector: DVec3,
}

/// A station with its splays.
#[derive(Debug, Clone, PartialEq)]
pub struct Hedgehog {
    /// Station name.
    pub station: String,
    /// Where the station is (`world_from_station` is a translation).
    pub position: DVec3,
    /// Its splays.
    pub splays: Vec<SplayVector>,
    /// The unit direction of its zero-shot (the wall normal), if it has one.
    pub zero_shot: Option<DVec3>,
}

impl Hedgehog {
    /// The splay end points in world coordinates.
    pub fn endpoints(&self) -> impl Iterator<Item = DVec3> + '_ {
        self.splays.iter().map(|s| self.position + s.vector)
    }

    /// The radius of the smallest ball around the station holding every
    /// splay end.
    pub fn reach_m(&self) -> f64 {
        self.splays
            .iter()
            .map(|s| s.vector.length())
            .fold(0.0, f64::max)
    }
}

/// Every hedgehog of a snapshot, by station name, with the neighbour graph.
#[derive(Debug, Clone, Default)]
pub struct Hedgehogs {
    /// Stations with a position (splays or not).
    pub stations: BTreeMap<String, Hedgehog>,
    /// Station → the stations it is joined to by a leg.
    pub legs: BTreeMap<String, BTreeSet<String>>,
    /// The pieces of the network the stations are in (default: one).
    pub pieces: Pieces,
}

impl Hedgehogs {
    /// Builds the hedgehogs of a snapshot.
    pub fn from_snapshot(snap: &Snapshot) -> Hedgehogs {
        let mut out = Hedgehogs {
            pieces: snap.coordinates.pieces.clone(),
            ..Hedgehogs::default()
        };
        for (name, p) in &snap.coordinates.positions {
            out.stations.insert(
                name.clone(),
                Hedgehog {
                    station: name.clone(),
                    position: DVec3::from_array(*p),
                    splays: Vec::new(),
                    zero_shot: None,
                },
            );
        }
        for (name, splays) in &snap.splays {
            let Some(h) = out.stations.get_mut(name) else {
                continue;
            };
            for s in splays {
                if s.distance_m < MIN_SPLAY_M {
                    continue;
                }
                let v = reading_vector(
                    s.distance_m,
                    s.azimuth_deg,
                    s.inclination_deg,
                    s.declination_deg,
                );
                h.splays.push(SplayVector {
                    shot: s.shot,
                    vector: DVec3::from_array(v),
                });
            }
        }
        for (name, zs) in &snap.zero_shots {
            if let (Some(h), Some(z)) = (out.stations.get_mut(name), zs.first()) {
                let v = reading_vector(1.0, z.azimuth_deg, z.inclination_deg, z.declination_deg);
                h.zero_shot = DVec3::from_array(v).try_normalize();
            }
        }
        for l in &snap.legs {
            if l.from == l.to {
                continue;
            }
            out.legs
                .entry(l.from.clone())
                .or_default()
                .insert(l.to.clone());
            out.legs
                .entry(l.to.clone())
                .or_default()
                .insert(l.from.clone());
        }
        out
    }

    /// Hedgehogs from plain data: each station with its position, splays
    /// and zero-shot as given, and the legs between stations (a pair given
    /// either way round, or twice, is one leg; a leg from a station to
    /// itself is left out). All in one frame, one piece. Nothing is left
    /// out of the splays: a caller that wants PMLS's rule leaves out
    /// splays under [`MIN_SPLAY_M`], as [`Hedgehogs::from_snapshot`] does.
    /// A station given twice is the later one.
    pub fn from_stations(
        stations: impl IntoIterator<Item = Hedgehog>,
        legs: impl IntoIterator<Item = (String, String)>,
    ) -> Hedgehogs {
        let mut out = Hedgehogs::default();
        for h in stations {
            out.stations.insert(h.station.clone(), h);
        }
        for (from, to) in legs {
            if from == to {
                continue;
            }
            out.legs.entry(from.clone()).or_default().insert(to.clone());
            out.legs.entry(to).or_default().insert(from);
        }
        out
    }

    /// The hedgehogs of each piece of the network apart, by piece index
    /// (see [`Pieces`]), in that order; each keeps the pieces. Legs never
    /// join two pieces, so every leg stays with its stations.
    pub fn by_piece(&self) -> Vec<(usize, Hedgehogs)> {
        let mut out: BTreeMap<usize, Hedgehogs> = BTreeMap::new();
        let empty = || Hedgehogs {
            pieces: self.pieces.clone(),
            ..Hedgehogs::default()
        };
        for (name, h) in &self.stations {
            out.entry(self.pieces.of(name))
                .or_insert_with(empty)
                .stations
                .insert(name.clone(), h.clone());
        }
        for (name, to) in &self.legs {
            out.entry(self.pieces.of(name))
                .or_insert_with(empty)
                .legs
                .insert(name.clone(), to.clone());
        }
        out.into_iter().collect()
    }

    /// The neighbours of `station` that have at least `min_splays` splays:
    /// stations reached by legs, walking through stations with fewer.
    pub fn neighbours(&self, station: &str, min_splays: usize) -> Vec<String> {
        let has = |s: &str| {
            self.stations
                .get(s)
                .is_some_and(|h| h.splays.len() >= min_splays.max(1))
        };
        let mut out = Vec::new();
        let mut seen = BTreeSet::from([station.to_string()]);
        let mut queue: VecDeque<String> = self
            .legs
            .get(station)
            .into_iter()
            .flatten()
            .cloned()
            .collect();
        for s in &queue {
            seen.insert(s.clone());
        }
        while let Some(s) = queue.pop_front() {
            if has(&s) {
                out.push(s);
                continue;
            }
            for n in self.legs.get(&s).into_iter().flatten() {
                if seen.insert(n.clone()) {
                    queue.push_back(n.clone());
                }
            }
        }
        out.sort();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::coords::LegObservation;
    use crate::survey::legs::LegReading;
    use crate::survey::snapshot::Splay;

    fn snap() -> Snapshot {
        let leg = |f: &str, t: &str, az: f64| LegObservation {
            from: f.into(),
            to: t.into(),
            reading: LegReading {
                distance_m: 5.0,
                azimuth_deg: az,
                inclination_deg: 0.0,
            },
            backsight: false,
            declination_deg: 0.0,
        };
        let splay = |id, d, az| Splay {
            shot: ShotRowId(id),
            trip: crate::ids::TripId(1),
            distance_m: d,
            azimuth_deg: az,
            inclination_deg: 0.0,
            declination_deg: 0.0,
            scan_run: None,
        };
        let legs = vec![leg("A", "B", 90.0), leg("B", "C", 90.0)];
        let mut s = Snapshot {
            legs: legs.clone(),
            coordinates: crate::survey::coords::adjust(&legs, "A"),
            ..Default::default()
        };
        s.splays
            .insert("A".into(), vec![splay(1, 2.0, 0.0), splay(2, 0.05, 0.0)]);
        s.splays.insert("C".into(), vec![splay(3, 1.0, 180.0)]);
        s
    }

    #[test]
    fn splays_in_world_coordinates_without_the_short_ones() {
        let h = Hedgehogs::from_snapshot(&snap());
        let a = &h.stations["A"];
        assert_eq!(a.splays.len(), 1, "the 5 cm shot is left out");
        assert!((a.splays[0].vector - DVec3::new(0.0, 2.0, 0.0)).length() < 1e-9);
        let c = &h.stations["C"];
        assert!((c.position - DVec3::new(10.0, 0.0, 0.0)).length() < 1e-9);
        assert!((c.endpoints().next().unwrap() - DVec3::new(10.0, -1.0, 0.0)).length() < 1e-9);
    }

    #[test]
    fn neighbours_walk_through_stations_without_splays() {
        let h = Hedgehogs::from_snapshot(&snap());
        assert_eq!(
            h.neighbours("A", 1),
            vec!["C".to_string()],
            "B has no splays"
        );
        assert_eq!(h.neighbours("C", 1), vec!["A".to_string()]);
    }

    #[test]
    fn plain_stations_and_legs_make_one_piece_of_hedgehogs() {
        let station = |name: &str, x: f64, splays: &[(i64, [f64; 3])]| Hedgehog {
            station: name.into(),
            position: DVec3::new(x, 0.0, 0.0),
            splays: splays
                .iter()
                .map(|&(id, v)| SplayVector {
                    shot: ShotRowId(id),
                    vector: DVec3::from_array(v),
                })
                .collect(),
            zero_shot: None,
        };
        let h = Hedgehogs::from_stations(
            [
                station("A", 0.0, &[(7, [0.0, 0.05, 0.0])]),
                station("B", 5.0, &[]),
                station("C", 10.0, &[(8, [0.0, 1.0, 0.0])]),
                station("C", 11.0, &[(9, [0.0, 2.0, 0.0])]),
            ],
            [
                ("A".to_string(), "B".to_string()),
                ("B".to_string(), "A".to_string()),
                ("C".to_string(), "B".to_string()),
                ("C".to_string(), "C".to_string()),
            ],
        );
        assert_eq!(h.stations.len(), 3);
        // Splays as given, the 5 cm one too; the later C.
        assert_eq!(h.stations["A"].splays[0].shot, ShotRowId(7));
        assert_eq!(h.stations["C"].position, DVec3::new(11.0, 0.0, 0.0));
        assert_eq!(h.stations["C"].splays[0].shot, ShotRowId(9));
        let legs: Vec<(&str, Vec<&str>)> = h
            .legs
            .iter()
            .map(|(k, v)| (k.as_str(), v.iter().map(String::as_str).collect()))
            .collect();
        assert_eq!(
            legs,
            [("A", vec!["B"]), ("B", vec!["A", "C"]), ("C", vec!["B"])]
        );
        assert_eq!(h.neighbours("A", 1), vec!["C".to_string()]);
        assert!(h.pieces.same("A", "C"));
    }
}
