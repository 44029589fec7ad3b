//! The daemon's write path: every data packet (a shot, an X310 vector, a
//! calibration reading, an unknown packet) in one durable transaction with
//! the journal entries before it and the link's duplicate memory, committed
//! before the device hears its ack.

use distox_protocol::link::{DedupeState, ShotId};
use distox_protocol::packet::{Calibration, Sensor, Vector};
use distox_protocol::{DeviceModel, Shot};
use rusqlite::{OptionalExtension, TransactionBehavior, params};

use super::{DeviceId, SessionId, ShotRowId, Store, StoreError, TripId};

/// A shot to store.
#[derive(Debug)]
pub struct NewShot<'a> {
    /// The trip it goes into.
    pub trip: TripId,
    /// The device it came from (`None` for imported shots).
    pub device: Option<DeviceId>,
    /// The link's id for it (`None`: not from a `Link`, e.g. a BRIC).
    pub link_shot: Option<ShotId>,
    /// When it arrived (UTC, ISO 8601, see [`super::now_utc`]).
    pub received_at: &'a str,
    /// The shot as decoded, with its raw bytes.
    pub shot: &'a Shot,
    /// The link flagged it (an inclination beyond ±90°); a reading that is
    /// not a number is flagged whatever this says.
    pub suspect: bool,
    /// The scan run it belongs to; `None`: the trip's open scan run, if
    /// any.
    pub scan_run: Option<i64>,
    /// The link's duplicate memory after this shot, stored in the same
    /// transaction (`None`: no link to restore, e.g. a BRIC).
    pub dedupe: Option<&'a DedupeState>,
    /// Journal entries to write in the same transaction.
    pub journal: &'a [JournalEntry],
    /// When it came, seconds on the leg detector's clock (`None`: not
    /// known). A shot from a device keeps this and whether it came in a
    /// scan run as leg detection's input (`leg_inputs`), so a restarted
    /// logger can replay them.
    pub leg_at_s: Option<f64>,
    /// The device held it until the logger's ack of the one before (kept
    /// with `leg_at_s` for leg detection: `DetectorShot::held`).
    pub leg_held: bool,
}

/// One chunk for the journal.
#[derive(Debug, Clone, PartialEq)]
pub struct JournalEntry {
    /// The connection session it belongs to.
    pub session: SessionId,
    /// Milliseconds since the session started.
    pub at_ms: i64,
    /// Device to host (else host to device).
    pub from_device: bool,
    /// The bytes as they crossed the transport (empty for a note alone).
    pub bytes: Vec<u8>,
    /// What the link made of it, when it discarded it.
    pub note: Option<String>,
}

impl Store {
    fn save_dedupe(
        tx: &rusqlite::Transaction<'_>,
        device: DeviceId,
        d: &DedupeState,
    ) -> Result<(), StoreError> {
        tx.execute(
            "INSERT INTO link_state (device_id, last_packet, next_shot, awaiting_vector) VALUES (?1, ?2, ?3, ?4)
             ON CONFLICT(device_id) DO UPDATE SET last_packet = ?2, next_shot = ?3, awaiting_vector = ?4",
            params![
                device.0,
                d.last_packet,
                d.next_shot as i64,
                d.awaiting_vector.map(|s| s.0 as i64)
            ],
        )?;
        Ok(())
    }

    fn write_journal(
        tx: &rusqlite::Transaction<'_>,
        entries: &[JournalEntry],
    ) -> Result<(), StoreError> {
        let mut st = tx.prepare_cached(
            "INSERT INTO journal (session_id, at_ms, direction, bytes, note) VALUES (?1, ?2, ?3, ?4, ?5)",
        )?;
        for e in entries {
            st.execute(params![
                e.session.0,
                e.at_ms,
                if e.from_device { "D" } else { "H" },
                e.bytes,
                e.note
            ])?;
        }
        Ok(())
    }

    /// The one durable write of a data packet: the journal entries before it,
    /// the packet's own rows (`write`) and the link's duplicate memory, in one
    /// transaction, committed before the caller releases the ack.
    pub(super) fn packet_tx<R>(
        &mut self,
        journal: &[JournalEntry],
        dedupe: Option<(DeviceId, &DedupeState)>,
        write: impl FnOnce(&rusqlite::Transaction<'_>) -> Result<R, StoreError>,
    ) -> Result<R, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        Self::write_journal(&tx, journal)?;
        let out = write(&tx)?;
        if let Some((device, state)) = dedupe {
            Self::save_dedupe(&tx, device, state)?;
        }
        tx.commit()?;
        Ok(out)
    }

    /// Stores a new shot, the journal entries before it, and the link's
    /// duplicate memory, in one durable transaction.
    pub fn store_shot(&mut self, new: &NewShot<'_>) -> Result<ShotRowId, StoreError> {
        let dedupe = new.device.zip(new.dedupe);
        self.packet_tx(new.journal, dedupe, |tx| {
        let s = new.shot;
        let vector = s.vector();
        tx.execute(
            "INSERT INTO shots (trip_id, device_id, link_shot, received_at, model, raw, vector_raw,
                distance_m, azimuth_deg, inclination_deg, roll_deg, abs_g, abs_m, dip_deg, backsight,
                scan_run, suspect, from_station)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15,
                coalesce(?16, (SELECT scan_run FROM trip_state WHERE trip_id = ?1)), ?17,
                (SELECT current_station FROM trip_state WHERE trip_id = ?1))",
            params![
                new.trip.0,
                new.device.map(|d| d.0),
                new.link_shot.map(|s| s.0 as i64),
                new.received_at,
                s.model.as_str(),
                s.raw,
                vector.map(|v| v.encode().to_vec()),
                s.distance_m(),
                s.azimuth_deg(),
                s.inclination_deg(),
                s.roll_deg(),
                vector.map(|v| v.abs_g_raw as f64),
                vector.map(|v| v.abs_m_raw as f64),
                vector.map(|v| v.dip_deg()),
                vector.is_some_and(|v| v.reverse),
                new.scan_run,
                // A reading that is not a finite number is kept (NaN is
                // stored as NULL) and always suspect.
                new.suspect
                    || ![s.distance_m(), s.azimuth_deg(), s.inclination_deg()]
                        .iter()
                        .all(|v| v.is_finite()),
            ],
        )?;
        let row = tx.last_insert_rowid();
        if new.device.is_some() {
            tx.execute(
                "INSERT INTO leg_inputs (shot_id, at_s, scan, held)
                 SELECT id, ?2, scan_run IS NOT NULL, ?3 FROM shots WHERE id = ?1",
                params![row, new.leg_at_s, new.leg_held],
            )?;
        }
        Ok(ShotRowId(row))
        })
    }

    /// Stores an X310 vector packet with the shot it belongs to (or as an
    /// unknown packet when there is none), durably.
    #[allow(clippy::too_many_arguments)] // the packet's parts, each stored as given
    pub fn store_vector(
        &mut self,
        device: DeviceId,
        shot: Option<ShotId>,
        vector: &Vector,
        raw: &[u8],
        received_at: &str,
        dedupe: &DedupeState,
        journal: &[JournalEntry],
    ) -> Result<Option<ShotRowId>, StoreError> {
        self.packet_tx(journal, Some((device, dedupe)), |tx| {
        let row: Option<(i64, Vec<u8>, String)> = match shot {
            Some(s) => tx
                .query_row(
                    "SELECT id, raw, model FROM shots WHERE device_id = ?1 AND link_shot = ?2",
                    params![device.0, s.0 as i64],
                    |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
                )
                .optional()?,
            None => None,
        };
        let out = match row {
            Some((id, mraw, model)) => {
                let model: DeviceModel = model.parse().unwrap_or(DeviceModel::X310);
                let roll = mraw
                    .get(7)
                    .map(|hi| model.roll_deg(*hi, Some(vector.roll_low_raw)));
                tx.execute(
                    "UPDATE shots SET vector_raw = ?2, abs_g = ?3, abs_m = ?4, dip_deg = ?5, backsight = ?6,
                        roll_deg = coalesce(?7, roll_deg) WHERE id = ?1",
                    params![
                        id,
                        raw,
                        vector.abs_g_raw as f64,
                        vector.abs_m_raw as f64,
                        vector.dip_deg(),
                        vector.reverse,
                        roll
                    ],
                )?;
                Some(ShotRowId(id))
            }
            None => {
                tx.execute(
                    "INSERT INTO unknown_packets (device_id, received_at, raw, error) VALUES (?1, ?2, ?3, ?4)",
                    params![device.0, received_at, raw, "vector packet with no measurement before it"],
                )?;
                None
            }
        };
        Ok(out)
        })
    }

    /// Stores calibration packets (one, or G and M together), durably.
    pub fn store_calibration(
        &mut self,
        device: DeviceId,
        readings: &[Calibration],
        raw: &[u8],
        received_at: &str,
        dedupe: &DedupeState,
        journal: &[JournalEntry],
    ) -> Result<(), StoreError> {
        self.packet_tx(journal, Some((device, dedupe)), |tx| {
        for c in readings {
            tx.execute(
                "INSERT INTO calibration_readings (device_id, received_at, raw, sensor, x, y, z, shot_index)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                params![
                    device.0,
                    received_at,
                    raw,
                    match c.sensor {
                        Sensor::G => "G",
                        Sensor::M => "M",
                    },
                    c.xyz[0],
                    c.xyz[1],
                    c.xyz[2],
                    c.index
                ],
            )?;
        }
        Ok(())
        })
    }

    /// Stores a data packet of unknown type, durably.
    pub fn store_unknown(
        &mut self,
        device: DeviceId,
        raw: &[u8],
        error: &str,
        received_at: &str,
        dedupe: &DedupeState,
        journal: &[JournalEntry],
    ) -> Result<(), StoreError> {
        self.packet_tx(journal, Some((device, dedupe)), |tx| {
        tx.execute(
            "INSERT INTO unknown_packets (device_id, received_at, raw, error) VALUES (?1, ?2, ?3, ?4)",
            params![device.0, received_at, raw, error],
        )?;
        Ok(())
        })
    }

    /// Writes journal entries on their own (when the link is quiet).
    pub fn store_journal(&mut self, journal: &[JournalEntry]) -> Result<(), StoreError> {
        if journal.is_empty() {
            return Ok(());
        }
        self.packet_tx(journal, None, |_| Ok(()))
    }
}
