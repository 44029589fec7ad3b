//! What can go wrong with the station log, and whether trying again may
//! help.

use std::path::PathBuf;

use super::edit::EditId;

/// What went wrong with the station log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StoreError {
    /// The file is a SQLite database of another program.
    #[error("{path}: not a Hedgehog station log (application id {found:#x}); left untouched")]
    NotOurs {
        /// The file.
        path: PathBuf,
        /// Its application id.
        found: i32,
    },
    /// The file is not a SQLite database at all or is damaged, or a record
    /// in it is not one Hedgehog wrote.
    #[error("{path}: {what}; left untouched")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Which part of it.
        what: Corruption,
        /// SQLite's or the record reader's words (boxed: the error stays
        /// small enough to pass around by value).
        source: Box<CorruptSource>,
    },
    /// The file was written by a newer Hedgehog.
    #[error(
        "{path}: station log schema version {found} is newer than this Hedgehog reads ({known}); upgrade Hedgehog"
    )]
    TooNew {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: i32,
        /// Ours.
        known: i32,
    },
    /// The file has an older schema and was opened read-only.
    #[error(
        "{path}: station log schema version {found} is older than {known}; open it once with `hedgehog log` to upgrade it"
    )]
    Outdated {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: i32,
        /// Ours.
        known: i32,
    },
    /// A command that writes was given a station log it cannot write: the
    /// file is read-only, or its folder is (SQLite writes its `-wal` and
    /// `-shm` files beside it). Reading commands work on it.
    #[error("{path}: the station log is not writable: {why}; nothing was changed")]
    NotWritable {
        /// The file.
        path: PathBuf,
        /// Why, in words.
        why: String,
    },
    /// A trip of that name exists already.
    #[error("a trip named {0:?} already exists")]
    TripExists(String),
    /// No trip of that name.
    #[error("no trip named {0:?}")]
    NoSuchTrip(String),
    /// No such shot, station or edit.
    #[error("no {what} with id {id}")]
    NotFound {
        /// What was looked for.
        what: &'static str,
        /// Its id.
        id: i64,
    },
    /// A station of that name exists already in the cave.
    #[error("station {0:?} already exists in this cave (to make them one station, join them)")]
    StationExists(String),
    /// A fix of a station that has a different fix already (boxed: the
    /// error stays small).
    #[error("{0}")]
    FixConflict(Box<FixConflict>),
    /// An edit with a value the log cannot take.
    #[error("{0}")]
    Invalid(String),
    /// SQLite failed.
    #[error("station log: {0}")]
    Sql(#[from] rusqlite::Error),
}

impl StoreError {
    /// SQLite's error code, when SQLite said no (directly or as the reason
    /// a file is not readable).
    pub fn sqlite_code(&self) -> Option<rusqlite::ErrorCode> {
        match self {
            StoreError::Sql(rusqlite::Error::SqliteFailure(e, _)) => Some(e.code),
            StoreError::Corrupt { source, .. } => match source.as_ref() {
                CorruptSource::Sqlite(rusqlite::Error::SqliteFailure(e, _)) => Some(e.code),
                _ => None,
            },
            _ => None,
        }
    }

    /// Whether trying again later may succeed: another program holds the
    /// file (`SQLITE_BUSY`, `SQLITE_LOCKED`). A full disk, an I/O error or
    /// a damaged file are not transient.
    pub fn is_transient(&self) -> bool {
        match self {
            StoreError::Sql(rusqlite::Error::SqliteFailure(e, _)) => matches!(
                e.code,
                rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked
            ),
            _ => false,
        }
    }
}

/// Two fixes of one station that disagree.
#[derive(Debug, Clone, PartialEq)]
pub struct FixConflict {
    /// The station.
    pub station: String,
    /// The fix stored (east, north, up).
    pub stored: [f64; 3],
    /// Where it came from.
    pub stored_from: String,
    /// The new fix.
    pub new: [f64; 3],
    /// Where it came from.
    pub new_from: String,
}

impl std::fmt::Display for FixConflict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let FixConflict {
            station,
            stored: s,
            stored_from,
            new: n,
            new_from,
        } = self;
        write!(
            f,
            "station {station:?} is fixed at {} {} {} (from {stored_from}); {new_from} fixes it at {} {} {}: two fixes of one station disagree; nothing stored (remove the stored one with hedgehog station --unfix {station:?} if the new one is right)",
            s[0], s[1], s[2], n[0], n[1], n[2]
        )
    }
}

/// Which part of a station log is corrupt.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Corruption {
    /// The file itself: SQLite cannot read it.
    File,
    /// The record of an edit: its kind is unknown or what it replaced does
    /// not read back, so it cannot be undone.
    Edit {
        /// The edit.
        edit: EditId,
        /// Its kind as stored.
        kind: String,
    },
}

impl std::fmt::Display for Corruption {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Corruption::File => write!(f, "not a readable SQLite database"),
            Corruption::Edit { edit, kind } => write!(
                f,
                "the record of edit {} (kind {kind:?}) does not read back, so it was not undone",
                edit.0
            ),
        }
    }
}

/// What could not read a corrupt part.
#[derive(Debug, thiserror::Error)]
pub enum CorruptSource {
    /// SQLite.
    #[error(transparent)]
    Sqlite(#[from] rusqlite::Error),
    /// The JSON of an edit's record.
    #[error(transparent)]
    Record(#[from] serde_json::Error),
}
