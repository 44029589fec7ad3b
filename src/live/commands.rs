//! What the surveyor asks of the station log from the window, and how each
//! ask becomes one of the store's reversible edits: [`LiveCommand`] (sent by
//! the panels), [`Editor`] (the worker's end of the store thread) and
//! [`CommandError`] (what went wrong, in words for the status line). *Undo*
//! and *Redo* name the edit they take back (the one the status bar shows:
//! the trip's newest, whoever made it); each is an edit of its own. Choosing a trip and exporting are
//! commands too, but not edits: the worker answers those itself.
//!
//! Every edit goes through the store thread (`store::writer`), the one
//! write path of the process: the logging session's when the window logs a
//! device (so its placement stage hears a *Stand at*, a next station's name
//! or a scan run as the edit commits), else one the editor starts at its
//! first edit. The editor runs on the model worker's thread, which waits
//! for the answer; the UI thread never does.

use std::path::{Path, PathBuf};

use crate::store::edit::{Edit, EditId};
use crate::store::writer::{StoreThread, StoreWriter, WriterGone};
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
    /// Join a station into another of the cave: two names for one point.
    JoinStations {
        /// The station that goes.
        station: String,
        /// The station that stays.
        into: String,
    },
    /// Open a scan run; with an interval, the daemon drives it.
    StartScan {
        /// Milliseconds between triggered shots.
        drive_ms: Option<u32>,
    },
    /// Close the scan run.
    StopScan,
    /// Undo this edit (the trip's newest, whoever made it: the status
    /// bar's *Undo*); the undo is an edit too.
    Undo(EditId),
    /// Take back this undo (the status bar's *Redo*).
    Redo(EditId),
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
    /// Reconstruct the walls of a scope (PMLS's model) at these voxel
    /// sizes, on a thread of its own (`crate::reconstruction`, as
    /// `hedgehog reconstruct`), and show the model in the 3D view.
    Reconstruct {
        /// The trip, its day or the whole cave.
        scope: crate::reconstruction::Scope,
        /// Voxel sizes, m, coarse to fine.
        voxels: Vec<f64>,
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
    /// *Undo* or *Redo* of an edit taken back already (by another window
    /// or process since the status bar showed it).
    #[error("edit {} was undone already; nothing changed", .0.0)]
    AlreadyUndone(EditId),
    /// *Redo* of an edit that is not an undo.
    #[error("edit {} is not an undo; nothing to redo", .0.0)]
    NotAnUndo(EditId),
    /// The command is not an edit of the trip (a trip choice, an export
    /// or a reconstruction, answered by the worker).
    #[error("not an edit of the trip in view")]
    NotAnEdit,
    /// The station log refused or failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The store thread has stopped (the session is closing).
    #[error(transparent)]
    Writer(#[from] WriterGone),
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
    /// *Reconstruct* while a reconstruction runs.
    #[error("a reconstruction is running: cancel it first, or wait for it")]
    Reconstructing,
    /// The reconstruction's thread could not be started.
    #[error("cannot start the reconstruction: {0}")]
    ReconstructThread(std::io::Error),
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

/// The worker's end of the store thread, and the edits made from this
/// window, newest last.
pub struct Editor {
    db: PathBuf,
    read_only: bool,
    writer: Option<StoreWriter>,
    /// The store thread this editor started itself (no session).
    own: Option<StoreThread>,
    undo: Vec<EditId>,
}

/// What one carried-out command did: its words, and the edit it made.
struct Outcome {
    done: Done,
    made: Option<EditId>,
}

impl Outcome {
    fn made(message: String, id: EditId) -> Outcome {
        Outcome {
            done: Done::says(message),
            made: Some(id),
        }
    }

    fn says(message: String) -> Outcome {
        Outcome {
            done: Done::says(message),
            made: None,
        }
    }
}

impl Editor {
    /// An editor of the log at `db` through `writer` (the logging
    /// session's store thread; `None`: one of its own, started at the
    /// first edit); a read-only one refuses every edit.
    pub fn new(db: &Path, read_only: bool, writer: Option<StoreWriter>) -> Editor {
        Editor {
            db: db.to_path_buf(),
            read_only,
            writer,
            own: None,
            undo: Vec::new(),
        }
    }

    /// How many edits this window made (undos and redos included).
    pub fn undoable(&self) -> usize {
        self.undo.len()
    }

    fn writer(&mut self) -> Result<&StoreWriter, CommandError> {
        if self.read_only {
            return Err(CommandError::ReadOnly);
        }
        if self.writer.is_none() {
            let (w, t) = StoreWriter::spawn(&self.db)?;
            self.own = Some(t);
            self.writer = Some(w);
        }
        self.writer.as_ref().ok_or(CommandError::Writer(WriterGone))
    }

    /// Carries out an edit command on trip `trip` (none: no trip in view),
    /// on the store thread, and waits for it.
    pub fn apply(&mut self, c: LiveCommand, trip: Option<TripId>) -> Result<Done, CommandError> {
        let trip = trip.ok_or(CommandError::NoTrip)?;
        if matches!(
            c,
            LiveCommand::SelectTrip(_)
                | LiveCommand::Export { .. }
                | LiveCommand::Reconstruct { .. }
        ) {
            return Err(CommandError::NotAnEdit);
        }
        let out = self.writer()?.call_telling(move |s| {
            let r = carry_out(s, c, trip);
            let told = r.is_ok().then_some(trip);
            (r, told)
        })??;
        if let Some(id) = out.made {
            self.undo.push(id);
        }
        Ok(out.done)
    }
}

impl Drop for Editor {
    /// Closes the store thread this editor started (after its edits).
    fn drop(&mut self) {
        self.writer = None;
        if let Some(t) = self.own.take() {
            t.join();
        }
    }
}

/// Carries out an edit command on the store thread.
fn carry_out(s: &mut Store, c: LiveCommand, trip: TripId) -> Result<Outcome, CommandError> {
    Ok(match c {
        LiveCommand::SelectTrip(_)
        | LiveCommand::Export { .. }
        | LiveCommand::Reconstruct { .. } => {
            return Err(CommandError::NotAnEdit);
        }
        LiveCommand::DeleteShot(id) => {
            let e = s.edit(&Edit::DeleteShot(id))?;
            Outcome::made(format!("shot {} deleted", id.0), e)
        }
        LiveCommand::UndeleteShot(id) => {
            let e = s.edit(&Edit::UndeleteShot(id))?;
            Outcome::made(format!("shot {} restored", id.0), e)
        }
        LiveCommand::MoveShots { shots, station } => {
            let st = s.station_or_new(trip, &station)?;
            let n = shots.len();
            let e = s.edit(&Edit::MoveShots { shots, station: st })?;
            Outcome::made(format!("{n} shot(s) moved to {station}"), e)
        }
        LiveCommand::MarkLeg { shot, to } => {
            let st = s.station_or_new(trip, &to)?;
            let e = s.edit(&Edit::SetLeg { shot, to: Some(st) })?;
            Outcome::made(format!("shot {} is a leg to {to}", shot.0), e)
        }
        LiveCommand::MarkSplay(shot) => {
            let e = s.edit(&Edit::SetLeg { shot, to: None })?;
            Outcome::made(format!("shot {} is a splay", shot.0), e)
        }
        LiveCommand::SetCurrentStation(name) => {
            let st = s.station_or_new(trip, &name)?;
            let e = s.edit(&Edit::SetCurrentStation {
                trip,
                station: Some(st),
            })?;
            Outcome::made(format!("current station is {name}"), e)
        }
        LiveCommand::SetNextStation(name) => {
            let said = match &name {
                Some(n) => format!("the next leg reaches {n}"),
                None => "the next leg's station will be numbered".to_string(),
            };
            let e = s.edit(&Edit::SetNextStation { trip, name })?;
            Outcome::made(said, e)
        }
        LiveCommand::RenameStation { station, name } => {
            let id = s
                .find_station(&station)?
                .ok_or_else(|| CommandError::NoStation(station.clone()))?;
            let e = s.edit(&Edit::RenameStation {
                station: id,
                name: name.clone(),
            })?;
            Outcome::made(format!("station {station} renamed {name}"), e)
        }
        LiveCommand::JoinStations { station, into } => {
            let find = |s: &Store, name: &str| {
                s.find_station(name)?
                    .ok_or_else(|| CommandError::NoStation(name.to_string()))
            };
            let (from, to) = (find(s, &station)?, find(s, &into)?);
            let e = s.edit(&Edit::JoinStations {
                station: from,
                into: to,
            })?;
            Outcome::made(format!("station {station} joined into {into}"), e)
        }
        LiveCommand::StartScan { drive_ms } => {
            let run = s.start_scan(trip, drive_ms)?;
            Outcome::says(match drive_ms {
                Some(ms) => format!(
                    "scan run {run} open, a shot every {:.1} s",
                    ms as f64 / 1000.0
                ),
                None => format!("scan run {run} open: every shot is a splay"),
            })
        }
        LiveCommand::StopScan => Outcome::says(match s.stop_scan(trip)? {
            Some(run) => format!("scan run {run} closed"),
            None => "no scan run was open".into(),
        }),
        LiveCommand::SetTripDetails {
            name,
            team,
            declination_deg,
        } => {
            let e = s.edit(&Edit::SetTripDetails {
                trip,
                name: name.clone(),
                team,
                declination_deg,
            })?;
            Outcome {
                done: Done {
                    message: format!("trip {name:?}: declination {declination_deg:+.2}°"),
                    renamed_trip: Some(name),
                },
                made: Some(e),
            }
        }
        LiveCommand::Undo(id) | LiveCommand::Redo(id) => {
            let redo = matches!(c, LiveCommand::Redo(_));
            let words = s
                .edit_history(trip, 200)?
                .row(id)
                .map(|r| r.words.clone())
                .unwrap_or_else(|| format!("edit {}", id.0));
            if redo {
                let kind: Option<String> = s.edit_kind(id)?;
                if kind.as_deref() != Some("undo") {
                    return Err(CommandError::NotAnUndo(id));
                }
            }
            let e = s.undo(id)?.ok_or(CommandError::AlreadyUndone(id))?;
            let what = if redo {
                format!("redone: {}", words.strip_prefix("undo: ").unwrap_or(&words))
            } else {
                format!("undone: {words}")
            };
            Outcome::made(format!("{what} (edit {})", e.0), e)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::TripState;
    use std::sync::{Arc, Mutex};

    fn temp_db(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("hedgehog-editor-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("log.sqlite")
    }

    #[test]
    fn edits_and_their_undo_go_through_the_store_thread_it_is_given() {
        let db = temp_db("session");
        let (w, thread) = StoreWriter::spawn(&db).unwrap();
        let trip = w.call(|s| s.trip_for_logging("day 1").unwrap()).unwrap();
        let heard: Arc<Mutex<Vec<TripState>>> = Arc::default();
        let h = heard.clone();
        w.listen(Box::new(move |_, st| {
            h.lock().unwrap().push(st.clone());
            true
        }));
        let mut ed = Editor::new(&db, false, Some(w.clone()));
        ed.apply(LiveCommand::SetCurrentStation("A3".into()), Some(trip))
            .unwrap();
        ed.apply(LiveCommand::SetNextStation(Some("B1".into())), Some(trip))
            .unwrap();
        assert_eq!(ed.undoable(), 2);
        // Undo takes back the trip's newest edit, named by its id.
        let newest = w
            .call(move |s| s.edit_history(trip, 10).unwrap().undo.unwrap())
            .unwrap();
        let done = ed.apply(LiveCommand::Undo(newest), Some(trip)).unwrap();
        assert!(
            done.message.starts_with("undone: the next leg reaches B1"),
            "{}",
            done.message
        );
        // The undo is an edit of its own; doing it twice changes nothing.
        assert_eq!(ed.undoable(), 3);
        assert!(matches!(
            ed.apply(LiveCommand::Undo(newest), Some(trip)),
            Err(CommandError::AlreadyUndone(_))
        ));
        // Each edit was told to the store thread's listener as it
        // committed: the current station, the name, the name taken back.
        let got: Vec<_> = heard
            .lock()
            .unwrap()
            .iter()
            .map(|s| (s.current.clone(), s.next.clone()))
            .collect();
        let a3 = Some("A3".to_string());
        assert_eq!(
            got,
            [
                (a3.clone(), None),
                (a3.clone(), Some("B1".to_string())),
                (a3, None)
            ]
        );
        drop(ed);
        // The editor started no store thread of its own: the session's is
        // still open.
        assert!(w.call(|_| ()).is_ok());
        thread.join();
    }

    #[test]
    fn a_window_without_a_session_writes_through_its_own_store_thread_and_a_watching_one_not_at_all()
     {
        let db = temp_db("own");
        let trip = Store::open(&db).unwrap().trip_for_logging("day 1").unwrap();
        let mut ed = Editor::new(&db, false, None);
        ed.apply(LiveCommand::SetCurrentStation("C7".into()), Some(trip))
            .unwrap();
        drop(ed);
        let mut s = Store::open_read_only(&db).unwrap();
        let st = s.trip_state(trip).unwrap();
        assert_eq!(st.current.as_deref(), Some("C7"));
        let mut watching = Editor::new(&db, true, None);
        let r = watching.apply(LiveCommand::SetCurrentStation("D1".into()), Some(trip));
        assert!(matches!(r, Err(CommandError::ReadOnly)), "{r:?}");
        assert!(matches!(
            watching.apply(LiveCommand::Undo(EditId(1)), Some(trip)),
            Err(CommandError::ReadOnly)
        ));
    }
}
