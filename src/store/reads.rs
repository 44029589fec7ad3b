//! Reading the log: read transactions, the shots after a row id (how the
//! readers follow the daemon), a device's recent shots, row counts.

use rusqlite::{OptionalExtension, params};

use super::{DeviceId, ShotRowId, StationId, Store, StoreError, TripId};

/// A stored shot, as readers see it.
#[derive(Debug, Clone, PartialEq)]
pub struct ShotRow {
    /// Its row; rows are numbered in the order they were stored.
    pub id: ShotRowId,
    /// The trip it was shot (or imported) in.
    pub trip: TripId,
    /// The device it came from; `None` for an imported shot.
    pub device: Option<DeviceId>,
    /// The link's shot id; `None` for an imported shot or a BRIC's.
    pub link_shot: Option<i64>,
    /// When it arrived (UTC, ISO 8601 with milliseconds).
    pub received_at: String,
    /// The device family (`x310`, `sap6`, …) or, for an imported shot, the
    /// format it came from (`pmls`, `topodroid-csv`, …).
    pub model: String,
    /// The measurement packet (or record) exactly as received.
    pub raw: Vec<u8>,
    /// The vector packet, when it came.
    pub vector_raw: Option<Vec<u8>>,
    /// Distance in metres; NaN when the device sent no number.
    pub distance_m: f64,
    /// Azimuth in degrees, magnetic, as the device read it (the trip's
    /// declination is not added); NaN when the device sent no number.
    pub azimuth_deg: f64,
    /// Inclination in degrees, up positive; NaN when the device sent no
    /// number.
    pub inclination_deg: f64,
    /// Roll in degrees; `None` when the device or file gives none.
    pub roll_deg: Option<f64>,
    /// |G| as the device gave it (an X310's vector packet: unitless, to
    /// compare with the same device's other shots); `None` without one.
    pub abs_g: Option<f64>,
    /// |M|, as `abs_g`.
    pub abs_m: Option<f64>,
    /// The magnetic dip in degrees (negative in the northern hemisphere);
    /// `None` when the device or file gives none.
    pub dip_deg: Option<f64>,
    /// Shot backwards (the X310's reverse bit).
    pub backsight: bool,
    /// The scan run it was taken in; `None`: not in a scan.
    pub scan_run: Option<i64>,
    /// Kept but flagged: an inclination beyond ±90° or a reading that is
    /// not a number.
    pub suspect: bool,
    /// The station it was shot from; `None` until the survey model
    /// placed it.
    pub from_station: Option<StationId>,
    /// To station (a leg), or `None` (a splay).
    pub to_station: Option<StationId>,
    /// Deleted by an edit (still stored).
    pub deleted: bool,
    /// The surveyor's note, or where an imported shot came from
    /// (`1.csv:17`).
    pub comment: String,
}

/// The columns of a [`ShotRow`], as [`shot_row`] reads them.
const SHOT_COLUMNS: &str = "SELECT id, trip_id, device_id, link_shot, received_at, model, raw,
    vector_raw, distance_m, azimuth_deg, inclination_deg, roll_deg, backsight, scan_run, suspect,
    from_station, to_station, deleted, comment, abs_g, abs_m, dip_deg FROM shots";

/// A [`ShotRow`] from a row of [`SHOT_COLUMNS`].
fn shot_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<ShotRow> {
    Ok(ShotRow {
        id: ShotRowId(r.get(0)?),
        trip: TripId(r.get(1)?),
        device: r.get::<_, Option<i64>>(2)?.map(DeviceId),
        link_shot: r.get(3)?,
        received_at: r.get(4)?,
        model: r.get(5)?,
        raw: r.get(6)?,
        vector_raw: r.get(7)?,
        // NULL: the device sent something that is not a number.
        distance_m: r.get::<_, Option<f64>>(8)?.unwrap_or(f64::NAN),
        azimuth_deg: r.get::<_, Option<f64>>(9)?.unwrap_or(f64::NAN),
        inclination_deg: r.get::<_, Option<f64>>(10)?.unwrap_or(f64::NAN),
        roll_deg: r.get(11)?,
        abs_g: r.get(19)?,
        abs_m: r.get(20)?,
        dip_deg: r.get(21)?,
        backsight: r.get(12)?,
        scan_run: r.get(13)?,
        suspect: r.get(14)?,
        from_station: r.get::<_, Option<i64>>(15)?.map(StationId),
        to_station: r.get::<_, Option<i64>>(16)?.map(StationId),
        deleted: r.get(17)?,
        comment: r.get(18)?,
    })
}

/// Tables that can be counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table {
    /// Shots as received (every row, deleted or not).
    Shots,
    /// Journal entries.
    Journal,
    /// Calibration readings.
    CalibrationReadings,
    /// Unknown packets.
    UnknownPackets,
    /// Stations of every trip.
    Stations,
    /// Edits made (reversible; undone ones too).
    Edits,
}

impl Table {
    fn name(self) -> &'static str {
        match self {
            Table::Shots => "shots",
            Table::Journal => "journal",
            Table::CalibrationReadings => "calibration_readings",
            Table::UnknownPackets => "unknown_packets",
            Table::Stations => "stations",
            Table::Edits => "edits",
        }
    }
}

impl Store {
    /// Starts a read transaction: every read until [`end_read`](Self::end_read)
    /// sees the log as of one moment (WAL), whatever the daemon writes
    /// meanwhile.
    pub fn begin_read(&self) -> Result<(), StoreError> {
        self.conn.execute_batch("BEGIN DEFERRED")?;
        Ok(())
    }

    /// Ends the read transaction of [`begin_read`](Self::begin_read).
    pub fn end_read(&self) -> Result<(), StoreError> {
        self.conn.execute_batch("COMMIT")?;
        Ok(())
    }

    /// Shots of a trip (deleted ones too, flagged) with id above `after`.
    pub fn shots_after(
        &self,
        trip: Option<TripId>,
        after: ShotRowId,
    ) -> Result<Vec<ShotRow>, StoreError> {
        let mut st = self.conn.prepare_cached(&format!(
            "{SHOT_COLUMNS} WHERE id > ?1 AND (?2 IS NULL OR trip_id = ?2) ORDER BY id"
        ))?;
        let rows = st.query_map(params![after.0, trip.map(|t| t.0)], shot_row)?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// One shot row, if it is there.
    pub(super) fn shot_row(&self, id: ShotRowId) -> Result<Option<ShotRow>, StoreError> {
        let mut st = self
            .conn
            .prepare_cached(&format!("{SHOT_COLUMNS} WHERE id = ?1"))?;
        Ok(st.query_row([id.0], shot_row).optional()?)
    }

    /// The raw record of a device's newest shot, if any.
    pub fn last_raw(&self, device: DeviceId) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(self
            .conn
            .query_row(
                "SELECT raw FROM shots WHERE device_id = ?1 ORDER BY id DESC LIMIT 1",
                [device.0],
                |r| r.get(0),
            )
            .optional()?)
    }

    /// The raw bytes of a device's last `n` shots, newest first (by the
    /// order they were stored).
    pub fn recent_raws(&self, device: DeviceId, n: usize) -> Result<Vec<Vec<u8>>, StoreError> {
        let mut st = self
            .conn
            .prepare("SELECT raw FROM shots WHERE device_id = ?1 ORDER BY id DESC LIMIT ?2")?;
        let rows = st.query_map(params![device.0, n as i64], |r| r.get(0))?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// A device's last `n` shots in a trip that came after its last leg and
    /// outside scan runs, oldest first: what leg detection had in its window
    /// when the daemon stopped.
    pub fn open_window(
        &self,
        trip: TripId,
        device: DeviceId,
        n: usize,
    ) -> Result<Vec<ShotRow>, StoreError> {
        let last_leg: i64 = self.conn.query_row(
            "SELECT coalesce(max(id), 0) FROM shots WHERE trip_id = ?1 AND device_id = ?2 AND to_station IS NOT NULL",
            params![trip.0, device.0],
            |r| r.get(0),
        )?;
        let mut rows: Vec<ShotRow> = self
            .shots_after(Some(trip), ShotRowId(last_leg))?
            .into_iter()
            .filter(|r| r.device == Some(device))
            .collect();
        // Only the run after the last scan shot can still make a leg.
        if let Some(p) = rows.iter().rposition(|r| r.scan_run.is_some()) {
            rows.drain(..=p);
        }
        let skip = rows.len().saturating_sub(n);
        Ok(rows.split_off(skip))
    }

    /// Every shot of every trip.
    pub fn all_shots(&self) -> Result<Vec<ShotRow>, StoreError> {
        self.shots_after(None, ShotRowId(0))
    }

    /// Counts rows of a table (for status lines and tests).
    pub fn count(&self, table: Table) -> Result<i64, StoreError> {
        let sql = format!("SELECT count(*) FROM {}", table.name());
        Ok(self.conn.query_row(&sql, [], |r| r.get(0))?)
    }
}
