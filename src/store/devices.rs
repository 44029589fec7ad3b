//! Devices and their connection sessions: the device row (created the
//! first time a device is seen), what it said about itself, and the link's
//! duplicate memory as last stored with its shots.

use distox_protocol::DeviceModel;
use distox_protocol::link::{DedupeState, ShotId};
use rusqlite::{OptionalExtension, params};

use super::{DeviceId, SessionId, Store, StoreError, TripId, now_utc};

impl Store {
    /// The device row for `model` at `address`, created if new.
    pub fn device_or_new(
        &mut self,
        model: DeviceModel,
        address: &str,
    ) -> Result<DeviceId, StoreError> {
        self.conn.execute(
            "INSERT OR IGNORE INTO devices (model, address) VALUES (?1, ?2)",
            params![model.as_str(), address],
        )?;
        Ok(DeviceId(self.conn.query_row(
            "SELECT id FROM devices WHERE model = ?1 AND address = ?2",
            params![model.as_str(), address],
            |r| r.get(0),
        )?))
    }

    /// Records what the device said about itself.
    pub fn set_device_info(
        &mut self,
        device: DeviceId,
        firmware: Option<&str>,
        hardware: Option<&str>,
        serial: Option<u16>,
    ) -> Result<(), StoreError> {
        self.conn.execute(
            "UPDATE devices SET firmware = coalesce(?2, firmware), hardware = coalesce(?3, hardware),
             serial = coalesce(?4, serial) WHERE id = ?1",
            params![device.0, firmware, hardware, serial],
        )?;
        Ok(())
    }

    /// The link's duplicate memory for a device, as last stored.
    pub fn dedupe_state(&self, device: DeviceId) -> Result<Option<DedupeState>, StoreError> {
        Ok(self
            .conn
            .query_row(
                "SELECT last_packet, next_shot, awaiting_vector FROM link_state WHERE device_id = ?1",
                [device.0],
                |r| {
                    Ok(DedupeState {
                        last_packet: r.get(0)?,
                        next_shot: r.get::<_, i64>(1)? as u64,
                        awaiting_vector: r.get::<_, Option<i64>>(2)?.map(|v| ShotId(v as u64)),
                    })
                },
            )
            .optional()?)
    }

    /// Starts a connection session (the journal's unit).
    pub fn start_session(
        &mut self,
        device: DeviceId,
        trip: TripId,
    ) -> Result<SessionId, StoreError> {
        self.conn.execute(
            "INSERT INTO sessions (device_id, trip_id, started_at) VALUES (?1, ?2, ?3)",
            params![device.0, trip.0, now_utc()],
        )?;
        Ok(SessionId(self.conn.last_insert_rowid()))
    }
}
