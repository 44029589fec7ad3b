//! Undoing an edit: reads an edit's row back (its `kind` and `before`
//! columns, as [`super::Before`]) and puts back the values it replaced, in
//! one transaction, marking the row undone. An edit already undone is left
//! as it is; a row whose `before` cannot be read is a typed corruption
//! error, never a default.
//!
//! It does not make edits or write their rows (that is [`super`]), and
//! does not redo an undone edit.

use rusqlite::{OptionalExtension, TransactionBehavior, params};

use super::{Before, EditId};
use crate::store::{Corruption, Store, StoreError};

impl Store {
    /// Undoes an edit: puts back the values it replaced.
    pub fn undo(&mut self, edit: EditId) -> Result<(), StoreError> {
        let path = self.path().to_path_buf();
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
        let before = read_before(&kind, &before).map_err(|source| StoreError::Corrupt {
            path,
            what: Corruption::Edit { edit, kind },
            source: Box::new(source.into()),
        })?;
        match before {
            Before::Deleted(was) => {
                tx.execute(
                    "UPDATE shots SET deleted = ?2 WHERE id = ?1",
                    params![target, was],
                )?;
            }
            Before::FromStation(shots) => {
                for (shot, from) in shots {
                    tx.execute(
                        "UPDATE shots SET from_station = ?2 WHERE id = ?1",
                        params![shot, from],
                    )?;
                }
            }
            Before::StationName(name) => {
                tx.execute(
                    "UPDATE stations SET name = ?2 WHERE id = ?1",
                    params![target, name],
                )?;
            }
            Before::ToStation(to) => {
                tx.execute(
                    "UPDATE shots SET to_station = ?2 WHERE id = ?1",
                    params![target, to],
                )?;
            }
            Before::JoinStations {
                from,
                to,
                standing,
                fix_moved,
            } => {
                if fix_moved {
                    let into: i64 = tx.query_row(
                        "SELECT json_extract(after, '$.into') FROM edits WHERE id = ?1",
                        [edit.0],
                        |r| r.get(0),
                    )?;
                    tx.execute(
                        "UPDATE fixes SET station_id = ?2 WHERE station_id = ?1",
                        params![into, target],
                    )?;
                }
                for (ids, sql) in [
                    (from, "UPDATE shots SET from_station = ?2 WHERE id = ?1"),
                    (to, "UPDATE shots SET to_station = ?2 WHERE id = ?1"),
                    (
                        standing,
                        "UPDATE trip_state SET current_station = ?2 WHERE trip_id = ?1",
                    ),
                ] {
                    for id in ids {
                        tx.execute(sql, params![id, target])?;
                    }
                }
            }
            Before::MarkScan {
                shots,
                open,
                current,
            } => {
                for (shot, to, run) in shots {
                    tx.execute(
                        "UPDATE shots SET to_station = ?2, scan_run = ?3 WHERE id = ?1",
                        params![shot, to, run],
                    )?;
                }
                tx.execute(
                    "UPDATE trip_state SET scan_run = ?2, current_station = ?3 WHERE trip_id = ?1",
                    params![target, open, current],
                )?;
            }
            Before::MakeLeg { shots, current } => {
                for (shot, from, to) in shots {
                    tx.execute(
                        "UPDATE shots SET from_station = ?2, to_station = ?3 WHERE id = ?1",
                        params![shot, from, to],
                    )?;
                }
                tx.execute(
                    "UPDATE trip_state SET current_station = ?2 WHERE trip_id = ?1",
                    params![target, current],
                )?;
            }
            Before::NextStation(name) => {
                tx.execute(
                    "UPDATE trip_state SET next_station = ?2 WHERE trip_id = ?1",
                    params![target, name],
                )?;
            }
            Before::CurrentStation(current) => {
                tx.execute(
                    "UPDATE trip_state SET current_station = ?2 WHERE trip_id = ?1",
                    params![target, current],
                )?;
            }
            Before::Fix(was) => {
                tx.execute("DELETE FROM fixes WHERE station_id = ?1", [target])?;
                if let Some(f) = was {
                    tx.execute(
                        "INSERT INTO fixes (id, station_id, east_m, north_m, up_m, source, set_at)
                         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                        params![
                            f.id, target, f.east_m, f.north_m, f.up_m, f.source, f.set_at
                        ],
                    )?;
                }
            }
            Before::TripDetails {
                name,
                team,
                declination_deg,
            } => {
                let taken: i64 = tx.query_row(
                    "SELECT count(*) FROM trips WHERE name = ?1 AND id != ?2",
                    params![name, target],
                    |r| r.get(0),
                )?;
                if taken > 0 {
                    return Err(StoreError::TripExists(name));
                }
                tx.execute(
                    "UPDATE trips SET name = ?2, team = ?3, declination_deg = ?4 WHERE id = ?1",
                    params![target, name, team, declination_deg],
                )?;
            }
        }
        tx.execute("UPDATE edits SET undone = 1 WHERE id = ?1", [edit.0])?;
        tx.commit()?;
        Ok(())
    }
}

/// Reads an edit's `kind` and `before` columns back; an unknown kind or a
/// `before` of the wrong shape is an error, never a default.
fn read_before(kind: &str, before: &str) -> Result<Before, serde_json::Error> {
    let before: serde_json::Value = serde_json::from_str(before)?;
    serde_json::from_value(serde_json::json!({ "kind": kind, "before": before }))
}
