//! Survey files turned into the shots a device would have sent, with what
//! each file says about its trips and shots beyond the reading: PMLS input
//! (`main.csv` plus one `<id>.csv` per trip), TopoDroid's CSV export,
//! PocketTopo's text export and, in [`crate::polygon`], Polygon `.cave`
//! centrelines.
//!
//! One scenario shot per row, in file order: legs appear as the shots the
//! surveyor took, exactly as the table holds them. Values are the readings
//! as taken; a trip's declination is kept on the trip and applied only when
//! positions are computed, never here. Errors name the file, the line and
//! what is wrong.
//!
//! What this module does not do: it stores nothing, joins nothing across
//! trips (station names are returned as written; a later trip that shoots
//! from `4` means station `4` of the survey, which is the importer's to
//! resolve) and computes no coordinates.
//!
//! # What a reader returns
//!
//! A [`Survey`]: its [`Trip`]s, and three lists in step, one entry per shot:
//! [`Survey::shots`] (the reading, with the index of its trip),
//! [`Survey::details`] (what the file says besides the reading:
//! [`ShotDetails`]) and [`Survey::sources`] (file, line, the line's text).
//! [`Survey::records`] walks the three together. A shot is a leg when its
//! `to` is set, a splay when it is not ([`ScenarioShot::is_leg`]).
//!
//! # PMLS input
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
//! fixed point to read (its [`Survey::fixed`] is empty and no trip's
//! [`Trip::fixed`] is set). PocketTopo's `FIX` section and Polygon's
//! `Fix point:` are the fixed points the readers find.
//!
//! `<id>.csv` has no header. Each line has 7 or more `|`-separated fields;
//! as in PMLS (pmls4matlab's `getrays.m`), fields 3–7 are from, to
//! (empty for a splay), distance in metres, azimuth and inclination in
//! degrees, and nothing else is needed. Field 1 is the survey id (PMLS
//! does not compare it with the file's name, and neither does this
//! reader) and field 2 the shot id, kept as [`ShotDetails::shot_id`]. The files PMLS
//! gets are mostly `SELECT * FROM shots` of TopoDroid's SQLite database,
//! whose columns after those seven changed as TopoDroid grew. Lines end
//! in LF or CRLF, empty lines are skipped, and a line whose from station
//! is empty is an error, as in PMLS (TopoDroid's shots not yet named have
//! one). A UTF-8 byte order mark at the start of a file is skipped. The layouts
//! accepted, by field count (sources: TopoDroid's `DataHelper.java`, the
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
//!
//! # TopoDroid CSV and PocketTopo text
//!
//! See [`read_topodroid_csv`] and [`read_pockettopo_txt`]. A TopoDroid CSV
//! with no shot row (an empty file, or its `#` header lines alone) is an
//! error: the file is one trip, and there is none in it.
//!
//! # What refuses a row, and inclinations beyond ±90°
//!
//! Every reader refuses a row whose reading is not a reading: a field that
//! is not a finite number (`nan` and `inf` included), a negative distance
//! or one beyond what a DistoX sends (1310.71 m), an empty from station.
//! Such an error names the file and line, and the whole file is refused.
//!
//! An inclination beyond ±90° is not refused. A real survey has a few (a
//! TopoDroid file with −179.69°), and PMLS takes each as the direction
//! its angles describe (it turns the angles into a vector with sines and
//! cosines). So do these readers, in every format (PMLS, TopoDroid CSV,
//! PocketTopo text, Polygon): the inclination is taken round the circle
//! into ±90° and the azimuth turned by 180° when it passes the vertical
//! (95° at azimuth 10° is read as 85° at 190°, −179.69° at 10° as −0.31°
//! at 190°, −90.0001° at 10° as −89.9999° at 190°), the same unit
//! vector. This is stored as the reading rather than the row flagged
//! suspect because it is not suspect: it is a direction, and what every
//! consumer of a reading (station coordinates, turtles, the simulated
//! device's packets, Survex and Therion exports that take only ±90°)
//! needs is that direction within range. Nothing of the row is lost: the
//! line's text stays in [`Survey::sources`] (the importer keeps it as the
//! shot's raw record), and each folded row is listed in
//! [`Survey::folded`] with its file, line and the angles as written, for
//! the importer to say.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::scenario::ScenarioShot;

/// A station whose coordinates the file gives.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedPoint {
    /// The station.
    pub station: String,
    /// Easting in metres, as written.
    pub east_m: f64,
    /// Northing in metres, as written.
    pub north_m: f64,
    /// Altitude in metres, as written.
    pub up_m: f64,
    /// The file the coordinates are in.
    pub path: PathBuf,
    /// The 1-based line of the coordinates, in that file.
    pub line: usize,
}

/// A trip as its file describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Trip {
    /// The trip id: PMLS's `<id>` (the `<id>.csv` file), the 1-based
    /// position of the trip in a Polygon, PocketTopo or TopoDroid file.
    pub id: String,
    /// Its name.
    pub name: String,
    /// Date as written (PMLS, TopoDroid, PocketTopo) or as `YYYY.MM.DD`
    /// (Polygon, whose files hold a day count).
    pub day: String,
    /// Team as written (Polygon: the club, then the members with their
    /// roles in parentheses).
    pub team: String,
    /// The trip's comment as written, else empty.
    pub comment: String,
    /// Magnetic declination in degrees (not applied to the shots).
    pub declination_deg: f64,
    /// PMLS: the station at the origin, when set. Polygon: the fixed
    /// point's station, when there is one. TopoDroid CSV and PocketTopo:
    /// the first station shot from.
    pub init_station: String,
    /// A station of the trip with known coordinates (Polygon's `Fix
    /// point:`), when the file gives one.
    pub fixed: Option<FixedPoint>,
    /// Instruments as the file lists them (Polygon), else empty.
    pub instruments: String,
}

impl Trip {
    pub(crate) fn new(id: impl Into<String>, name: impl Into<String>) -> Trip {
        Trip {
            id: id.into(),
            name: name.into(),
            day: String::new(),
            team: String::new(),
            comment: String::new(),
            declination_deg: 0.0,
            init_station: String::new(),
            fixed: None,
            instruments: String::new(),
        }
    }
}

/// What a file says about a shot besides its reading.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ShotDetails {
    /// How many `|`-separated fields the PMLS line had (0 for other
    /// formats): tells which layout the fields below were read in.
    pub fields: usize,
    /// The file's own id for the shot (PMLS field 2), as written.
    pub shot_id: Option<String>,
    /// Roll in degrees, when the file gives it (it is also the scenario
    /// shot's `roll_deg`, which is 0 when unknown).
    pub roll_deg: Option<f64>,
    /// TopoDroid's `acceleration` (the G magnitude, device units).
    pub acceleration: Option<f64>,
    /// TopoDroid's `magnetic` (the M magnitude, device units).
    pub magnetic: Option<f64>,
    /// Magnetic dip in degrees.
    pub dip_deg: Option<f64>,
    /// TopoDroid's `extend` (-1 left, 0 vertical, 1 right, 2 ignore, …).
    pub extend: Option<i64>,
    /// TopoDroid's `flag` (0 none, 1 surface, 2 duplicate, …).
    pub flag: Option<i64>,
    /// TopoDroid's `leg` (the block type: 0 normal, 1 extra leg shot, …).
    pub leg: Option<i64>,
    /// TopoDroid's `status` (0 normal, 1 deleted, 2 overshoot, 3 check,
    /// 4 blunder).
    pub status: Option<i64>,
    /// TopoDroid's `type` (0 DistoX, 1 manual, -1 DistoX backshot).
    pub shot_type: Option<i64>,
    /// The shot's comment (TopoDroid's `comment`, Polygon's `Note`), else
    /// empty.
    pub comment: String,
    /// Polygon's `Label` column, else empty.
    pub label: String,
    /// Polygon's `Left Right Up Down` at the leg's end, in metres.
    pub lrud_m: Option<[f64; 4]>,
    /// Deleted in the source (TopoDroid status 1). The shot is still in
    /// the survey: the importer stores it deleted.
    pub deleted: bool,
}

/// Where a shot came from.
pub type Source = (PathBuf, usize, String);

/// A survey read from a file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Survey {
    /// Trips (one for a TopoDroid CSV).
    pub trips: Vec<Trip>,
    /// Every shot, in file order, with the trip index it belongs to. Shots
    /// deleted in the source are here too ([`ShotDetails::deleted`]).
    pub shots: Vec<(usize, ScenarioShot)>,
    /// For each shot, what the file says besides the reading.
    pub details: Vec<ShotDetails>,
    /// For each shot, where it came from: file, 1-based line, the line's
    /// text (decoded to UTF-8, without its line end).
    pub sources: Vec<Source>,
    /// The shots whose inclination was written beyond ±90° and which
    /// were read as the direction they describe (see the module docs),
    /// in file order.
    pub folded: Vec<Folded>,
    /// Stations whose coordinates the file gives for the whole survey,
    /// not for one trip (PocketTopo's `FIX` section), in file order; a
    /// Polygon survey's fixed point is its trip's [`Trip::fixed`].
    pub fixed: Vec<FixedPoint>,
}

impl Survey {
    /// Every fixed point the file gives: the survey's, then each trip's,
    /// in file order.
    pub fn fixed_points(&self) -> impl Iterator<Item = &FixedPoint> + '_ {
        self.fixed
            .iter()
            .chain(self.trips.iter().filter_map(|t| t.fixed.as_ref()))
    }
}

/// A row whose inclination is beyond ±90°, read as the direction it
/// describes: the shot holds the folded reading, this the one written.
#[derive(Debug, Clone, PartialEq)]
pub struct Folded {
    /// Index of the shot in [`Survey::shots`].
    pub shot: usize,
    /// The file.
    pub path: PathBuf,
    /// Its 1-based line.
    pub line: usize,
    /// The azimuth as written, in degrees.
    pub azimuth_written_deg: f64,
    /// The inclination as written, in degrees.
    pub inclination_written_deg: f64,
    /// The azimuth read (the written one turned by 180°, in [0°, 360°)).
    pub azimuth_deg: f64,
    /// The inclination read, within ±90°.
    pub inclination_deg: f64,
}

impl fmt::Display for Folded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}: inclination {}° is beyond ±90°: read as the direction it describes, inclination {}° at azimuth {}° (written {}°)",
            self.path.display(),
            self.line,
            self.inclination_written_deg,
            self.inclination_deg,
            self.azimuth_deg,
            self.azimuth_written_deg
        )
    }
}

/// The reading `(azimuth, inclination)` of the direction an inclination
/// beyond ±90° describes: the inclination taken round the circle into
/// ±90° and the azimuth turned by 180° when it passes the vertical
/// (95° at 10° is 85° at 190°; −179.69° at 10° is −0.31° at 190°).
/// `None` when the inclination is within ±90° already. Both finite.
///
/// The folded angles are rounded to 10⁻⁹°, so that −179.69° reads as
/// −0.31°, as a surveyor would fold it, and not as the
/// −0.31000000000000227° of binary arithmetic (10⁻⁹° is a million times
/// finer than any instrument reads).
fn fold_direction(azimuth_deg: f64, inclination_deg: f64) -> Option<(f64, f64)> {
    if (-90.0..=90.0).contains(&inclination_deg) {
        return None;
    }
    let tidy = |v: f64| {
        let r = (v * 1e9).round() / 1e9;
        if r == 0.0 { 0.0 } else { r }
    };
    // Into [-180°, 180°): the same direction.
    let r = (inclination_deg + 180.0).rem_euclid(360.0) - 180.0;
    if (-90.0..=90.0).contains(&r) {
        // A whole number of turns away (450° is 90°): the azimuth stays.
        return Some((azimuth_deg, tidy(r)));
    }
    let inclination = if r > 90.0 { 180.0 - r } else { -180.0 - r };
    let azimuth = (azimuth_deg + 180.0).rem_euclid(360.0);
    Some((tidy(azimuth), tidy(inclination)))
}

/// One shot of a survey with everything known about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotRecord<'a> {
    /// Index of its trip in [`Survey::trips`].
    pub trip_index: usize,
    /// Its trip.
    pub trip: &'a Trip,
    /// The reading.
    pub shot: &'a ScenarioShot,
    /// The rest.
    pub details: &'a ShotDetails,
    /// File, 1-based line, text.
    pub source: &'a Source,
}

impl Survey {
    /// The shots alone, in order, deleted ones included (a device took
    /// them).
    pub fn scenario(&self) -> Vec<ScenarioShot> {
        self.shots.iter().map(|(_, s)| s.clone()).collect()
    }

    /// Every shot with its trip, details and source, in order.
    pub fn records(&self) -> impl Iterator<Item = ShotRecord<'_>> + '_ {
        self.shots
            .iter()
            .zip(&self.details)
            .zip(&self.sources)
            .filter_map(|(((t, shot), details), source)| {
                Some(ShotRecord {
                    trip_index: *t,
                    trip: self.trips.get(*t)?,
                    shot,
                    details,
                    source,
                })
            })
    }

    /// Appends another survey's trips and shots after these (for example
    /// PMLS hedgehogs after the Polygon centreline they hang off), so the
    /// result reads as one survey; trip indices of `other` are shifted.
    pub fn extend(&mut self, other: Survey) {
        let base = self.trips.len();
        let shots = self.shots.len();
        self.trips.extend(other.trips);
        self.folded.extend(other.folded.into_iter().map(|f| Folded {
            shot: f.shot + shots,
            ..f
        }));
        self.shots
            .extend(other.shots.into_iter().map(|(t, s)| (t + base, s)));
        self.details.extend(other.details);
        self.sources.extend(other.sources);
        self.fixed.extend(other.fixed);
    }

    /// Adds a shot that [`check_shot`] passed; `folded` is what it
    /// returned (the reading as written, when the shot was folded).
    pub(crate) fn push(
        &mut self,
        trip: usize,
        shot: ScenarioShot,
        details: ShotDetails,
        source: Source,
        folded: Option<(f64, f64)>,
    ) {
        if let Some((azimuth_written_deg, inclination_written_deg)) = folded {
            self.folded.push(Folded {
                shot: self.shots.len(),
                path: source.0.clone(),
                line: source.1,
                azimuth_written_deg,
                inclination_written_deg,
                azimuth_deg: shot.azimuth_deg,
                inclination_deg: shot.inclination_deg,
            });
        }
        self.shots.push((trip, shot));
        self.details.push(details);
        self.sources.push(source);
    }
}

/// A survey file that could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SurveyError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, 0 when the whole file is at fault.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SurveyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.path.display(), self.message)
        } else {
            write!(f, "{}:{}: {}", self.path.display(), self.line, self.message)
        }
    }
}

pub(crate) fn err(path: &Path, line: usize, message: impl Into<String>) -> SurveyError {
    SurveyError {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, SurveyError> {
    std::fs::read(path).map_err(|e| err(path, 0, format!("cannot read: {e}")))
}

/// UTF-8 text, without a leading byte order mark (as Windows editors
/// write one).
fn utf8(path: &Path, mut bytes: Vec<u8>) -> Result<String, SurveyError> {
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| {
        let text = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = text.iter().filter(|b| **b == b'\n').count() + 1;
        err(path, line, "not valid UTF-8")
    })
}

fn read(path: &Path) -> Result<String, SurveyError> {
    utf8(path, read_bytes(path)?)
}

pub(crate) fn number(
    path: &Path,
    line: usize,
    field: &str,
    text: &str,
) -> Result<f64, SurveyError> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| err(path, line, format!("{field} {text:?} is not a number")))?;
    if !v.is_finite() {
        return Err(err(path, line, format!("{field} {text:?} is not finite")));
    }
    Ok(v)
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

/// Checks a shot's reading: a negative distance, one beyond what a DistoX
/// sends, or an empty from station is an error. An inclination beyond ±90°
/// is folded into the direction it describes ([`fold_direction`]): the shot
/// is changed, and the reading as written, `(azimuth, inclination)`, is
/// returned for [`Survey::folded`].
pub(crate) fn check_shot(
    path: &Path,
    line: usize,
    s: &mut ScenarioShot,
) -> Result<Option<(f64, f64)>, SurveyError> {
    if s.distance_m < 0.0 {
        return Err(err(
            path,
            line,
            format!("negative distance {}", s.distance_m),
        ));
    }
    if s.distance_m > 1310.71 {
        return Err(err(
            path,
            line,
            format!(
                "distance {} m is beyond what a DistoX can send",
                s.distance_m
            ),
        ));
    }
    if s.from.is_empty() {
        return Err(err(path, line, "empty from station"));
    }
    let written = (s.azimuth_deg, s.inclination_deg);
    Ok(
        fold_direction(s.azimuth_deg, s.inclination_deg).map(|(azimuth, inclination)| {
            s.azimuth_deg = azimuth;
            s.inclination_deg = inclination;
            written
        }),
    )
}

/// Reads any supported survey file: a Polygon `.cave` (by its extension or
/// its first line), a PMLS `main.csv` (or a `|`-separated table whose
/// header starts `id|`), a PocketTopo text export, or a TopoDroid CSV
/// export. `hedgehog sim --survey` plays what this reads.
pub fn read_survey(path: &Path) -> Result<Survey, SurveyError> {
    let bytes = read_bytes(path)?;
    if crate::polygon::looks_like_polygon(path, &bytes) {
        return crate::polygon::parse_polygon(path, &bytes);
    }
    let text = utf8(path, bytes)?;
    let first = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .unwrap_or("");
    if first.starts_with("id|") || path.file_name().is_some_and(|n| n == "main.csv") {
        read_pmls(path)
    } else if matches!(first.trim(), "FIX" | "TRIP" | "DATA") {
        read_pockettopo_txt(path)
    } else {
        read_topodroid_csv(path)
    }
}

/// Reads a PocketTopo text export: `FIX`, `TRIP` (with `DATE` and
/// `DECLINATION`) and `DATA` sections; data lines are tab-separated
/// `from to azimuth inclination distance extend`, an empty `to` for a splay.
/// Each `TRIP` starts a new trip. The drawing sections after the data
/// (`PLAN`, `ELEVATION` and what they hold) are skipped.
///
/// `FIX` lines are tab-separated `station east north altitude` (metres;
/// `503.0⇥600123.000⇥200456.000⇥777.770`, ⇥ a tab, in PocketTopo's own
/// `Demo.txt`, which its Therion export writes as `fix 503.0 600123.000
/// 200456.000 777.770`): each is a [`FixedPoint`] of the survey
/// ([`Survey::fixed`]). Fields after the fourth are not read. A `FIX`
/// line with fewer than four fields, an empty station or a coordinate
/// that is not a finite number is an error naming the line; a station
/// fixed twice in one file at different coordinates is an error naming
/// both lines (the same coordinates twice are one fix).
pub fn read_pockettopo_txt(path: &Path) -> Result<Survey, SurveyError> {
    let text = read(path)?;
    parse_pockettopo_txt(path, &text)
}

/// [`read_pockettopo_txt`] on text already read (`path` names it in errors
/// and gives the trip's default name).
pub fn parse_pockettopo_txt(path: &Path, text: &str) -> Result<Survey, SurveyError> {
    let mut survey = Survey::default();
    let mut section = "";
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim_end_matches('\r');
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        match t {
            "FIX" => {
                section = "fix";
                continue;
            }
            "DATA" => {
                section = "data";
                continue;
            }
            "PLAN" | "ELEVATION" => {
                section = "drawing";
                continue;
            }
            "TRIP" => {
                section = "trip";
                let k = survey.trips.len() + 1;
                let name = if k == 1 {
                    stem.clone()
                } else {
                    format!("{stem} {k}")
                };
                survey.trips.push(Trip::new(k.to_string(), name));
                continue;
            }
            _ => {}
        }
        match section {
            "fix" => {
                let f: Vec<&str> = line.split('\t').collect();
                if f.len() < 4 {
                    return Err(err(
                        path,
                        n,
                        format!(
                            "FIX line: expected station, east, north and altitude, tab-separated; found {} field(s)",
                            f.len()
                        ),
                    ));
                }
                let station = f[0].trim();
                if station.is_empty() {
                    return Err(err(path, n, "FIX line: no station name"));
                }
                let fixed = FixedPoint {
                    station: station.to_string(),
                    east_m: number(path, n, "FIX east", f[1])?,
                    north_m: number(path, n, "FIX north", f[2])?,
                    up_m: number(path, n, "FIX altitude", f[3])?,
                    path: path.to_path_buf(),
                    line: n,
                };
                if let Some(old) = survey.fixed.iter().find(|o| o.station == fixed.station) {
                    if (old.east_m, old.north_m, old.up_m)
                        != (fixed.east_m, fixed.north_m, fixed.up_m)
                    {
                        return Err(err(
                            path,
                            n,
                            format!(
                                "FIX line: station {station:?} is fixed at {} {} {} on line {} and at {} {} {} here",
                                old.east_m,
                                old.north_m,
                                old.up_m,
                                old.line,
                                fixed.east_m,
                                fixed.north_m,
                                fixed.up_m
                            ),
                        ));
                    }
                    continue;
                }
                survey.fixed.push(fixed);
            }
            "trip" => {
                let Some(trip) = survey.trips.last_mut() else {
                    continue;
                };
                if let Some(d) = t.strip_prefix("DATE") {
                    trip.day = d.trim().to_string();
                } else if let Some(d) = t.strip_prefix("DECLINATION") {
                    trip.declination_deg = number(path, n, "declination", d)?;
                }
            }
            "data" => {
                if survey.trips.is_empty() {
                    return Err(err(path, n, "data before any TRIP section"));
                }
                let f: Vec<&str> = line.split('\t').collect();
                if f.len() < 5 {
                    return Err(err(
                        path,
                        n,
                        format!(
                            "expected at least 5 tab-separated fields, found {}",
                            f.len()
                        ),
                    ));
                }
                let to = f[1].trim();
                let mut shot = ScenarioShot {
                    from: f[0].trim().to_string(),
                    to: (!to.is_empty()).then(|| to.to_string()),
                    azimuth_deg: number(path, n, "azimuth", f[2])?,
                    inclination_deg: number(path, n, "inclination", f[3])?,
                    distance_m: number(path, n, "distance", f[4])?,
                    roll_deg: 0.0,
                    backsight: false,
                };
                let folded = check_shot(path, n, &mut shot)?;
                let k = survey.trips.len() - 1;
                if survey.trips[k].init_station.is_empty() {
                    survey.trips[k].init_station = shot.from.clone();
                }
                survey.push(
                    k,
                    shot,
                    ShotDetails::default(),
                    (path.to_path_buf(), n, line.to_string()),
                    folded,
                );
            }
            _ => {}
        }
    }
    if survey.trips.is_empty() {
        return Err(err(
            path,
            0,
            "no TRIP section: not a PocketTopo text export",
        ));
    }
    Ok(survey)
}

/// Reads PMLS input: `main.csv` and, beside it, the `<id>.csv` of each of
/// its trips, in the layouts the module docs list.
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
pub fn parse_main_csv(path: &Path, text: &str) -> Result<Vec<(Trip, usize)>, SurveyError> {
    let mut trips: Vec<(Trip, usize)> = Vec::new();
    let mut header_seen = false;
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim_end_matches('\r');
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
        let mut trip = Trip::new(id, field(1));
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
    survey.trips.push(Trip::new(stem.clone(), stem));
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

/// The TopoDroid columns of a line of `f.len()` fields (see the module
/// docs for the layouts).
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
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim_end_matches('\r');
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
        let mut shot = ScenarioShot {
            from: f[2].to_string(),
            to,
            distance_m: pmls_number(path, n, "distance", 5, f[4])?,
            azimuth_deg: pmls_number(path, n, "azimuth", 6, f[5])?,
            inclination_deg: pmls_number(path, n, "inclination", 7, f[6])?,
            roll_deg: details.roll_deg.unwrap_or(0.0),
            backsight: false,
        };
        let folded = check_shot(path, n, &mut shot)?;
        survey.push(
            trip,
            shot,
            details,
            (path.to_path_buf(), n, line.to_string()),
            folded,
        );
    }
    Ok(())
}

fn station(name: &str) -> String {
    match name.split_once('@') {
        Some((s, _)) => s.to_string(),
        None => name.to_string(),
    }
}

/// Reads a TopoDroid CSV export (`from, to, tape, compass, clino, ...`;
/// `-` as `to` marks a splay; `#` lines are headers).
pub fn read_topodroid_csv(path: &Path) -> Result<Survey, SurveyError> {
    let text = read(path)?;
    parse_topodroid_csv(path, &text)
}

/// [`read_topodroid_csv`] on text already read (`path` names it in errors
/// and gives the trip's name when the header has none).
pub fn parse_topodroid_csv(path: &Path, text: &str) -> Result<Survey, SurveyError> {
    let mut trip = Trip::new(
        "1",
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    let mut survey = Survey::default();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim_end_matches('\r');
        if let Some(h) = line.strip_prefix('#') {
            let h = h.trim();
            if let Some(v) = h.strip_prefix("name:") {
                trip.name = v.trim().to_string();
            } else if let Some(v) = h.strip_prefix("date:") {
                trip.day = v.trim().to_string();
            } else if let Some(v) = h.strip_prefix("team:") {
                trip.team = v.trim().to_string();
            } else if let Some(v) = h.strip_prefix("declination:") {
                // TopoDroid writes `undefined` when none was set (read as
                // 0); anything else must be a finite number, not nan/inf.
                let v = v.trim();
                if !v.is_empty() && v != "undefined" {
                    trip.declination_deg = number(path, n, "declination", v)?;
                }
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 {
            return Err(err(
                path,
                n,
                format!(
                    "expected at least 5 comma-separated fields, found {}",
                    f.len()
                ),
            ));
        }
        let to = station(f[1].trim());
        let mut shot = ScenarioShot {
            from: station(f[0].trim()),
            to: (!to.is_empty() && to != "-").then_some(to),
            distance_m: number(path, n, "tape", f[2])?,
            azimuth_deg: number(path, n, "compass", f[3])?,
            inclination_deg: number(path, n, "clino", f[4])?,
            roll_deg: 0.0,
            backsight: false,
        };
        let folded = check_shot(path, n, &mut shot)?;
        if trip.init_station.is_empty() {
            trip.init_station = shot.from.clone();
        }
        survey.push(
            0,
            shot,
            ShotDetails::default(),
            (path.to_path_buf(), n, line.to_string()),
            folded,
        );
    }
    if survey.shots.is_empty() {
        let what = if text.lines().all(|l| l.trim().is_empty()) {
            "empty file"
        } else {
            "only header lines"
        };
        return Err(err(
            path,
            0,
            format!("{what}, no shot rows: a TopoDroid CSV export of a trip has at least one"),
        ));
    }
    survey.trips.push(trip);
    Ok(survey)
}
