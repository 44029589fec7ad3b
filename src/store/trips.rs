//! Trips: created by name, found by name, listed.

use rusqlite::{Connection, OptionalExtension, params};

use super::{Store, StoreError, TripId, now_utc};

/// A trip to create.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewTrip {
    /// Its name, unique among the log's trips.
    pub name: String,
    /// The date as the surveyors write it (a new trip's is `YYYY-MM-DD`).
    pub date: String,
    /// Who surveyed, as written (empty: not said).
    pub team: String,
    /// Magnetic declination in degrees, east positive: added to every
    /// azimuth of the trip when the cave is placed.
    pub declination_deg: f64,
    /// The instruments used, as written.
    pub instruments: String,
    /// The surveyors' note.
    pub comment: String,
}

/// A trip as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct Trip {
    /// Its row.
    pub id: TripId,
    /// Its name, date, team, declination and notes.
    pub details: NewTrip,
}

impl Store {
    /// Creates a trip; its name must be new.
    pub fn create_trip(&mut self, trip: &NewTrip) -> Result<TripId, StoreError> {
        if self.trip_by_name(&trip.name)?.is_some() {
            return Err(StoreError::TripExists(trip.name.clone()));
        }
        insert_trip(&self.conn, trip)
    }

    /// The trip of that name, if any.
    pub fn trip_by_name(&self, name: &str) -> Result<Option<Trip>, StoreError> {
        Ok(self
            .conn
            .query_row(
                "SELECT id, name, date, team, declination_deg, instruments, comment FROM trips WHERE name = ?1",
                [name],
                |r| {
                    Ok(Trip {
                        id: TripId(r.get(0)?),
                        details: NewTrip {
                            name: r.get(1)?,
                            date: r.get(2)?,
                            team: r.get(3)?,
                            declination_deg: r.get(4)?,
                            instruments: r.get(5)?,
                            comment: r.get(6)?,
                        },
                    })
                },
            )
            .optional()?)
    }

    /// The trip of that name, created with today's date if it is new.
    pub fn trip_for_logging(&mut self, name: &str) -> Result<TripId, StoreError> {
        if let Some(t) = self.trip_by_name(name)? {
            return Ok(t.id);
        }
        self.create_trip(&NewTrip {
            name: name.to_string(),
            date: now_utc()[..10].to_string(),
            ..Default::default()
        })
    }

    /// Every trip, oldest first.
    pub fn trips(&self) -> Result<Vec<Trip>, StoreError> {
        let mut st = self.conn.prepare("SELECT name FROM trips ORDER BY id")?;
        let names: Vec<String> = st.query_map([], |r| r.get(0))?.collect::<Result<_, _>>()?;
        let mut out = Vec::new();
        for n in names {
            if let Some(t) = self.trip_by_name(&n)? {
                out.push(t);
            }
        }
        Ok(out)
    }
}

/// Inserts a trip row (its name already checked to be new), on the store's
/// connection or inside a transaction.
pub(super) fn insert_trip(conn: &Connection, trip: &NewTrip) -> Result<TripId, StoreError> {
    conn.execute(
        "INSERT INTO trips (name, date, team, declination_deg, instruments, comment, created_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        params![
            trip.name,
            trip.date,
            trip.team,
            trip.declination_deg,
            trip.instruments,
            trip.comment,
            now_utc()
        ],
    )?;
    Ok(TripId(conn.last_insert_rowid()))
}
