//! The check before a trip (`hedgehog calibrate before-trip`): its shots,
//! stored as they come (each before its ack, with the link's duplicate
//! memory, as every data packet), in their own table — never a survey leg
//! or splay, never in a trip — and read back by session.

use distox_protocol::link::DedupeState;
use distox_protocol::packet::Vector;
use distox_protocol::shot::Shot;
use rusqlite::params;

use super::{DeviceId, Store, StoreError};

/// One shot of a check session, as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckShot {
    /// Its row.
    pub id: i64,
    /// The session (one run of the procedure).
    pub session: i64,
    /// The device.
    pub device: DeviceId,
    /// Its place in the procedure (1-based).
    pub step: u32,
    /// When it arrived (UTC).
    pub received_at: String,
    /// The measurement exactly as received.
    pub raw: Vec<u8>,
    /// The X310's vector packet, when it came.
    pub vector_raw: Option<Vec<u8>>,
    /// Distance, metres (NaN: not a number).
    pub distance_m: f64,
    /// Azimuth, degrees, magnetic, as the device read it.
    pub azimuth_deg: f64,
    /// Inclination, degrees.
    pub inclination_deg: f64,
    /// Roll, degrees, where the device sends one.
    pub roll_deg: Option<f64>,
}

impl Store {
    /// The number for a new check session.
    pub fn new_check_session(&self) -> Result<i64, StoreError> {
        Ok(self.conn.query_row(
            "SELECT coalesce(max(session), 0) + 1 FROM calibration_checks",
            [],
            |r| r.get(0),
        )?)
    }

    /// Stores shot `step` of check session `session`, durably, with the
    /// link's duplicate memory; returns its row.
    pub fn store_check_shot(
        &mut self,
        device: DeviceId,
        session: i64,
        step: u32,
        shot: &Shot,
        received_at: &str,
        dedupe: &DedupeState,
    ) -> Result<i64, StoreError> {
        self.packet_tx(&[], Some((device, dedupe)), |tx| {
            tx.execute(
                "INSERT INTO calibration_checks (session, device_id, step, received_at, model, raw,
                    vector_raw, distance_m, azimuth_deg, inclination_deg, roll_deg)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
                params![
                    session,
                    device.0,
                    step,
                    received_at,
                    shot.model.as_str(),
                    shot.raw,
                    shot.vector().map(|v| v.encode().to_vec()),
                    shot.distance_m(),
                    shot.azimuth_deg(),
                    shot.inclination_deg(),
                    shot.roll_deg(),
                ],
            )?;
            Ok(tx.last_insert_rowid())
        })
    }

    /// Stores the vector packet of check shot `id` (its roll completed),
    /// durably, with the link's duplicate memory.
    pub fn store_check_vector(
        &mut self,
        device: DeviceId,
        id: i64,
        vector: &Vector,
        roll_deg: Option<f64>,
        dedupe: &DedupeState,
    ) -> Result<(), StoreError> {
        self.packet_tx(&[], Some((device, dedupe)), |tx| {
            tx.execute(
                "UPDATE calibration_checks SET vector_raw = ?2, roll_deg = coalesce(?3, roll_deg)
                 WHERE id = ?1",
                params![id, vector.encode().to_vec(), roll_deg],
            )?;
            Ok(())
        })
    }

    /// The shots of check session `session` (the newest session when
    /// `None`), in step order.
    pub fn check_shots(&self, session: Option<i64>) -> Result<Vec<CheckShot>, StoreError> {
        let mut st = self.conn.prepare(
            "SELECT id, session, device_id, step, received_at, raw, vector_raw, distance_m,
                    azimuth_deg, inclination_deg, roll_deg
             FROM calibration_checks
             WHERE session = coalesce(?1, (SELECT max(session) FROM calibration_checks))
             ORDER BY step",
        )?;
        let rows = st.query_map([session], |r| {
            Ok(CheckShot {
                id: r.get(0)?,
                session: r.get(1)?,
                device: DeviceId(r.get(2)?),
                step: r.get(3)?,
                received_at: r.get(4)?,
                raw: r.get(5)?,
                vector_raw: r.get(6)?,
                distance_m: r.get::<_, Option<f64>>(7)?.unwrap_or(f64::NAN),
                azimuth_deg: r.get::<_, Option<f64>>(8)?.unwrap_or(f64::NAN),
                inclination_deg: r.get::<_, Option<f64>>(9)?.unwrap_or(f64::NAN),
                roll_deg: r.get(10)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }
}
