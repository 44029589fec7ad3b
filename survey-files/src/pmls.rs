//! PMLS input: `main.csv` and, beside it, one `<id>.csv` of shots per
//! trip, in PMLS's own 7-field layout or in the layouts of TopoDroid's
//! `shots` table that PMLS is given.
//!
//! `main.csv`: a header line (its first field `id`), then one trip a line,
//! `|`-separated: `id|name|day|team|comment|declination|init_station`. The
//! trip's shots are in `<id>.csv` beside it. PMLS itself needs only the id
//! and reads the declination when there are 6 fields or more, so rows with
//! fewer fields read with the rest empty (declination 0), and fields after
//! the seventh (a `SELECT * FROM surveys` of TopoDroid's database has up to
//! twelve) are ignored. `init_station`, when set, is the station at the
//! origin.
//!
//! No PMLS file gives coordinates: `init_station` is a station's name,
//! not a position (and pmls4matlab ignores it, placing station `0` at its
//! origin), and the trip files hold readings only; so a PMLS survey has no
//! fixed point to read (its [`Survey::fixed`](crate::Survey::fixed) is
//! empty and no trip's [`SurveyTrip::fixed`](crate::SurveyTrip::fixed) is set).
//! PocketTopo's `FIX` section ([`crate::pockettopo`]) and Polygon's
//! `Fix point:` ([`crate::polygon`]) are the fixed points the readers find.
//!
//! `<id>.csv` has no header. Each line has 7 or more `|`-separated fields;
//! as in PMLS (pmls4matlab's `getrays.m`), fields 3–7 are from, to
//! (empty for a splay), distance in metres, azimuth and inclination in
//! degrees, and nothing else is needed. Field 1 is the survey id (PMLS
//! does not compare it with the file's name, and neither does this
//! reader) and field 2 the shot id, kept as [`ShotDetails::shot_id`]. The
//! files PMLS gets are mostly `SELECT * FROM shots` of TopoDroid's SQLite database,
//! whose columns after those seven changed as TopoDroid grew. Lines end
//! in LF or CRLF, empty lines are skipped, and a line whose from station
//! is empty is an error, as in PMLS (TopoDroid's shots not yet named have
//! one). A UTF-8 byte order mark at the start of a file is skipped. The
//! layouts accepted, by field count (sources: TopoDroid's `DataHelper.java`, the
//! `create table shots` statement and the `ALTER TABLE shots` upgrades, in
//! the TopoDroid repository and the old branches kept in the TopoLinux
//! repository; the 15- and 16-field files in pmls4matlab's `testdata/legeny`,
//! the 17-field ones in `testdata/speizi`):
//!
//! | fields | columns after `surveyId\|id\|from\|to\|distance\|bearing\|clino` | where it comes from |
//! |---|---|---|
//! | 7 | none | PMLS's documented minimum |
//! | 12 | `roll\|extend\|flag\|status\|comment` | TopoDroid 0.7 and 1.0 (database versions 1 to 7) |
//! | 13 | `roll\|extend\|flag\|leg\|status\|comment` | TopoDroid 1.1 and 1.2 (versions 9 to 11) |
//! | 15 | `roll\|acceleration\|magnetic\|dip\|extend\|flag\|leg\|status` | the 16-field layout with its last (comment) column missing, as in pmls4matlab's test data |
//! | 16 | `roll\|acceleration\|magnetic\|dip\|extend\|flag\|leg\|status\|comment` | TopoDroid 2.1 to 2.3 (versions 13 to 21) |
//! | 17 | `roll\|acceleration\|magnetic\|dip\|extend\|flag\|leg\|status\|comment\|type` | TopoDroid 2.4 on (version 22 on: `type` was added by the upgrade from 21) |
//! | 18 or more | the 17 above, then newer columns (`millis`, `color`, `stretch`, `address`, raw G and M, …; 30 fields today) | newer TopoDroid, which adds columns at the end; the extra fields stay in the raw line only |
//! | 8–11, 14 | field 8 is `roll` in every TopoDroid layout; the others cannot be told apart and stay in the raw line | |
//!
//! The TopoDroid columns are read leniently, as PMLS ignores them: an
//! empty or non-numeric value is `None` (the raw line still holds it). A
//! comment holding a `|` shifts the fields after it; nothing can tell that
//! apart from another layout. TopoDroid's `status` 1 means deleted: such a
//! shot is read with [`ShotDetails::deleted`] set, and stays in the list
//! (the importer stores it deleted, reversibly). The simulated device plays
//! deleted shots too: the device took them; TopoDroid deleted them
//! afterwards.
//!
//! `main.csv` keys its trips by id, as PMLS does: two trips may have the
//! same name (TopoDroid names every trip of a survey alike), and are read
//! as two trips; giving them distinct names in a cave is the importer's
//! business. An id listed twice is an error (which `<id>.csv` is whose
//! cannot be told), and so is a `main.csv` that lists no trip. An empty
//! `<id>.csv` is a trip with no shots, as PMLS takes it.

use std::path::Path;

use crate::check::check_shot;
use crate::error::{SurveyError, err};
use crate::lines::{number, numbered, read, utf8};
use crate::survey::{ShotDetails, Source, Survey, SurveyShot, SurveyTrip};

/// Reads PMLS input: `main.csv` and, beside it, the `<id>.csv` of each of
/// its trips, in the layouts this module's docs list.
pub fn read_pmls(main_csv: &Path) -> Result<Survey, SurveyError> {
    let text = read(main_csv)?;
    let dir = main_csv.parent().unwrap_or(Path::new("."));
    let trips = parse_main_csv(main_csv, &text)?;
    if trips.is_empty() {
        return Err(err(
            main_csv,
            0,
            "lists no trips (a header and no trip line): nothing to read",
        ));
    }
    let mut survey = Survey::default();
    for (trip, n) in trips {
        let path = dir.join(format!("{}.csv", trip.id));
        let text = match std::fs::read(&path) {
            Ok(b) => utf8(&path, b)?,
            Err(e) => {
                return Err(err(
                    main_csv,
                    n,
                    format!(
                        "trip {:?}: cannot read its shots file {}: {e}",
                        trip.id,
                        path.display()
                    ),
                ));
            }
        };
        let t = survey.trips.len();
        survey.trips.push(trip);
        parse_trip_lines(&path, &text, t, &mut survey)?;
    }
    Ok(survey)
}

/// Reads the text of a PMLS `main.csv`: its trips, each with the 1-based
/// line it is on. `path` is only for error messages.
pub fn parse_main_csv(path: &Path, text: &str) -> Result<Vec<(SurveyTrip, usize)>, SurveyError> {
    let mut trips: Vec<(SurveyTrip, usize)> = Vec::new();
    let mut header_seen = false;
    for (n, line) in numbered(text) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split('|').collect();
        if !header_seen {
            if f.first().map(|s| s.trim()) != Some("id") {
                return Err(err(
                    path,
                    n,
                    "expected the header id|name|day|team|comment|declination|init_station",
                ));
            }
            header_seen = true;
            continue;
        }
        let field = |k: usize| f.get(k).map(|s| s.to_string()).unwrap_or_default();
        let id = field(0);
        if id.trim().is_empty() {
            return Err(err(path, n, "empty trip id (field 1)"));
        }
        if id.contains(['/', '\\']) || id == "." || id == ".." {
            return Err(err(
                path,
                n,
                format!("trip id {id:?} is not a file name (field 1)"),
            ));
        }
        let declination_deg = match f.get(5).map(|s| s.trim()) {
            None | Some("") => 0.0,
            Some(d) => pmls_number(path, n, "declination", 6, d)?,
        };
        if let Some((_, first)) = trips.iter().find(|(t, _)| t.id == id) {
            return Err(err(
                path,
                n,
                format!(
                    "trip id {id:?} is listed twice (lines {first} and {n}): which trip its {id}.csv is cannot be told (field 1)"
                ),
            ));
        }
        let mut trip = SurveyTrip::new(id, field(1));
        trip.day = field(2);
        trip.team = field(3);
        trip.comment = field(4);
        trip.declination_deg = declination_deg;
        trip.init_station = field(6).trim().to_string();
        trips.push((trip, n));
    }
    if !header_seen {
        return Err(err(path, 0, "empty file: no header"));
    }
    Ok(trips)
}

/// Reads the text of one PMLS trip file (`<id>.csv`) as a one-trip survey
/// whose trip id and name are the file's stem. `path` names the file in
/// errors and sources; nothing is read from it.
pub fn parse_pmls_trip(path: &Path, text: &str) -> Result<Survey, SurveyError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut survey = Survey::default();
    survey.trips.push(SurveyTrip::new(stem.clone(), stem));
    parse_trip_lines(path, text, 0, &mut survey)?;
    Ok(survey)
}

/// A TopoDroid column read leniently: `None` when empty or not a number.
fn loose_f64(f: &[&str], k: usize) -> Option<f64> {
    f.get(k)
        .and_then(|s| s.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite())
}

fn loose_i64(f: &[&str], k: usize) -> Option<i64> {
    let s = f.get(k)?.trim();
    s.parse::<i64>().ok().or_else(|| {
        let v = s.parse::<f64>().ok()?;
        (v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15).then_some(v as i64)
    })
}

/// The TopoDroid columns of a line of `f.len()` fields (this module's
/// docs list the layouts).
fn topodroid_columns(f: &[&str]) -> ShotDetails {
    let mut d = ShotDetails {
        fields: f.len(),
        shot_id: f.get(1).map(|s| s.to_string()),
        roll_deg: loose_f64(f, 7),
        ..ShotDetails::default()
    };
    // Positions (0-based) of extend, flag, leg, status, comment, type.
    let (extend, flag, leg, status, comment, shot_type) = match f.len() {
        12 => (Some(8), Some(9), None, Some(10), Some(11), None),
        13 => (Some(8), Some(9), Some(10), Some(11), Some(12), None),
        15.. => (Some(11), Some(12), Some(13), Some(14), Some(15), Some(16)),
        _ => (None, None, None, None, None, None),
    };
    if f.len() >= 15 {
        d.acceleration = loose_f64(f, 8);
        d.magnetic = loose_f64(f, 9);
        d.dip_deg = loose_f64(f, 10);
    }
    d.extend = extend.and_then(|k| loose_i64(f, k));
    d.flag = flag.and_then(|k| loose_i64(f, k));
    d.leg = leg.and_then(|k| loose_i64(f, k));
    d.status = status.and_then(|k| loose_i64(f, k));
    d.comment = comment
        .and_then(|k| f.get(k))
        .map(|s| s.to_string())
        .unwrap_or_default();
    d.shot_type = shot_type.and_then(|k| loose_i64(f, k));
    d.deleted = d.status == Some(1);
    d
}

fn parse_trip_lines(
    path: &Path,
    text: &str,
    trip: usize,
    survey: &mut Survey,
) -> Result<(), SurveyError> {
    for (n, line) in numbered(text) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split('|').collect();
        if f.len() < 7 {
            return Err(err(
                path,
                n,
                format!(
                    "expected at least 7 |-separated fields (surveyId|shotId|from|to|distance|azimuth|inclination), found {}",
                    f.len()
                ),
            ));
        }
        let details = topodroid_columns(&f);
        let to = (!f[3].is_empty()).then(|| f[3].to_string());
        let mut shot = SurveyShot {
            from: f[2].to_string(),
            to,
            distance_m: pmls_number(path, n, "distance", 5, f[4])?,
            azimuth_deg: pmls_number(path, n, "azimuth", 6, f[5])?,
            inclination_deg: pmls_number(path, n, "inclination", 7, f[6])?,
        };
        let folded = check_shot(path, n, &mut shot)?;
        survey.push(trip, shot, details, Source::new(path, n, line), folded);
    }
    Ok(())
}

/// A PMLS field that must be a number: the message names the field's
/// position too.
fn pmls_number(
    path: &Path,
    line: usize,
    name: &str,
    k: usize,
    text: &str,
) -> Result<f64, SurveyError> {
    number(path, line, name, text).map_err(|e| SurveyError {
        message: format!("{} (field {k})", e.message),
        ..e
    })
}
