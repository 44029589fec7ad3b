//! TopoDroid's CSV export, as its own files under
//! `testdata/topodroid-csv/` look: `#` header lines (name, date,
//! team, declination, units, the column list), then one line per shot
//! `from@survey,to@survey,tape,compass,clino,extend,flags,"comment"`, `-`
//! as the to-station of a splay, `from == to` for a zero-shot.
//!
//! Unlike TopoDroid, which rounds to 2 decimals, every digit the device
//! measured is kept. Extend and flags are left empty (Hedgehog records
//! neither). A station name holding `,` `@` `"` or a line break, starting or
//! ending with a space, or named
//! `-`, cannot be written and is an error; the survey name loses `,` and
//! `@`. One trip per file, under the cave's station names; the CSV
//! fixes no station, so a trip that goes on from another trip's stations
//! is placed by TopoDroid from its own first station.

use super::{ExportError, Format, Header, ShotKind, TripData, decimal, one_line};

pub(crate) fn render(t: &TripData, header: &Header) -> Result<Vec<u8>, ExportError> {
    let d = &t.trip.details;
    for n in t.station_names() {
        if n == "-"
            || n.trim() != n
            || n.contains([',', '@', '"'])
            || n.chars().any(char::is_control)
        {
            return Err(ExportError::StationName {
                format: Format::TopodroidCsv,
                trip: d.name.clone(),
                station: n.to_string(),
                why: "TopoDroid CSV separates fields with , and surveys with @, quotes comments, and marks splays with -".into(),
            });
        }
    }
    let survey = one_line(&d.name).replace([',', '@'], "_");
    let mut out = String::new();
    out.push_str(&format!("# {}\n", header.line()));
    out.push_str(&format!("# name: {survey}\n"));
    out.push_str(&format!("# date: {}\n", one_line(&d.date)));
    out.push_str(&format!("# team: {}\n", one_line(&d.team)));
    out.push_str(&format!("# declination: {}\n", decimal(d.declination_deg)));
    out.push_str("# units: tape meter compass clino degree\n");
    out.push_str("# from, to, tape, compass, clino, extend, flags, comment\n");
    for s in &t.shots {
        let to = match (s.kind, &s.to) {
            (ShotKind::Splay, _) | (_, None) => "-".to_string(),
            (_, Some(to)) => format!("{to}@{survey}"),
        };
        out.push_str(&format!(
            "{}@{survey},{to},{},{},{},,,\"\"\n",
            s.from,
            decimal(s.distance_m),
            decimal(s.azimuth_deg),
            decimal(s.inclination_deg)
        ));
    }
    Ok(out.into_bytes())
}
