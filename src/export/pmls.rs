//! The PMLS input, as pmls4matlab's README describes it and
//! `testdata/pmls-ferenc/` shows: a folder holding `main.csv`
//! (`id|name|day|team|comment|declination|init_station`, a header line,
//! one row per exported trip) and one `<id>.csv` per trip in the TopoDroid
//! shots-table layout (`surveyId|shotId|from|to|dist|azimuth|clino`, no
//! header), `|`-separated.
//!
//! Every splay and zero-shot is written as read (an empty `to` for a
//! splay, `from == to` for a zero-shot), and every leg: as the vector
//! between its stations or as its shots (below); azimuths without
//! declination, the trip's declination in `main.csv`. The shot id is the
//! station log's row id (a leg written as one row: its first shot's). Station names are the cave's, as they are: PMLS reads every trip of
//! a `main.csv` into one set of stations, so a station two trips name is
//! one station there too. PMLS places station `0` at the origin (it
//! ignores `init_station`, written `0` on the first row and empty on the
//! others, which our importer reads as "its first shot's station") and
//! places each other station from one already placed, in file order, with
//! no loop adjustment. So every station the survey tools would fix whose
//! place in the cave is known (the cave's origin when it is not `0`, and
//! for `--trip`/`--day` the stations shared with trips not exported) is
//! tied to `0` by a leg of its cave coordinates (zero-length at the
//! origin), written at the top of the first exported trip naming it,
//! before the shots from it (the tie legs get ids after that trip's last
//! shot). A cave with a station named `0` that is not its origin is
//! shifted by PMLS so that `0` is at the origin.
//!
//! PMLS's files hold no coordinates (`main.csv`'s `init_station` is a
//! name, and PMLS ignores it): a georeferenced cave (one with fixed
//! points, `hedgehog station --fix`) is written in the cave's frame moved
//! so that station `0` is at PMLS's origin: the ties are legs of each
//! tied fixed station's coordinates minus `0`'s (when `0` is a station of
//! the tied piece), or minus the first fixed station's fix (which `0`
//! then stands at). The first trip's `comment` in `main.csv` says where
//! PMLS's origin is (`georeferenced: PMLS's origin (station 0) is … at
//! east E north N up U m`), so PMLS's output can be put back at the fixes
//! by adding it.
//!
//! An untied piece of the network (no leg to the cave, no station shared
//! with it: a trip logged without saying where it started, a station with
//! splays and no leg) gets no tie: its place in the cave is unknown, and a
//! leg from `0` would tell PMLS it is known (it used to be tied to `0` by a
//! zero-length leg, so PMLS built it on top of the cave's origin). It is
//! written as it was shot, so nothing in the files places it from `0`;
//! the `comment` of each trip holding one says so in `main.csv`
//! (`untied: stations … have no leg to the cave; their place in it is
//! unknown`), and so does the export's summary. Tie it in the cave
//! (`hedgehog station --join`) before reconstructing it with the cave.
//! Text fields lose `|` and line breaks (written `/` and space); a station
//! name holding either is an error.
//!
//! **Where PMLS puts the stations.** PMLS reads no coordinates: it places
//! the stations itself, from the legs, in file order, closing no loop
//! (the rule, and where it was read, are in
//! [`crate::survey::pmls`]: station `0` at the origin; a leg from a placed
//! station to an unplaced one places it at the first plus the leg's
//! vector, azimuth plus the trip's declination; a leg from an unplaced
//! station to a placed one places the first at the second minus the
//! vector; a leg between two placed stations only joins them). Hedgehog
//! places the same stations by least squares over the network, so with
//! measured legs PMLS's model of a cave with loops stands apart from the
//! cave the checks checked by up to the loops' misclosures. The export
//! therefore writes, by default ([`PmlsLegs::Adjusted`]), each trip's
//! centreline so that PMLS's placement reproduces the cave's
//! coordinates:
//!
//! - each leg PMLS will use to place a station is written as one row, the
//!   vector between its two stations as Hedgehog places them (the adjusted
//!   coordinates, the trip's declination taken out again), with the id of
//!   the leg's first shot; then the loop-closing legs (both stations
//!   placed when PMLS reaches them), also as the vectors between their
//!   stations, so that a reader that adjusts (pmls4matlab's
//!   `getinputmainblind`) finds no misclosure to spread either;
//! - a leg whose every shot already reads the vector between its stations
//!   (within 0.1 µm: a survey without loops whose repeated shots agree
//!   exactly) is written as its shots, as read, where it stands;
//! - each station's splays and zero-shots come after the leg that places
//!   it (the order stored otherwise): every row is one PMLS can read when
//!   it reaches it ([`crate::survey::pmls::reading_order`]);
//! - the measured readings stay in the station log and in the survey-tool
//!   exports (Survex, Therion, Compass, TopoDroid and PocketTopo keep the
//!   measured legs and let those tools adjust).
//!
//! [`PmlsLegs::Measured`] (`--legs measured`) writes every leg shot as
//! read (in the order stored, a row PMLS cannot read yet moved after the
//! leg that makes it readable), for whoever wants PMLS's own placement;
//! `hedgehog check` says where that puts a station more than a few
//! centimetres from the cave's coordinates. The first trip's `comment`
//! in `main.csv` and the export's summary say which was written.

use std::collections::{BTreeMap, BTreeSet};

use super::load::NamedShot;
use super::{
    Cave, ExportError, Format, PmlsLegs, Rendered, ShotKind, decimal, first_trip_naming, one_line,
    vector_reading,
};
use crate::survey::coords::reading_vector;
use crate::survey::pmls::{Row, origin_offset, reading_order};

/// A leg shot reads the vector between its stations when it is this
/// close to it, metres (rounding: a survey with no loops whose repeated
/// shots agree).
const SAME_VECTOR_M: f64 = 1e-7;

/// Where PMLS's origin (station `0`) is in the cave's coordinates, when it
/// is not the cave's origin, and what stands there: in a georeferenced
/// cave, station `0` when it is in the tied piece, else the first fixed
/// station (then written as `0`'s position by its tie); in a cave with no
/// fixed point whose station `0` is not its origin, station `0`.
fn pmls_origin(cave: &Cave) -> Option<([f64; 3], String)> {
    let c = &cave.snapshot.coordinates;
    let p = origin_offset(c);
    let zero = matches!(c.positions.get("0"), Some(q) if *q == p && c.pieces.is_tied("0"));
    match c.fixes.first() {
        Some(_) if zero => Some((p, "station 0".to_string())),
        Some(first) => Some((p, format!("the fix of station {}", first.station))),
        None if p != [0.0; 3] => Some((p, "station 0".to_string())),
        None => None,
    }
}

/// What is written for one item of a trip: a leg (its shots) or one
/// splay or zero-shot.
struct Item<'a> {
    shots: Vec<&'a NamedShot>,
}

impl<'a> Item<'a> {
    fn first(&self) -> &'a NamedShot {
        self.shots[0]
    }

    fn row(&self) -> Row<'a> {
        let s = self.first();
        match s.kind {
            ShotKind::Splay => Row {
                from: &s.from,
                to: None,
            },
            _ => Row {
                from: &s.from,
                to: s.to.as_deref(),
            },
        }
    }

    fn is_leg(&self) -> bool {
        self.first().kind == ShotKind::Leg
    }
}

/// The trip's shots as items: with `by_leg` a leg's shots (every shot
/// between the same two stations) are one item, where its first shot
/// stands; else every shot is one.
fn items(shots: &[NamedShot], by_leg: bool) -> Vec<Item<'_>> {
    let mut out: Vec<Item<'_>> = Vec::new();
    let mut leg_at: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    for s in shots {
        if by_leg
            && s.kind == ShotKind::Leg
            && let Some(to) = s.to.as_deref()
        {
            let key = if s.from.as_str() <= to {
                (s.from.as_str(), to)
            } else {
                (to, s.from.as_str())
            };
            if let Some(&k) = leg_at.get(&key) {
                out[k].shots.push(s);
                continue;
            }
            leg_at.insert(key, out.len());
        }
        out.push(Item { shots: vec![s] });
    }
    out
}

fn shot_line(id: usize, s: &NamedShot) -> String {
    let to = match s.kind {
        ShotKind::Splay => "",
        _ => s.to.as_deref().unwrap_or(""),
    };
    format!(
        "{id}|{}|{}|{to}|{}|{}|{}\n",
        s.id.0,
        s.from,
        decimal(s.distance_m),
        decimal(s.azimuth_deg),
        decimal(s.inclination_deg)
    )
}

/// The vector between a leg shot's stations as Hedgehog places them.
fn adjusted(cave: &Cave, s: &NamedShot) -> Option<[f64; 3]> {
    let p = &cave.snapshot.coordinates.positions;
    let (a, b) = (p.get(&s.from)?, p.get(s.to.as_deref()?)?);
    Some([0, 1, 2].map(|i| b[i] - a[i]))
}

pub(crate) fn render(cave: &Cave, legs: PmlsLegs) -> Result<Rendered, ExportError> {
    let mut main = String::from("id|name|day|team|comment|declination|init_station\n");
    // PMLS reads no coordinates: its frame is the cave's moved so that `0`
    // is at PMLS's origin, said in the comment when that is not the
    // cave's origin.
    let origin = pmls_origin(cave);
    let offset = origin_offset(&cave.snapshot.coordinates);
    let mut files = Vec::new();
    let (mut shots, mut splays) = (0, 0);
    // Legs written as the vector between their stations, of legs written.
    let (mut rewritten, mut leg_items) = (0usize, 0usize);
    // The stations PMLS has placed when it reaches each trip.
    let mut placed: BTreeSet<String> = BTreeSet::from(["0".to_string()]);
    for (k, t) in cave.trips.iter().enumerate() {
        let id = k + 1;
        let d = &t.trip.details;
        let field = |s: &str| one_line(s).replace('|', "/");
        // The trip's stations in untied pieces, said in its comment.
        let named: BTreeSet<&str> = t.station_names().into_iter().collect();
        let mut comment = d.comment.clone();
        let say = |comment: &mut String, what: String| {
            if !comment.trim().is_empty() {
                comment.push_str("; ");
            }
            comment.push_str(&what);
        };
        if k == 0 {
            say(
                &mut comment,
                match legs {
                    PmlsLegs::Adjusted => "legs adjusted: each leg PMLS places a station from is the vector between its stations as Hedgehog places them, loops closed (the readings are in the station log and the survey-tool exports)".to_string(),
                    PmlsLegs::Measured => "legs as measured (--legs measured): PMLS places each station from the first leg it reads to it, closing no loop".to_string(),
                },
            );
        }
        if let (0, Some((p, what))) = (k, &origin) {
            let of = if cave.snapshot.coordinates.fixes.is_empty() {
                "of the cave's origin"
            } else {
                "of the cave's fixed points"
            };
            say(
                &mut comment,
                format!(
                    "{}: PMLS's origin (station 0) is {what}, at east {} north {} up {} m {of}; add it to PMLS's coordinates",
                    if cave.snapshot.coordinates.fixes.is_empty() {
                        "moved"
                    } else {
                        "georeferenced"
                    },
                    decimal(p[0]),
                    decimal(p[1]),
                    decimal(p[2])
                ),
            );
        }
        for (root, stations) in cave.untied_pieces() {
            let here: Vec<&str> = stations.into_iter().filter(|s| named.contains(s)).collect();
            if here.is_empty() {
                continue;
            }
            say(
                &mut comment,
                format!(
                    "untied: stations {} (from {root}) have no leg to the cave; their place in it is unknown",
                    here.join(" ")
                ),
            );
        }
        main.push_str(&format!(
            "{id}|{}|{}|{}|{}|{}|{}\n",
            field(&d.name),
            field(&d.date),
            field(&d.team),
            field(&comment),
            decimal(d.declination_deg),
            if k == 0 { "0" } else { "" }
        ));
        for n in t.station_names() {
            if n.contains('|') || n.chars().any(char::is_control) {
                return Err(ExportError::StationName {
                    format: Format::Pmls,
                    trip: d.name.clone(),
                    station: n.to_string(),
                    why: "PMLS separates fields with | and rows with line breaks".into(),
                });
            }
        }
        let mut csv = String::new();
        // Ties from station 0 first, so that PMLS, which places each
        // station from one already placed, meets them before the shots
        // from them; their ids come after the trip's last shot.
        let mut tie_id = t.shots.iter().map(|s| s.id.0).max().unwrap_or(0);
        for f in cave.fixed.iter().filter(|f| {
            !f.untied && f.station != "0" && first_trip_naming(&cave.trips, &f.station) == k
        }) {
            tie_id += 1;
            let v = [0, 1, 2].map(|i| f.position[i] - offset[i]);
            let (dist, az, inc) = vector_reading(v, d.declination_deg);
            csv.push_str(&format!(
                "{id}|{tie_id}|0|{}|{}|{}|{}\n",
                f.station,
                decimal(dist),
                decimal(az),
                decimal(inc)
            ));
            placed.insert(f.station.clone());
        }
        let adjust = legs == PmlsLegs::Adjusted;
        let items = items(&t.shots, adjust);
        let rows: Vec<Row<'_>> = items.iter().map(Item::row).collect();
        let before = placed.clone();
        let (order, never) = reading_order(&rows, &mut placed);
        // Adjusted: the legs that place a station (with the splays after
        // them), then the loop-closing legs; measured: as read.
        let mut closing = Vec::new();
        let mut now = before;
        let mut written: Vec<usize> = Vec::with_capacity(items.len());
        for i in order {
            let r = rows[i];
            if let (true, Some(to)) = (items[i].is_leg(), r.to) {
                if adjust && now.contains(r.from) && now.contains(to) {
                    closing.push(i);
                    continue;
                }
                now.insert(r.from.to_string());
                now.insert(to.to_string());
            }
            written.push(i);
        }
        written.extend(closing);
        written.extend(never);
        for i in written {
            let item = &items[i];
            if item.is_leg() {
                leg_items += 1;
            }
            let vector = match (adjust && item.is_leg(), adjusted(cave, item.first())) {
                (true, Some(v)) => {
                    let reads_it = item.shots.iter().all(|s| {
                        let m = reading_vector(
                            s.distance_m,
                            s.azimuth_deg,
                            s.inclination_deg,
                            d.declination_deg,
                        );
                        adjusted(cave, s).is_some_and(|a| {
                            (0..3).map(|k| (m[k] - a[k]).powi(2)).sum::<f64>().sqrt()
                                <= SAME_VECTOR_M
                        })
                    });
                    (!reads_it).then_some(v)
                }
                _ => None,
            };
            match vector {
                Some(v) => {
                    rewritten += 1;
                    let s = item.first();
                    let (dist, az, inc) = vector_reading(v, d.declination_deg);
                    csv.push_str(&format!(
                        "{id}|{}|{}|{}|{}|{}|{}\n",
                        s.id.0,
                        s.from,
                        s.to.as_deref().unwrap_or(""),
                        decimal(dist),
                        decimal(az),
                        decimal(inc)
                    ));
                    shots += 1;
                }
                None => {
                    for s in &item.shots {
                        csv.push_str(&shot_line(id, s));
                        shots += 1;
                        splays += (s.kind == ShotKind::Splay) as usize;
                    }
                }
            }
        }
        files.push((format!("{id}.csv"), csv.into_bytes()));
    }
    files.insert(0, ("main.csv".to_string(), main.into_bytes()));
    let note = match legs {
        PmlsLegs::Adjusted => format!(
            "legs adjusted: {rewritten} of {leg_items} legs written as the vector between their stations as Hedgehog places them (loops closed, a leg's shots as one row), so PMLS places every station where `hedgehog stations` does; the others read so already and are written as shot; --legs measured writes every leg shot as read"
        ),
        PmlsLegs::Measured => "legs as measured (--legs measured): PMLS places each station from the first leg it reads to it, closing no loop; `hedgehog check` notes each station that puts more than 3 cm from `hedgehog stations`".to_string(),
    };
    Ok(Rendered {
        files,
        stations: cave.stations.len(),
        shots,
        splays,
        notes: vec![note],
    })
}
