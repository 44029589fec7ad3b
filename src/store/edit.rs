//! Reversible edits of the station log: delete and undelete a shot, move
//! shots to another station, rename a station, mark or unmark a leg, set
//! the current station, name the next station, change a trip's name, team
//! and declination, fix a station at known coordinates or remove its fix.
//!
//! Every edit writes a row to `edits` with the values before and after, in
//! the same transaction as the change, and can be undone. No edit touches a
//! shot's raw packets or its decoded readings. Undoing an edit (reading
//! its row back and putting back what it replaced) is in `edit/undo.rs`,
//! and is an edit too (`undo`, and its undo a `redo`), with the values it
//! writes in `edit/cells.rs`; a trip's edits in words, and which one
//! *Undo* and *Redo* take back, in `edit/history.rs`.

use rusqlite::{OptionalExtension, TransactionBehavior, params};
use serde::{Deserialize, Serialize};

use super::stations::name_of;
use super::{ShotRowId, StationId, Store, StoreError, TripId, now_utc};

mod cells;
mod history;
mod undo;

pub use history::{EditHistory, EditRow};

/// An edit's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EditId(pub i64);

/// A change to the log.
#[derive(Debug, Clone, PartialEq)]
pub enum Edit {
    /// Mark a shot deleted (it stays stored).
    DeleteShot(ShotRowId),
    /// Clear a shot's deleted mark.
    UndeleteShot(ShotRowId),
    /// Make these shots start from `station`.
    MoveShots {
        /// The shots.
        shots: Vec<ShotRowId>,
        /// The new from-station.
        station: StationId,
    },
    /// Rename a station.
    RenameStation {
        /// The station.
        station: StationId,
        /// Its new name (unique in its trip).
        name: String,
    },
    /// Join `station` into `into`: every shot from or to it, and every
    /// trip standing at it, now uses `into` (two names for one point, as a
    /// v2 log's trips or two teams' names leave them), and so does its fix
    /// when `into` has none (both fixed at different coordinates is
    /// [`StoreError::FixConflict`]: one point has one place). The emptied
    /// station keeps its row and name, so undoing puts everything back.
    JoinStations {
        /// The station that goes.
        station: StationId,
        /// The station that stays.
        into: StationId,
    },
    /// Make a shot a leg to `to`, or a splay with `None`.
    SetLeg {
        /// The shot.
        shot: ShotRowId,
        /// The station it reaches.
        to: Option<StationId>,
    },
    /// Make these shots one leg from `from` to `to`, and set the current
    /// station: what leg detection does, undone as one edit.
    MakeLeg {
        /// The trip.
        trip: TripId,
        /// The shots.
        shots: Vec<ShotRowId>,
        /// From station.
        from: StationId,
        /// To station.
        to: StationId,
        /// The current station afterwards.
        current: StationId,
    },
    /// Undo a leg that leg detection made (the shots were a resting sweep
    /// of a scan after all): the shots become splays of `station`, and the
    /// current station is `current`. Undone like a `MakeLeg`.
    UnmakeLeg {
        /// The trip.
        trip: TripId,
        /// The leg's shots.
        shots: Vec<ShotRowId>,
        /// Where they are splays now.
        station: StationId,
        /// The current station afterwards.
        current: StationId,
    },
    /// Set the trip's current station (new shots start there).
    SetCurrentStation {
        /// The trip.
        trip: TripId,
        /// The station, or none.
        station: Option<StationId>,
    },
    /// Name the station the trip's next leg reaches (`None`: the next new
    /// station is numbered). Leg detection uses the name once.
    SetNextStation {
        /// The trip.
        trip: TripId,
        /// The name, or none.
        name: Option<String>,
    },
    /// Fix a station at east, north, up (metres), replacing any fix it
    /// had, or (`None`) remove its fix. The source recorded is
    /// [`MANUAL_FIX`].
    SetFix {
        /// The station.
        station: StationId,
        /// Its coordinates, or none.
        position: Option<[f64; 3]>,
    },
    /// Change a trip's name, team and declination (the declination turns
    /// every shot's azimuth; the readings themselves are not touched).
    SetTripDetails {
        /// The trip.
        trip: TripId,
        /// Its new name (unique among trips).
        name: String,
        /// The team.
        team: String,
        /// Magnetic declination, degrees east.
        declination_deg: f64,
    },
}

/// The source of a fix set by [`Edit::SetFix`].
pub const MANUAL_FIX: &str = "hedgehog station --fix";

/// A station's fix row as an edit saves it, to put it back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FixRow {
    id: i64,
    east_m: f64,
    north_m: f64,
    up_m: f64,
    source: String,
    set_at: String,
}

/// What an edit replaced: its row's `kind` and `before` columns, read back
/// to undo it. Each variant is one kind (its name in snake case) and holds
/// the `before` JSON exactly as earlier versions wrote it, so old logs undo
/// the same way. Row ids are the raw `i64`s of the columns they restore.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "before", rename_all = "snake_case")]
enum Before {
    /// The shot's deleted mark (`target` is the shot).
    Deleted(bool),
    /// Each shot with the from-station it had.
    FromStation(Vec<(i64, Option<i64>)>),
    /// The station's name (`target` is the station).
    StationName(String),
    /// The shot's to-station (`target` is the shot).
    ToStation(Option<i64>),
    /// The shots and trips that used the joined station (`target`).
    JoinStations {
        /// Shots that started from it.
        from: Vec<i64>,
        /// Shots that reached it.
        to: Vec<i64>,
        /// Trips standing at it.
        standing: Vec<i64>,
        /// Its fix went to the station it was joined into (written only
        /// when it did, so a join with no fix keeps the format older logs
        /// hold; absent: false).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        fix_moved: bool,
    },
    /// Each shot's to-station and scan run, and the trip's (`target`) open
    /// scan run and current station.
    MarkScan {
        /// `(shot, to_station, scan_run)`.
        shots: Vec<(i64, Option<i64>, Option<i64>)>,
        /// The scan run that was open.
        open: Option<i64>,
        /// The current station.
        current: Option<i64>,
    },
    /// Each shot's stations and the trip's (`target`) current station; a
    /// leg made or unmade.
    MakeLeg {
        /// `(shot, from_station, to_station)`.
        shots: Vec<(i64, Option<i64>, Option<i64>)>,
        /// The current station.
        current: Option<i64>,
    },
    /// The trip's (`target`) current station.
    CurrentStation(Option<i64>),
    /// The name the trip (`target`) had for its next station.
    NextStation(Option<String>),
    /// The station's (`target`) fix, if it had one.
    Fix(Option<FixRow>),
    /// The trip's (`target`) details.
    TripDetails {
        /// Its name.
        name: String,
        /// Its team.
        team: String,
        /// Its declination, degrees east.
        declination_deg: f64,
    },
    /// An undo of edit `target`: the values it replaced (undoing it is a
    /// redo).
    Undo(Vec<cells::Cell>),
    /// A redo: the undo of undo `target`, with the values it replaced.
    Redo(Vec<cells::Cell>),
}

/// The `after` column of a `join_stations` edit.
#[derive(Serialize)]
struct JoinedInto {
    into: i64,
}

/// The `after` column of a `mark_scan` edit.
#[derive(Serialize)]
struct ScanRun {
    run: i64,
}

/// The `after` column of a `make_leg` edit: `(shot, from, to)` and the
/// current station.
#[derive(Serialize)]
struct LegAfter {
    shots: Vec<(i64, i64, Option<i64>)>,
    current: i64,
}

/// The `after` column of a `trip_details` edit.
#[derive(Serialize)]
struct TripAfter<'a> {
    name: &'a str,
    team: &'a str,
    declination_deg: f64,
}

/// Writes an edit's row: its kind and `before` from `before`, and what it
/// set, in the transaction of the change.
fn record(
    tx: &rusqlite::Connection,
    at: &str,
    target: i64,
    before: &Before,
    after: &impl Serialize,
) -> Result<EditId, StoreError> {
    let tagged = serde_json::to_value(before).map_err(|e| StoreError::Invalid(e.to_string()))?;
    let after = serde_json::to_string(after).map_err(|e| StoreError::Invalid(e.to_string()))?;
    tx.execute(
        "INSERT INTO edits (at, kind, target, before, after) VALUES (?1, ?2, ?3, ?4, ?5)",
        params![
            at,
            tagged["kind"].as_str(),
            target,
            tagged["before"].to_string(),
            after
        ],
    )?;
    Ok(EditId(tx.last_insert_rowid()))
}

/// Sets a trip's current station, returning the one it replaces.
fn swap_current(
    tx: &rusqlite::Connection,
    trip: TripId,
    station: Option<i64>,
) -> Result<Option<i64>, StoreError> {
    let was: Option<i64> = tx
        .query_row(
            "SELECT current_station FROM trip_state WHERE trip_id = ?1",
            [trip.0],
            |r| r.get(0),
        )
        .optional()?
        .flatten();
    tx.execute(
        "INSERT INTO trip_state (trip_id, current_station) VALUES (?1, ?2)
         ON CONFLICT(trip_id) DO UPDATE SET current_station = ?2",
        params![trip.0, station],
    )?;
    Ok(was)
}

impl Store {
    /// Confirms after the fact that shots `from..=to` (or `from` onward when
    /// `to` is `None`, leaving the run open for the shots still to come)
    /// were a scan: they join a new scan run and become splays, undoing any
    /// leg made of them. One reversible edit.
    pub fn mark_scan(
        &mut self,
        trip: TripId,
        from: ShotRowId,
        to: Option<ShotRowId>,
    ) -> Result<(i64, EditId), StoreError> {
        let tx = self
            .conn()
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let at = now_utc();
        tx.execute(
            "INSERT INTO scan_runs (trip_id, started_at, stopped_at) VALUES (?1, ?2, ?3)",
            params![trip.0, at, to.map(|_| at.clone())],
        )?;
        let run = tx.last_insert_rowid();
        let rows: Vec<(i64, Option<i64>, Option<i64>)> = {
            let mut st = tx.prepare(
                "SELECT id, to_station, scan_run FROM shots
                 WHERE trip_id = ?1 AND id >= ?2 AND (?3 IS NULL OR id <= ?3) ORDER BY id",
            )?;
            st.query_map(params![trip.0, from.0, to.map(|t| t.0)], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?))
            })?
            .collect::<Result<_, _>>()?
        };
        if rows.is_empty() {
            return Err(StoreError::NotFound {
                what: "shot",
                id: from.0,
            });
        }
        for (id, _, _) in &rows {
            tx.execute(
                "UPDATE shots SET scan_run = ?2, to_station = NULL WHERE id = ?1",
                params![id, run],
            )?;
        }
        let (was_open, was_current): (Option<i64>, Option<i64>) = tx
            .query_row(
                "SELECT scan_run, current_station FROM trip_state WHERE trip_id = ?1",
                [trip.0],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()?
            .unwrap_or((None, None));
        // The surveyor stood where the scan was taken: legs made of it are
        // gone, so that is the current station again.
        let scan_station: Option<i64> = tx.query_row(
            "SELECT from_station FROM shots WHERE id = ?1",
            [rows[0].0],
            |r| r.get(0),
        )?;
        if scan_station.is_some() {
            tx.execute(
                "INSERT INTO trip_state (trip_id, current_station) VALUES (?1, ?2)
                 ON CONFLICT(trip_id) DO UPDATE SET current_station = ?2",
                params![trip.0, scan_station],
            )?;
        }
        if to.is_none() {
            tx.execute(
                "INSERT INTO trip_state (trip_id, scan_run) VALUES (?1, ?2)
                 ON CONFLICT(trip_id) DO UPDATE SET scan_run = ?2",
                params![trip.0, run],
            )?;
        }
        let before = Before::MarkScan {
            shots: rows,
            open: was_open,
            current: was_current,
        };
        let edit = record(&tx, &at, trip.0, &before, &ScanRun { run })?;
        tx.commit()?;
        Ok((run, edit))
    }

    /// Applies an edit and records it.
    pub fn edit(&mut self, edit: &Edit) -> Result<EditId, StoreError> {
        // Its own transaction, or a savepoint inside the caller's
        // ([`Store::atomically`]: leg decisions with their bookkeeping).
        let tx = super::Nested::begin(self.conn())?;
        let shot_exists = |id: ShotRowId| -> Result<(), StoreError> {
            let n: i64 = tx.query_row("SELECT count(*) FROM shots WHERE id = ?1", [id.0], |r| {
                r.get(0)
            })?;
            if n == 0 {
                Err(StoreError::NotFound {
                    what: "shot",
                    id: id.0,
                })
            } else {
                Ok(())
            }
        };
        let at = now_utc();
        // A leg from `from` to `to`, or (`to` None) its shots made splays of
        // `from`; with the trip's current station, one `make_leg` record.
        let set_leg = |trip: TripId,
                       shots: &[ShotRowId],
                       from: StationId,
                       to: Option<StationId>,
                       current: StationId|
         -> Result<EditId, StoreError> {
            let mut before = Vec::new();
            for id in shots {
                shot_exists(*id)?;
                let (f, t): (Option<i64>, Option<i64>) = tx.query_row(
                    "SELECT from_station, to_station FROM shots WHERE id = ?1",
                    [id.0],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )?;
                before.push((id.0, f, t));
                tx.execute(
                    "UPDATE shots SET from_station = ?2, to_station = ?3 WHERE id = ?1",
                    params![id.0, from.0, to.map(|t| t.0)],
                )?;
            }
            let was = swap_current(&tx, trip, Some(current.0))?;
            let after = LegAfter {
                shots: shots
                    .iter()
                    .map(|id| (id.0, from.0, to.map(|t| t.0)))
                    .collect(),
                current: current.0,
            };
            let before = Before::MakeLeg {
                shots: before,
                current: was,
            };
            record(&tx, &at, trip.0, &before, &after)
        };
        let id = match edit {
            Edit::DeleteShot(id) | Edit::UndeleteShot(id) => {
                shot_exists(*id)?;
                let was: bool =
                    tx.query_row("SELECT deleted FROM shots WHERE id = ?1", [id.0], |r| {
                        r.get(0)
                    })?;
                let now = matches!(edit, Edit::DeleteShot(_));
                tx.execute(
                    "UPDATE shots SET deleted = ?2 WHERE id = ?1",
                    params![id.0, now],
                )?;
                record(&tx, &at, id.0, &Before::Deleted(was), &now)?
            }
            Edit::MoveShots { shots, station } => {
                let mut before = Vec::new();
                for id in shots {
                    shot_exists(*id)?;
                    let was: Option<i64> = tx.query_row(
                        "SELECT from_station FROM shots WHERE id = ?1",
                        [id.0],
                        |r| r.get(0),
                    )?;
                    before.push((id.0, was));
                    tx.execute(
                        "UPDATE shots SET from_station = ?2 WHERE id = ?1",
                        params![id.0, station.0],
                    )?;
                }
                let after: Vec<(i64, i64)> = shots.iter().map(|id| (id.0, station.0)).collect();
                record(&tx, &at, 0, &Before::FromStation(before), &after)?
            }
            Edit::RenameStation { station, name } => {
                let was = name_of(&tx, *station)?;
                if name.trim().is_empty() {
                    return Err(StoreError::Invalid("a station needs a name".into()));
                }
                let taken: i64 = tx.query_row(
                    "SELECT count(*) FROM stations WHERE name = ?1 AND id != ?2",
                    params![name, station.0],
                    |r| r.get(0),
                )?;
                if taken > 0 {
                    return Err(StoreError::StationExists(name.clone()));
                }
                tx.execute(
                    "UPDATE stations SET name = ?2 WHERE id = ?1",
                    params![station.0, name],
                )?;
                record(&tx, &at, station.0, &Before::StationName(was), name)?
            }
            Edit::JoinStations { station, into } => {
                for id in [station, into] {
                    let n: i64 =
                        tx.query_row("SELECT count(*) FROM stations WHERE id = ?1", [id.0], |r| {
                            r.get(0)
                        })?;
                    if n == 0 {
                        return Err(StoreError::NotFound {
                            what: "station",
                            id: id.0,
                        });
                    }
                }
                if station == into {
                    return Err(StoreError::Invalid(
                        "a station cannot be joined into itself".into(),
                    ));
                }
                let ids = |sql: &str| -> Result<Vec<i64>, StoreError> {
                    let mut st = tx.prepare(sql)?;
                    let v = st
                        .query_map([station.0], |r| r.get(0))?
                        .collect::<Result<Vec<i64>, _>>()?;
                    Ok(v)
                };
                let from = ids("SELECT id FROM shots WHERE from_station = ?1")?;
                let to = ids("SELECT id FROM shots WHERE to_station = ?1")?;
                let standing = ids("SELECT trip_id FROM trip_state WHERE current_station = ?1")?;
                // One point, one fix: the joined station's goes with it.
                let fix_moved = match (
                    super::fixes::fix_of(&tx, *station)?,
                    super::fixes::fix_of(&tx, *into)?,
                ) {
                    (Some(_), None) => {
                        tx.execute(
                            "UPDATE fixes SET station_id = ?2 WHERE station_id = ?1",
                            params![station.0, into.0],
                        )?;
                        true
                    }
                    (Some(f), Some(g)) if !super::fixes::same_fix(f.position, g.position) => {
                        return Err(StoreError::FixConflict(Box::new(super::FixConflict {
                            station: g.name,
                            stored: g.position,
                            stored_from: g.source,
                            new: f.position,
                            new_from: format!(
                                "joining station {:?} (fixed from {})",
                                f.name, f.source
                            ),
                        })));
                    }
                    _ => false,
                };
                tx.execute(
                    "UPDATE shots SET from_station = ?2 WHERE from_station = ?1",
                    params![station.0, into.0],
                )?;
                tx.execute(
                    "UPDATE shots SET to_station = ?2 WHERE to_station = ?1",
                    params![station.0, into.0],
                )?;
                tx.execute(
                    "UPDATE trip_state SET current_station = ?2 WHERE current_station = ?1",
                    params![station.0, into.0],
                )?;
                record(
                    &tx,
                    &at,
                    station.0,
                    &Before::JoinStations {
                        from,
                        to,
                        standing,
                        fix_moved,
                    },
                    &JoinedInto { into: into.0 },
                )?
            }
            Edit::SetLeg { shot, to } => {
                shot_exists(*shot)?;
                let was: Option<i64> = tx.query_row(
                    "SELECT to_station FROM shots WHERE id = ?1",
                    [shot.0],
                    |r| r.get(0),
                )?;
                tx.execute(
                    "UPDATE shots SET to_station = ?2 WHERE id = ?1",
                    params![shot.0, to.map(|s| s.0)],
                )?;
                record(&tx, &at, shot.0, &Before::ToStation(was), &to.map(|s| s.0))?
            }
            Edit::MakeLeg {
                trip,
                shots,
                from,
                to,
                current,
            } => set_leg(*trip, shots, *from, Some(*to), *current)?,
            // Recorded as a leg edit: undoing it puts the leg back.
            Edit::UnmakeLeg {
                trip,
                shots,
                station,
                current,
            } => set_leg(*trip, shots, *station, None, *current)?,
            Edit::SetCurrentStation { trip, station } => {
                let was = swap_current(&tx, *trip, station.map(|s| s.0))?;
                record(
                    &tx,
                    &at,
                    trip.0,
                    &Before::CurrentStation(was),
                    &station.map(|s| s.0),
                )?
            }
            Edit::SetNextStation { trip, name } => {
                let name = name.as_deref().map(str::trim);
                if name.is_some_and(str::is_empty) {
                    return Err(StoreError::Invalid(
                        "the next station needs a name (or none, to number it)".into(),
                    ));
                }
                let was: Option<String> = tx
                    .query_row(
                        "SELECT next_station FROM trip_state WHERE trip_id = ?1",
                        [trip.0],
                        |r| r.get(0),
                    )
                    .optional()?
                    .flatten();
                tx.execute(
                    "INSERT INTO trip_state (trip_id, next_station) VALUES (?1, ?2)
                     ON CONFLICT(trip_id) DO UPDATE SET next_station = ?2",
                    params![trip.0, name],
                )?;
                record(&tx, &at, trip.0, &Before::NextStation(was), &name)?
            }
            Edit::SetFix { station, position } => {
                let name = name_of(&tx, *station)?;
                if let Some(p) = position {
                    super::fixes::check_position(&name, *p)?;
                }
                let was = cells::fix_row(&tx, station.0)?;
                tx.execute("DELETE FROM fixes WHERE station_id = ?1", [station.0])?;
                if let Some(p) = position {
                    tx.execute(
                        "INSERT INTO fixes (station_id, east_m, north_m, up_m, source, set_at)
                         VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                        params![station.0, p[0], p[1], p[2], MANUAL_FIX, at],
                    )?;
                }
                record(&tx, &at, station.0, &Before::Fix(was), position)?
            }
            Edit::SetTripDetails {
                trip,
                name,
                team,
                declination_deg,
            } => {
                if !declination_deg.is_finite() || declination_deg.abs() > 180.0 {
                    return Err(StoreError::Invalid(format!(
                        "declination {declination_deg}° is not within ±180°"
                    )));
                }
                if name.trim().is_empty() {
                    return Err(StoreError::Invalid("a trip needs a name".into()));
                }
                let (was_name, was_team, was_decl): (String, String, f64) = tx
                    .query_row(
                        "SELECT name, team, declination_deg FROM trips WHERE id = ?1",
                        [trip.0],
                        |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
                    )
                    .optional()?
                    .ok_or(StoreError::NotFound {
                        what: "trip",
                        id: trip.0,
                    })?;
                let taken: i64 = tx.query_row(
                    "SELECT count(*) FROM trips WHERE name = ?1 AND id != ?2",
                    params![name, trip.0],
                    |r| r.get(0),
                )?;
                if taken > 0 {
                    return Err(StoreError::TripExists(name.clone()));
                }
                tx.execute(
                    "UPDATE trips SET name = ?2, team = ?3, declination_deg = ?4 WHERE id = ?1",
                    params![trip.0, name, team, declination_deg],
                )?;
                let before = Before::TripDetails {
                    name: was_name,
                    team: was_team,
                    declination_deg: was_decl,
                };
                let after = TripAfter {
                    name,
                    team,
                    declination_deg: *declination_deg,
                };
                record(&tx, &at, trip.0, &before, &after)?
            }
        };
        tx.commit()?;
        Ok(id)
    }
}
