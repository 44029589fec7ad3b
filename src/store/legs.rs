//! What leg detection needs to continue after a restart: per trip and
//! device, the station and naming it started from and the last shot whose
//! decisions are stored (`leg_detection`); per shot, its time on the
//! detector's clock and whether it came in a scan run, as the detector was
//! given them (`leg_inputs`, written in the shot's own transaction); and
//! what the caver told the detector between shots (`leg_events`).
//!
//! It decides nothing: the daemon replays these through
//! `survey::legs::LegDetector`, which is deterministic, and stores what the
//! replay decides beyond `decided_through`.

use rusqlite::{OptionalExtension, params};

use super::{DeviceId, ShotRowId, Store, StoreError, TripId};

/// Where a trip's leg detection for one device started.
#[derive(Debug, Clone, PartialEq)]
pub struct LegStart {
    /// The station it stood at first.
    pub start_station: String,
    /// The prefix of the stations it names.
    pub naming_prefix: String,
    /// The first number it named a station with.
    pub naming_next: u64,
    /// Shots before this row id (logged before leg detection was kept) are
    /// not replayed.
    pub replay_from: ShotRowId,
    /// The last shot whose decisions are stored (row id 0: none).
    pub decided_through: ShotRowId,
    /// The newest edit that set the trip's current station when it
    /// started (0: none).
    pub start_edit: i64,
}

/// A shot as leg detection was given it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegInput {
    /// The shot.
    pub shot: ShotRowId,
    /// Its reading as received (never edited).
    pub distance_m: f64,
    /// Azimuth as read.
    pub azimuth_deg: f64,
    /// Inclination.
    pub inclination_deg: f64,
    /// It came in a scan run.
    pub scan: bool,
    /// When it came, seconds on the detector's clock (`None`: not known).
    pub at_s: Option<f64>,
    /// The device held it until the logger's ack of the shot before
    /// (`DetectorShot::held`).
    pub held: bool,
}

/// What the caver told leg detection between two shots.
#[derive(Debug, Clone, PartialEq)]
pub enum LegEvent {
    /// Stand at this station (the next leg starts there): `edit` the edit
    /// that set it (0: a change no edit of that kind made, e.g. a scan
    /// marked).
    Current {
        /// The station.
        station: String,
        /// The `current_station` edit followed.
        edit: i64,
    },
    /// The next new station's name (`None`: numbered).
    Next(Option<String>),
    /// The recognised scan is none: its last rest is a leg.
    NotAScan,
}

impl Store {
    /// Where leg detection of `trip` on `device` started, if it has.
    pub fn leg_start(
        &self,
        trip: TripId,
        device: DeviceId,
    ) -> Result<Option<LegStart>, StoreError> {
        Ok(self
            .conn_ref()
            .query_row(
                "SELECT start_station, naming_prefix, naming_next, replay_from, decided_through,
                        start_edit
                 FROM leg_detection WHERE trip_id = ?1 AND device_id = ?2",
                params![trip.0, device.0],
                |r| {
                    Ok(LegStart {
                        start_station: r.get(0)?,
                        naming_prefix: r.get(1)?,
                        naming_next: r.get::<_, i64>(2)? as u64,
                        replay_from: ShotRowId(r.get(3)?),
                        decided_through: ShotRowId(r.get(4)?),
                        start_edit: r.get(5)?,
                    })
                },
            )
            .optional()?)
    }

    /// Records where leg detection of `trip` on `device` starts (once).
    pub fn begin_leg_detection(
        &mut self,
        trip: TripId,
        device: DeviceId,
        start: &LegStart,
    ) -> Result<(), StoreError> {
        self.conn().execute(
            "INSERT INTO leg_detection (trip_id, device_id, start_station, naming_prefix,
                naming_next, replay_from, decided_through, start_edit)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
            params![
                trip.0,
                device.0,
                start.start_station,
                start.naming_prefix,
                start.naming_next.min(i64::MAX as u64) as i64,
                start.replay_from.0,
                start.decided_through.0,
                start.start_edit
            ],
        )?;
        Ok(())
    }

    /// The decisions of every shot up to `shot` are stored (call it in the
    /// transaction that stores them, [`Store::atomically`]).
    pub fn set_decided_through(
        &mut self,
        trip: TripId,
        device: DeviceId,
        shot: ShotRowId,
    ) -> Result<(), StoreError> {
        self.conn().execute(
            "UPDATE leg_detection SET decided_through = max(decided_through, ?3)
             WHERE trip_id = ?1 AND device_id = ?2",
            params![trip.0, device.0, shot.0],
        )?;
        Ok(())
    }

    /// The shots of `trip` from `device`, from row `from` on, as leg
    /// detection was given them, in the order it was (row ids). A shot
    /// logged before its inputs were kept reads its scan run and no time.
    pub fn leg_inputs(
        &self,
        trip: TripId,
        device: DeviceId,
        from: ShotRowId,
    ) -> Result<Vec<LegInput>, StoreError> {
        let mut st = self.conn_ref().prepare(
            "SELECT s.id, s.distance_m, s.azimuth_deg, s.inclination_deg,
                    coalesce(i.scan, s.scan_run IS NOT NULL), i.at_s,
                    coalesce(i.held, 0)
             FROM shots s LEFT JOIN leg_inputs i ON i.shot_id = s.id
             WHERE s.trip_id = ?1 AND s.device_id = ?2 AND s.id >= ?3 ORDER BY s.id",
        )?;
        let v = st
            .query_map(params![trip.0, device.0, from.0], |r| {
                Ok(LegInput {
                    shot: ShotRowId(r.get(0)?),
                    distance_m: r.get::<_, Option<f64>>(1)?.unwrap_or(f64::NAN),
                    azimuth_deg: r.get::<_, Option<f64>>(2)?.unwrap_or(f64::NAN),
                    inclination_deg: r.get::<_, Option<f64>>(3)?.unwrap_or(f64::NAN),
                    scan: r.get(4)?,
                    at_s: r.get(5)?,
                    held: r.get(6)?,
                })
            })?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(v)
    }

    /// What the caver told leg detection of `trip` on `device`, in order,
    /// each with the last shot it had been given then.
    pub fn leg_events(
        &self,
        trip: TripId,
        device: DeviceId,
    ) -> Result<Vec<(ShotRowId, LegEvent)>, StoreError> {
        let mut st = self.conn_ref().prepare(
            "SELECT after_shot, kind, name, coalesce(edit_id, 0) FROM leg_events
             WHERE trip_id = ?1 AND device_id = ?2 ORDER BY id",
        )?;
        let rows = st
            .query_map(params![trip.0, device.0], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, Option<String>>(2)?,
                    r.get::<_, i64>(3)?,
                ))
            })?
            .collect::<Result<Vec<_>, _>>()?;
        rows.into_iter()
            .map(|(at, kind, name, edit)| {
                let e = match (kind.as_str(), name) {
                    ("current", Some(station)) => LegEvent::Current { station, edit },
                    ("next", n) => LegEvent::Next(n),
                    ("not_a_scan", _) => LegEvent::NotAScan,
                    (k, _) => {
                        return Err(StoreError::Invalid(format!(
                            "leg_events: unknown event {k:?} after shot {at}"
                        )));
                    }
                };
                Ok((ShotRowId(at), e))
            })
            .collect()
    }

    /// Records what the caver told leg detection, after shot `after`.
    pub fn record_leg_event(
        &mut self,
        trip: TripId,
        device: DeviceId,
        after: ShotRowId,
        event: &LegEvent,
    ) -> Result<(), StoreError> {
        let (kind, name, edit) = match event {
            LegEvent::Current { station, edit } => ("current", Some(station.as_str()), Some(*edit)),
            LegEvent::Next(n) => ("next", n.as_deref(), None),
            LegEvent::NotAScan => ("not_a_scan", None, None),
        };
        self.conn().execute(
            "INSERT INTO leg_events (trip_id, device_id, after_shot, kind, name, edit_id)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![trip.0, device.0, after.0, kind, name, edit],
        )?;
        Ok(())
    }

    /// The newest edit that set `trip`'s current station (`hedgehog
    /// station --current`, *Stand at…*, a logger's start; 0: none): a
    /// caver who says where they stand is heard even when the station is
    /// the one the log had.
    pub fn last_current_station_edit(&self, trip: TripId) -> Result<i64, StoreError> {
        Ok(self.conn_ref().query_row(
            "SELECT coalesce(max(id), 0) FROM edits WHERE kind = 'current_station' AND target = ?1",
            [trip.0],
            |r| r.get(0),
        )?)
    }

    /// The newest shot of `trip` from `device` (row id 0: none).
    pub fn last_device_shot(
        &self,
        trip: TripId,
        device: DeviceId,
    ) -> Result<ShotRowId, StoreError> {
        Ok(ShotRowId(self.conn_ref().query_row(
            "SELECT coalesce(max(id), 0) FROM shots WHERE trip_id = ?1 AND device_id = ?2",
            params![trip.0, device.0],
            |r| r.get(0),
        )?))
    }
}
