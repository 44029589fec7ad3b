//! Hedgehogs for reconstruction and viewing: each station's position and
//! its splay ends, in survey coordinates (east, north, up in metres,
//! declination applied, the trip's origin at 0, 0, 0), as the turtles are
//! built from them (splays under 0.1 m left out, as PMLS does).
//!
//! - JSON: `{"trips": [{"trip", "date", "declination_deg", "origin",
//!   "stations": [{"station", "position", "zero_shot", "neighbours",
//!   "splays": [{"shot", "end"}], "extended": [{"shot", "from", "end"}]}]}]}`.
//!   `neighbours` are the stations joined by legs that have splays of
//!   their own (walking through those without). `extended` is the
//!   station's extended hedgehog (PMLS's first step): the splay ends of
//!   other stations visible from it, as [`Field::extended`] finds them
//!   (stations with a turtle only).
//! - OFF: a point set (no faces): for each station its position, then its
//!   splay ends; `#` comments before the counts name each station and
//!   its vertex range. Stations without splays are points on their own.

use std::collections::BTreeMap;

use serde_json::json;

use crate::geometry::checks::CheckOptions;
use crate::geometry::field::Field;

use super::{Header, Rendered, TripData};

pub(crate) fn json(trips: &[TripData], header: &Header) -> Rendered {
    let (mut stations, mut splays) = (0, 0);
    let trips_json: Vec<serde_json::Value> = trips
        .iter()
        .map(|t| {
            // The extended hedgehogs: splay ends of other stations each
            // station sees (PMLS's first step), from the field model.
            let field = Field::new(t.hedgehogs.clone(), CheckOptions::default());
            let extended = field.extended();
            let mut seen: BTreeMap<&str, Vec<serde_json::Value>> = BTreeMap::new();
            for e in &extended.extensions {
                for v in &e.visible_from {
                    seen.entry(v.as_str()).or_default().push(json!({
                        "shot": e.shot.0,
                        "from": e.station,
                        "end": e.end.to_array(),
                    }));
                }
            }
            let st: Vec<serde_json::Value> = t
                .hedgehogs
                .stations
                .values()
                .map(|h| {
                    stations += 1;
                    splays += h.splays.len();
                    json!({
                        "station": h.station,
                        "position": h.position.to_array(),
                        "zero_shot": h.zero_shot.map(|z| z.to_array()),
                        "neighbours": t.hedgehogs.neighbours(&h.station, 1),
                        "splays": h.splays.iter().map(|s| json!({
                            "shot": s.shot.0,
                            "end": (h.position + s.vector).to_array(),
                        })).collect::<Vec<_>>(),
                        "extended": seen.remove(h.station.as_str()).unwrap_or_default(),
                    })
                })
                .collect();
            json!({
                "trip": t.trip.details.name,
                "date": t.trip.details.date,
                "declination_deg": t.trip.details.declination_deg,
                "origin": t.origin,
                "stations": st,
            })
        })
        .collect();
    let doc = json!({
        "generator": header.line(),
        "coordinates": "east, north, up in metres; declination applied; each trip's origin at 0, 0, 0",
        "trips": trips_json,
    });
    let mut bytes = serde_json::to_vec_pretty(&doc).unwrap_or_default();
    bytes.push(b'\n');
    Rendered {
        files: vec![(String::new(), bytes)],
        stations,
        shots: splays,
        splays,
    }
}

pub(crate) fn off(trips: &[TripData], header: &Header) -> Rendered {
    let mut body = String::new();
    let mut index = String::new();
    let (mut n, mut stations, mut splays) = (0usize, 0, 0);
    for t in trips {
        for h in t.hedgehogs.stations.values() {
            let count = 1 + h.splays.len();
            index.push_str(&format!(
                "# trip {:?} station {:?}: vertices {} to {} (the station, then {} splay ends)\n",
                t.trip.details.name,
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
    }
    let text = format!(
        "OFF\n# {}\n# hedgehogs in survey coordinates: east, north, up in metres\n{index}{n} 0 0\n{body}",
        header.line()
    );
    Rendered {
        files: vec![(String::new(), text.into_bytes())],
        stations,
        shots: splays,
        splays,
    }
}
