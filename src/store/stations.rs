//! The cave's stations: found or created by name (names are the cave's,
//! not a trip's), the stations a trip uses, its current station and the
//! name the caver gave its next one, the cave's origin, and the survey
//! model's first placement of a new shot.
//!
//! Changes a surveyor makes (rename, join, set the current or next
//! station) are reversible edits (`edit`); only the placement of a new
//! shot and leg detection's use of a next-station name are not.

use rusqlite::{Connection, OptionalExtension, params};

use super::{ShotRowId, StationId, Store, StoreError, TripId};

impl Store {
    /// Sets a shot's from-station without recording an edit: the survey
    /// model's first placement of a new shot (not a change by the user).
    /// A shot already stored at that station (a splay of the station the
    /// trip stood at when it came, the common case) is not written again.
    pub fn place_shot(&mut self, shot: ShotRowId, station: StationId) -> Result<(), StoreError> {
        self.conn().execute(
            "UPDATE shots SET from_station = ?2
              WHERE id = ?1 AND to_station IS NULL AND from_station IS NOT ?2",
            params![shot.0, station.0],
        )?;
        Ok(())
    }

    /// Every station of the cave, by id.
    pub fn cave_station_names(&self) -> Result<Vec<(StationId, String)>, StoreError> {
        let mut st = self
            .conn_ref()
            .prepare("SELECT id, name FROM stations ORDER BY id")?;
        let v = st
            .query_map([], |r| Ok((StationId(r.get(0)?), r.get(1)?)))?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(v)
    }

    /// The stations a trip uses: those its shots start from or reach, the
    /// ones it named first, and its current station.
    pub fn station_names(&mut self, trip: TripId) -> Result<Vec<(StationId, String)>, StoreError> {
        let mut st = self.conn().prepare(
            "SELECT id, name FROM stations WHERE first_trip_id = ?1
                OR id IN (SELECT from_station FROM shots WHERE trip_id = ?1)
                OR id IN (SELECT to_station FROM shots WHERE trip_id = ?1)
                OR id IN (SELECT current_station FROM trip_state WHERE trip_id = ?1)
             ORDER BY id",
        )?;
        let v = st
            .query_map([trip.0], |r| Ok((StationId(r.get(0)?), r.get(1)?)))?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(v)
    }

    /// The cave's station of that name, created if new (then `trip` is
    /// the trip that named it first).
    pub fn station_or_new(&mut self, trip: TripId, name: &str) -> Result<StationId, StoreError> {
        let c = self.conn();
        c.execute(
            "INSERT OR IGNORE INTO stations (name, first_trip_id) VALUES (?1, ?2)",
            params![name, trip.0],
        )?;
        Ok(StationId(c.query_row(
            "SELECT id FROM stations WHERE name = ?1",
            params![name],
            |r| r.get(0),
        )?))
    }

    /// The cave's origin: the station chosen as origin, else the station
    /// named `0`, else the first station named; `None` in an empty cave.
    pub fn cave_origin(&self) -> Result<Option<String>, StoreError> {
        let chosen: Option<String> = self
            .conn_ref()
            .query_row(
                "SELECT s.name FROM cave_state c JOIN stations s ON s.id = c.origin_station",
                [],
                |r| r.get(0),
            )
            .optional()?;
        if chosen.is_some() {
            return Ok(chosen);
        }
        Ok(self
            .conn_ref()
            .query_row(
                "SELECT name FROM stations ORDER BY name != '0', id LIMIT 1",
                [],
                |r| r.get(0),
            )
            .optional()?)
    }

    /// Chooses the cave's origin station (the import of a survey that
    /// names one when the cave has none yet).
    pub fn set_cave_origin(&mut self, station: StationId) -> Result<(), StoreError> {
        self.conn().execute(
            "INSERT INTO cave_state (id, origin_station) VALUES (1, ?1)
             ON CONFLICT(id) DO UPDATE SET origin_station = ?1",
            [station.0],
        )?;
        Ok(())
    }

    /// The cave's station of that name, if there is one.
    pub fn find_station(&self, name: &str) -> Result<Option<StationId>, StoreError> {
        Ok(self
            .conn_ref()
            .query_row("SELECT id FROM stations WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?
            .map(StationId))
    }

    /// The trips whose shots start from or reach a station, oldest first.
    pub fn station_trips(&self, station: StationId) -> Result<Vec<TripId>, StoreError> {
        let mut st = self.conn_ref().prepare(
            "SELECT DISTINCT trip_id FROM shots WHERE from_station = ?1 OR to_station = ?1
             ORDER BY trip_id",
        )?;
        let v = st
            .query_map([station.0], |r| Ok(TripId(r.get(0)?)))?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(v)
    }

    /// A station's name.
    pub fn station_name(&mut self, station: StationId) -> Result<String, StoreError> {
        name_of(self.conn(), station)
    }

    /// The name the caver gave the station the trip's next leg reaches,
    /// not yet used by a leg.
    pub fn next_station(&mut self, trip: TripId) -> Result<Option<String>, StoreError> {
        Ok(self
            .conn()
            .query_row(
                "SELECT next_station FROM trip_state WHERE trip_id = ?1",
                [trip.0],
                |r| r.get::<_, Option<String>>(0),
            )
            .optional()?
            .flatten())
    }

    /// Leg detection used the next station's name (`now` `None`), or a
    /// revision gave it back: sets it to `now` when it is still `was`, so
    /// a name the caver gave meanwhile is kept. Not an edit: the caver's
    /// own [`Edit::SetNextStation`](super::edit::Edit::SetNextStation) is. Returns whether it was set.
    pub fn follow_next_station(
        &mut self,
        trip: TripId,
        was: Option<&str>,
        now: Option<&str>,
    ) -> Result<bool, StoreError> {
        let n = self.conn().execute(
            "UPDATE trip_state SET next_station = ?3 WHERE trip_id = ?1 AND next_station IS ?2",
            params![trip.0, was, now],
        )?;
        Ok(n > 0)
    }

    /// The trip's current station.
    pub fn current_station(&mut self, trip: TripId) -> Result<Option<StationId>, StoreError> {
        Ok(self
            .conn()
            .query_row(
                "SELECT current_station FROM trip_state WHERE trip_id = ?1",
                [trip.0],
                |r| r.get::<_, Option<i64>>(0),
            )
            .optional()?
            .flatten()
            .map(StationId))
    }
}

/// What the surveyor set of a trip, as the placement stage follows it:
/// where they stand, the next station's name, the open scan run, and the
/// newest edit that set the current station (0: none), so that a caver who
/// says *Stand at* the station already current is heard too.
#[derive(Debug, Clone, PartialEq)]
pub struct TripState {
    /// The trip.
    pub trip: TripId,
    /// The current station's name.
    pub current: Option<String>,
    /// The name the caver gave the station the next leg reaches.
    pub next: Option<String>,
    /// The open scan run and its drive interval (ms), if any.
    pub scan: Option<(i64, Option<u32>)>,
    /// The newest `current_station` edit of the trip (0: none).
    pub current_edit: i64,
}

impl Store {
    /// The trip's state as the surveyor set it ([`TripState`]).
    pub fn trip_state(&mut self, trip: TripId) -> Result<TripState, StoreError> {
        let current = match self.current_station(trip)? {
            Some(c) => Some(self.station_name(c)?),
            None => None,
        };
        Ok(TripState {
            trip,
            current,
            next: self.next_station(trip)?,
            scan: self.scan_state(trip)?,
            current_edit: self.last_current_station_edit(trip)?,
        })
    }
}

/// A station's name, on the store's connection or in a transaction; a
/// station that is not there is [`StoreError::NotFound`].
pub(super) fn name_of(conn: &Connection, station: StationId) -> Result<String, StoreError> {
    conn.query_row(
        "SELECT name FROM stations WHERE id = ?1",
        [station.0],
        |r| r.get(0),
    )
    .optional()?
    .ok_or(StoreError::NotFound {
        what: "station",
        id: station.0,
    })
}
