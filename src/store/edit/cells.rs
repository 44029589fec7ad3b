//! The values an undo puts back, one [`Cell`] each: a column of a shot, of
//! a trip's state or of a trip, a station's name, a station's fix. Every
//! edit's `before` is turned into the cells its undo writes
//! ([`writes_of`]); the undo reads what each cell holds first, so that the
//! undo's own row (an `undo` edit) holds what it replaced, and undoing
//! that (a `redo`) writes it back. Cells are written in order; what they
//! replaced is kept in the reverse order, so that writing it back undoes
//! them in the reverse order (a fix that moved from one station to another
//! moves back).
//!
//! It reads and writes only the rows an edit touched; it decides nothing
//! about which edit to undo (`super::history` says which).

use rusqlite::{Connection, OptionalExtension, params};
use serde::{Deserialize, Serialize};

use super::{Before, FixRow};
use crate::store::StoreError;

/// One value of the log an undo writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cell", rename_all = "snake_case")]
pub(super) enum Cell {
    /// A shot's deleted mark.
    Deleted {
        /// The shot.
        shot: i64,
        /// The mark.
        deleted: bool,
    },
    /// The station a shot starts from.
    FromStation {
        /// The shot.
        shot: i64,
        /// The station.
        station: Option<i64>,
    },
    /// The station a shot reaches (none: a splay).
    ToStation {
        /// The shot.
        shot: i64,
        /// The station.
        station: Option<i64>,
    },
    /// A shot's scan run.
    ScanRun {
        /// The shot.
        shot: i64,
        /// The run.
        run: Option<i64>,
    },
    /// A trip's current station.
    Current {
        /// The trip.
        trip: i64,
        /// The station.
        station: Option<i64>,
    },
    /// The name a trip gave its next station.
    Next {
        /// The trip.
        trip: i64,
        /// The name.
        name: Option<String>,
    },
    /// A trip's open scan run.
    OpenScan {
        /// The trip.
        trip: i64,
        /// The run.
        run: Option<i64>,
    },
    /// A station's name.
    StationName {
        /// The station.
        station: i64,
        /// Its name.
        name: String,
    },
    /// A station's fix row, or none.
    Fix {
        /// The station.
        station: i64,
        /// Its fix.
        fix: Option<FixRow>,
    },
    /// A trip's name, team and declination.
    TripDetails {
        /// The trip.
        trip: i64,
        /// Its name.
        name: String,
        /// Its team.
        team: String,
        /// Its declination, degrees east.
        declination_deg: f64,
    },
}

/// The fix row of a station, if it has one.
pub(super) fn fix_row(tx: &Connection, station: i64) -> Result<Option<FixRow>, StoreError> {
    Ok(tx
        .query_row(
            "SELECT id, east_m, north_m, up_m, source, set_at FROM fixes WHERE station_id = ?1",
            [station],
            |r| {
                Ok(FixRow {
                    id: r.get(0)?,
                    east_m: r.get(1)?,
                    north_m: r.get(2)?,
                    up_m: r.get(3)?,
                    source: r.get(4)?,
                    set_at: r.get(5)?,
                })
            },
        )
        .optional()?)
}

/// A column of a trip's state (none without a state row).
fn state_of<T: rusqlite::types::FromSql>(
    tx: &Connection,
    trip: i64,
    column: &str,
) -> Result<Option<T>, StoreError> {
    let sql = format!("SELECT {column} FROM trip_state WHERE trip_id = ?1");
    Ok(tx
        .query_row(&sql, [trip], |r| r.get::<_, Option<T>>(0))
        .optional()?
        .flatten())
}

/// A column of a shot.
fn shot_of<T: rusqlite::types::FromSql>(
    tx: &Connection,
    shot: i64,
    column: &str,
) -> Result<T, StoreError> {
    let sql = format!("SELECT {column} FROM shots WHERE id = ?1");
    tx.query_row(&sql, [shot], |r| r.get(0))
        .optional()?
        .ok_or(StoreError::NotFound {
            what: "shot",
            id: shot,
        })
}

impl Cell {
    /// The same cell as the log holds it now.
    fn now(&self, tx: &Connection) -> Result<Cell, StoreError> {
        Ok(match self {
            Cell::Deleted { shot, .. } => Cell::Deleted {
                shot: *shot,
                deleted: shot_of(tx, *shot, "deleted")?,
            },
            Cell::FromStation { shot, .. } => Cell::FromStation {
                shot: *shot,
                station: shot_of(tx, *shot, "from_station")?,
            },
            Cell::ToStation { shot, .. } => Cell::ToStation {
                shot: *shot,
                station: shot_of(tx, *shot, "to_station")?,
            },
            Cell::ScanRun { shot, .. } => Cell::ScanRun {
                shot: *shot,
                run: shot_of(tx, *shot, "scan_run")?,
            },
            Cell::Current { trip, .. } => Cell::Current {
                trip: *trip,
                station: state_of(tx, *trip, "current_station")?,
            },
            Cell::Next { trip, .. } => Cell::Next {
                trip: *trip,
                name: state_of(tx, *trip, "next_station")?,
            },
            Cell::OpenScan { trip, .. } => Cell::OpenScan {
                trip: *trip,
                run: state_of(tx, *trip, "scan_run")?,
            },
            Cell::StationName { station, .. } => Cell::StationName {
                station: *station,
                name: crate::store::stations::name_of(tx, crate::ids::StationId(*station))?,
            },
            Cell::Fix { station, .. } => Cell::Fix {
                station: *station,
                fix: fix_row(tx, *station)?,
            },
            Cell::TripDetails { trip, .. } => {
                let (name, team, declination_deg) = tx
                    .query_row(
                        "SELECT name, team, declination_deg FROM trips WHERE id = ?1",
                        [trip],
                        |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
                    )
                    .optional()?
                    .ok_or(StoreError::NotFound {
                        what: "trip",
                        id: *trip,
                    })?;
                Cell::TripDetails {
                    trip: *trip,
                    name,
                    team,
                    declination_deg,
                }
            }
        })
    }

    /// Writes the cell's value.
    fn write(&self, tx: &Connection) -> Result<(), StoreError> {
        let state = |column: &str, trip: i64, v: &dyn rusqlite::ToSql| {
            let sql = format!(
                "INSERT INTO trip_state (trip_id, {column}) VALUES (?1, ?2)
                 ON CONFLICT(trip_id) DO UPDATE SET {column} = ?2"
            );
            tx.execute(&sql, params![trip, v])
        };
        match self {
            Cell::Deleted { shot, deleted } => {
                tx.execute(
                    "UPDATE shots SET deleted = ?2 WHERE id = ?1",
                    params![shot, deleted],
                )?;
            }
            Cell::FromStation { shot, station } => {
                tx.execute(
                    "UPDATE shots SET from_station = ?2 WHERE id = ?1",
                    params![shot, station],
                )?;
            }
            Cell::ToStation { shot, station } => {
                tx.execute(
                    "UPDATE shots SET to_station = ?2 WHERE id = ?1",
                    params![shot, station],
                )?;
            }
            Cell::ScanRun { shot, run } => {
                tx.execute(
                    "UPDATE shots SET scan_run = ?2 WHERE id = ?1",
                    params![shot, run],
                )?;
            }
            Cell::Current { trip, station } => {
                state("current_station", *trip, station)?;
            }
            Cell::Next { trip, name } => {
                state("next_station", *trip, name)?;
            }
            Cell::OpenScan { trip, run } => {
                state("scan_run", *trip, run)?;
            }
            Cell::StationName { station, name } => {
                let taken: i64 = tx.query_row(
                    "SELECT count(*) FROM stations WHERE name = ?1 AND id != ?2",
                    params![name, station],
                    |r| r.get(0),
                )?;
                if taken > 0 {
                    return Err(StoreError::StationExists(name.clone()));
                }
                tx.execute(
                    "UPDATE stations SET name = ?2 WHERE id = ?1",
                    params![station, name],
                )?;
            }
            Cell::Fix { station, fix } => {
                tx.execute("DELETE FROM fixes WHERE station_id = ?1", [station])?;
                if let Some(f) = fix {
                    tx.execute(
                        "INSERT INTO fixes (id, station_id, east_m, north_m, up_m, source, set_at)
                         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                        params![
                            f.id, station, f.east_m, f.north_m, f.up_m, f.source, f.set_at
                        ],
                    )?;
                }
            }
            Cell::TripDetails {
                trip,
                name,
                team,
                declination_deg,
            } => {
                let taken: i64 = tx.query_row(
                    "SELECT count(*) FROM trips WHERE name = ?1 AND id != ?2",
                    params![name, trip],
                    |r| r.get(0),
                )?;
                if taken > 0 {
                    return Err(StoreError::TripExists(name.clone()));
                }
                tx.execute(
                    "UPDATE trips SET name = ?2, team = ?3, declination_deg = ?4 WHERE id = ?1",
                    params![trip, name, team, declination_deg],
                )?;
            }
        }
        Ok(())
    }
}

/// Writes `cells` in order; returns what they replaced, in the reverse
/// order (written back, it undoes them).
pub(super) fn write_all(tx: &Connection, cells: &[Cell]) -> Result<Vec<Cell>, StoreError> {
    let mut was = Vec::with_capacity(cells.len());
    for c in cells {
        was.push(c.now(tx)?);
        c.write(tx)?;
    }
    was.reverse();
    Ok(was)
}

/// The cells the undo of an edit of row `edit` (its `target` and `before`)
/// writes.
pub(super) fn writes_of(
    tx: &Connection,
    edit: i64,
    target: i64,
    before: Before,
) -> Result<Vec<Cell>, StoreError> {
    Ok(match before {
        Before::Deleted(deleted) => vec![Cell::Deleted {
            shot: target,
            deleted,
        }],
        Before::FromStation(shots) => shots
            .into_iter()
            .map(|(shot, station)| Cell::FromStation { shot, station })
            .collect(),
        Before::StationName(name) => vec![Cell::StationName {
            station: target,
            name,
        }],
        Before::ToStation(station) => vec![Cell::ToStation {
            shot: target,
            station,
        }],
        Before::JoinStations {
            from,
            to,
            standing,
            fix_moved,
        } => {
            let mut cells = Vec::new();
            if fix_moved {
                // The fix goes back from the station joined into.
                let into: i64 = tx.query_row(
                    "SELECT json_extract(after, '$.into') FROM edits WHERE id = ?1",
                    [edit],
                    |r| r.get(0),
                )?;
                let fix = fix_row(tx, into)?;
                cells.push(Cell::Fix {
                    station: into,
                    fix: None,
                });
                cells.push(Cell::Fix {
                    station: target,
                    fix,
                });
            }
            let station = Some(target);
            cells.extend(
                from.into_iter()
                    .map(|shot| Cell::FromStation { shot, station }),
            );
            cells.extend(to.into_iter().map(|shot| Cell::ToStation { shot, station }));
            cells.extend(
                standing
                    .into_iter()
                    .map(|trip| Cell::Current { trip, station }),
            );
            cells
        }
        Before::MarkScan {
            shots,
            open,
            current,
        } => {
            let mut cells = Vec::new();
            for (shot, to, run) in shots {
                cells.push(Cell::ToStation { shot, station: to });
                cells.push(Cell::ScanRun { shot, run });
            }
            cells.push(Cell::OpenScan {
                trip: target,
                run: open,
            });
            cells.push(Cell::Current {
                trip: target,
                station: current,
            });
            cells
        }
        Before::MakeLeg { shots, current } => {
            let mut cells = Vec::new();
            for (shot, from, to) in shots {
                cells.push(Cell::FromStation {
                    shot,
                    station: from,
                });
                cells.push(Cell::ToStation { shot, station: to });
            }
            cells.push(Cell::Current {
                trip: target,
                station: current,
            });
            cells
        }
        Before::CurrentStation(station) => vec![Cell::Current {
            trip: target,
            station,
        }],
        Before::NextStation(name) => vec![Cell::Next { trip: target, name }],
        Before::Fix(fix) => vec![Cell::Fix {
            station: target,
            fix,
        }],
        Before::TripDetails {
            name,
            team,
            declination_deg,
        } => vec![Cell::TripDetails {
            trip: target,
            name,
            team,
            declination_deg,
        }],
        Before::Undo(cells) | Before::Redo(cells) => cells,
    })
}
