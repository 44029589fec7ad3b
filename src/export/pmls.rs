//! The PMLS input, as pmls4matlab's README describes it and
//! `testdata/pmls-ferenc/` shows: a folder holding `main.csv`
//! (`id|name|day|team|comment|declination|init_station`, a header line,
//! one row per exported trip) and one `<id>.csv` per trip in the TopoDroid
//! shots-table layout (`surveyId|shotId|from|to|dist|azimuth|clino`, no
//! header), `|`-separated.
//!
//! Every shot is written: legs as their individual shots, an empty `to`
//! for a splay, `from == to` for a zero-shot; azimuths as read, with the
//! trip's declination in `main.csv`. The shot id is the station log's row
//! id. Station names are the cave's, as they are: PMLS reads every trip of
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

use super::{
    Cave, ExportError, Format, Rendered, ShotKind, decimal, first_trip_naming, one_line,
    vector_reading,
};

/// Where PMLS's origin (station `0`) is in the cave's coordinates: the
/// origin (0, 0, 0) in a cave with no fixed point; in a georeferenced one,
/// station `0` when it is in the tied piece, else the first fixed station
/// (then written as `0`'s position by its tie).
fn pmls_origin(cave: &Cave) -> Option<([f64; 3], String)> {
    let c = &cave.snapshot.coordinates;
    let first = c.fixes.first()?;
    match c.positions.get("0") {
        Some(p) if c.pieces.is_tied("0") => Some((*p, "station 0".to_string())),
        _ => Some((
            first.position,
            format!("the fix of station {}", first.station),
        )),
    }
}

pub(crate) fn render(cave: &Cave) -> Result<Rendered, ExportError> {
    let mut main = String::from("id|name|day|team|comment|declination|init_station\n");
    // PMLS reads no coordinates: in a georeferenced cave its frame is the
    // cave's moved so that `0` is at PMLS's origin, said in the comment.
    let origin = pmls_origin(cave);
    let offset = origin.as_ref().map_or([0.0; 3], |(p, _)| *p);
    let mut files = Vec::new();
    let (mut shots, mut splays) = (0, 0);
    for (k, t) in cave.trips.iter().enumerate() {
        let id = k + 1;
        let d = &t.trip.details;
        let field = |s: &str| one_line(s).replace('|', "/");
        // The trip's stations in untied pieces, said in its comment.
        let named: std::collections::BTreeSet<&str> = t.station_names().into_iter().collect();
        let mut comment = d.comment.clone();
        if let (0, Some((p, what))) = (k, &origin) {
            if !comment.trim().is_empty() {
                comment.push_str("; ");
            }
            comment.push_str(&format!(
                "georeferenced: PMLS's origin (station 0) is {what}, at east {} north {} up {} m of the cave's fixed points; add it to PMLS's coordinates",
                decimal(p[0]),
                decimal(p[1]),
                decimal(p[2])
            ));
        }
        for (root, stations) in cave.untied_pieces() {
            let here: Vec<&str> = stations.into_iter().filter(|s| named.contains(s)).collect();
            if here.is_empty() {
                continue;
            }
            if !comment.trim().is_empty() {
                comment.push_str("; ");
            }
            comment.push_str(&format!(
                "untied: stations {} (from {root}) have no leg to the cave; their place in it is unknown",
                here.join(" ")
            ));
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
        }
        for s in &t.shots {
            let to = match s.kind {
                ShotKind::Splay => "",
                _ => s.to.as_deref().unwrap_or(""),
            };
            csv.push_str(&format!(
                "{id}|{}|{}|{to}|{}|{}|{}\n",
                s.id.0,
                s.from,
                decimal(s.distance_m),
                decimal(s.azimuth_deg),
                decimal(s.inclination_deg)
            ));
            shots += 1;
            splays += (s.kind == ShotKind::Splay) as usize;
        }
        files.push((format!("{id}.csv"), csv.into_bytes()));
    }
    files.insert(0, ("main.csv".to_string(), main.into_bytes()));
    Ok(Rendered {
        files,
        stations: cave.stations.len(),
        shots,
        splays,
    })
}
