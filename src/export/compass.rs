//! Compass `.dat`: one survey per trip in one file (Compass joins the
//! surveys of a file by station name, as cavern does reading it), each
//! with its header (cave and survey name, date, team, declination, format,
//! corrections) and its shots, read by Compass and by Survex's `cavern`.
//!
//! Compass stores lengths in decimal feet whatever the display format
//! says, so distances are converted (metres / 0.3048, every digit kept);
//! angles are degrees as read, with the declination in the header. Station
//! names are the cave's, at most 12 characters without spaces: names are
//! escaped as for Survex (`+XX` for characters outside letters, digits,
//! `_ - .`) and a name still over 12 characters is an error naming it, as
//! is a generated splay name over 12. Compass has no anonymous stations:
//! each splay goes to a station named `<from>~<k>` (k counting the splays
//! of that station over the whole file), flagged `S` (splay). Zero-shots
//! are written from the station to itself, flagged `X` (left out of
//! processing). Passage dimensions are `-9.90` (missing). Survey names are
//! the trip's letters and digits, made unique.
//!
//! Compass holds no fixed points in a `.dat` (they are in a project's
//! `.mak`, which this export does not write): the stations the
//! other formats fix (pieces Hedgehog places at the origin; for
//! `--trip`/`--day`, the stations shared with trips not exported) are tied
//! to the first of them, in the first survey, by legs of their
//! cave-coordinate difference (zero-length for stations at the same place),
//! flagged `L` (not counted in the length). No error model either: cavern
//! weighs a `.dat` by its default instrument errors, so around loops its
//! positions can differ from Hedgehog's by the loop's misclosure share,
//! and the tie legs are observations, not fixes. A georeferenced cave's
//! fixed points are written in the first survey's header comment (`fixed:
//! 503.0 E 600123 N 200456 U 777.77 m, …`), so that they can be entered
//! as the `.mak`'s fixed stations (`#cave.dat,503.0[m,600123,200456,777.77];`);
//! the `.dat`'s positions themselves are relative to its first station.

use std::collections::{BTreeMap, BTreeSet};

use super::{
    Cave, ExportError, Format, Header, ShotKind, decimal, escape_name, one_line, vector_reading,
};

const FEET: f64 = 0.3048;
const MAX_NAME: usize = 12;
const LRUD: &str = "-9.90 -9.90 -9.90 -9.90";

pub(crate) fn render(cave: &Cave, header: &Header) -> Result<Vec<u8>, ExportError> {
    let mut names: BTreeMap<&str, String> = BTreeMap::new();
    for t in &cave.trips {
        for n in t.station_names() {
            let e = escape_name(n);
            if e.len() > MAX_NAME {
                return Err(ExportError::StationName {
                    format: Format::Compass,
                    trip: t.trip.details.name.clone(),
                    station: n.to_string(),
                    why: format!(
                        "Compass station names hold at most {MAX_NAME} characters; this one is written {e:?} ({} characters)",
                        e.len()
                    ),
                });
            }
            names.insert(n, e);
        }
    }
    let taken: BTreeSet<String> = names.values().cloned().collect();
    // Splay stations are numbered over the whole file: one namespace.
    let mut splay_count: BTreeMap<&str, usize> = BTreeMap::new();
    let mut surveys: BTreeSet<String> = BTreeSet::new();
    let mut out = String::new();
    for (k, t) in cave.trips.iter().enumerate() {
        let d = &t.trip.details;
        let bad = |station: &str, why: String| ExportError::StationName {
            format: Format::Compass,
            trip: d.name.clone(),
            station: station.to_string(),
            why,
        };
        let (y, m, day) = t.date().unwrap_or_else(|| {
            crate::export::parse_date(&crate::store::now_utc()).unwrap_or((2000, 1, 1))
        });
        out.push_str(&format!("{}\r\n", one_line(&d.name)));
        let base: String = d
            .name
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .take(MAX_NAME)
            .collect();
        let base = if base.is_empty() {
            "HH".to_string()
        } else {
            base
        };
        let mut survey = base.clone();
        let mut n = 2;
        while !surveys.insert(survey.clone()) {
            let suffix = n.to_string();
            let keep = MAX_NAME.saturating_sub(suffix.len()).min(base.len());
            survey = format!("{}{suffix}", &base[..keep]);
            n += 1;
        }
        out.push_str(&format!("SURVEY NAME: {survey}\r\n"));
        let mut fixed_words = String::new();
        if k == 0 {
            for f in &cave.fixed {
                if let crate::export::load::FixReason::Fixed(_) = f.why {
                    let [x, y, z] = f.position.map(decimal);
                    fixed_words.push_str(&format!(
                        "{}{} E {x} N {y} U {z} m",
                        if fixed_words.is_empty() {
                            " fixed: "
                        } else {
                            ", "
                        },
                        names[f.station.as_str()]
                    ));
                }
            }
            if !fixed_words.is_empty() {
                fixed_words.push_str(" (a .mak's fixed stations)");
            }
        }
        out.push_str(&format!(
            "SURVEY DATE: {m} {day} {y}  COMMENT:{} ({}){fixed_words}\r\n",
            one_line(&d.comment),
            header.line()
        ));
        out.push_str("SURVEY TEAM:\r\n");
        out.push_str(&format!("{}\r\n", one_line(&d.team)));
        out.push_str(&format!(
            "DECLINATION: {}  FORMAT: DMMDLUDRLADN  CORRECTIONS: 0.00 0.00 0.00\r\n",
            decimal(d.declination_deg)
        ));
        out.push_str("\r\n");
        out.push_str("FROM TO LENGTH BEARING INC LEFT UP DOWN RIGHT FLAGS COMMENTS\r\n");
        out.push_str("\r\n");
        for s in &t.shots {
            let from = &names[s.from.as_str()];
            let reading = format!(
                "{} {} {}",
                decimal(s.distance_m / FEET),
                decimal(s.azimuth_deg),
                decimal(s.inclination_deg)
            );
            match s.kind {
                ShotKind::Leg => {
                    let to = &names[s.to.as_deref().unwrap_or_default()];
                    out.push_str(&format!("{from} {to} {reading} {LRUD}\r\n"));
                }
                ShotKind::ZeroShot => {
                    out.push_str(&format!(
                        "{from} {from} {reading} {LRUD} #|X# zero-shot\r\n"
                    ));
                }
                ShotKind::Splay => {
                    let c = splay_count.entry(s.from.as_str()).or_default();
                    let to = loop {
                        *c += 1;
                        let to = format!("{from}~{c}");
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
        // No fixed points in a .dat: the stations to fix are tied to the
        // first with shots of their cave-coordinate difference.
        if k == 0
            && let Some((first, rest)) = cave.fixed.split_first()
        {
            for f in rest {
                let v = [0, 1, 2].map(|i| f.position[i] - first.position[i]);
                let (dist, az, inc) = vector_reading(v, d.declination_deg);
                out.push_str(&format!(
                    "{} {} {} {} {} {LRUD} #|L# tie: {}\r\n",
                    names[first.station.as_str()],
                    names[f.station.as_str()],
                    decimal(dist / FEET),
                    decimal(az),
                    decimal(inc),
                    one_line(&f.why_text())
                ));
            }
        }
        out.push('\u{c}');
        out.push_str("\r\n");
    }
    Ok(out.into_bytes())
}
