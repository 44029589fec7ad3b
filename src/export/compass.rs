//! Compass `.dat`: one survey (one trip), its header (cave and survey
//! name, date, team, declination, format, corrections) and its shots, read
//! by Compass and by Survex's `cavern`.
//!
//! Compass stores lengths in decimal feet whatever the display format
//! says, so distances are converted (metres / 0.3048, every digit kept);
//! angles are degrees as read, with the declination in the header. Station
//! names are at most 12 characters without spaces: names are escaped as
//! for Survex (`+XX` for characters outside letters, digits, `_ - .`) and a
//! name still over 12 characters is an error naming it, as is a generated
//! splay name over 12. Compass has no anonymous stations: each splay goes to
//! a station named `<from>~<k>` (k counting the splays of that station),
//! flagged `S` (splay). Zero-shots are written from the station to itself,
//! flagged `X` (left out of processing). Passage dimensions are `-9.90`
//! (missing). Compass holds no fixed points (those are in a `.mak`):
//! stations Hedgehog places at the origin besides the first are tied to it
//! with zero-length shots, which Compass and cavern read as "same place".
//! No error model either: cavern weighs a `.dat` by its default instrument
//! errors, so around loops its positions can differ from Hedgehog's by the
//! loop's misclosure share.

use std::collections::{BTreeMap, BTreeSet};

use super::{ExportError, Format, Header, Kind, TripData, escape_name, num, one_line};

const FEET: f64 = 0.3048;
const MAX_NAME: usize = 12;

pub(crate) fn render(t: &TripData, header: &Header) -> Result<Vec<u8>, ExportError> {
    let d = &t.trip.details;
    let bad = |station: &str, why: String| ExportError::StationName {
        format: Format::Compass,
        trip: d.name.clone(),
        station: station.to_string(),
        why,
    };
    let mut names: BTreeMap<&str, String> = BTreeMap::new();
    for n in t.station_names() {
        let e = escape_name(n);
        if e.len() > MAX_NAME {
            return Err(bad(
                n,
                format!(
                    "Compass station names hold at most {MAX_NAME} characters; this one is written {e:?} ({} characters)",
                    e.len()
                ),
            ));
        }
        names.insert(n, e);
    }
    let taken: BTreeSet<String> = names.values().cloned().collect();
    let (y, m, day) = t.date().unwrap_or_else(|| {
        crate::export::parse_date(&crate::store::now_utc()).unwrap_or((2000, 1, 1))
    });
    let mut out = String::new();
    out.push_str(&format!("{}\r\n", one_line(&d.name)));
    let survey: String = d
        .name
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .take(MAX_NAME)
        .collect();
    let survey = if survey.is_empty() {
        "HH".to_string()
    } else {
        survey
    };
    out.push_str(&format!("SURVEY NAME: {survey}\r\n"));
    out.push_str(&format!(
        "SURVEY DATE: {m} {day} {y}  COMMENT:{} ({})\r\n",
        one_line(&d.comment),
        header.line()
    ));
    out.push_str("SURVEY TEAM:\r\n");
    out.push_str(&format!("{}\r\n", one_line(&d.team)));
    out.push_str(&format!(
        "DECLINATION: {}  FORMAT: DMMDLUDRLADN  CORRECTIONS: 0.00 0.00 0.00\r\n",
        num(d.declination_deg)
    ));
    out.push_str("\r\n");
    out.push_str("FROM TO LENGTH BEARING INC LEFT UP DOWN RIGHT FLAGS COMMENTS\r\n");
    out.push_str("\r\n");
    const LRUD: &str = "-9.90 -9.90 -9.90 -9.90";
    let mut splay_count: BTreeMap<&str, usize> = BTreeMap::new();
    for s in &t.shots {
        let from = &names[s.from.as_str()];
        let reading = format!(
            "{} {} {}",
            num(s.distance_m / FEET),
            num(s.azimuth_deg),
            num(s.inclination_deg)
        );
        match s.kind {
            Kind::Leg => {
                let to = &names[s.to.as_deref().unwrap_or_default()];
                out.push_str(&format!("{from} {to} {reading} {LRUD}\r\n"));
            }
            Kind::ZeroShot => {
                out.push_str(&format!(
                    "{from} {from} {reading} {LRUD} #|X# zero-shot\r\n"
                ));
            }
            Kind::Splay => {
                let k = splay_count.entry(s.from.as_str()).or_default();
                let to = loop {
                    *k += 1;
                    let to = format!("{from}~{k}");
                    if !taken.contains(&to) {
                        break to;
                    }
                };
                if to.len() > MAX_NAME {
                    return Err(bad(
                        &s.from,
                        format!(
                            "its splay stations are named {to:?}, over Compass's {MAX_NAME} characters; shorten the station name"
                        ),
                    ));
                }
                out.push_str(&format!("{from} {to} {reading} {LRUD} #|S#\r\n"));
            }
        }
    }
    // Stations Hedgehog places at the origin too: tied to the first.
    if let Some((first, rest)) = t.fixed.split_first() {
        for f in rest {
            out.push_str(&format!(
                "{} {} 0 0 0 {LRUD}\r\n",
                names[first.as_str()],
                names[f.as_str()]
            ));
        }
    }
    out.push('\u{c}');
    out.push_str("\r\n");
    Ok(out.into_bytes())
}
