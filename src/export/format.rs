//! The export's vocabulary: the [`Format`] registry (names, extensions,
//! which formats write a folder), the [`Selection`] of trips, the
//! [`ExportOptions`] (how PMLS gets its legs, [`PmlsLegs`]), the
//! [`ExportSummary`] of what was written, and [`ExportError`], every way an
//! export can fail.
//!
//! Only types and their wording: nothing here reads the station log or
//! writes a file.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::store::StoreError;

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

    /// How the format writes an untied piece of the network (one whose
    /// place in the cave is unknown), for the export's summary.
    pub(crate) fn untied_words(self) -> &'static str {
        match self {
            Format::Pmls => {
                "written without a tie to station 0: nothing in the file places it from the cave"
            }
            Format::Survex | Format::Therion => {
                "its first station fixed at 0, 0, 0 only so that the tool reads it (a comment says so), not at its place"
            }
            Format::Compass => {
                "tied to the first fixed station with a leg of their coordinate difference in its own frame, only so that the file reads as one survey"
            }
            Format::TopodroidCsv | Format::PockettopoTxt => {
                "written as shot: the file places it no more than the cave does"
            }
            _ => "in its piece's own coordinates (its first station at 0, 0, 0), not the cave's",
        }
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

/// How the PMLS export writes the legs (`hedgehog export --legs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PmlsLegs {
    /// Each leg PMLS places a station from written as the vector between
    /// its stations as Hedgehog places them (loops closed), so that PMLS
    /// places every station where `hedgehog stations` does; a leg whose
    /// shots read that vector already is written as its shots.
    #[default]
    Adjusted,
    /// Every leg shot as read: PMLS places the stations from the first
    /// legs it reads, closing no loop.
    Measured,
}

impl PmlsLegs {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PmlsLegs::Adjusted => "adjusted",
            PmlsLegs::Measured => "measured",
        }
    }
}

impl fmt::Display for PmlsLegs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PmlsLegs {
    type Err = String;
    fn from_str(s: &str) -> Result<PmlsLegs, String> {
        [PmlsLegs::Adjusted, PmlsLegs::Measured]
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| format!("{s:?}: the legs are written adjusted or measured"))
    }
}

/// What an export is asked besides the format and the trips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExportOptions {
    /// How the PMLS export writes the legs (the other formats always
    /// write them as measured).
    pub pmls_legs: PmlsLegs,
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
    /// One line per untied piece of the network among the stations
    /// written (no leg or shared station ties it to the cave, so its place
    /// in the cave is unknown), saying how the format wrote it.
    pub untied: Vec<String>,
    /// What else the format says of how it wrote the cave (PMLS: how the
    /// legs were written).
    pub notes: Vec<String>,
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
        /// What the selection lacks for this format (no splays, no legs, …).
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
