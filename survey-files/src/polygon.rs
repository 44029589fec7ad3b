//! Polygon `.cave` centrelines (Polygon is the Hungarian cave surveying
//! program; PMLS can take one as the centreline its hedgehogs hang off):
//! each survey of the file becomes a [`SurveyTrip`] with its legs.
//!
//! What it does not do: it reads no drawing or surface data, applies no
//! declination and computes no coordinates (the fixed point's coordinates
//! are returned as written), and it does not join the legs to any other
//! file's stations: names are returned as written, and PMLS hedgehogs
//! whose `from` is a Polygon station hang off it by that name
//! ([`Survey::extend`](crate::Survey::extend) puts the two in one survey).
//!
//! # The layout read
//!
//! Worked out from the made-up example in Hedgehog's shared test data
//! (`polygon/example.cave` and its README) and a real file, pmls4matlab's
//! `testdata/legeny/legeny.cave`, which PMLS's `getpoligon.m` reads; no
//! published description of the format was found.
//!
//! - Windows code page 1250 text (Hungarian letters such as `ő` and `ű`
//!   are bytes 0xF5 and 0xFB), decoded here by a table of the upper half
//!   (the five bytes 1250 leaves undefined become U+0081 and so on, as web
//!   browsers decode them). A file that starts with a UTF-8 byte order mark
//!   is read as UTF-8. Line ends CRLF or LF.
//! - A banner (`POLYGON Cave Surveying Software`, versions), then
//!   `*** Project ***` with `Key: value` lines (not read), then
//!   `*** Surveys ***`.
//! - One block per survey, in this order:
//!   - `Survey name: NAME`: starts the survey (the trip's name).
//!   - `Survey team: CLUB`, then up to five lines `member<TAB>role`
//!     (empty slots are a lone tab). The trip's team is
//!     `CLUB: member (role), …`.
//!   - `Survey date: DAYS`: days since 1899-12-30, a fraction for the time
//!     of day (Delphi's date); the trip's day is written `YYYY.MM.DD`.
//!   - `Declination: DEGREES`.
//!   - `Instruments:`, then lines `name<TAB>number` (kept as written,
//!     distinct lines joined by `; `, as the trip's instruments).
//!   - `Fix point: STATION`, then always one line of tab-separated numbers:
//!     when the station is given, its easting, northing and altitude in
//!     metres come first (for Hungarian surveys EOV's Y, X and height; the
//!     four numbers after them are not read). With no station the line is
//!     empty, zeros or left-over memory, and is not read.
//!   - `Survey data`, then the tab-separated header
//!     `From To Length Azimuth Vertical Label Left Right Up Down Note`,
//!     then one leg a line until an empty line: from and to station,
//!     length in metres, azimuth and inclination in degrees (the azimuth
//!     magnetic, to be corrected by the declination), a label, the
//!     passage's left, right, up and down in metres, and a free-text note.
//!     Columns are found by the header's names; a row with fewer columns
//!     than the header is an error, except that a missing last `Note` is
//!     an empty note.
//! - `End of survey data.` ends the surveys; the `*** Surface ***` section
//!   and anything after it is not read.
//!
//! Unknown `Key: value` lines in a survey's block are skipped. Errors name
//! the file, the line and what is wrong: a table row with a missing
//! column, a number that does not read, a table with no header.

use std::path::Path;

use crate::check::check_shot;
use crate::error::{SurveyError, err};
use crate::lines::{not_text, number, read_bytes};
use crate::survey::{FixedPoint, ShotDetails, Source, Survey, SurveyShot, SurveyTrip};

/// Windows-1250, bytes 0x80–0xFF, as Unicode scalar values.
const CP1250_HIGH: [u16; 128] = [
    0x20AC, 0x0081, 0x201A, 0x0083, 0x201E, 0x2026, 0x2020, 0x2021, // 80
    0x0088, 0x2030, 0x0160, 0x2039, 0x015A, 0x0164, 0x017D, 0x0179, // 88
    0x0090, 0x2018, 0x2019, 0x201C, 0x201D, 0x2022, 0x2013, 0x2014, // 90
    0x0098, 0x2122, 0x0161, 0x203A, 0x015B, 0x0165, 0x017E, 0x017A, // 98
    0x00A0, 0x02C7, 0x02D8, 0x0141, 0x00A4, 0x0104, 0x00A6, 0x00A7, // A0
    0x00A8, 0x00A9, 0x015E, 0x00AB, 0x00AC, 0x00AD, 0x00AE, 0x017B, // A8
    0x00B0, 0x00B1, 0x02DB, 0x0142, 0x00B4, 0x00B5, 0x00B6, 0x00B7, // B0
    0x00B8, 0x0105, 0x015F, 0x00BB, 0x013D, 0x02DD, 0x013E, 0x017C, // B8
    0x0154, 0x00C1, 0x00C2, 0x0102, 0x00C4, 0x0139, 0x0106, 0x00C7, // C0
    0x010C, 0x00C9, 0x0118, 0x00CB, 0x011A, 0x00CD, 0x00CE, 0x010E, // C8
    0x0110, 0x0143, 0x0147, 0x00D3, 0x00D4, 0x0150, 0x00D6, 0x00D7, // D0
    0x0158, 0x016E, 0x00DA, 0x0170, 0x00DC, 0x00DD, 0x0162, 0x00DF, // D8
    0x0155, 0x00E1, 0x00E2, 0x0103, 0x00E4, 0x013A, 0x0107, 0x00E7, // E0
    0x010D, 0x00E9, 0x0119, 0x00EB, 0x011B, 0x00ED, 0x00EE, 0x010F, // E8
    0x0111, 0x0144, 0x0148, 0x00F3, 0x00F4, 0x0151, 0x00F6, 0x00F7, // F0
    0x0159, 0x016F, 0x00FA, 0x0171, 0x00FC, 0x00FD, 0x0163, 0x02D9, // F8
];

/// Decodes Windows-1250 text. Every byte is a character: this never fails.
pub fn decode_cp1250(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|&b| {
            if b < 0x80 {
                b as char
            } else {
                char::from_u32(u32::from(CP1250_HIGH[usize::from(b - 0x80)]))
                    .unwrap_or(char::REPLACEMENT_CHARACTER)
            }
        })
        .collect()
}

const BOM: &[u8] = b"\xEF\xBB\xBF";

/// Whether a file is a Polygon `.cave`: by its extension, or by its first
/// line (`POLYGON ...`).
pub fn looks_like_polygon(path: &Path, bytes: &[u8]) -> bool {
    let by_name = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("cave"));
    let bytes = bytes.strip_prefix(BOM).unwrap_or(bytes);
    by_name || bytes.starts_with(b"POLYGON")
}

/// Reads a Polygon `.cave` file.
pub fn read_polygon(path: &Path) -> Result<Survey, SurveyError> {
    let bytes = read_bytes(path)?;
    parse_polygon(path, &bytes)
}

/// Reads the bytes of a Polygon `.cave` file; `path` names it in errors
/// and sources, nothing is read from it.
pub fn parse_polygon(path: &Path, bytes: &[u8]) -> Result<Survey, SurveyError> {
    let text = match bytes.strip_prefix(BOM) {
        Some(rest) => String::from_utf8(rest.to_vec()).map_err(|e| {
            not_text(
                path,
                &rest[..e.utf8_error().valid_up_to()],
                "starts with a UTF-8 byte order mark but is not valid UTF-8",
            )
        })?,
        None => decode_cp1250(bytes),
    };
    Parser {
        path,
        lines: text
            .split('\n')
            .map(|l| l.strip_suffix('\r').unwrap_or(l))
            .enumerate()
            .map(|(i, l)| (i + 1, l))
            .collect(),
        at: 0,
        survey: Survey::default(),
    }
    .run()
}

/// Where a survey block's lines go.
#[derive(Clone, Copy, PartialEq)]
enum Block {
    Head,
    Team,
    Instruments,
}

struct Parser<'a> {
    path: &'a Path,
    lines: Vec<(usize, &'a str)>,
    at: usize,
    survey: Survey,
}

impl<'a> Parser<'a> {
    fn next(&mut self) -> Option<(usize, &'a str)> {
        let l = self.lines.get(self.at).copied();
        self.at += 1;
        l
    }

    fn run(mut self) -> Result<Survey, SurveyError> {
        // Banner and project: skipped up to the surveys.
        loop {
            match self.next() {
                Some((_, l)) if l.trim() == "*** Surveys ***" => break,
                Some(_) => {}
                None => {
                    return Err(err(
                        self.path,
                        0,
                        "no \"*** Surveys ***\" section: not a Polygon .cave file",
                    ));
                }
            }
        }
        let mut block = Block::Head;
        let mut members: Vec<String> = Vec::new();
        let mut instruments: Vec<String> = Vec::new();
        while let Some((n, line)) = self.next() {
            let t = line.trim();
            if t == "End of survey data." || (t.starts_with("***") && t.ends_with("***")) {
                break;
            }
            if t.is_empty() {
                continue;
            }
            if let Some(name) = t.strip_prefix("Survey name:") {
                self.finish_trip(&mut members, &mut instruments);
                let k = self.survey.trips.len() + 1;
                self.survey
                    .trips
                    .push(SurveyTrip::new(k.to_string(), name.trim()));
                block = Block::Head;
                continue;
            }
            let Some(trip) = self.survey.trips.last_mut() else {
                // Nothing belongs before the first survey's name.
                continue;
            };
            if let Some(club) = t.strip_prefix("Survey team:") {
                trip.team = club.trim().to_string();
                block = Block::Team;
            } else if let Some(d) = t.strip_prefix("Survey date:") {
                trip.day = day(self.path, n, d.trim())?;
                block = Block::Head;
            } else if let Some(d) = t.strip_prefix("Declination:") {
                trip.declination_deg = number(self.path, n, "declination", d)?;
                block = Block::Head;
            } else if let Some(i) = t.strip_prefix("Instruments:") {
                if !i.trim().is_empty() {
                    instruments.push(i.trim().to_string());
                }
                block = Block::Instruments;
            } else if let Some(s) = t.strip_prefix("Fix point:") {
                block = Block::Head;
                self.fix_point(s.trim())?;
            } else if t == "Survey data" {
                block = Block::Head;
                self.finish_trip(&mut members, &mut instruments);
                self.table(n)?;
            } else {
                match block {
                    Block::Team => {
                        let f: Vec<&str> = line.split('\t').map(str::trim).collect();
                        let name = f.first().copied().unwrap_or("");
                        let role = f.get(1..).map(|r| r.join(" ")).unwrap_or_default();
                        let role = role.trim();
                        if !name.is_empty() {
                            members.push(if role.is_empty() {
                                name.to_string()
                            } else {
                                format!("{name} ({role})")
                            });
                        }
                    }
                    Block::Instruments => {
                        let f: Vec<&str> = line
                            .split('\t')
                            .map(str::trim)
                            .filter(|s| !s.is_empty())
                            .collect();
                        let i = f.join(" ");
                        if !i.is_empty() && !instruments.contains(&i) {
                            instruments.push(i);
                        }
                    }
                    // An unknown line of the survey's head: skipped.
                    Block::Head => {}
                }
            }
        }
        self.finish_trip(&mut members, &mut instruments);
        if self.survey.trips.is_empty() {
            return Err(err(
                self.path,
                0,
                "no \"Survey name:\" in the \"*** Surveys ***\" section",
            ));
        }
        Ok(self.survey)
    }

    /// Puts the team members and instruments gathered so far on the last
    /// trip.
    fn finish_trip(&mut self, members: &mut Vec<String>, instruments: &mut Vec<String>) {
        let Some(trip) = self.survey.trips.last_mut() else {
            return;
        };
        if !members.is_empty() {
            let m = members.join(", ");
            trip.team = if trip.team.is_empty() {
                m
            } else {
                format!("{}: {m}", trip.team)
            };
        }
        if !instruments.is_empty() {
            trip.instruments = instruments.join("; ");
        }
        members.clear();
        instruments.clear();
    }

    fn fix_point(&mut self, station: &str) -> Result<(), SurveyError> {
        // The coordinates line, unless the file goes straight on to the
        // table.
        let coords = match self.lines.get(self.at) {
            Some((_, l)) if l.trim() == "Survey data" => None,
            _ => self.next(),
        };
        if station.is_empty() {
            return Ok(());
        }
        let Some((n, line)) = coords else {
            return Err(err(
                self.path,
                0,
                format!("fix point {station:?}: the file ends before its coordinates"),
            ));
        };
        let f: Vec<&str> = line.split('\t').collect();
        if f.len() < 3 {
            return Err(err(
                self.path,
                n,
                format!(
                    "fix point {station:?}: expected its easting, northing and altitude, tab-separated; found {} field(s)",
                    f.len()
                ),
            ));
        }
        let fixed = FixedPoint {
            station: station.to_string(),
            east_m: number(self.path, n, "fix point easting", f[0])?,
            north_m: number(self.path, n, "fix point northing", f[1])?,
            up_m: number(self.path, n, "fix point altitude", f[2])?,
            path: self.path.to_path_buf(),
            line: n,
        };
        if let Some(trip) = self.survey.trips.last_mut() {
            trip.init_station = fixed.station.clone();
            trip.fixed = Some(fixed);
        }
        Ok(())
    }

    /// The header and rows after `Survey data` (on line `at`).
    fn table(&mut self, at: usize) -> Result<(), SurveyError> {
        let path = self.path;
        let (hn, header) = loop {
            match self.next() {
                Some((_, l)) if l.trim().is_empty() => continue,
                Some(h) => break h,
                None => {
                    return Err(err(path, at, "\"Survey data\" with no table after it"));
                }
            }
        };
        let names: Vec<&str> = header.split('\t').map(str::trim).collect();
        let col = |name: &str| names.iter().position(|c| c.eq_ignore_ascii_case(name));
        let (Some(from), Some(to), Some(length), Some(azimuth), Some(vertical)) = (
            col("From"),
            col("To"),
            col("Length"),
            col("Azimuth"),
            col("Vertical"),
        ) else {
            return Err(err(
                path,
                hn,
                "expected the table header From, To, Length, Azimuth, Vertical, Label, Left, Right, Up, Down, Note (tab-separated)",
            ));
        };
        let label = col("Label");
        let lrud = [col("Left"), col("Right"), col("Up"), col("Down")];
        let note = col("Note");
        let trip = self.survey.trips.len().saturating_sub(1);
        while let Some((n, line)) = self.next() {
            if line.trim().is_empty() {
                break;
            }
            let f: Vec<&str> = line.split('\t').collect();
            let needed = if note == Some(names.len() - 1) {
                names.len() - 1
            } else {
                names.len()
            };
            if f.len() < needed {
                let missing = names.get(f.len()).copied().unwrap_or("");
                return Err(err(
                    path,
                    n,
                    format!(
                        "expected {} tab-separated columns as the header on line {hn} has, found {} (no {missing:?})",
                        names.len(),
                        f.len()
                    ),
                ));
            }
            let text = |k: usize| f.get(k).map(|s| s.trim()).unwrap_or("");
            let to_name = text(to);
            if to_name.is_empty() {
                return Err(err(path, n, "empty To station"));
            }
            let mut shot = SurveyShot {
                from: text(from).to_string(),
                to: Some(to_name.to_string()),
                distance_m: number(path, n, "Length", text(length))?,
                azimuth_deg: number(path, n, "Azimuth", text(azimuth))?,
                inclination_deg: number(path, n, "Vertical", text(vertical))?,
            };
            let folded = check_shot(path, n, &mut shot)?;
            let lrud_m = match lrud {
                [Some(l), Some(r), Some(u), Some(d)] => Some([
                    number(path, n, "Left", text(l))?,
                    number(path, n, "Right", text(r))?,
                    number(path, n, "Up", text(u))?,
                    number(path, n, "Down", text(d))?,
                ]),
                _ => None,
            };
            let details = ShotDetails {
                comment: note
                    .and_then(|k| f.get(k..))
                    .map(|rest| rest.join("\t").trim().to_string())
                    .unwrap_or_default(),
                label: label.map(text).unwrap_or("").to_string(),
                lrud_m,
                ..ShotDetails::default()
            };
            self.survey
                .push(trip, shot, details, Source::new(path, n, line), folded);
        }
        Ok(())
    }
}

/// Polygon's survey date (days since 1899-12-30, with a fraction for the
/// time) as `YYYY.MM.DD`; empty stays empty.
fn day(path: &Path, line: usize, text: &str) -> Result<String, SurveyError> {
    if text.is_empty() {
        return Ok(String::new());
    }
    let d = number(path, line, "survey date", text)?;
    // Years 1 to 9999.
    if !(-693_593.0..2_958_466.0).contains(&d) {
        return Err(err(
            path,
            line,
            format!("survey date {text:?} is out of range (days since 1899-12-30)"),
        ));
    }
    let (y, m, dd) = civil_from_days(d.floor() as i64 - 25_569);
    Ok(format!("{y:04}.{m:02}.{dd:02}"))
}

/// The Gregorian date `days` after 1970-01-01.
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    // Count from 0000-03-01, in 400-year eras of 146 097 days, so that the
    // leap day falls at the end of each year.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delphi_days_are_the_dates_polygon_names_its_surveys_by() {
        let p = Path::new("x.cave");
        // legeny.cave's first survey, "2011.03.03.".
        assert_eq!(day(p, 1, "40605.5698484722").unwrap(), "2011.03.03");
        assert_eq!(day(p, 1, "46032.5").unwrap(), "2026.01.10");
        assert_eq!(day(p, 1, "0").unwrap(), "1899.12.30");
        assert_eq!(day(p, 1, "60").unwrap(), "1900.02.28");
        assert_eq!(day(p, 1, "59").unwrap(), "1900.02.27");
        // 2024 is a leap year.
        assert_eq!(day(p, 1, "45351").unwrap(), "2024.02.29");
        assert_eq!(day(p, 1, "45352").unwrap(), "2024.03.01");
        assert!(day(p, 7, "1e300").unwrap_err().to_string().contains(":7:"));
        assert!(day(p, 7, "x").is_err());
    }

    #[test]
    fn cp1250_table_decodes_the_hungarian_letters() {
        assert_eq!(
            decode_cp1250(
                b"\xe1\xe9\xed\xf3\xf6\xf5\xfa\xfc\xfb \xc1\xc9\xcd\xd3\xd6\xd5\xda\xdc\xdb"
            ),
            "áéíóöőúüű ÁÉÍÓÖŐÚÜŰ"
        );
        assert_eq!(decode_cp1250(b"\x80\x8a\x9a\xa3\xb3"), "€ŠšŁł");
        assert_eq!(decode_cp1250(b"plain"), "plain");
    }
}
