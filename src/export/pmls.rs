//! The PMLS input, as pmls4matlab's README describes it and
//! `../shared/data/pmls-ferenc/` shows: a folder holding `main.csv`
//! (`id|name|day|team|comment|declination|init_station`, a header line,
//! one row per trip) and one `<id>.csv` per trip in the TopoDroid
//! shots-table layout (`surveyId|shotId|from|to|dist|azimuth|clino`, no
//! header), `|`-separated.
//!
//! Every shot is written: legs as their individual shots, an empty `to`
//! for a splay, `from == to` for a zero-shot; azimuths as read, with the
//! trip's declination in `main.csv`. The shot id is the station log's row
//! id. PMLS assumes station `0` at the origin (`init_station` is always
//! `0`) and one connected network: when a trip has no station `0`, or its
//! legs make several pieces, or a station has shots but no leg, a
//! zero-length leg from `0` ties each such station to the origin, as
//! Hedgehog places them (the tie legs get ids after the trip's last shot).
//! Text fields lose `|` and line breaks (written `/` and space); a station
//! name holding either is an error.

use super::{ExportError, Format, Kind, Rendered, TripData, num, one_line};

pub(crate) fn render(trips: &[TripData]) -> Result<Rendered, ExportError> {
    let mut main = String::from("id|name|day|team|comment|declination|init_station\n");
    let mut files = Vec::new();
    let (mut shots, mut splays, mut stations) = (0, 0, 0);
    for (k, t) in trips.iter().enumerate() {
        let id = k + 1;
        let d = &t.trip.details;
        let field = |s: &str| one_line(s).replace('|', "/");
        main.push_str(&format!(
            "{id}|{}|{}|{}|{}|{}|0\n",
            field(&d.name),
            field(&d.date),
            field(&d.team),
            field(&d.comment),
            num(d.declination_deg)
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
        let mut last_id = 0;
        for s in &t.shots {
            let to = match s.kind {
                Kind::Splay => "",
                _ => s.to.as_deref().unwrap_or(""),
            };
            csv.push_str(&format!(
                "{id}|{}|{}|{to}|{}|{}|{}\n",
                s.id.0,
                s.from,
                num(s.distance_m),
                num(s.azimuth_deg),
                num(s.inclination_deg)
            ));
            last_id = last_id.max(s.id.0);
            shots += 1;
            splays += (s.kind == Kind::Splay) as usize;
        }
        // Ties to station 0 for what Hedgehog places at the origin.
        for f in &t.fixed {
            if f != "0" {
                last_id += 1;
                csv.push_str(&format!("{id}|{last_id}|0|{f}|0|0|0\n"));
            }
        }
        stations += t.station_names().len();
        files.push((format!("{id}.csv"), csv.into_bytes()));
    }
    files.insert(0, ("main.csv".to_string(), main.into_bytes()));
    Ok(Rendered {
        files,
        stations,
        shots,
        splays,
    })
}
