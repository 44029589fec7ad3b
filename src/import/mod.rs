//! Import of existing surveys into the station log: PMLS CSV (`main.csv`
//! and its survey files, one trip per survey, declination from `main.csv`),
//! TopoDroid CSV exports, PocketTopo text exports and Polygon `.cave`
//! centrelines (each survey a trip; its fixed station is the origin of a
//! new cave). Station names are kept
//! as they are (case-sensitive) and are the cave's: a trip that names `4`
//! continues the `4` of any trip already in the log, as PMLS reads every
//! trip of a `main.csv` into one namespace. A file's trips are stored in
//! one transaction (all or none); its first trip's `init_station` becomes
//! the origin of a cave that was empty. Each shot keeps its source line as
//! its raw record, so nothing of the original is lost.
//!
//! The file readers live in `distox_sim::survey`, because the simulator
//! plays the same files as packet streams and must not depend on the app.

use std::path::Path;

use distox_sim::scenario::ScenarioShot;
use distox_sim::survey::{Survey, SurveyError, read_pmls, read_pockettopo_txt, read_topodroid_csv};

use crate::store::{ImportTrip, ImportedShot, NewTrip, Store, StoreError, TripId};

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
}

/// What an import stored.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportSummary {
    /// Trips created, with their shot counts.
    pub trips: Vec<(String, TripId, usize)>,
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
        SurveyFormat::Polygon => distox_sim::polygon::read_polygon(path)?,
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
    // Check every name first, so a clash stores nothing.
    let names: Vec<String> = survey
        .trips
        .iter()
        .map(|t| trip.map(str::to_string).unwrap_or_else(|| t.name.clone()))
        .collect();
    for n in &names {
        if store.trip_by_name(n)?.is_some() {
            return Err(StoreError::TripExists(n.to_string()).into());
        }
    }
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
                .filter(|r| r.trip_index == k)
                .map(|r| {
                    let (file, line, text) = r.source;
                    let d = r.details;
                    ImportedShot {
                        raw: text.as_bytes().to_vec(),
                        comment: format!(
                            "{}:{line}",
                            file.file_name()
                                .map(|f| f.to_string_lossy().into_owned())
                                .unwrap_or_default()
                        ),
                        // TopoDroid's status 1: in the log, deleted.
                        deleted: d.deleted,
                        roll_deg: d.roll_deg,
                        abs_g: d.acceleration,
                        abs_m: d.magnetic,
                        dip_deg: d.dip_deg,
                        ..ImportedShot::from(r.shot)
                    }
                })
                .collect(),
            start: Some(t.init_station.clone()).filter(|s| !s.is_empty()),
        })
        .collect();
    // All the file's trips in one transaction, or none.
    let stored = store.import_trips(format.name(), &trips)?;
    let summary = ImportSummary {
        trips: stored
            .into_iter()
            .zip(names)
            .map(|((id, n), name)| (name, id, n))
            .collect(),
    };
    Ok(summary)
}

impl From<&ScenarioShot> for ImportedShot {
    /// A survey or simulator shot's reading, with no raw record or comment
    /// (the importer adds the source line it came from).
    fn from(s: &ScenarioShot) -> Self {
        ImportedShot {
            from: s.from.clone(),
            to: s.to.clone(),
            distance_m: s.distance_m,
            azimuth_deg: s.azimuth_deg,
            inclination_deg: s.inclination_deg,
            raw: Vec::new(),
            comment: String::new(),
            ..Default::default()
        }
    }
}
