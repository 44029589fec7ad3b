//! Export of the cave from the station log: the PMLS input for surface
//! reconstruction, hedgehogs, turtles and point clouds for 3D tools, and
//! the survey files of Survex, Therion, Compass, TopoDroid and PocketTopo.
//!
//! What it does:
//!
//! - [`export`] opens the station log read-only, picks the trips
//!   ([`Selection`]), reads the whole cave once (every trip's shots that
//!   are not deleted, the stations, the origin) and builds its survey
//!   model ([`Snapshot`], [`Hedgehogs`], [`Turtle`]): one network over
//!   every trip, each trip's shots turned by its own declination, the
//!   cave's origin at (0, 0, 0). It renders the whole export in memory,
//!   then writes it: each file to a temporary file beside its destination,
//!   synced, then renamed over it. If anything fails before the renames,
//!   every temporary file is removed and no destination is touched;
//!   nothing half-written is ever left under a destination name.
//! - Station names belong to the cave: a station two trips name is one
//!   station in every format. `--all` is one network: the Survex and
//!   Therion files hold one block per trip (its date, team, declination)
//!   with the shared stations equated, which cavern and therion read as one
//!   connected cave; Compass gets one survey per trip in one `.dat` under
//!   the same names; PMLS every trip in `main.csv`, names as they are.
//! - `--trip`/`--day` write those trips' shots plus what places them where
//!   the whole cave does: the stations they share with trips not exported
//!   are fixed at their cave coordinates (Survex `*fix`, Therion `fix`,
//!   PocketTopo `FIX`; PMLS ties them to station `0` with a leg of their
//!   cave coordinates; Compass, which fixes nothing, ties them to the first
//!   with legs of their coordinate differences). With every shared station
//!   where the whole network puts it, the tools' least squares over the
//!   exported legs alone gives the other stations their cave positions.
//! - Readings are written as read (azimuth without declination; the trip's
//!   declination is stated so the tool applies it), with every digit the
//!   station log holds: numbers are printed in the shortest form that reads
//!   back to the same `f64`. Where a format has no metres (Compass stores
//!   feet) or only single precision (STL), the conversion is the only loss.
//! - Coordinates (hedgehogs, turtles, points, fixed stations) are the
//!   cave's: east, north, up in metres, declination applied, the cave's
//!   origin at (0, 0, 0): the coordinates `hedgehog stations` prints.
//! - Hedgehogs, turtles and points are per station of the cave: a station
//!   is one hedgehog, one turtle, one file (named by the station), its
//!   splays from every trip that shot them. `--trip`/`--day` write the
//!   stations those trips' shots name, each with its whole-cave turtle.
//! - Legs are written as their individual shots, in the order taken. A
//!   backsight shot (the reverse bit of an X310) is written from the station
//!   it was read at, so every format sees the reading as a foresight.
//!   Zero-shots (a shot from a station to itself: the wall normal) go into
//!   the formats that know them (PMLS, TopoDroid, PocketTopo, JSON) and are
//!   comments elsewhere. Shots not yet placed at any station, and readings
//!   that are not finite numbers, are left out, as the survey model leaves
//!   them out.
//! - Pieces of the cave's network not joined to the origin are placed as
//!   Hedgehog places them: their first station fixed at the origin (the
//!   survey model's choice, [`crate::survey::coords::Coordinates::roots`]);
//!   a station with shots but no leg is fixed at the origin so the tools
//!   accept the file.
//! - Station names are case-sensitive everywhere (`A1` and `a1` are two
//!   stations). Each survey tool's name rules are in its module: [`survex`]
//!   and [`therion`] keep names such as `1.10` as they are and escape other
//!   characters reversibly as `+XX`; [`compass`] refuses names over 12
//!   characters with an error naming the station.
//!
//! What it does not do: no reconstruction (the PMLS pipeline does that from
//! the `pmls` export), no extended hedgehogs as points (PMLS finds which
//! stations see which splays by ray casting; the JSON lists each station's
//! neighbours instead), no LRUD (the formats' passage columns are left
//! empty or marked missing). TopoDroid CSV holds one trip per file. A
//! `--trip` export does not carry the other trips' shots: where a trip
//! closes a loop through stations of other trips, the tools keep those
//! stations where the whole cave's adjustment put them, they do not
//! re-adjust the loop.

mod compass;
mod hedgehogs;
mod mesh;
mod pmls;
mod pockettopo;
mod points;
mod survex;
mod therion;
mod topodroid;

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::geometry::hedgehog::{Hedgehog, Hedgehogs};
use crate::store::{ShotRowId, StationId, Store, StoreError, Trip, TripId};
use crate::survey::snapshot::Snapshot;

#[cfg(doc)]
use crate::geometry::turtle::Turtle;

/// What to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// PMLS input: `main.csv` and one `<id>.csv` per trip (a folder).
    Pmls,
    /// Hedgehogs as JSON: stations, splay ends, neighbours.
    HedgehogsJson,
    /// Hedgehogs as an OFF point set: each station, then its splay ends.
    HedgehogsOff,
    /// Turtles as binary PLY meshes, one file per station (a folder).
    TurtlesPly,
    /// Turtles as OBJ meshes, one file per station (a folder).
    TurtlesObj,
    /// Turtles as binary STL meshes, one file per station (a folder).
    TurtlesStl,
    /// Splay ends as a binary PLY point cloud.
    PointsPly,
    /// Splay ends as an XYZ text point cloud.
    PointsXyz,
    /// Splay ends as a LAS 1.2 point cloud.
    PointsLas,
    /// Survex `.svx`.
    Survex,
    /// Therion `.th` centreline.
    Therion,
    /// Compass `.dat`.
    Compass,
    /// TopoDroid CSV export.
    TopodroidCsv,
    /// PocketTopo text export.
    PockettopoTxt,
}

impl Format {
    /// Every format, in the order the menu lists them.
    pub const ALL: [Format; 14] = [
        Format::Pmls,
        Format::HedgehogsJson,
        Format::HedgehogsOff,
        Format::TurtlesPly,
        Format::TurtlesObj,
        Format::TurtlesStl,
        Format::PointsPly,
        Format::PointsXyz,
        Format::PointsLas,
        Format::Survex,
        Format::Therion,
        Format::Compass,
        Format::TopodroidCsv,
        Format::PockettopoTxt,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Format::Pmls => "pmls",
            Format::HedgehogsJson => "hedgehogs-json",
            Format::HedgehogsOff => "hedgehogs-off",
            Format::TurtlesPly => "turtles-ply",
            Format::TurtlesObj => "turtles-obj",
            Format::TurtlesStl => "turtles-stl",
            Format::PointsPly => "points-ply",
            Format::PointsXyz => "points-xyz",
            Format::PointsLas => "points-las",
            Format::Survex => "survex",
            Format::Therion => "therion",
            Format::Compass => "compass",
            Format::TopodroidCsv => "topodroid-csv",
            Format::PockettopoTxt => "pockettopo-txt",
        }
    }

    /// Whether the output path is a folder (several files).
    pub fn writes_folder(self) -> bool {
        matches!(
            self,
            Format::Pmls | Format::TurtlesPly | Format::TurtlesObj | Format::TurtlesStl
        )
    }

    /// The usual file extension: "svx", "th", "dat", "csv", "ply", …; ""
    /// for the formats that write a folder.
    pub fn extension(self) -> &'static str {
        if self.writes_folder() {
            return "";
        }
        self.file_extension()
    }

    /// The extension of the files written (inside the folder, for folder
    /// formats; PMLS names its own `.csv` files).
    pub(crate) fn file_extension(self) -> &'static str {
        match self {
            Format::Pmls => "csv",
            Format::HedgehogsJson => "json",
            Format::HedgehogsOff => "off",
            Format::TurtlesPly | Format::PointsPly => "ply",
            Format::TurtlesObj => "obj",
            Format::TurtlesStl => "stl",
            Format::PointsXyz => "xyz",
            Format::PointsLas => "las",
            Format::Survex => "svx",
            Format::Therion => "th",
            Format::Compass => "dat",
            Format::TopodroidCsv => "csv",
            Format::PockettopoTxt => "txt",
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Format {
    type Err = ExportError;
    fn from_str(s: &str) -> Result<Format, ExportError> {
        Format::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| ExportError::UnknownFormat {
                given: s.to_string(),
                valid: Format::ALL
                    .iter()
                    .map(|f| f.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

/// Which trips to export.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selection {
    /// The trip of that name.
    Trip(String),
    /// Every trip dated that day (`YYYY-MM-DD`; trip dates written
    /// `YYYY.MM.DD` or `YYYY/MM/DD` match too).
    Day(String),
    /// Every trip.
    All,
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExportSummary {
    /// The files written (final paths).
    pub files: Vec<PathBuf>,
    /// Trips exported.
    pub trips: usize,
    /// Stations written (with a position, for the geometric formats).
    pub stations: usize,
    /// Shots written (legs' shots, splays and zero-shots).
    pub shots: usize,
    /// Of them, splays.
    pub splays: usize,
    /// Files that were there before and were replaced (only with
    /// `replace`).
    pub replaced: Vec<PathBuf>,
}

/// Why an export failed. Nothing is written then.
#[non_exhaustive]
#[derive(thiserror::Error, Debug)]
pub enum ExportError {
    /// The format name is not one of ours.
    #[error("unknown export format {given:?}; the formats are: {valid}")]
    UnknownFormat {
        /// What was asked for.
        given: String,
        /// The valid names.
        valid: String,
    },
    /// The station log could not be read.
    #[error("{}", store_text(path, source))]
    Store {
        /// The station log.
        path: PathBuf,
        /// What the store said.
        source: StoreError,
    },
    /// No trip of that name.
    #[error("{db}: no trip named {name:?} (trips: {known})")]
    NoSuchTrip {
        /// The station log.
        db: PathBuf,
        /// The name asked for.
        name: String,
        /// The trips there are.
        known: String,
    },
    /// `--day` is not a date.
    #[error("day {0:?} is not a date: write it YYYY-MM-DD")]
    BadDay(String),
    /// No trip on that day.
    #[error("{db}: no trip on {day} (trip dates: {known})")]
    NoTripOnDay {
        /// The station log.
        db: PathBuf,
        /// The day.
        day: String,
        /// The dates there are.
        known: String,
    },
    /// No file at the station log's path.
    #[error("{0}: no such station log")]
    NoStationLog(PathBuf),
    /// The station log holds no trip.
    #[error("{0}: no trips yet")]
    NoTrips(PathBuf),
    /// The trip has no shot to export.
    #[error("trip {0:?} has no shots to export (none stored, or all deleted)")]
    EmptyTrip(String),
    /// Every selected trip is empty.
    #[error("the selected trips have no shots to export: {0}")]
    EmptySelection(String),
    /// The format holds one trip only.
    #[error("{format} holds one trip, but {n} trips have shots ({trips}); pick one with --trip")]
    ManyTrips {
        /// The format.
        format: Format,
        /// How many.
        n: usize,
        /// Their names.
        trips: String,
    },
    /// A station name the format cannot hold.
    #[error("{format}: trip {trip:?}, station {station:?}: {why}")]
    StationName {
        /// The format.
        format: Format,
        /// The (first) trip whose shots name it.
        trip: String,
        /// The station.
        station: String,
        /// What is wrong.
        why: String,
    },
    /// The format would be empty (no turtle closes, no splay).
    #[error("{format}: nothing to write: {why}")]
    NothingToWrite {
        /// The format.
        format: Format,
        /// Why.
        why: String,
    },
    /// The output path is of the wrong kind.
    #[error("{path}: {why}")]
    BadOutput {
        /// The path.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The output is there already and replacing was not asked for.
    #[error("{path}: {what} is there already; nothing was written (--force replaces it)")]
    Exists {
        /// The path.
        path: PathBuf,
        /// "a file", "a folder holding 12 files".
        what: String,
    },
    /// The output is the station log, or another SQLite database: never
    /// replaced, whatever is asked.
    #[error("{path}: {why}; an export never replaces it, so nothing was written")]
    Database {
        /// The path.
        path: PathBuf,
        /// What it is.
        why: String,
    },
    /// Two stations would be one file (on the case-insensitive file
    /// systems of USB sticks, Windows and macOS).
    #[error(
        "stations {stations} would be the one file {file} where letter case does not count (USB sticks, Windows, macOS); rename one of them; nothing was written"
    )]
    NameClash {
        /// The stations, quoted.
        stations: String,
        /// The file name.
        file: String,
    },
    /// Renaming the staged files into a folder that held files failed
    /// part way: the files before it are the new ones, the rest as before.
    #[error(
        "writing {path}: {source}; {done} of {total} files were replaced before it, the others are as they were"
    )]
    PartlyWritten {
        /// The file that failed.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
        /// Files in place before it.
        done: usize,
        /// Files in all.
        total: usize,
    },
    /// Writing failed; nothing was left behind.
    #[error("writing {path}: {source}; nothing was written")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A turtle mesh failed its closedness check (a bug; nothing written).
    #[error("turtle of station {station:?} is not watertight: {why}")]
    OpenMesh {
        /// The station.
        station: String,
        /// What is wrong.
        why: String,
    },
}

/// The store's words, with the station log's path in front unless they
/// name it already.
fn store_text(path: &Path, e: &StoreError) -> String {
    let text = e.to_string();
    if text.starts_with(&path.display().to_string()) {
        text
    } else {
        format!("{}: {text}", path.display())
    }
}

/// Opens the station log read-only and writes the export (temp file + rename: nothing half-done).
///
/// `out` is never the station log nor any SQLite database; an existing
/// file, or a folder that holds files, is replaced only with `replace`
/// (`--force`): then the summary lists what was replaced.
pub fn export(
    db: &Path,
    selection: &Selection,
    format: Format,
    out: &Path,
    replace: bool,
) -> Result<ExportSummary, ExportError> {
    let store_err = |source| ExportError::Store {
        path: db.to_path_buf(),
        source,
    };
    if !db.exists() {
        return Err(ExportError::NoStationLog(db.to_path_buf()));
    }
    let mut store = Store::open_read_only(db).map_err(store_err)?;
    // One read transaction: the trips, shots and stations as of one moment,
    // so a leg the daemon makes meanwhile is wholly in or wholly out.
    store.begin_read().map_err(store_err)?;
    let trips = select(&store, db, selection)?;
    let cave = Cave::load(&mut store, &trips).map_err(store_err)?;
    store.end_read().map_err(store_err)?;
    if cave.trips.is_empty() {
        return Err(match selection {
            Selection::Trip(name) => ExportError::EmptyTrip(name.clone()),
            _ => ExportError::EmptySelection(quoted(&cave.empty)),
        });
    }
    check_output(out, format, db, replace)?;
    let rendered = render(&cave, format, db)?;
    check_names(&rendered.files)?;
    let (files, replaced) = commit(out, format.writes_folder(), &rendered.files, db)?;
    Ok(ExportSummary {
        files,
        replaced,
        trips: cave.trips.len(),
        stations: rendered.stations,
        shots: rendered.shots,
        splays: rendered.splays,
    })
}

/// An export rendered in memory.
pub(crate) struct Rendered {
    /// File names (relative to the output folder; "" for a single file) and
    /// their bytes.
    pub files: Vec<(String, Vec<u8>)>,
    pub stations: usize,
    pub shots: usize,
    pub splays: usize,
}

impl Rendered {
    /// One file, counting the shots and stations of the survey formats
    /// (a station shared by two trips once).
    fn survey_file(bytes: Vec<u8>, cave: &Cave) -> Rendered {
        Rendered {
            files: vec![(String::new(), bytes)],
            stations: cave.stations.len(),
            shots: cave.trips.iter().map(|t| t.shots.len()).sum(),
            splays: cave.trips.iter().map(|t| t.splay_count()).sum(),
        }
    }
}

fn render(cave: &Cave, format: Format, db: &Path) -> Result<Rendered, ExportError> {
    let header = Header::new(db);
    let trips = &cave.trips;
    let one = |format| -> Result<&TripData, ExportError> {
        match trips.as_slice() {
            [t] => Ok(t),
            _ => Err(ExportError::ManyTrips {
                format,
                n: trips.len(),
                trips: cave.what(),
            }),
        }
    };
    Ok(match format {
        Format::Pmls => pmls::render(cave)?,
        Format::HedgehogsJson => hedgehogs::json(cave, &header),
        Format::HedgehogsOff => hedgehogs::off(cave, &header),
        Format::TurtlesPly | Format::TurtlesObj | Format::TurtlesStl => {
            mesh::render(cave, format, &header)?
        }
        Format::PointsPly | Format::PointsXyz | Format::PointsLas => {
            points::render(cave, format, &header)?
        }
        Format::Survex => Rendered::survey_file(survex::render(cave, &header)?, cave),
        Format::Therion => Rendered::survey_file(therion::render(cave, &header)?, cave),
        Format::Compass => Rendered::survey_file(compass::render(cave, &header)?, cave),
        Format::TopodroidCsv => {
            let t = one(format)?;
            Rendered::survey_file(topodroid::render(t, &header)?, cave)
        }
        Format::PockettopoTxt => Rendered::survey_file(pockettopo::render(cave, &header)?, cave),
    })
}

/// What every file says about where it came from.
pub(crate) struct Header {
    /// "Hedgehog 0.1.0".
    pub program: String,
    /// The station log's file name.
    pub source: String,
    /// When (UTC, ISO 8601).
    pub at: String,
}

impl Header {
    fn new(db: &Path) -> Header {
        Header {
            program: format!("Hedgehog {}", env!("CARGO_PKG_VERSION")),
            source: db
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            at: crate::store::now_utc(),
        }
    }

    /// "Hedgehog 0.1.0 export of log.sqlite, 2026-12-13T…".
    pub fn line(&self) -> String {
        format!(
            "{} export of {}, {}",
            self.program,
            one_line(&self.source),
            self.at
        )
    }
}

// ---- what is exported ---------------------------------------------------

/// What a shot is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A leg shot (between two stations).
    Leg,
    /// A splay.
    Splay,
    /// A shot from a station to itself.
    ZeroShot,
}

/// One shot to export.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Shot {
    /// Row id in the station log.
    pub id: ShotRowId,
    /// The station the reading was taken at.
    pub from: String,
    /// The station it reaches (a leg or zero-shot).
    pub to: Option<String>,
    pub kind: Kind,
    pub distance_m: f64,
    /// Azimuth as read (no declination).
    pub azimuth_deg: f64,
    pub inclination_deg: f64,
}

/// A selected trip ready to write: its own shots, under the cave's
/// station names.
pub(crate) struct TripData {
    pub trip: Trip,
    /// Every shot not deleted and placed at a station, in the order stored.
    pub shots: Vec<Shot>,
}

impl TripData {
    /// Names of the stations the shots name, in order of first mention.
    pub fn station_names(&self) -> Vec<&str> {
        let mut seen = BTreeSet::new();
        let mut out = Vec::new();
        for s in &self.shots {
            for n in std::iter::once(s.from.as_str()).chain(s.to.as_deref()) {
                if seen.insert(n) {
                    out.push(n);
                }
            }
        }
        out
    }

    fn splay_count(&self) -> usize {
        self.shots.iter().filter(|s| s.kind == Kind::Splay).count()
    }

    /// The trip's date as (year, month, day), if it reads as one.
    pub fn date(&self) -> Option<(i32, u32, u32)> {
        parse_date(&self.trip.details.date)
    }
}

/// Why a station is fixed in a survey tool's file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum FixReason {
    /// The cave's origin.
    Origin,
    /// The first station of a piece of the cave's leg network not joined to
    /// the origin: Hedgehog places it at the origin.
    Piece,
    /// A station the selected trips share with these trips that are not
    /// exported: fixed where the whole cave places it.
    Joins(Vec<String>),
    /// A station with shots but no leg anywhere in the cave: Hedgehog
    /// cannot place it; fixed at the origin so the tools accept the file.
    Unplaced,
}

/// A station the tools must fix to place the exported shots where
/// Hedgehog places them.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fix {
    pub station: String,
    /// Cave coordinates: east, north, up in metres.
    pub position: [f64; 3],
    pub why: FixReason,
}

impl Fix {
    /// Why, in words, for a comment.
    pub fn why_text(&self) -> String {
        match &self.why {
            FixReason::Origin => "the cave's origin".into(),
            FixReason::Piece => {
                "not joined to the origin by legs: Hedgehog places it at the origin".into()
            }
            FixReason::Joins(trips) => format!(
                "shared with {} (not exported): where the whole cave places it",
                quoted(trips)
            ),
            FixReason::Unplaced => "no leg: Hedgehog cannot place it; fixed at the origin".into(),
        }
    }
}

/// The cave as exported: the survey model of the whole cave (every trip,
/// one network, one origin) and the selected trips' shots.
pub(crate) struct Cave {
    /// The whole cave's survey model (no trip in view).
    pub snapshot: Snapshot,
    /// The whole cave's hedgehogs.
    pub hedgehogs: Hedgehogs,
    /// The selected trips that have shots, in the station log's order.
    pub trips: Vec<TripData>,
    /// The stations the selected trips' shots name: the stations the
    /// per-station formats write.
    pub stations: BTreeSet<String>,
    /// What the survey tools must fix (see [`Cave::fixes`]).
    pub fixed: Vec<Fix>,
    /// Selected trips without shots (named in errors).
    pub empty: Vec<String>,
    /// Every trip's name, by id.
    pub all_trips: BTreeMap<TripId, String>,
}

impl Cave {
    /// One read of the cave: its trips, shots and stations, the survey
    /// model over all of them, and the selected trips' shots.
    fn load(store: &mut Store, selected: &[Trip]) -> Result<Cave, StoreError> {
        let all = store.trips()?;
        // Shots first, then the stations, so every station a shot read
        // names is known even while the daemon logs.
        let rows = store.shots_after(None, ShotRowId(0))?;
        let stations: BTreeMap<StationId, String> =
            store.cave_station_names()?.into_iter().collect();
        let origin = store.cave_origin()?;
        let declinations: BTreeMap<TripId, f64> = all
            .iter()
            .map(|t| (t.id, t.details.declination_deg))
            .collect();
        let snapshot = Snapshot::from_rows(None, &declinations, stations, origin.as_deref(), &rows);
        let hedgehogs = Hedgehogs::from_snapshot(&snapshot);
        let name = |id: Option<StationId>| id.and_then(|i| snapshot.stations.get(&i).cloned());
        let chosen: BTreeSet<TripId> = selected.iter().map(|t| t.id).collect();
        let mut by_trip: BTreeMap<TripId, Vec<Shot>> = BTreeMap::new();
        // Which unselected trips name each station.
        let mut others: BTreeMap<String, BTreeSet<TripId>> = BTreeMap::new();
        for r in &rows {
            // As the survey model: deleted shots, and readings that are not
            // finite numbers, place nothing and are not written.
            let finite = [r.distance_m, r.azimuth_deg, r.inclination_deg]
                .iter()
                .all(|v| v.is_finite());
            if r.deleted || !finite {
                continue;
            }
            let Some(from) = name(r.from_station) else {
                continue;
            };
            let to = name(r.to_station);
            if !chosen.contains(&r.trip) {
                for n in std::iter::once(&from).chain(to.as_ref()) {
                    others.entry(n.clone()).or_default().insert(r.trip);
                }
                continue;
            }
            let (from, to, kind) = match to {
                Some(to) if to == from => (from, Some(to), Kind::ZeroShot),
                // A backsight was read at the to-station toward the from-station.
                Some(to) if r.backsight => (to, Some(from), Kind::Leg),
                Some(to) => (from, Some(to), Kind::Leg),
                None => (from, None, Kind::Splay),
            };
            by_trip.entry(r.trip).or_default().push(Shot {
                id: r.id,
                from,
                to,
                kind,
                distance_m: r.distance_m,
                azimuth_deg: r.azimuth_deg,
                inclination_deg: r.inclination_deg,
            });
        }
        let mut trips = Vec::new();
        let mut empty = Vec::new();
        for t in selected {
            match by_trip.remove(&t.id) {
                Some(shots) if !shots.is_empty() => trips.push(TripData {
                    trip: t.clone(),
                    shots,
                }),
                _ => empty.push(t.details.name.clone()),
            }
        }
        let trip_names: BTreeMap<TripId, String> =
            all.iter().map(|t| (t.id, t.details.name.clone())).collect();
        let fixed = Self::fixes(&snapshot, &trips, &others, &trip_names);
        let all_trips = trip_names;
        let stations = trips
            .iter()
            .flat_map(|t| t.station_names())
            .map(str::to_string)
            .collect();
        Ok(Cave {
            snapshot,
            hedgehogs,
            trips,
            stations,
            fixed,
            empty,
            all_trips,
        })
    }

    /// The stations to fix so that a survey tool reading only the selected
    /// trips' shots places them where the whole cave's adjustment does:
    /// the station each piece of the cave's network is placed from (the
    /// origin, and the first station of each piece not joined to it, as the
    /// survey model picks them), then every station the selected trips share
    /// with trips not exported, at its cave coordinates, then the stations
    /// with shots but no leg (at the origin). Only stations the selected
    /// shots name, each once, in that order (joins in order of first
    /// mention). With every station shared with another trip fixed where
    /// the whole network puts it, the least squares over the selected legs
    /// alone gives the other stations their whole-cave positions too.
    fn fixes(
        snap: &Snapshot,
        trips: &[TripData],
        others: &BTreeMap<String, BTreeSet<TripId>>,
        trip_names: &BTreeMap<TripId, String>,
    ) -> Vec<Fix> {
        let mut named: Vec<&str> = Vec::new();
        let mut seen = BTreeSet::new();
        for t in trips {
            for n in t.station_names() {
                if seen.insert(n) {
                    named.push(n);
                }
            }
        }
        let positions = &snap.coordinates.positions;
        let mut out: Vec<Fix> = Vec::new();
        let mut done: BTreeSet<&str> = BTreeSet::new();
        for (k, root) in snap.coordinates.roots.iter().enumerate() {
            if seen.contains(root.as_str()) && done.insert(root.as_str()) {
                out.push(Fix {
                    station: root.clone(),
                    position: positions.get(root).copied().unwrap_or([0.0; 3]),
                    why: if k == 0 {
                        FixReason::Origin
                    } else {
                        FixReason::Piece
                    },
                });
            }
        }
        for n in &named {
            let (Some(trips), Some(p)) = (others.get(*n), positions.get(*n)) else {
                continue;
            };
            if done.insert(n) {
                out.push(Fix {
                    station: n.to_string(),
                    position: *p,
                    why: FixReason::Joins(
                        trips
                            .iter()
                            .filter_map(|t| trip_names.get(t).cloned())
                            .collect(),
                    ),
                });
            }
        }
        for n in &named {
            if !positions.contains_key(*n) && done.insert(n) {
                out.push(Fix {
                    station: n.to_string(),
                    position: [0.0; 3],
                    why: FixReason::Unplaced,
                });
            }
        }
        out
    }

    /// The hedgehogs of the stations exported, in station order.
    pub fn exported_hedgehogs(&self) -> impl Iterator<Item = &Hedgehog> {
        self.hedgehogs
            .stations
            .values()
            .filter(|h| self.stations.contains(&h.station))
    }

    /// The trip name of each selected trip, for error messages.
    fn trip_names(&self) -> Vec<String> {
        self.trips
            .iter()
            .map(|t| t.trip.details.name.clone())
            .collect()
    }

    /// The selected trips' names, for the files' comments.
    pub fn what(&self) -> String {
        quoted(&self.trip_names())
    }
}

/// The stations several selected trips name, each with the trips (by
/// index into `trips`) that name it, in order of first mention: the
/// stations a per-trip survey block must share.
pub(crate) fn shared_stations(trips: &[TripData]) -> Vec<(String, Vec<usize>)> {
    let mut by: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    let mut order = Vec::new();
    for (k, t) in trips.iter().enumerate() {
        for n in t.station_names() {
            let v = by.entry(n).or_default();
            if v.is_empty() {
                order.push(n);
            }
            v.push(k);
        }
    }
    order
        .into_iter()
        .filter(|n| by[n].len() > 1)
        .map(|n| (n.to_string(), by[n].clone()))
        .collect()
}

/// The index of the first trip whose shots name the station.
pub(crate) fn first_trip_naming(trips: &[TripData], station: &str) -> usize {
    trips
        .iter()
        .position(|t| {
            t.shots
                .iter()
                .any(|s| s.from == station || s.to.as_deref() == Some(station))
        })
        .unwrap_or(0)
}

/// A vector (east, north, up) as a reading: distance, azimuth as read by a
/// trip of `declination_deg`, inclination (for the tie legs of the formats
/// that cannot fix a station).
pub(crate) fn vector_reading(v: [f64; 3], declination_deg: f64) -> (f64, f64, f64) {
    let h = v[0].hypot(v[1]);
    let d = h.hypot(v[2]);
    if d == 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let az = (v[0].atan2(v[1]).to_degrees() - declination_deg).rem_euclid(360.0);
    (d, az, v[2].atan2(h).to_degrees())
}

fn select(store: &Store, db: &Path, selection: &Selection) -> Result<Vec<Trip>, ExportError> {
    let store_err = |source| ExportError::Store {
        path: db.to_path_buf(),
        source,
    };
    let all = store.trips().map_err(store_err)?;
    if all.is_empty() {
        return Err(ExportError::NoTrips(db.to_path_buf()));
    }
    match selection {
        Selection::All => Ok(all),
        Selection::Trip(name) => match all.iter().find(|t| &t.details.name == name) {
            Some(t) => Ok(vec![t.clone()]),
            None => Err(ExportError::NoSuchTrip {
                db: db.to_path_buf(),
                name: name.clone(),
                known: quoted(
                    &all.iter()
                        .map(|t| t.details.name.clone())
                        .collect::<Vec<_>>(),
                ),
            }),
        },
        Selection::Day(day) => {
            let want = match parse_date(day) {
                Some(d)
                    if day.len() == 10
                        && day.as_bytes()[4] == b'-'
                        && day.as_bytes()[7] == b'-' =>
                {
                    d
                }
                _ => return Err(ExportError::BadDay(day.clone())),
            };
            let on: Vec<Trip> = all
                .iter()
                .filter(|t| parse_date(&t.details.date) == Some(want))
                .cloned()
                .collect();
            if on.is_empty() {
                let dates: BTreeSet<String> = all.iter().map(|t| t.details.date.clone()).collect();
                return Err(ExportError::NoTripOnDay {
                    db: db.to_path_buf(),
                    day: day.clone(),
                    known: quoted(&dates.into_iter().collect::<Vec<_>>()),
                });
            }
            Ok(on)
        }
    }
}

// ---- small helpers shared by the formats --------------------------------

/// A number in the shortest form that reads back to the same `f64`, never
/// in exponent notation, `-0` written `0`.
pub(crate) fn num(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x}")
    }
}

/// A date as surveyors write it (`2022.01.29`, `2022-01-29`, `2022/1/29`,
/// a leading ISO timestamp), as (year, month, day).
pub(crate) fn parse_date(s: &str) -> Option<(i32, u32, u32)> {
    let s = s.trim();
    let s = s.split(['T', ' ']).next().unwrap_or(s);
    let parts: Vec<&str> = s.split(['.', '-', '/']).collect();
    if parts.len() != 3
        || parts
            .iter()
            .any(|p| p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()))
    {
        return None;
    }
    if parts[0].len() != 4 {
        return None;
    }
    let y: i32 = parts[0].parse().ok()?;
    let m: u32 = parts[1].parse().ok()?;
    let d: u32 = parts[2].parse().ok()?;
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days = match m {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if leap => 29,
        2 => 28,
        _ => return None,
    };
    ((1..=days).contains(&d)).then_some((y, m, d))
}

/// Names as a quoted list.
fn quoted(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    names
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Text on one line (newlines and tabs become spaces).
pub(crate) fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// Escapes a name for the survey tools: ASCII letters, digits, `_`, `-` and
/// `.` stay; every other byte of its UTF-8 (`+` too) becomes `+XX` (two
/// lowercase hex digits); a name that is a lone `-` (the splay marker)
/// becomes `+2d`. Reversible: see [`unescape_name`].
pub(crate) fn escape_name(name: &str) -> String {
    if name == "-" {
        return "+2d".into();
    }
    let mut out = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.') {
            out.push(b as char);
        } else {
            out.push_str(&format!("+{b:02x}"));
        }
    }
    out
}

/// Reverses [`escape_name`].
pub fn unescape_name(escaped: &str) -> Option<String> {
    let b = escaped.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'+' {
            let hex = escaped.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// A survey identifier (`*begin`, `survey`): letters, digits and `_` only,
/// unique among `taken`.
pub(crate) fn survey_id(name: &str, taken: &mut BTreeSet<String>) -> String {
    let mut base: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if base.is_empty() || !base.as_bytes()[0].is_ascii_alphabetic() {
        base.insert(0, 't');
    }
    let mut id = base.clone();
    let mut k = 2;
    while !taken.insert(id.clone()) {
        id = format!("{base}_{k}");
        k += 1;
    }
    id
}

/// A file name for a station (or trip) inside an export folder.
pub(crate) fn file_stem(name: &str) -> String {
    let e = escape_name(name);
    match e.strip_prefix('.') {
        Some(rest) => format!("+2e{rest}"),
        None => e,
    }
}

/// The order survey tools should read a trip's shots in so that each leg
/// shot stays an observation of its own. Survex (and Therion, which uses
/// its engine) averages a leg repeated on consecutive lines into one leg
/// with the variance of a single shot, while Hedgehog's adjustment weighs
/// every shot; a repeated shot is therefore moved after the next shot that
/// is not the same leg (usually a splay), keeping the order taken
/// otherwise, or, with none left after it, between two earlier lines that
/// are not that leg. Only a trip holding nothing but one leg's shots keeps
/// them together (and then their average is Hedgehog's too). Zero-shots,
/// comments there, come last.
pub(crate) fn tool_order(shots: &[Shot]) -> Vec<&Shot> {
    fn pair(s: &Shot) -> Option<(&str, &str)> {
        match (s.kind, s.to.as_deref()) {
            (Kind::Leg, Some(t)) => Some((s.from.as_str(), t)),
            _ => None,
        }
    }
    let mut pending: std::collections::VecDeque<&Shot> =
        shots.iter().filter(|s| s.kind != Kind::ZeroShot).collect();
    let mut out: Vec<&Shot> = Vec::with_capacity(shots.len());
    while let Some(s) = pending.pop_front() {
        let p = pair(s);
        if p.is_some()
            && out.last().and_then(|l| pair(l)) == p
            && let Some(k) = pending.iter().position(|o| pair(o) != p)
            && let Some(breaker) = pending.remove(k)
        {
            pending.push_front(s);
            out.push(breaker);
            continue;
        }
        out.push(s);
    }
    // Runs left at the end: move each repeat between two other lines.
    let mut i = 1;
    while i < out.len() {
        let p = pair(out[i]);
        if p.is_none() || pair(out[i - 1]) != p {
            i += 1;
            continue;
        }
        let s = out.remove(i);
        let slot = (0..=out.len())
            .find(|&j| (j == 0 || pair(out[j - 1]) != p) && (j == out.len() || pair(out[j]) != p));
        match slot {
            Some(j) => out.insert(j, s),
            None => {
                out.insert(i, s);
                i += 1;
            }
        }
    }
    out.extend(shots.iter().filter(|s| s.kind == Kind::ZeroShot));
    out
}

// ---- writing ------------------------------------------------------------

/// Whether `path` is `db` or one of its WAL files (the same file by
/// canonical path, whatever way it is spelt).
fn is_station_log(path: &Path, db: &Path) -> bool {
    let Ok(p) = std::fs::canonicalize(path) else {
        return false;
    };
    let Ok(d) = std::fs::canonicalize(db) else {
        return false;
    };
    let mut wal = d.clone().into_os_string();
    wal.push("-wal");
    let mut shm = d.clone().into_os_string();
    shm.push("-shm");
    p == d || p.as_os_str() == wal || p.as_os_str() == shm
}

/// Whether the file at `path` starts as a SQLite database does.
fn is_sqlite(path: &Path) -> bool {
    let mut head = [0u8; 16];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok_and(|()| &head == b"SQLite format 3\0")
}

/// Refuses an output that is the station log or a database, and a file
/// that is there already unless `replace`.
fn guard_target(path: &Path, db: &Path, replace: bool) -> Result<(), ExportError> {
    guard_database(path, db)?;
    if path.exists() && !path.is_dir() && !replace {
        return Err(ExportError::Exists {
            path: path.to_path_buf(),
            what: "a file".into(),
        });
    }
    Ok(())
}

/// Refuses an output that is the station log or any SQLite database.
fn guard_database(path: &Path, db: &Path) -> Result<(), ExportError> {
    if is_station_log(path, db) {
        return Err(ExportError::Database {
            path: path.to_path_buf(),
            why: format!("is the station log {} being exported", db.display()),
        });
    }
    if path.is_file() && is_sqlite(path) {
        return Err(ExportError::Database {
            path: path.to_path_buf(),
            why: "is a SQLite database (a station log?)".into(),
        });
    }
    Ok(())
}

fn check_output(out: &Path, format: Format, db: &Path, replace: bool) -> Result<(), ExportError> {
    let bad = |why: String| ExportError::BadOutput {
        path: out.to_path_buf(),
        why,
    };
    guard_database(out, db)?;
    match std::fs::metadata(out) {
        Ok(m) if format.writes_folder() && !m.is_dir() => Err(bad(format!(
            "{format} writes a folder of files, and this is a file"
        ))),
        Ok(m) if !format.writes_folder() && m.is_dir() => Err(bad(format!(
            "is a folder; {format} writes one file: give its name"
        ))),
        Ok(_) if !format.writes_folder() => guard_target(out, db, replace),
        Ok(_) => {
            let n = std::fs::read_dir(out).map_or(0, |d| d.count());
            if n > 0 && !replace {
                return Err(ExportError::Exists {
                    path: out.to_path_buf(),
                    what: format!("a folder holding {n} file(s)"),
                });
            }
            Ok(())
        }
        _ => {
            let parent = parent_dir(out);
            match std::fs::metadata(&parent) {
                Ok(m) if m.is_dir() => Ok(()),
                Ok(_) => Err(bad(format!("{} is not a folder", parent.display()))),
                Err(e) => Err(bad(format!(
                    "folder {} cannot be used: {e}",
                    parent.display()
                ))),
            }
        }
    }
}

/// Refuses file names that are one file where letter case does not count
/// (`A1.ply`, `a1.ply`), naming the stations.
fn check_names(files: &[(String, Vec<u8>)]) -> Result<(), ExportError> {
    let mut seen: std::collections::HashMap<String, &str> = Default::default();
    for (name, _) in files {
        let folded = name.to_lowercase();
        if let Some(first) = seen.insert(folded, name) {
            let station = |f: &str| {
                let stem = f.rsplit_once('.').map_or(f, |(s, _)| s);
                unescape_name(stem).unwrap_or_else(|| stem.to_string())
            };
            return Err(ExportError::NameClash {
                stations: quoted(&[station(first), station(name)]),
                file: name.clone(),
            });
        }
    }
    Ok(())
}

/// Makes a folder's entries durable (Linux: fsync on the directory).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
}

fn parent_dir(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes the files, durable before any is in place. One file: a temporary
/// file beside it, synced, renamed over it. A folder that is not there (or
/// is empty): every file in a staging folder beside it, synced, and the
/// staging folder renamed into place, so it appears whole or not at all. A
/// folder that holds files (only with `replace`): staged the same way, then
/// each file renamed in; the files replaced are returned. The folders are
/// synced after the renames.
fn commit(
    out: &Path,
    folder: bool,
    files: &[(String, Vec<u8>)],
    db: &Path,
) -> Result<(Vec<PathBuf>, Vec<PathBuf>), ExportError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ExportError::Io { path, source }
    };
    let write = |path: &Path, bytes: &[u8]| -> std::io::Result<()> {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)?;
        f.write_all(bytes)?;
        f.sync_all()
    };
    let parent = parent_dir(out);
    let name = out
        .file_name()
        .map_or("export".into(), |n| n.to_string_lossy().into_owned());
    if !folder {
        let (_, bytes) = &files[0];
        let replaced = out.exists();
        let temp = parent.join(format!(".{name}.hedgehog-{}.tmp", std::process::id()));
        if let Err(e) = write(&temp, bytes) {
            let _ = std::fs::remove_file(&temp);
            return Err(io(out)(e));
        }
        if let Err(e) = std::fs::rename(&temp, out) {
            let _ = std::fs::remove_file(&temp);
            return Err(io(out)(e));
        }
        sync_dir(&parent).map_err(io(&parent))?;
        let replaced = if replaced {
            vec![out.to_path_buf()]
        } else {
            Vec::new()
        };
        return Ok((vec![out.to_path_buf()], replaced));
    }
    let stage = parent.join(format!(".{name}.hedgehog-{}.tmp", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir(&stage).map_err(io(&stage))?;
    let staged = (|| -> std::io::Result<()> {
        for (f, bytes) in files {
            write(&stage.join(f), bytes)?;
        }
        sync_dir(&stage)
    })();
    if let Err(e) = staged {
        let _ = std::fs::remove_dir_all(&stage);
        return Err(io(out)(e));
    }
    let targets: Vec<PathBuf> = files.iter().map(|(f, _)| out.join(f)).collect();
    let empty = std::fs::read_dir(out).map_or(true, |mut d| d.next().is_none());
    if empty {
        // Whole or not at all.
        if out.exists() {
            let _ = std::fs::remove_dir(out);
        }
        if let Err(e) = std::fs::rename(&stage, out) {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(io(out)(e));
        }
        sync_dir(&parent).map_err(io(&parent))?;
        return Ok((targets, Vec::new()));
    }
    // Into a folder that holds files (asked to replace): nothing is in
    // the way that is a folder, the station log or a database.
    for t in &targets {
        let refused = if t.is_dir() {
            Some(ExportError::BadOutput {
                path: t.clone(),
                why: "is a folder: it cannot be replaced by the exported file".into(),
            })
        } else {
            guard_target(t, db, true).err()
        };
        if let Some(e) = refused {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(e);
        }
    }
    let mut replaced = Vec::new();
    for ((f, _), t) in files.iter().zip(&targets) {
        let existed = t.exists();
        if let Err(source) = std::fs::rename(stage.join(f), t) {
            let _ = std::fs::remove_dir_all(&stage);
            let _ = sync_dir(out);
            return Err(ExportError::PartlyWritten {
                path: t.clone(),
                source,
                done: replaced.len(),
                total: targets.len(),
            });
        }
        if existed {
            replaced.push(t.clone());
        }
    }
    let _ = std::fs::remove_dir(&stage);
    sync_dir(out).map_err(io(out))?;
    Ok((targets, replaced))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_escape_reversibly_and_keep_dots_and_case() {
        for n in [
            "1.10", "A1", "a1", "-1", "-", "Plöm 1", "a+b", "x_y", "%", "é@,",
        ] {
            let e = escape_name(n);
            assert!(
                e.bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b"_-.+".contains(&b)),
                "{e}"
            );
            assert_eq!(unescape_name(&e).as_deref(), Some(n), "{n} -> {e}");
        }
        assert_eq!(escape_name("1.10"), "1.10");
        assert_eq!(escape_name("-"), "+2d");
        assert_ne!(escape_name("A1"), escape_name("a1"));
    }

    #[test]
    fn numbers_keep_every_digit() {
        for x in [
            3.246,
            90.0,
            0.1 + 0.2,
            1e-7,
            123456.789,
            -12.34,
            71.19873046875,
        ] {
            assert_eq!(num(x).parse::<f64>().unwrap(), x);
            assert!(!num(x).contains('e'), "{}", num(x));
        }
        assert_eq!(num(-0.0), "0");
    }

    #[test]
    fn dates_as_surveyors_write_them() {
        assert_eq!(parse_date("2022.01.29"), Some((2022, 1, 29)));
        assert_eq!(parse_date("2008-01-01 "), Some((2008, 1, 1)));
        assert_eq!(parse_date("2026-12-13T04:12:00.000Z"), Some((2026, 12, 13)));
        assert_eq!(parse_date("2023-02-29"), None);
        assert_eq!(parse_date("yesterday"), None);
        assert_eq!(parse_date("29.01.2022"), None);
    }

    #[test]
    fn a_vector_as_a_reading_reads_back_to_the_vector() {
        for v in [
            [3.0, 4.0, 12.0],
            [-2.5, 0.5, -1.0],
            [0.0, -7.0, 0.0],
            [1e-3, 0.0, 0.0],
        ] {
            for decl in [0.0, 3.0, -4.25, 359.0] {
                let (d, az, inc) = vector_reading(v, decl);
                assert!((0.0..360.0).contains(&az), "{az}");
                let back = crate::survey::coords::reading_vector(d, az, inc, decl);
                for k in 0..3 {
                    assert!((back[k] - v[k]).abs() < 1e-12, "{v:?} {decl}: {back:?}");
                }
            }
        }
        assert_eq!(vector_reading([0.0; 3], 3.0), (0.0, 0.0, 0.0));
    }

    /// A cave of three trips: A goes 0-1-2, B goes on 2-3-4 with a splay
    /// at 1, C is a piece of its own (9-10) and E a station with splays
    /// only.
    fn three_trips() -> (std::path::PathBuf, Store, Vec<Trip>) {
        let dir = std::env::temp_dir().join(format!("hedgehog-export-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let db = dir.join("log.sqlite");
        let mut store = Store::open(&db).unwrap();
        let leg = |f: &str, t: Option<&str>, az: f64| crate::store::ImportedShot {
            from: f.into(),
            to: t.map(Into::into),
            distance_m: 5.0,
            azimuth_deg: az,
            inclination_deg: 1.0,
            ..Default::default()
        };
        for (name, decl, shots) in [
            (
                "A",
                0.0,
                vec![leg("0", Some("1"), 10.0), leg("1", Some("2"), 80.0)],
            ),
            (
                "B",
                3.0,
                vec![
                    leg("2", Some("3"), 170.0),
                    leg("3", Some("4"), 200.0),
                    leg("1", None, 0.0),
                ],
            ),
            (
                "C",
                0.0,
                vec![leg("9", Some("10"), 45.0), leg("E", None, 0.0)],
            ),
        ] {
            let t = store
                .create_trip(&crate::store::NewTrip {
                    name: name.into(),
                    declination_deg: decl,
                    ..Default::default()
                })
                .unwrap();
            store.import_shots(t, "test", &shots).unwrap();
        }
        let trips = store.trips().unwrap();
        (db, store, trips)
    }

    #[test]
    fn the_stations_to_fix_come_from_the_survey_model_and_the_trips_left_out() {
        let (_db, mut store, trips) = three_trips();
        let by = |names: &[&str]| -> Vec<Trip> {
            trips
                .iter()
                .filter(|t| names.contains(&t.details.name.as_str()))
                .cloned()
                .collect()
        };
        let fixes = |names: &[&str], store: &mut Store| -> Vec<(String, FixReason)> {
            Cave::load(store, &by(names))
                .unwrap()
                .fixed
                .into_iter()
                .map(|f| (f.station, f.why))
                .collect()
        };
        // The whole cave: the origin, the piece C, and E with no leg.
        assert_eq!(
            fixes(&["A", "B", "C"], &mut store),
            vec![
                ("0".to_string(), FixReason::Origin),
                ("9".to_string(), FixReason::Piece),
                ("E".to_string(), FixReason::Unplaced),
            ]
        );
        // B alone: where it joins A (2, and 1 where it shot a splay), at
        // the cave's coordinates.
        let cave = Cave::load(&mut store, &by(&["B"])).unwrap();
        let joins: Vec<&str> = cave.fixed.iter().map(|f| f.station.as_str()).collect();
        assert_eq!(joins, vec!["2", "1"]);
        for f in &cave.fixed {
            assert_eq!(f.why, FixReason::Joins(vec!["A".to_string()]));
            assert_eq!(f.position, cave.snapshot.coordinates.positions[&f.station]);
            assert_ne!(f.position, [0.0; 3]);
        }
        // The stations B names, each once, B's shots only.
        assert_eq!(cave.stations, ["1", "2", "3", "4"].map(String::from).into());
        assert_eq!(cave.trips.len(), 1);
        assert_eq!(cave.trips[0].shots.len(), 3);
        // A and B: the origin only.
        assert_eq!(
            fixes(&["A", "B"], &mut store),
            vec![("0".to_string(), FixReason::Origin)]
        );
        // Shared stations of A and B, by trip index.
        let cave = Cave::load(&mut store, &by(&["A", "B"])).unwrap();
        assert_eq!(
            shared_stations(&cave.trips),
            vec![("1".to_string(), vec![0, 1]), ("2".to_string(), vec![0, 1])]
        );
    }

    fn shot(id: i64, from: &str, to: Option<&str>) -> Shot {
        Shot {
            id: ShotRowId(id),
            from: from.into(),
            to: to.map(Into::into),
            kind: match to {
                None => Kind::Splay,
                Some(t) if t == from => Kind::ZeroShot,
                Some(_) => Kind::Leg,
            },
            distance_m: 1.0,
            azimuth_deg: 0.0,
            inclination_deg: 0.0,
        }
    }

    #[test]
    fn tool_order_never_puts_a_leg_shot_after_the_same_leg() {
        let shots = vec![
            shot(1, "A", Some("B")),
            shot(2, "A", Some("B")),
            shot(3, "A", Some("B")),
            shot(4, "B", None),
            shot(5, "B", None),
            shot(6, "B", Some("C")),
            shot(7, "B", Some("C")),
            shot(8, "C", None),
        ];
        let order: Vec<i64> = tool_order(&shots).iter().map(|s| s.id.0).collect();
        assert_eq!(order, vec![1, 4, 2, 5, 3, 6, 8, 7]);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (1..=8).collect::<Vec<_>>(), "every shot once");
        // A leg repeated at the very end goes between earlier lines.
        let shots = vec![
            shot(1, "A", None),
            shot(2, "A", Some("B")),
            shot(3, "B", None),
            shot(4, "B", Some("C")),
            shot(5, "B", Some("C")),
            shot(6, "B", Some("C")),
            shot(7, "C", Some("C")),
        ];
        let order: Vec<i64> = tool_order(&shots).iter().map(|s| s.id.0).collect();
        assert_eq!(order.len(), 7);
        assert_eq!(order.last(), Some(&7), "the zero-shot last");
        let legs: Vec<Option<(&str, &str)>> = order
            .iter()
            .map(|id| {
                let s = &shots[*id as usize - 1];
                (s.kind == Kind::Leg).then(|| (s.from.as_str(), s.to.as_deref().unwrap()))
            })
            .collect();
        for w in legs.windows(2) {
            assert!(w[0].is_none() || w[0] != w[1], "{order:?}");
        }
    }
}
