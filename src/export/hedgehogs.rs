//! Hedgehogs for reconstruction and viewing: each station of the cave with
//! its position and its splay ends (from every trip that shot them: one
//! hedgehog per station), in the cave's coordinates (east, north, up in
//! metres, declination applied, the cave's origin at 0, 0, 0: what
//! `hedgehog stations` prints), as the turtles are built from them (splays
//! under 0.1 m left out, as PMLS does). `--trip`/`--day` write the stations
//! those trips' shots name, each with its whole hedgehog.
//!
//! - JSON: `{"origin", "trips": [{"trip", "date", "declination_deg"}],
//!   "stations": [{"station", "trips", "untied_from", "position", "zero_shot", "neighbours",
//!   "splays": [{"shot", "trip", "end"}], "extended": [{"shot", "from",
//!   "end"}]}]}`. A station's `trips` are the trips whose splays it holds.
//!   `untied_from` is `null` for a station of the cave's piece of the
//!   network, else the first station of its untied piece (no leg to the
//!   cave, no station shared with it): its `position` and splay ends are
//!   then in that piece's own frame (the first station at 0, 0, 0), its
//!   place in the cave unknown. `neighbours` are the stations joined by legs that have splays of
//!   their own (walking through those without). `extended` is the
//!   station's extended hedgehog (PMLS's first step): the splay ends of
//!   other stations of the cave visible from it, as
//!   [`PieceChecks::extended`] finds them (stations with a turtle only; a
//!   sight line never leaves its piece of the network).
//! - OFF: a point set (no faces): for each station its position, then its
//!   splay ends; `#` comments before the counts name each station and
//!   its vertex range. Stations without splays are points on their own.

use std::collections::{BTreeMap, BTreeSet};

use serde_json::json;

use crate::geometry::checks::{CheckOptions, PieceChecks};
use crate::store::{ShotRowId, TripId};

use super::{Cave, Header, Rendered};

pub(crate) fn json(cave: &Cave, header: &Header) -> Rendered {
    let (mut stations, mut splays) = (0, 0);
    // The extended hedgehogs: splay ends of other stations each station
    // sees (PMLS's first step), from the field model of the whole cave.
    let field = PieceChecks::new(&cave.hedgehogs, &CheckOptions::default());
    let extended = field.extended();
    let mut seen: BTreeMap<&str, Vec<serde_json::Value>> = BTreeMap::new();
    for e in &extended.extensions {
        for v in &e.visible_from {
            seen.entry(v).or_default().push(json!({
                "shot": e.shot.0,
                "from": &*e.station,
                "end": e.end.to_array(),
            }));
        }
    }
    // The trip of each splay, by shot.
    let trip_of: BTreeMap<ShotRowId, TripId> = cave
        .snapshot
        .splays
        .values()
        .flatten()
        .map(|s| (s.shot, s.trip))
        .collect();
    let names: BTreeMap<TripId, &str> = cave
        .all_trips
        .iter()
        .map(|(id, n)| (*id, n.as_str()))
        .collect();
    let trip_name = |shot: ShotRowId| {
        trip_of
            .get(&shot)
            .and_then(|t| names.get(t))
            .copied()
            .unwrap_or("")
    };
    let st: Vec<serde_json::Value> = cave
        .exported_hedgehogs()
        .map(|h| {
            stations += 1;
            splays += h.splays.len();
            let trips: BTreeSet<&str> = h.splays.iter().map(|s| trip_name(s.shot)).collect();
            json!({
                "station": h.station,
                "trips": trips,
                "untied_from": cave
                    .hedgehogs
                    .pieces
                    .piece_of(&h.station)
                    .filter(|p| !p.tied)
                    .map(|p| p.root.as_str()),
                "position": h.position.to_array(),
                "zero_shot": h.zero_shot.map(|z| z.to_array()),
                "neighbours": cave.hedgehogs.neighbours(&h.station, 1),
                "splays": h.splays.iter().map(|s| json!({
                    "shot": s.shot.0,
                    "trip": trip_name(s.shot),
                    "end": (h.position + s.vector).to_array(),
                })).collect::<Vec<_>>(),
                "extended": seen.remove(h.station.as_str()).unwrap_or_default(),
            })
        })
        .collect();
    let trips: Vec<serde_json::Value> = cave
        .trips
        .iter()
        .map(|t| {
            json!({
                "trip": t.trip.details.name,
                "date": t.trip.details.date,
                "declination_deg": t.trip.details.declination_deg,
            })
        })
        .collect();
    let doc = json!({
        "generator": header.line(),
        "coordinates": "east, north, up in metres; declination applied; the cave's origin at 0, 0, 0",
        "origin": cave.snapshot.origin,
        "trips": trips,
        "stations": st,
    });
    let mut bytes = serde_json::to_vec_pretty(&doc).unwrap_or_default();
    bytes.push(b'\n');
    Rendered {
        files: vec![(String::new(), bytes)],
        stations,
        shots: splays,
        splays,
        notes: Vec::new(),
    }
}

pub(crate) fn off(cave: &Cave, header: &Header) -> Rendered {
    let mut body = String::new();
    let mut index = String::new();
    let (mut n, mut stations, mut splays) = (0usize, 0, 0);
    for h in cave.exported_hedgehogs() {
        let count = 1 + h.splays.len();
        index.push_str(&format!(
            "# station {:?}: vertices {} to {} (the station, then {} splay ends)\n",
            h.station,
            n,
            n + count - 1,
            h.splays.len()
        ));
        let p = h.position;
        body.push_str(&format!("{} {} {}\n", p.x, p.y, p.z));
        for e in h.endpoints() {
            body.push_str(&format!("{} {} {}\n", e.x, e.y, e.z));
        }
        n += count;
        stations += 1;
        splays += h.splays.len();
    }
    let text = format!(
        "OFF\n# {}\n# trips: {}\n# hedgehogs in the cave's coordinates: east, north, up in metres\n{index}{n} 0 0\n{body}",
        header.line(),
        cave.what()
    );
    Rendered {
        files: vec![(String::new(), text.into_bytes())],
        stations,
        shots: splays,
        splays,
        notes: Vec::new(),
    }
}
