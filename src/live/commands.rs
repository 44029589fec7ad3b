//! What the surveyor asks of the station log from the window, and how each
//! ask becomes one of the store's reversible edits: [`LiveCommand`] (sent by
//! the panels), [`Editor`] (the worker's writable connection and the undo
//! list of this window's edits) and [`CommandError`] (what went wrong, in
//! words for the status line). Choosing a trip and exporting are commands
//! too, but not edits: the worker answers those itself.

use std::path::{Path, PathBuf};

use crate::store::edit::{Edit, EditId};
use crate::store::{ShotRowId, Store, StoreError, TripId};

/// What the surveyor asks of the model (from the panels).
#[derive(Debug, Clone, PartialEq)]
pub enum LiveCommand {
    /// Show this trip.
    SelectTrip(String),
    /// Mark a shot deleted.
    DeleteShot(ShotRowId),
    /// Clear a shot's deleted mark.
    UndeleteShot(ShotRowId),
    /// Move shots to a station (created if new).
    MoveShots {
        /// The shots.
        shots: Vec<ShotRowId>,
        /// The station.
        station: String,
    },
    /// Make a shot a leg to a station (created if new).
    MarkLeg {
        /// The shot.
        shot: ShotRowId,
        /// The station it reaches.
        to: String,
    },
    /// Make a leg shot a splay again.
    MarkSplay(ShotRowId),
    /// Set the trip's current station (created if new).
    SetCurrentStation(String),
    /// Name the station the trip's next leg reaches, before it is shot
    /// (none: number it); the logging daemon gives the next leg that name.
    SetNextStation(Option<String>),
    /// Rename a station.
    RenameStation {
        /// Its name now.
        station: String,
        /// The new name.
        name: String,
    },
    /// Open a scan run; with an interval, the daemon drives it.
    StartScan {
        /// Milliseconds between triggered shots.
        drive_ms: Option<u32>,
    },
    /// Close the scan run.
    StopScan,
    /// Undo the newest edit made from this window.
    Undo,
    /// Change the trip's name, team and declination.
    SetTripDetails {
        /// Its name.
        name: String,
        /// Its team.
        team: String,
        /// Declination, degrees east.
        declination_deg: f64,
    },
    /// Export the trip in view (or every trip of its day) in a format,
    /// into the export folder beside the log (`<log>-exports/`).
    Export {
        /// The format.
        format: crate::export::Format,
        /// Every trip of the trip's day, not only the trip.
        day: bool,
    },
}

/// Why a command was not carried out.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CommandError {
    /// The window watches a log another logger writes (`--watch`).
    #[error("watching read-only (--watch): edits are made where the log is written")]
    ReadOnly,
    /// There is no trip in view to edit.
    #[error("no trip yet")]
    NoTrip,
    /// A station named in the command is not in the cave.
    #[error("no station {0:?} in the cave")]
    NoStation(String),
    /// *Undo* with no edit of this window left.
    #[error("nothing to undo")]
    NothingToUndo,
    /// The command is not an edit of the trip (a trip choice or an export,
    /// answered by the worker).
    #[error("not an edit of the trip in view")]
    NotAnEdit,
    /// The station log refused or failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The export folder could not be made.
    #[error("cannot make the export folder {}: {source}", dir.display())]
    ExportFolder {
        /// The folder.
        dir: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The export's thread could not be started.
    #[error("cannot start the export: {0}")]
    ExportThread(std::io::Error),
}

/// What a carried-out edit says, and the trip to show after it (a renamed
/// trip is shown under its new name).
#[derive(Debug, Clone, PartialEq)]
pub struct Done {
    /// For the status line.
    pub message: String,
    /// The trip's new name, when the edit renamed it.
    pub renamed_trip: Option<String>,
}

impl Done {
    fn says(message: String) -> Done {
        Done {
            message,
            renamed_trip: None,
        }
    }
}

/// The worker's writable end of the station log: opened at the first
/// edit (WAL lets it write beside the logging daemon), and the edits made
/// from this window, newest last, for *Undo*.
pub struct Editor {
    db: PathBuf,
    read_only: bool,
    write: Option<Store>,
    undo: Vec<EditId>,
}

impl Editor {
    /// An editor of the log at `db`; a read-only one refuses every edit.
    pub fn new(db: &Path, read_only: bool) -> Editor {
        Editor {
            db: db.to_path_buf(),
            read_only,
            write: None,
            undo: Vec::new(),
        }
    }

    /// How many edits *Undo* can take back.
    pub fn undoable(&self) -> usize {
        self.undo.len()
    }

    fn writable(&mut self) -> Result<&mut Store, CommandError> {
        if self.read_only {
            return Err(CommandError::ReadOnly);
        }
        let store = match self.write.take() {
            Some(s) => s,
            None => Store::open(&self.db)?,
        };
        Ok(self.write.insert(store))
    }

    /// Makes an edit and remembers it for *Undo*.
    fn edit(&mut self, edit: &Edit) -> Result<(), CommandError> {
        let id = self.writable()?.edit(edit)?;
        self.undo.push(id);
        Ok(())
    }

    /// Carries out an edit command on trip `trip` (none: no trip in view).
    pub fn apply(&mut self, c: LiveCommand, trip: Option<TripId>) -> Result<Done, CommandError> {
        let trip = trip.ok_or(CommandError::NoTrip)?;
        let message = match c {
            LiveCommand::SelectTrip(_) | LiveCommand::Export { .. } => {
                return Err(CommandError::NotAnEdit);
            }
            LiveCommand::DeleteShot(id) => {
                self.edit(&Edit::DeleteShot(id))?;
                format!("shot {} deleted", id.0)
            }
            LiveCommand::UndeleteShot(id) => {
                self.edit(&Edit::UndeleteShot(id))?;
                format!("shot {} restored", id.0)
            }
            LiveCommand::MoveShots { shots, station } => {
                let st = self.writable()?.station_or_new(trip, &station)?;
                let n = shots.len();
                self.edit(&Edit::MoveShots { shots, station: st })?;
                format!("{n} shot(s) moved to {station}")
            }
            LiveCommand::MarkLeg { shot, to } => {
                let st = self.writable()?.station_or_new(trip, &to)?;
                self.edit(&Edit::SetLeg { shot, to: Some(st) })?;
                format!("shot {} is a leg to {to}", shot.0)
            }
            LiveCommand::MarkSplay(shot) => {
                self.edit(&Edit::SetLeg { shot, to: None })?;
                format!("shot {} is a splay", shot.0)
            }
            LiveCommand::SetCurrentStation(name) => {
                let st = self.writable()?.station_or_new(trip, &name)?;
                self.edit(&Edit::SetCurrentStation {
                    trip,
                    station: Some(st),
                })?;
                format!("current station is {name}")
            }
            LiveCommand::SetNextStation(name) => {
                let said = match &name {
                    Some(n) => format!("the next leg reaches {n}"),
                    None => "the next leg's station will be numbered".to_string(),
                };
                self.edit(&Edit::SetNextStation { trip, name })?;
                said
            }
            LiveCommand::RenameStation { station, name } => {
                let id = self
                    .writable()?
                    .find_station(&station)?
                    .ok_or_else(|| CommandError::NoStation(station.clone()))?;
                self.edit(&Edit::RenameStation {
                    station: id,
                    name: name.clone(),
                })?;
                format!("station {station} renamed {name}")
            }
            LiveCommand::StartScan { drive_ms } => {
                let run = self.writable()?.start_scan(trip, drive_ms)?;
                match drive_ms {
                    Some(ms) => format!(
                        "scan run {run} open, a shot every {:.1} s",
                        ms as f64 / 1000.0
                    ),
                    None => format!("scan run {run} open: every shot is a splay"),
                }
            }
            LiveCommand::StopScan => match self.writable()?.stop_scan(trip)? {
                Some(run) => format!("scan run {run} closed"),
                None => "no scan run was open".into(),
            },
            LiveCommand::SetTripDetails {
                name,
                team,
                declination_deg,
            } => {
                self.edit(&Edit::SetTripDetails {
                    trip,
                    name: name.clone(),
                    team,
                    declination_deg,
                })?;
                return Ok(Done {
                    message: format!("trip {name:?}: declination {declination_deg:+.2}°"),
                    renamed_trip: Some(name),
                });
            }
            LiveCommand::Undo => {
                let id = self.undo.pop().ok_or(CommandError::NothingToUndo)?;
                let undone = self
                    .writable()
                    .and_then(|s| s.undo(id).map_err(CommandError::from));
                if let Err(e) = undone {
                    self.undo.push(id);
                    return Err(e);
                }
                format!("edit {} undone", id.0)
            }
        };
        Ok(Done::says(message))
    }
}
