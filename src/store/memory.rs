//! What `hedgehog memory` keeps: the device's data store as read back
//! (whole, or as far as the device answered), and the shots recovered
//! from it — stored in a trip as shots the logger never saw come, placed
//! at no station (where they were taken is not known: the caver places
//! them), each with the data-store slot it came from.

use rusqlite::params;

use super::{DeviceId, ShotRowId, Store, StoreError, TripId};

/// A shot found in the device's memory and not in the log. It is stored
/// with no device row, as an imported shot is: it never came over the
/// link, so no link state (duplicate memory, leg decisions) is about it;
/// the dump it came from is in `memory_dumps`, its slot in the row.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoveredShot<'a> {
    /// Its family (`a3`, `x310`, `xble`).
    pub model: &'a str,
    /// Where it was in the device's memory: the data-store slot (DistoX),
    /// or the shot's index (BRIC).
    pub slot: i64,
    /// The measurement packet as stored (sequence bit clear), or a BRIC's
    /// records as the link hands them on.
    pub raw: Vec<u8>,
    /// Its vector packet, where the device stores one.
    pub vector_raw: Option<Vec<u8>>,
    /// Decoded distance, azimuth, inclination, roll.
    pub distance_m: f64,
    /// Azimuth, degrees.
    pub azimuth_deg: f64,
    /// Inclination, degrees.
    pub inclination_deg: f64,
    /// Roll, degrees.
    pub roll_deg: Option<f64>,
    /// |G|, |M|, dip from the vector.
    pub abs_g: Option<f64>,
    /// |M|.
    pub abs_m: Option<f64>,
    /// Dip, degrees.
    pub dip_deg: Option<f64>,
}

/// A BRIC shot as the link handed it on: its records (primary, metadata,
/// errors) and their decoding.
#[derive(Debug, Clone)]
pub struct BricShotRaw<'a> {
    /// The records, as the log keeps a BRIC shot's `raw`.
    pub raw: &'a [u8],
    /// Their decoding.
    pub shot: distox_protocol::ble::bric::BricShot,
}

impl Store {
    /// Keeps a dump of `device`'s data store; returns its row.
    pub fn store_memory_dump(
        &mut self,
        device: DeviceId,
        read_at: &str,
        bytes: &[u8],
        complete: bool,
    ) -> Result<i64, StoreError> {
        self.conn.execute(
            "INSERT INTO memory_dumps (device_id, read_at, bytes, complete) VALUES (?1, ?2, ?3, ?4)",
            params![device.0, read_at, bytes, complete],
        )?;
        Ok(self.conn.last_insert_rowid())
    }

    /// Adds recovered shots to `trip`, in the order given (the device's),
    /// in one transaction; placed at no station, marked with their slot.
    pub fn store_recovered(
        &mut self,
        trip: TripId,
        received_at: &str,
        shots: &[RecoveredShot<'_>],
    ) -> Result<Vec<ShotRowId>, StoreError> {
        let tx = self.conn.transaction()?;
        let mut rows = Vec::with_capacity(shots.len());
        for s in shots {
            tx.execute(
                "INSERT INTO shots (trip_id, received_at, model, raw, vector_raw,
                    distance_m, azimuth_deg, inclination_deg, roll_deg, abs_g, abs_m, dip_deg,
                    backsight, suspect, comment, recovered_slot)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)",
                params![
                    trip.0,
                    received_at,
                    s.model,
                    s.raw,
                    s.vector_raw,
                    s.distance_m,
                    s.azimuth_deg,
                    s.inclination_deg,
                    s.roll_deg,
                    s.abs_g,
                    s.abs_m,
                    s.dip_deg,
                    s.vector_raw
                        .as_ref()
                        .is_some_and(|v| v.first().is_some_and(|b| b & 0x40 != 0)),
                    ![s.distance_m, s.azimuth_deg, s.inclination_deg]
                        .iter()
                        .all(|v| v.is_finite())
                        || !(-90.0..=90.0).contains(&s.inclination_deg),
                    format!("recovered from the device's memory (slot {})", s.slot),
                    s.slot,
                ],
            )?;
            rows.push(ShotRowId(tx.last_insert_rowid()));
        }
        tx.commit()?;
        Ok(rows)
    }
}
