//! The cave's fixed points: stations with known coordinates (east, north,
//! up in metres) and where each fix came from (an imported file's name and
//! line, or `hedgehog station --fix`). One fix per station.
//!
//! Reading them is here; setting and removing one by hand is a reversible
//! edit ([`Edit::SetFix`](super::edit::Edit::SetFix)); an import stores
//! the fixes its file gives in its own transaction
//! ([`Store::import_trips_fixed`](super::Store::import_trips_fixed)), and
//! a fix that disagrees with one already stored for that station is an
//! error naming both ([`StoreError::FixConflict`]).

use rusqlite::{Connection, OptionalExtension, params};

use super::{StationId, Store, StoreError};

/// How close two fixes of one station must be (in each coordinate,
/// metres) to be the same fix rather than a conflict.
pub const SAME_FIX_M: f64 = 0.001;

/// A station's fix as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StationFix {
    /// The fix's row id (the order fixes were made in).
    pub id: i64,
    /// The station.
    pub station: StationId,
    /// Its name.
    pub name: String,
    /// East, north, up in metres.
    pub position: [f64; 3],
    /// Where it came from: `FILE:LINE` of an import, or
    /// `hedgehog station --fix`.
    pub source: String,
}

/// A fix to store with an import.
#[derive(Debug, Clone, PartialEq)]
pub struct NewFix {
    /// The station's name (created if the cave does not have it).
    pub station: String,
    /// East, north, up in metres.
    pub position: [f64; 3],
    /// Where it came from, `FILE:LINE`.
    pub source: String,
}

impl Store {
    /// Every fix of the cave, in the order they were made.
    pub fn fixes(&self) -> Result<Vec<StationFix>, StoreError> {
        all_fixes(self.conn_ref())
    }

    /// The fix of one station, if it has one.
    pub fn fix_of(&self, station: StationId) -> Result<Option<StationFix>, StoreError> {
        fix_of(self.conn_ref(), station)
    }
}

/// Every fix, in the order made, on a connection or in a transaction.
pub(super) fn all_fixes(conn: &Connection) -> Result<Vec<StationFix>, StoreError> {
    let mut st = conn.prepare(
        "SELECT f.id, f.station_id, s.name, f.east_m, f.north_m, f.up_m, f.source
         FROM fixes f JOIN stations s ON s.id = f.station_id ORDER BY f.id",
    )?;
    let v = st.query_map([], row)?.collect::<Result<Vec<_>, _>>()?;
    Ok(v)
}

/// One station's fix.
pub(super) fn fix_of(
    conn: &Connection,
    station: StationId,
) -> Result<Option<StationFix>, StoreError> {
    Ok(conn
        .query_row(
            "SELECT f.id, f.station_id, s.name, f.east_m, f.north_m, f.up_m, f.source
             FROM fixes f JOIN stations s ON s.id = f.station_id WHERE f.station_id = ?1",
            [station.0],
            row,
        )
        .optional()?)
}

fn row(r: &rusqlite::Row<'_>) -> rusqlite::Result<StationFix> {
    Ok(StationFix {
        id: r.get(0)?,
        station: StationId(r.get(1)?),
        name: r.get(2)?,
        position: [r.get(3)?, r.get(4)?, r.get(5)?],
        source: r.get(6)?,
    })
}

/// Whether two positions are one fix (within [`SAME_FIX_M`] in each
/// coordinate).
pub fn same_fix(a: [f64; 3], b: [f64; 3]) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() <= SAME_FIX_M)
}

/// A position is three finite numbers.
pub(super) fn check_position(station: &str, p: [f64; 3]) -> Result<(), StoreError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(StoreError::Invalid(format!(
            "fix of station {station:?}: east, north and up must be numbers, got {} {} {}",
            p[0], p[1], p[2]
        )))
    }
}

/// Stores an import's fix of `station` (its id) unless the same fix is
/// there already; a different one is [`StoreError::FixConflict`].
pub(super) fn insert_import_fix(
    conn: &Connection,
    station: StationId,
    fix: &NewFix,
    at: &str,
) -> Result<(), StoreError> {
    check_position(&fix.station, fix.position)?;
    if let Some(old) = fix_of(conn, station)? {
        if same_fix(old.position, fix.position) {
            return Ok(());
        }
        return Err(StoreError::FixConflict(Box::new(super::FixConflict {
            station: fix.station.clone(),
            stored: old.position,
            stored_from: old.source,
            new: fix.position,
            new_from: fix.source.clone(),
        })));
    }
    conn.execute(
        "INSERT INTO fixes (station_id, east_m, north_m, up_m, source, set_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![
            station.0,
            fix.position[0],
            fix.position[1],
            fix.position[2],
            fix.source,
            at
        ],
    )?;
    Ok(())
}
