//! Reversible edits of the station log: delete and undelete a shot, move
//! shots to another station, rename a station, mark or unmark a leg, set
//! the current station, name the next station, change a trip's name, team
//! and declination.
//!
//! Every edit writes a row to `edits` with the values before and after, in
//! the same transaction as the change, and can be undone. No edit touches a
//! shot's raw packets or its decoded readings.

use rusqlite::{OptionalExtension, TransactionBehavior, params};
use serde_json::{Value, json};

use super::{ShotRowId, StationId, Store, StoreError, TripId, now_utc};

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
    /// v2 log's trips or two teams' names leave them). The emptied station
    /// keeps its row and name, so undoing puts everything back.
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

/// Sets a trip's current station, returning the one it replaces.
fn swap_current(
    tx: &rusqlite::Transaction<'_>,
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
        let before: Vec<Value> = rows.iter().map(|(id, t, r)| json!([id, t, r])).collect();
        tx.execute(
            "INSERT INTO edits (at, kind, target, before, after) VALUES (?1, 'mark_scan', ?2, ?3, ?4)",
            params![
                at,
                trip.0,
                json!({"shots": before, "open": was_open, "current": was_current}).to_string(),
                json!({"run": run}).to_string()
            ],
        )?;
        let edit = EditId(tx.last_insert_rowid());
        tx.commit()?;
        Ok((run, edit))
    }

    /// Sets a shot's from-station without recording an edit: the survey
    /// model's first placement of a new shot (not a change by the user).
    pub fn place_shot(&mut self, shot: ShotRowId, station: StationId) -> Result<(), StoreError> {
        self.conn().execute(
            "UPDATE shots SET from_station = ?2 WHERE id = ?1 AND to_station IS NULL",
            params![shot.0, station.0],
        )?;
        Ok(())
    }

    /// Every station of the cave, by id.
    pub fn cave_station_names(&self) -> Result<Vec<(StationId, String)>, StoreError> {
        let mut st = self
            .conn_ref()
            .prepare("SELECT id, name FROM stations ORDER BY id")?;
        let v = st
            .query_map([], |r| Ok((StationId(r.get(0)?), r.get(1)?)))?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(v)
    }

    /// The stations a trip uses: those its shots start from or reach, the
    /// ones it named first, and its current station.
    pub fn station_names(&mut self, trip: TripId) -> Result<Vec<(StationId, String)>, StoreError> {
        let mut st = self.conn().prepare(
            "SELECT id, name FROM stations WHERE first_trip_id = ?1
                OR id IN (SELECT from_station FROM shots WHERE trip_id = ?1)
                OR id IN (SELECT to_station FROM shots WHERE trip_id = ?1)
                OR id IN (SELECT current_station FROM trip_state WHERE trip_id = ?1)
             ORDER BY id",
        )?;
        let v = st
            .query_map([trip.0], |r| Ok((StationId(r.get(0)?), r.get(1)?)))?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(v)
    }

    /// The cave's station of that name, created if new (then `trip` is
    /// the trip that named it first).
    pub fn station(&mut self, trip: TripId, name: &str) -> Result<StationId, StoreError> {
        let c = self.conn();
        c.execute(
            "INSERT OR IGNORE INTO stations (name, first_trip_id) VALUES (?1, ?2)",
            params![name, trip.0],
        )?;
        Ok(StationId(c.query_row(
            "SELECT id FROM stations WHERE name = ?1",
            params![name],
            |r| r.get(0),
        )?))
    }

    /// The cave's origin: the station chosen as origin, else the station
    /// named `0`, else the first station named; `None` in an empty cave.
    pub fn cave_origin(&self) -> Result<Option<String>, StoreError> {
        let chosen: Option<String> = self
            .conn_ref()
            .query_row(
                "SELECT s.name FROM cave_state c JOIN stations s ON s.id = c.origin_station",
                [],
                |r| r.get(0),
            )
            .optional()?;
        if chosen.is_some() {
            return Ok(chosen);
        }
        Ok(self
            .conn_ref()
            .query_row(
                "SELECT name FROM stations ORDER BY name != '0', id LIMIT 1",
                [],
                |r| r.get(0),
            )
            .optional()?)
    }

    /// Chooses the cave's origin station (the import of a survey that
    /// names one when the cave has none yet).
    pub fn set_cave_origin(&mut self, station: StationId) -> Result<(), StoreError> {
        self.conn().execute(
            "INSERT INTO cave_state (id, origin_station) VALUES (1, ?1)
             ON CONFLICT(id) DO UPDATE SET origin_station = ?1",
            [station.0],
        )?;
        Ok(())
    }

    /// The cave's station of that name, if there is one.
    pub fn find_station(&self, name: &str) -> Result<Option<StationId>, StoreError> {
        Ok(self
            .conn_ref()
            .query_row("SELECT id FROM stations WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?
            .map(StationId))
    }

    /// The trips whose shots start from or reach a station, oldest first.
    pub fn station_trips(&self, station: StationId) -> Result<Vec<TripId>, StoreError> {
        let mut st = self.conn_ref().prepare(
            "SELECT DISTINCT trip_id FROM shots WHERE from_station = ?1 OR to_station = ?1
             ORDER BY trip_id",
        )?;
        let v = st
            .query_map([station.0], |r| Ok(TripId(r.get(0)?)))?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(v)
    }

    /// A station's name.
    pub fn station_name(&mut self, station: StationId) -> Result<String, StoreError> {
        self.conn()
            .query_row(
                "SELECT name FROM stations WHERE id = ?1",
                [station.0],
                |r| r.get(0),
            )
            .optional()?
            .ok_or(StoreError::NotFound {
                what: "station",
                id: station.0,
            })
    }

    /// The name the caver gave the station the trip's next leg reaches,
    /// not yet used by a leg.
    pub fn next_station(&mut self, trip: TripId) -> Result<Option<String>, StoreError> {
        Ok(self
            .conn()
            .query_row(
                "SELECT next_station FROM trip_state WHERE trip_id = ?1",
                [trip.0],
                |r| r.get::<_, Option<String>>(0),
            )
            .optional()?
            .flatten())
    }

    /// Leg detection used the next station's name (`now` `None`), or a
    /// revision gave it back: sets it to `now` when it is still `was`, so
    /// a name the caver gave meanwhile is kept. Not an edit: the caver's
    /// own [`Edit::SetNextStation`] is. Returns whether it was set.
    pub fn follow_next_station(
        &mut self,
        trip: TripId,
        was: Option<&str>,
        now: Option<&str>,
    ) -> Result<bool, StoreError> {
        let n = self.conn().execute(
            "UPDATE trip_state SET next_station = ?3 WHERE trip_id = ?1 AND next_station IS ?2",
            params![trip.0, was, now],
        )?;
        Ok(n > 0)
    }

    /// The trip's current station.
    pub fn current_station(&mut self, trip: TripId) -> Result<Option<StationId>, StoreError> {
        Ok(self
            .conn()
            .query_row(
                "SELECT current_station FROM trip_state WHERE trip_id = ?1",
                [trip.0],
                |r| r.get::<_, Option<i64>>(0),
            )
            .optional()?
            .flatten()
            .map(StationId))
    }

    /// Applies an edit and records it.
    pub fn edit(&mut self, edit: &Edit) -> Result<EditId, StoreError> {
        let tx = self
            .conn()
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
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
        let (kind, target, before, after) = match edit {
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
                ("deleted", id.0, json!(was), json!(now))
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
                    before.push(json!([id.0, was]));
                    tx.execute(
                        "UPDATE shots SET from_station = ?2 WHERE id = ?1",
                        params![id.0, station.0],
                    )?;
                }
                let after: Vec<Value> = shots.iter().map(|id| json!([id.0, station.0])).collect();
                ("from_station", 0, Value::Array(before), Value::Array(after))
            }
            Edit::RenameStation { station, name } => {
                let was: String = tx
                    .query_row(
                        "SELECT name FROM stations WHERE id = ?1",
                        [station.0],
                        |r| r.get(0),
                    )
                    .optional()?
                    .ok_or(StoreError::NotFound {
                        what: "station",
                        id: station.0,
                    })?;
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
                ("station_name", station.0, json!(was), json!(name))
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
                (
                    "join_stations",
                    station.0,
                    json!({"from": from, "to": to, "standing": standing}),
                    json!({"into": into.0}),
                )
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
                ("to_station", shot.0, json!(was), json!(to.map(|s| s.0)))
            }
            Edit::MakeLeg {
                trip,
                shots,
                from,
                to,
                current,
            } => {
                let mut before = Vec::new();
                for id in shots {
                    shot_exists(*id)?;
                    let (f, t): (Option<i64>, Option<i64>) = tx.query_row(
                        "SELECT from_station, to_station FROM shots WHERE id = ?1",
                        [id.0],
                        |r| Ok((r.get(0)?, r.get(1)?)),
                    )?;
                    before.push(json!([id.0, f, t]));
                    tx.execute(
                        "UPDATE shots SET from_station = ?2, to_station = ?3 WHERE id = ?1",
                        params![id.0, from.0, to.0],
                    )?;
                }
                let was = swap_current(&tx, *trip, Some(current.0))?;
                let after: Vec<Value> =
                    shots.iter().map(|id| json!([id.0, from.0, to.0])).collect();
                (
                    "make_leg",
                    trip.0,
                    json!({"shots": before, "current": was}),
                    json!({"shots": after, "current": current.0}),
                )
            }
            Edit::UnmakeLeg {
                trip,
                shots,
                station,
                current,
            } => {
                let mut before = Vec::new();
                for id in shots {
                    shot_exists(*id)?;
                    let (f, t): (Option<i64>, Option<i64>) = tx.query_row(
                        "SELECT from_station, to_station FROM shots WHERE id = ?1",
                        [id.0],
                        |r| Ok((r.get(0)?, r.get(1)?)),
                    )?;
                    before.push(json!([id.0, f, t]));
                    tx.execute(
                        "UPDATE shots SET from_station = ?2, to_station = NULL WHERE id = ?1",
                        params![id.0, station.0],
                    )?;
                }
                let was = swap_current(&tx, *trip, Some(current.0))?;
                let after: Vec<Value> = shots
                    .iter()
                    .map(|id| json!([id.0, station.0, Value::Null]))
                    .collect();
                // Recorded as a leg edit: undoing it puts the leg back.
                (
                    "make_leg",
                    trip.0,
                    json!({"shots": before, "current": was}),
                    json!({"shots": after, "current": current.0}),
                )
            }
            Edit::SetCurrentStation { trip, station } => {
                let was = swap_current(&tx, *trip, station.map(|s| s.0))?;
                (
                    "current_station",
                    trip.0,
                    json!(was),
                    json!(station.map(|s| s.0)),
                )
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
                ("next_station", trip.0, json!(was), json!(name))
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
                (
                    "trip_details",
                    trip.0,
                    json!({"name": was_name, "team": was_team, "declination_deg": was_decl}),
                    json!({"name": name, "team": team, "declination_deg": declination_deg}),
                )
            }
        };
        tx.execute(
            "INSERT INTO edits (at, kind, target, before, after) VALUES (?1, ?2, ?3, ?4, ?5)",
            params![
                now_utc(),
                kind,
                target,
                before.to_string(),
                after.to_string()
            ],
        )?;
        let id = EditId(tx.last_insert_rowid());
        tx.commit()?;
        Ok(id)
    }

    /// Undoes an edit: puts back the values it replaced.
    pub fn undo(&mut self, edit: EditId) -> Result<(), StoreError> {
        let tx = self
            .conn()
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let (kind, target, before, undone): (String, i64, String, bool) = tx
            .query_row(
                "SELECT kind, target, before, undone FROM edits WHERE id = ?1",
                [edit.0],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
            )
            .optional()?
            .ok_or(StoreError::NotFound {
                what: "edit",
                id: edit.0,
            })?;
        if undone {
            return Ok(());
        }
        let before: Value = serde_json::from_str(&before).unwrap_or(Value::Null);
        match kind.as_str() {
            "deleted" => {
                tx.execute(
                    "UPDATE shots SET deleted = ?2 WHERE id = ?1",
                    params![target, before.as_bool().unwrap_or(false)],
                )?;
            }
            "from_station" => {
                for pair in before.as_array().into_iter().flatten() {
                    tx.execute(
                        "UPDATE shots SET from_station = ?2 WHERE id = ?1",
                        params![pair[0].as_i64(), pair[1].as_i64()],
                    )?;
                }
            }
            "station_name" => {
                tx.execute(
                    "UPDATE stations SET name = ?2 WHERE id = ?1",
                    params![target, before.as_str().unwrap_or_default()],
                )?;
            }
            "to_station" => {
                tx.execute(
                    "UPDATE shots SET to_station = ?2 WHERE id = ?1",
                    params![target, before.as_i64()],
                )?;
            }
            "join_stations" => {
                for (key, sql) in [
                    ("from", "UPDATE shots SET from_station = ?2 WHERE id = ?1"),
                    ("to", "UPDATE shots SET to_station = ?2 WHERE id = ?1"),
                    (
                        "standing",
                        "UPDATE trip_state SET current_station = ?2 WHERE trip_id = ?1",
                    ),
                ] {
                    for id in before[key].as_array().into_iter().flatten() {
                        tx.execute(sql, params![id.as_i64(), target])?;
                    }
                }
            }
            "mark_scan" => {
                for t in before["shots"].as_array().into_iter().flatten() {
                    tx.execute(
                        "UPDATE shots SET to_station = ?2, scan_run = ?3 WHERE id = ?1",
                        params![t[0].as_i64(), t[1].as_i64(), t[2].as_i64()],
                    )?;
                }
                tx.execute(
                    "UPDATE trip_state SET scan_run = ?2, current_station = ?3 WHERE trip_id = ?1",
                    params![target, before["open"].as_i64(), before["current"].as_i64()],
                )?;
            }
            "make_leg" => {
                for t in before["shots"].as_array().into_iter().flatten() {
                    tx.execute(
                        "UPDATE shots SET from_station = ?2, to_station = ?3 WHERE id = ?1",
                        params![t[0].as_i64(), t[1].as_i64(), t[2].as_i64()],
                    )?;
                }
                tx.execute(
                    "UPDATE trip_state SET current_station = ?2 WHERE trip_id = ?1",
                    params![target, before["current"].as_i64()],
                )?;
            }
            "next_station" => {
                tx.execute(
                    "UPDATE trip_state SET next_station = ?2 WHERE trip_id = ?1",
                    params![target, before.as_str()],
                )?;
            }
            "current_station" => {
                tx.execute(
                    "UPDATE trip_state SET current_station = ?2 WHERE trip_id = ?1",
                    params![target, before.as_i64()],
                )?;
            }
            "trip_details" => {
                let name = before["name"].as_str().unwrap_or_default();
                let taken: i64 = tx.query_row(
                    "SELECT count(*) FROM trips WHERE name = ?1 AND id != ?2",
                    params![name, target],
                    |r| r.get(0),
                )?;
                if taken > 0 {
                    return Err(StoreError::TripExists(name.to_string()));
                }
                tx.execute(
                    "UPDATE trips SET name = ?2, team = ?3, declination_deg = ?4 WHERE id = ?1",
                    params![
                        target,
                        name,
                        before["team"].as_str().unwrap_or_default(),
                        before["declination_deg"].as_f64().unwrap_or(0.0)
                    ],
                )?;
            }
            _ => {}
        }
        tx.execute("UPDATE edits SET undone = 1 WHERE id = ?1", [edit.0])?;
        tx.commit()?;
        Ok(())
    }
}
