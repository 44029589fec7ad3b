//! PocketTopo's text export: a `FIX` section (the stations to fix at
//! their cave coordinates: the cave's fixed points at their fixes, or in
//! a cave with none the origin at 0 0 0, and for one trip of several, the
//! stations it shares with the others; `station east north up`, read back
//! by the importer as fixes, so never a station of an untied piece, whose
//! place is unknown), then one `TRIP`
//! section (date, declination) and its `DATA` lines per trip,
//! tab-separated `from to azimuth inclination distance extend`, an empty
//! `to` for a splay, `from == to` for a zero-shot, as
//! `testdata/pockettopo/` shows. Every digit is kept (PocketTopo
//! writes 2 or 3). Extend is `>` (Hedgehog records none). Station names are
//! the cave's, kept as they are (PocketTopo's trips share one set of
//! stations, as Hedgehog's do; PocketTopo itself names stations
//! `series.number`); a name holding a tab or line break, or starting or
//! ending with a space, is an error.

use super::{Cave, ExportError, Format, Header, ShotKind, decimal, one_line};

pub(crate) fn render(cave: &Cave, header: &Header) -> Result<Vec<u8>, ExportError> {
    let _ = header;
    let mut out = String::from("FIX\n");
    // Only stations whose place is known: a `FIX` line says where a
    // station is (the importer stores it as a fix), so an untied piece's
    // stations, whose place in the cave is unknown, get none.
    for f in cave.fixed.iter().filter(|f| !f.untied) {
        let [x, y, z] = f.position.map(decimal);
        out.push_str(&format!("{}\t{x}\t{y}\t{z}\n", f.station));
    }
    for t in &cave.trips {
        let d = &t.trip.details;
        for n in t.station_names() {
            if n.trim() != n || n.chars().any(char::is_control) {
                return Err(ExportError::StationName {
                    format: Format::PockettopoTxt,
                    trip: d.name.clone(),
                    station: n.to_string(),
                    why: "PocketTopo text separates fields with tabs and shots with line breaks"
                        .into(),
                });
            }
        }
        out.push_str("TRIP\n");
        match t.date() {
            Some((y, m, day)) => out.push_str(&format!("DATE {y:04}-{m:02}-{day:02}\n")),
            None => out.push_str(&format!("DATE {}\n", one_line(&d.date))),
        }
        out.push_str(&format!("DECLINATION\t{}\n", decimal(d.declination_deg)));
        out.push_str("DATA\n");
        for s in &t.shots {
            let to = match s.kind {
                ShotKind::Splay => "",
                _ => s.to.as_deref().unwrap_or_default(),
            };
            out.push_str(&format!(
                "{}\t{to}\t{}\t{}\t{}\t>\n",
                s.from,
                decimal(s.azimuth_deg),
                decimal(s.inclination_deg),
                decimal(s.distance_m)
            ));
        }
    }
    Ok(out.into_bytes())
}
