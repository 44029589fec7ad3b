//! Shots and trips from other programs' files, each file in one
//! transaction with the fixed points it gives; stations by name, the
//! cave's. What the files say is read
//! by `crate::import`; this only stores it.

use rusqlite::{TransactionBehavior, params};

use super::trips::insert_trip;
use super::{NewTrip, Store, StoreError, TripId, now_utc};

/// A trip to import whole (see [`Store::import_trips`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ImportTrip {
    /// The trip's details; its name must be new.
    pub trip: NewTrip,
    /// Its shots, in order.
    pub shots: Vec<ImportedShot>,
    /// The station it starts at (PMLS `init_station`), if named.
    pub start: Option<String>,
}

/// A shot read from another program's file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImportedShot {
    /// The station it was shot from (a name of the cave's).
    pub from: String,
    /// The station a leg reaches (equal to `from` for a zero-length
    /// shot); `None`: a splay.
    pub to: Option<String>,
    /// Distance in metres.
    pub distance_m: f64,
    /// Azimuth in degrees, magnetic, as the file gives it (the trip's
    /// declination is not added).
    pub azimuth_deg: f64,
    /// Inclination in degrees, up positive.
    pub inclination_deg: f64,
    /// The source record exactly as read (the raw record of an import).
    pub raw: Vec<u8>,
    /// Where it came from, e.g. `1.csv:17`.
    pub comment: String,
    /// Deleted in the source (TopoDroid status 1): stored deleted, so an
    /// undelete brings it back.
    pub deleted: bool,
    /// Roll in degrees; `None` when the file gives none.
    pub roll_deg: Option<f64>,
    /// The G magnitude as the file gives it (TopoDroid's `acc`).
    pub abs_g: Option<f64>,
    /// The M magnitude (TopoDroid's `mag`).
    pub abs_m: Option<f64>,
    /// Magnetic dip in degrees; `None` when the file gives none.
    pub dip_deg: Option<f64>,
}

impl Store {
    /// Stores imported shots into a trip in one transaction: stations by
    /// name (the cave's, created as needed), the source line kept as the
    /// raw record.
    pub fn import_shots(
        &mut self,
        trip: TripId,
        model: &str,
        shots: &[ImportedShot],
    ) -> Result<usize, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let n = insert_imported(&tx, trip, model, shots)?;
        tx.commit()?;
        Ok(n)
    }

    /// Imports whole trips in one transaction: all of them or, on any
    /// error, none. Each trip's name must be new. Its stations are the
    /// cave's (a trip that shoots from `4` continues any earlier `4`); its
    /// `start` becomes its current station and, when the cave had no
    /// station before, the cave's origin.
    pub fn import_trips(
        &mut self,
        model: &str,
        trips: &[ImportTrip],
    ) -> Result<Vec<(TripId, usize)>, StoreError> {
        self.import_trips_fixed(model, trips, &[])
    }

    /// [`Store::import_trips`] with the fixed points the file gives, in
    /// the same transaction: each fix's station (created if the file names
    /// it nowhere else, as a station of the first trip) gets it, unless it
    /// has the same fix already (within [`super::SAME_FIX_M`]); a station
    /// with another fix is [`StoreError::FixConflict`] and nothing of the
    /// file is stored.
    pub fn import_trips_fixed(
        &mut self,
        model: &str,
        trips: &[ImportTrip],
        fixes: &[super::NewFix],
    ) -> Result<Vec<(TripId, usize)>, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let empty_cave: bool =
            tx.query_row("SELECT count(*) = 0 FROM stations", [], |r| r.get(0))?;
        let mut out = Vec::new();
        for (k, t) in trips.iter().enumerate() {
            let taken: i64 = tx.query_row(
                "SELECT count(*) FROM trips WHERE name = ?1",
                [&t.trip.name],
                |r| r.get(0),
            )?;
            if taken > 0 {
                return Err(StoreError::TripExists(t.trip.name.clone()));
            }
            let id = insert_trip(&tx, &t.trip)?;
            let n = insert_imported(&tx, id, model, &t.shots)?;
            if let Some(start) = t.start.as_deref().filter(|s| !s.is_empty()) {
                tx.execute(
                    "INSERT OR IGNORE INTO stations (name, first_trip_id) VALUES (?1, ?2)",
                    params![start, id.0],
                )?;
                let st: i64 =
                    tx.query_row("SELECT id FROM stations WHERE name = ?1", [start], |r| {
                        r.get(0)
                    })?;
                tx.execute(
                    "INSERT INTO trip_state (trip_id, current_station) VALUES (?1, ?2)
                     ON CONFLICT(trip_id) DO UPDATE SET current_station = ?2",
                    params![id.0, st],
                )?;
                if k == 0 && empty_cave {
                    tx.execute(
                        "INSERT INTO cave_state (id, origin_station) VALUES (1, ?1)
                         ON CONFLICT(id) DO UPDATE SET origin_station = ?1",
                        [st],
                    )?;
                }
            }
            out.push((id, n));
        }
        let at = now_utc();
        for f in fixes {
            let first_trip = out.first().map(|(id, _)| id.0);
            tx.execute(
                "INSERT OR IGNORE INTO stations (name, first_trip_id) VALUES (?1, ?2)",
                params![f.station, first_trip],
            )?;
            let st: i64 = tx.query_row(
                "SELECT id FROM stations WHERE name = ?1",
                [&f.station],
                |r| r.get(0),
            )?;
            super::fixes::insert_import_fix(&tx, super::StationId(st), f, &at)?;
        }
        tx.commit()?;
        Ok(out)
    }
}

/// Inserts imported shots of `trip` (stations by name, the cave's).
fn insert_imported(
    tx: &rusqlite::Transaction<'_>,
    trip: TripId,
    model: &str,
    shots: &[ImportedShot],
) -> Result<usize, StoreError> {
    let at = now_utc();
    let mut station =
        tx.prepare_cached("INSERT OR IGNORE INTO stations (name, first_trip_id) VALUES (?1, ?2)")?;
    let mut find = tx.prepare_cached("SELECT id FROM stations WHERE name = ?1")?;
    let mut insert = tx.prepare_cached(
        "INSERT INTO shots (trip_id, received_at, model, raw, distance_m, azimuth_deg, inclination_deg,
            suspect, from_station, to_station, comment, deleted, roll_deg, abs_g, abs_m, dip_deg)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)",
    )?;
    let mut id = |name: &str| -> Result<i64, StoreError> {
        station.execute(params![name, trip.0])?;
        Ok(find.query_row(params![name], |r| r.get(0))?)
    };
    for s in shots {
        let from = id(&s.from)?;
        let to = match &s.to {
            Some(t) => Some(id(t)?),
            None => None,
        };
        insert.execute(params![
            trip.0,
            at,
            model,
            s.raw,
            s.distance_m,
            s.azimuth_deg,
            s.inclination_deg,
            !(-90.0..=90.0).contains(&s.inclination_deg),
            from,
            to,
            s.comment,
            s.deleted,
            s.roll_deg,
            s.abs_g,
            s.abs_m,
            s.dip_deg
        ])?;
    }
    Ok(shots.len())
}
