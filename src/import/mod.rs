//! Import of existing surveys into the station log: PMLS CSV (`main.csv`
//! and its survey files, one trip per survey, declination from `main.csv`),
//! TopoDroid CSV exports, PocketTopo text exports and Polygon `.cave`
//! centrelines (each survey a trip; its fixed station is the origin of a
//! new cave), with the fixed points the files give (below). Station names are kept
//! as they are (case-sensitive) and are the cave's: a trip that names `4`
//! continues the `4` of any trip already in the log, as PMLS reads every
//! trip of a `main.csv` into one namespace. A file's trips are stored in
//! one transaction (all or none); its first trip's `init_station` becomes
//! the origin of a cave that was empty. Each shot keeps its source line as
//! its raw record, so nothing of the original is lost.
//!
//! # Trip names
//!
//! A file's trips are keyed by the file's id (PMLS's `main.csv` id; the
//! position of a trip in the other formats), and a trip's name in the log
//! is its name in the file, unless another trip of the same file has that
//! name too (TopoDroid names every trip of a survey alike, and PMLS does
//! not mind): then every trip sharing it is stored as `NAME (id ID)`, the
//! first one too, so that no trip takes the plain name by the accident of
//! coming first and each name says which trip of the file it is. The rule
//! depends only on the file, so importing the same file into another log
//! gives the same names. [`ImportSummary::renamed`] lists each such trip
//! (`hedgehog import` prints them). A name the rule makes that another
//! trip of the file has as its own is refused, naming both.
//!
//! A trip whose name (after that rule) is in the log already is refused,
//! and nothing of the file is stored: it is the same file imported again,
//! most likely, and storing it under another name would put every shot in
//! the cave twice (station names are the cave's, so its splays would join
//! the same turtles). `--trip` names a one-trip file's trip when it is
//! really another trip.
//!
//! # Rows read differently from how they are written
//!
//! An inclination beyond ±90° is read as the direction it describes
//! (the `survey_files` crate's docs say how, and why rather than a
//! suspect flag). Such a shot keeps its source line as its raw record, its
//! comment says the angles as written, and [`ImportSummary::folded`] lists
//! it with file and line (`hedgehog import` prints each).
//!
//! # Fixed points
//!
//! The coordinates a file gives for a station (PocketTopo's `FIX` lines,
//! a Polygon survey's `Fix point:`; PMLS files give none, see
//! `survey_files::pmls`) are stored as the cave's fixes, in the import's
//! transaction, each with its source (`FILE:LINE`, the file as named on
//! the command line). A station that has the same fix already (within
//! 1 mm) keeps it; one fixed elsewhere at other coordinates (by an earlier
//! import, `hedgehog station --fix`, or another line of the same file)
//! refuses the file, naming both fixes and where each came from, and
//! nothing is stored. [`ImportSummary::fixes`] lists what was read.
//!
//! # Empty files
//!
//! A TopoDroid CSV with no shot row is an error of the reader (the file is
//! one trip, and there is none). A PMLS trip file with no line is a trip
//! with no shots, as PMLS takes it. A survey that comes to no trip at all
//! is an error. Nothing is stored in any of the errors.
//!
//! The file readers are the `survey-files` crate's, which the simulator
//! uses too (it plays the same files as packet streams); this module turns
//! what they read into the station log's rows.

use std::path::Path;

use survey_files::pmls::read_pmls;
use survey_files::pockettopo::read_pockettopo_txt;
use survey_files::polygon::read_polygon;
use survey_files::topodroid::read_topodroid_csv;
use survey_files::{Folded, Survey, SurveyError, SurveyShot};

use crate::store::{ImportTrip, ImportedShot, NewFix, NewTrip, Store, StoreError, TripId};

/// The formats `hedgehog import` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SurveyFormat {
    /// PMLS `main.csv` and its `<id>.csv`.
    Pmls,
    /// TopoDroid CSV export.
    TopodroidCsv,
    /// PocketTopo text export.
    PockettopoTxt,
    /// A Polygon `.cave` centreline: its surveys become trips.
    Polygon,
}

impl SurveyFormat {
    /// The name used on the command line and as the shots' model.
    pub fn name(self) -> &'static str {
        match self {
            SurveyFormat::Pmls => "pmls",
            SurveyFormat::TopodroidCsv => "topodroid-csv",
            SurveyFormat::PockettopoTxt => "pockettopo-txt",
            SurveyFormat::Polygon => "polygon",
        }
    }
}

/// Why an import failed. Nothing is stored then.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImportError {
    /// The file is malformed (file, line and what).
    #[error(transparent)]
    File(#[from] SurveyError),
    /// The station log refused.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// `--trip` names one trip but the file holds several.
    #[error(
        "{path}: holds {n} trips; --trip names only one (leave it out to keep the file's trip names)"
    )]
    ManyTrips {
        /// The file.
        path: String,
        /// How many.
        n: usize,
    },
    /// A trip of the file has a name a trip of the log has already.
    #[error(
        "{path}: a trip named {name:?} already exists in the station log (trip id {id} of the file): importing it again would store its shots twice; nothing imported (--trip NAME imports a one-trip file under another name)"
    )]
    TripInLog {
        /// The file.
        path: String,
        /// The trip's name, as it would be stored.
        name: String,
        /// The trip's id in the file.
        id: String,
    },
    /// Two trips of the file would have one name in the log.
    #[error(
        "{path}: trips {first} and {second} of the file would both be named {name:?} in the station log; nothing imported"
    )]
    NameClash {
        /// The file.
        path: String,
        /// The name.
        name: String,
        /// One trip's id in the file.
        first: String,
        /// The other's.
        second: String,
    },
    /// The file holds no trip.
    #[error("{path}: no trips and no shots in it; nothing imported")]
    Empty {
        /// The file.
        path: String,
    },
}

/// A trip stored under another name than the file gives it, because
/// another trip of the file has that name too.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RenamedTrip {
    /// Its id in the file.
    pub id: String,
    /// Its name in the file.
    pub name: String,
    /// Its name in the log.
    pub stored_as: String,
}

/// What an import stored.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportSummary {
    /// Trips created, with their shot counts.
    pub trips: Vec<(String, TripId, usize)>,
    /// Trips stored under a name other than the file's (see the module
    /// docs), in file order.
    pub renamed: Vec<RenamedTrip>,
    /// Rows whose inclination was beyond ±90°, stored as the direction
    /// they describe, in file order.
    pub folded: Vec<Folded>,
    /// The fixed points the file gives, stored (or found stored already,
    /// the same), in file order.
    pub fixes: Vec<NewFix>,
}

/// Imports `path` into `store`: [`read`], then [`store_survey`]. Trip
/// names must be new; `trip` renames a single-trip file's trip.
pub fn import(
    store: &mut Store,
    format: SurveyFormat,
    path: &Path,
    trip: Option<&str>,
) -> Result<ImportSummary, ImportError> {
    let survey = read(format, path)?;
    store_survey(store, format, path, &survey, trip)
}

/// Reads and checks a survey file (every file a `main.csv` names) without
/// touching any station log: a malformed file is an error naming the file
/// and line before a log is opened or made.
pub fn read(format: SurveyFormat, path: &Path) -> Result<Survey, ImportError> {
    Ok(match format {
        SurveyFormat::Pmls => read_pmls(path)?,
        SurveyFormat::TopodroidCsv => read_topodroid_csv(path)?,
        SurveyFormat::PockettopoTxt => read_pockettopo_txt(path)?,
        SurveyFormat::Polygon => read_polygon(path)?,
    })
}

/// Stores a survey [`read`] from `path`: all its trips in one transaction,
/// or none.
pub fn store_survey(
    store: &mut Store,
    format: SurveyFormat,
    path: &Path,
    survey: &Survey,
    trip: Option<&str>,
) -> Result<ImportSummary, ImportError> {
    if trip.is_some() && survey.trips.len() > 1 {
        return Err(ImportError::ManyTrips {
            path: path.display().to_string(),
            n: survey.trips.len(),
        });
    }
    if survey.trips.is_empty() {
        return Err(ImportError::Empty {
            path: path.display().to_string(),
        });
    }
    let (names, renamed) = trip_names(path, survey, trip)?;
    // Check every name first, so a clash stores nothing.
    for (k, n) in names.iter().enumerate() {
        if store.trip_by_name(n)?.is_some() {
            return Err(ImportError::TripInLog {
                path: path.display().to_string(),
                name: n.clone(),
                id: survey.trips[k].id.clone(),
            });
        }
    }
    let folded_at: std::collections::HashMap<usize, &Folded> =
        survey.folded.iter().map(|f| (f.shot, f)).collect();
    let trips: Vec<ImportTrip> = survey
        .trips
        .iter()
        .enumerate()
        .map(|(k, t)| ImportTrip {
            trip: NewTrip {
                name: names[k].clone(),
                date: t.day.clone(),
                team: t.team.clone(),
                declination_deg: t.declination_deg,
                instruments: t.instruments.clone(),
                comment: t.comment.clone(),
            },
            shots: survey
                .records()
                .enumerate()
                .filter(|(_, r)| r.trip_index == k)
                .map(|(i, r)| {
                    let d = r.details;
                    let mut comment = format!(
                        "{}:{}",
                        r.source
                            .path
                            .file_name()
                            .map(|f| f.to_string_lossy().into_owned())
                            .unwrap_or_default(),
                        r.source.line
                    );
                    if let Some(f) = folded_at.get(&i) {
                        comment.push_str(&format!(
                            " (written: azimuth {}°, inclination {}°; stored as the direction it describes)",
                            f.azimuth_written_deg, f.inclination_written_deg
                        ));
                    }
                    ImportedShot {
                        raw: r.source.text.as_bytes().to_vec(),
                        comment,
                        // TopoDroid's status 1: in the log, deleted.
                        deleted: d.deleted,
                        roll_deg: d.roll_deg,
                        abs_g: d.acceleration,
                        abs_m: d.magnetic,
                        dip_deg: d.dip_deg,
                        ..reading(r.shot)
                    }
                })
                .collect(),
            start: Some(t.init_station.clone()).filter(|s| !s.is_empty()),
        })
        .collect();
    let fixes: Vec<NewFix> = survey
        .fixed_points()
        .map(|f| NewFix {
            station: f.station.clone(),
            position: [f.east_m, f.north_m, f.up_m],
            source: format!("{}:{}", f.path.display(), f.line),
        })
        .collect();
    // All the file's trips and fixes in one transaction, or none.
    let stored = store.import_trips_fixed(format.name(), &trips, &fixes)?;
    let summary = ImportSummary {
        trips: stored
            .into_iter()
            .zip(names)
            .map(|((id, n), name)| (name, id, n))
            .collect(),
        renamed,
        folded: survey.folded.clone(),
        fixes,
    };
    Ok(summary)
}

/// The name each trip of `survey` gets in the log (the module docs give
/// the rule), and the trips renamed by it.
fn trip_names(
    path: &Path,
    survey: &Survey,
    trip: Option<&str>,
) -> Result<(Vec<String>, Vec<RenamedTrip>), ImportError> {
    if let Some(t) = trip {
        return Ok((vec![t.to_string()], Vec::new()));
    }
    let mut count: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for t in &survey.trips {
        *count.entry(t.name.as_str()).or_default() += 1;
    }
    let mut names = Vec::new();
    let mut renamed = Vec::new();
    for t in &survey.trips {
        if count[t.name.as_str()] > 1 {
            let stored_as = if t.name.trim().is_empty() {
                format!("id {}", t.id)
            } else {
                format!("{} (id {})", t.name, t.id)
            };
            renamed.push(RenamedTrip {
                id: t.id.clone(),
                name: t.name.clone(),
                stored_as: stored_as.clone(),
            });
            names.push(stored_as);
        } else {
            names.push(t.name.clone());
        }
    }
    let mut seen: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for (k, n) in names.iter().enumerate() {
        if let Some(&j) = seen.get(n.as_str()) {
            return Err(ImportError::NameClash {
                path: path.display().to_string(),
                name: n.clone(),
                first: survey.trips[j].id.clone(),
                second: survey.trips[k].id.clone(),
            });
        }
        seen.insert(n, k);
    }
    Ok((names, renamed))
}

/// A survey file's shot as a row to import: its reading, with no raw
/// record or comment yet (the caller adds the source line it came from).
fn reading(s: &SurveyShot) -> ImportedShot {
    ImportedShot {
        from: s.from.clone(),
        to: s.to.clone(),
        distance_m: s.distance_m,
        azimuth_deg: s.azimuth_deg,
        inclination_deg: s.inclination_deg,
        ..Default::default()
    }
}
