//! Calibration sessions as the station log holds them: the G and M packets
//! of `calibration_readings`, paired into readings and cut into sessions.
//!
//! The log keeps every packet as it came (one row per sensor); it has no
//! session column. A G row followed by an M row of the same device is one
//! reading. A new session starts at a change of device or after a pause of
//! more than [`SESSION_GAP_SECONDS`] between packets (a calibration's 56
//! shots are taken in one go). A G with no M after it (or an M with no G)
//! is counted as unpaired and left out of the readings. Sessions are
//! numbered from 1, oldest first.
//!
//! This module reads; the packets are written by the logger's daemon and
//! by `hedgehog calibrate collect`, through `Store::store_calibration`.

use distox_calibration::Reading;

use crate::store::{Store, StoreError};

/// A pause longer than this (seconds) between packets starts a new session.
pub const SESSION_GAP_SECONDS: f64 = 600.0;

/// One calibration session.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSession {
    /// 1-based number, oldest first.
    pub number: usize,
    /// The device's row id.
    pub device: Option<i64>,
    /// When its first packet came (UTC, ISO 8601).
    pub first_at: String,
    /// When its last packet came.
    pub last_at: String,
    /// The readings, in order.
    pub readings: Vec<Reading>,
    /// The X310's shot number of each reading's G packet (0 on the A3).
    pub shot_numbers: Vec<u8>,
    /// Packets left out for want of a partner.
    pub unpaired: usize,
}

struct Row {
    device: Option<i64>,
    at: String,
    seconds: f64,
    sensor: String,
    xyz: [i16; 3],
    index: u8,
}

/// Every calibration session in the log, oldest first.
pub fn sessions(store: &Store) -> Result<Vec<CalibrationSession>, StoreError> {
    let conn = store.conn_ref();
    let mut stmt = conn.prepare(
        "SELECT device_id, received_at, (julianday(received_at) - 2440587.5) * 86400.0,
                sensor, x, y, z, shot_index
         FROM calibration_readings ORDER BY id",
    )?;
    let rows = stmt
        .query_map([], |r| {
            Ok(Row {
                device: r.get(0)?,
                at: r.get(1)?,
                seconds: r.get::<_, Option<f64>>(2)?.unwrap_or(0.0),
                sensor: r.get(3)?,
                xyz: [r.get(4)?, r.get(5)?, r.get(6)?],
                index: r.get::<_, i64>(7)?.clamp(0, 255) as u8,
            })
        })?
        .collect::<Result<Vec<_>, _>>()?;
    let mut out: Vec<CalibrationSession> = Vec::new();
    let mut last: Option<(Option<i64>, f64)> = None;
    let mut pending_g: Option<&Row> = None;
    for row in &rows {
        let new_session = match last {
            None => true,
            Some((device, seconds)) => {
                device != row.device || row.seconds - seconds > SESSION_GAP_SECONDS
            }
        };
        last = Some((row.device, row.seconds));
        if new_session {
            if pending_g.take().is_some()
                && let Some(s) = out.last_mut()
            {
                s.unpaired += 1;
            }
            out.push(CalibrationSession {
                number: out.len() + 1,
                device: row.device,
                first_at: row.at.clone(),
                last_at: row.at.clone(),
                readings: Vec::new(),
                shot_numbers: Vec::new(),
                unpaired: 0,
            });
        }
        let Some(session) = out.last_mut() else {
            continue;
        };
        session.last_at = row.at.clone();
        match (row.sensor.as_str(), pending_g.take()) {
            ("G", previous) => {
                if previous.is_some() {
                    session.unpaired += 1;
                }
                pending_g = Some(row);
            }
            (_, Some(g)) => {
                session.readings.push(Reading {
                    g: g.xyz,
                    m: row.xyz,
                });
                session.shot_numbers.push(g.index);
            }
            (_, None) => session.unpaired += 1,
        }
    }
    if pending_g.is_some()
        && let Some(s) = out.last_mut()
    {
        s.unpaired += 1;
    }
    Ok(out)
}
