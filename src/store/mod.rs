//! The station log: one SQLite file per survey project.
//!
//! [`Store`] opens (or creates) the file, checks that it is ours and of a
//! version this build reads, migrates older files forward, and offers the
//! single write path of the daemon: one transaction per shot, committed
//! with `synchronous=FULL` in WAL mode before the device hears its ack, the
//! link's duplicate memory stored in the same transaction. Edits are
//! reversible and never touch the raw packets. Readers open their own
//! connection ([`Store::open_read_only`]) and learn of new rows from
//! [`Store::data_version`] and row ids, without scanning.
//!
//! Its parts: `open` (create, check, migrate), `calibration_checks` (the
//! shots of the check before a trip, kept apart from the survey), `cave` (the whole cave
//! read in one read transaction, and what changed since), `trips`, `devices` (and
//! sessions), `packets` (the daemon's durable writes), `scans`,
//! `stations`, `fixes` (the cave's fixed points), `imports`, `reads`, `legs` (what leg detection needs to
//! continue after a restart), `memory` (the device's data store read back,
//! and the shots recovered from it), and [`edit`] (the reversible edits), on
//! [`schema`]; [`writer`] is the one write thread.
//!
//! It does not decide what is a leg or where stations are (see
//! `crate::survey`), and it does no I/O besides its file (and the private
//! copy a reader makes of a log SQLite cannot read in place in a read-only
//! folder: see `open`'s docs). A log a writing command may not write is
//! refused as [`StoreError::NotWritable`].

mod calibration_checks;
mod cave;
mod devices;
pub mod edit;
mod error;
mod fixes;
mod imports;
mod legs;
mod memory;
mod open;
mod packets;
mod reads;
mod scans;
pub mod schema;
mod stations;
mod trips;
pub mod writer;

use std::path::PathBuf;

use rusqlite::Connection;

pub use crate::ids::{DeviceId, SessionId, ShotRowId, StationId, TripId};
pub use calibration_checks::CheckShot;
pub use cave::{CaveChanges, CaveRows, CaveStamp, Decided, TripRows};
pub use error::{CorruptSource, Corruption, FixConflict, StoreError};
pub use fixes::{NewFix, SAME_FIX_M, StationFix, same_fix};
pub use imports::{ImportTrip, ImportedShot};
pub use legs::{LegEvent, LegInput, LegStart};
pub use memory::{BricShotRaw, RecoveredShot};
pub use packets::{JournalEntry, NewShot};
pub use reads::{ShotRow, Table};
pub use stations::TripState;
pub use trips::{NewTrip, Trip};

/// The station log.
pub struct Store {
    conn: Connection,
    path: PathBuf,
    migration_notes: Vec<schema::MigrationNote>,
    /// A private copy read instead of `path` (see
    /// [`Store::open_read_only`]); after `conn`, so it is removed only
    /// once the connection is closed.
    _scratch: Option<open::Scratch>,
}

/// The current UTC time as ISO 8601 with milliseconds.
pub fn now_utc() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        d.subsec_millis()
    )
}

/// A write transaction of its own, or a savepoint inside one already open
/// on the connection (so that a write can be part of a caller's
/// [`Store::atomically`]); committed by [`Nested::commit`], rolled back
/// when dropped.
pub(crate) enum Nested<'a> {
    Top(rusqlite::Transaction<'a>),
    Inner(rusqlite::Savepoint<'a>),
}

impl<'a> Nested<'a> {
    pub(crate) fn begin(conn: &'a mut Connection) -> Result<Nested<'a>, rusqlite::Error> {
        if conn.is_autocommit() {
            conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
                .map(Nested::Top)
        } else {
            conn.savepoint().map(Nested::Inner)
        }
    }

    pub(crate) fn commit(self) -> Result<(), rusqlite::Error> {
        match self {
            Nested::Top(t) => t.commit(),
            Nested::Inner(s) => s.commit(),
        }
    }
}

impl std::ops::Deref for Nested<'_> {
    type Target = Connection;
    fn deref(&self) -> &Connection {
        match self {
            Nested::Top(t) => t,
            Nested::Inner(s) => s,
        }
    }
}

impl Store {
    /// Runs `f` in one write transaction: everything it writes (edits
    /// included, as savepoints) commits together, or nothing does.
    pub fn atomically<R>(
        &mut self,
        f: impl FnOnce(&mut Store) -> Result<R, StoreError>,
    ) -> Result<R, StoreError> {
        if !self.conn.is_autocommit() {
            // Already inside one: part of it.
            return f(self);
        }
        self.conn.execute_batch("BEGIN IMMEDIATE")?;
        let r = f(self).and_then(|v| {
            self.conn.execute_batch("COMMIT")?;
            Ok(v)
        });
        if r.is_err() && !self.conn.is_autocommit() {
            let _ = self.conn.execute_batch("ROLLBACK");
        }
        r
    }

    /// The underlying connection, for the edit and survey modules.
    pub(crate) fn conn(&mut self) -> &mut Connection {
        &mut self.conn
    }

    pub(crate) fn conn_ref(&self) -> &Connection {
        &self.conn
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn now_utc_looks_like_iso_8601() {
        let t = now_utc();
        assert_eq!(t.len(), 24, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z') && &t[10..11] == "T");
    }
}
