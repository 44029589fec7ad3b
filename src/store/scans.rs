//! Scan runs: while one is open in a trip, the shots that arrive are marked
//! with it and are never legs.

use rusqlite::{OptionalExtension, TransactionBehavior, params};

use super::{ShotRowId, Store, StoreError, TripId, now_utc};

impl Store {
    /// The scan run a stored shot belongs to, if any.
    pub fn shot_scan_run(&self, shot: ShotRowId) -> Result<Option<i64>, StoreError> {
        Ok(self
            .conn
            .query_row("SELECT scan_run FROM shots WHERE id = ?1", [shot.0], |r| {
                r.get(0)
            })
            .optional()?
            .flatten())
    }

    /// Opens a scan run in a trip (closing any open one): shots that arrive
    /// while it is open are marked with it and are never legs. With
    /// `drive_ms`, a daemon whose device accepts trigger-measurement asks
    /// for a shot at that interval.
    pub fn start_scan(&mut self, trip: TripId, drive_ms: Option<u32>) -> Result<i64, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let at = now_utc();
        tx.execute(
            "UPDATE scan_runs SET stopped_at = ?2 WHERE trip_id = ?1 AND stopped_at IS NULL",
            params![trip.0, at],
        )?;
        tx.execute(
            "INSERT INTO scan_runs (trip_id, started_at, drive_ms) VALUES (?1, ?2, ?3)",
            params![trip.0, at, drive_ms],
        )?;
        let id = tx.last_insert_rowid();
        tx.execute(
            "INSERT INTO trip_state (trip_id, scan_run) VALUES (?1, ?2)
             ON CONFLICT(trip_id) DO UPDATE SET scan_run = ?2",
            params![trip.0, id],
        )?;
        tx.commit()?;
        Ok(id)
    }

    /// Closes the trip's open scan run; returns it.
    pub fn stop_scan(&mut self, trip: TripId) -> Result<Option<i64>, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let run: Option<i64> = tx
            .query_row(
                "SELECT scan_run FROM trip_state WHERE trip_id = ?1",
                [trip.0],
                |r| r.get(0),
            )
            .optional()?
            .flatten();
        tx.execute(
            "UPDATE scan_runs SET stopped_at = ?2 WHERE trip_id = ?1 AND stopped_at IS NULL",
            params![trip.0, now_utc()],
        )?;
        tx.execute(
            "UPDATE trip_state SET scan_run = NULL WHERE trip_id = ?1",
            [trip.0],
        )?;
        tx.commit()?;
        Ok(run)
    }

    /// The trip's open scan run and its drive interval, if any.
    pub fn scan_state(&self, trip: TripId) -> Result<Option<(i64, Option<u32>)>, StoreError> {
        Ok(self
            .conn
            .query_row(
                "SELECT r.id, r.drive_ms FROM trip_state t JOIN scan_runs r ON r.id = t.scan_run
                 WHERE t.trip_id = ?1",
                [trip.0],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()?)
    }
}
