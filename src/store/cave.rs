//! The cave as plain rows, read in one read transaction: every trip, every
//! shot, every station, the origin, the fixed points, the state of the
//! trip in view, and a [`CaveStamp`] of what can change under rows already
//! read. [`Store::read_cave`] reads it all; [`Store::read_cave_changes`]
//! reads only what came after rows already read (the shots after a row id,
//! the rows that may still change without an edit, the trip's state and
//! the stamp), so a reader that holds the cave can follow the daemon
//! without reading it again.
//!
//! Plain data: it builds no survey model (that is `crate::survey::snapshot`,
//! from these rows) and decides nothing.

use std::collections::BTreeMap;

use rusqlite::Connection;

use super::fixes::all_fixes;
use super::{DeviceId, ShotRow, ShotRowId, StationFix, StationId, Store, StoreError, Trip, TripId};

/// The edit kinds that change only a trip's state (where the caver
/// stands, the next station's name), never a shot, a station or a fix.
const TRIP_STATE_EDITS: &str = "('current_station', 'next_station')";

/// What can change rows a reader already holds, as of one read: edits
/// (other than the trip-state ones: the current and next station) made or
/// undone, stations, fixes and trips added or removed, the origin chosen.
/// Two equal stamps mean none of these happened between the two reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CaveStamp {
    /// The newest edit that is not a trip-state one.
    pub last_edit: i64,
    /// How many such edits are undone.
    pub undone: i64,
    /// The newest station row and the number of stations.
    pub stations: (i64, i64),
    /// The newest fix row and the number of fixes.
    pub fixes: (i64, i64),
    /// The newest trip row and the number of trips.
    pub trips: (i64, i64),
    /// The station chosen as the cave's origin, if one was.
    pub origin: Option<i64>,
}

/// The state of the trip in view, as of one read.
#[derive(Debug, Clone, PartialEq)]
pub struct TripRows {
    /// The trip.
    pub trip: TripId,
    /// The stations it named first (`stations.first_trip_id`).
    pub first_named: Vec<StationId>,
    /// Its current station.
    pub current: Option<StationId>,
    /// The name the caver gave its next station, not used by a leg yet.
    pub next: Option<String>,
    /// Its open scan run and that run's drive interval.
    pub scan: Option<(i64, Option<u32>)>,
}

/// Where leg detection stands for one device in one trip: the last shot
/// whose decisions are stored. A later shot of that device may still be
/// placed (its from-station set) without an edit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decided {
    /// The trip.
    pub trip: TripId,
    /// The device.
    pub device: DeviceId,
    /// The last shot decided.
    pub through: ShotRowId,
}

/// The whole cave, as of one read transaction.
#[derive(Debug, Clone, Default)]
pub struct CaveRows {
    /// Every trip, oldest first.
    pub trips: Vec<Trip>,
    /// Every shot of every trip (deleted ones too), in row order.
    pub shots: Vec<ShotRow>,
    /// Every station of the cave, by id.
    pub stations: BTreeMap<StationId, String>,
    /// The cave's origin (see [`Store::cave_origin`]).
    pub origin: Option<String>,
    /// The cave's fixed points, in the order they were made.
    pub fixes: Vec<StationFix>,
    /// The trip in view, if one was picked and exists.
    pub trip: Option<TripRows>,
    /// Where leg detection stands, per trip and device.
    pub decided: Vec<Decided>,
    /// What can change the rows above without a new shot row.
    pub stamp: CaveStamp,
}

/// What changed since rows already read, as of one read transaction.
#[derive(Debug, Clone, Default)]
pub struct CaveChanges {
    /// The shots stored after the row id asked for, in row order.
    pub shots: Vec<ShotRow>,
    /// The rows asked to be read again (those that may have changed
    /// without an edit), as they are now; a row no longer there is left
    /// out.
    pub reread: Vec<ShotRow>,
    /// The trip in view, as it is now.
    pub trip: Option<TripRows>,
    /// Where leg detection stands now.
    pub decided: Vec<Decided>,
    /// The stamp now.
    pub stamp: CaveStamp,
}

impl Store {
    /// Reads the whole cave in one read transaction; `pick` chooses the
    /// trip in view from every trip (none: no trip in view). Shots are read
    /// before the stations, so every station a shot names is there.
    pub fn read_cave(
        &mut self,
        pick: impl FnOnce(&[Trip]) -> Option<TripId>,
    ) -> Result<CaveRows, StoreError> {
        self.in_read(|s| {
            let trips = s.trips()?;
            let shots = s.shots_after(None, ShotRowId(0))?;
            let stations = s.cave_station_names()?.into_iter().collect();
            let origin = s.cave_origin()?;
            let fixes = all_fixes(s.conn_ref())?;
            let trip = match pick(&trips) {
                Some(t) => Some(trip_rows(s, t)?),
                None => None,
            };
            Ok(CaveRows {
                trips,
                shots,
                stations,
                origin,
                fixes,
                trip,
                decided: decided(s.conn_ref())?,
                stamp: stamp(s.conn_ref())?,
            })
        })
    }

    /// Reads, in one read transaction, what changed since rows read
    /// before: the shots after `after`, the rows `reread` as they are now,
    /// the state of `trip` (if any), where leg detection stands, and the
    /// stamp.
    pub fn read_cave_changes(
        &mut self,
        after: ShotRowId,
        reread: &[ShotRowId],
        trip: Option<TripId>,
    ) -> Result<CaveChanges, StoreError> {
        self.in_read(|s| {
            let shots = s.shots_after(None, after)?;
            let mut again = Vec::with_capacity(reread.len());
            for id in reread {
                if let Some(r) = s.shot_row(*id)? {
                    again.push(r);
                }
            }
            let trip = match trip {
                Some(t) => Some(trip_rows(s, t)?),
                None => None,
            };
            Ok(CaveChanges {
                shots,
                reread: again,
                trip,
                decided: decided(s.conn_ref())?,
                stamp: stamp(s.conn_ref())?,
            })
        })
    }

    /// Runs `f` in a read transaction of its own, or in the one already
    /// open on the connection.
    fn in_read<R>(
        &mut self,
        f: impl FnOnce(&mut Store) -> Result<R, StoreError>,
    ) -> Result<R, StoreError> {
        if !self.conn_ref().is_autocommit() {
            return f(self);
        }
        self.begin_read()?;
        let r = f(self);
        // A failed read still ends its transaction; its error is the one told.
        let end = self.end_read();
        let v = r?;
        end?;
        Ok(v)
    }
}

/// The state of trip `trip`.
fn trip_rows(s: &mut Store, trip: TripId) -> Result<TripRows, StoreError> {
    let first_named = {
        let mut st = s
            .conn_ref()
            .prepare_cached("SELECT id FROM stations WHERE first_trip_id = ?1 ORDER BY id")?;
        st.query_map([trip.0], |r| Ok(StationId(r.get(0)?)))?
            .collect::<Result<Vec<_>, _>>()?
    };
    Ok(TripRows {
        trip,
        first_named,
        current: s.current_station(trip)?,
        next: s.next_station(trip)?,
        scan: s.scan_state(trip)?,
    })
}

/// Where leg detection stands for every trip and device.
fn decided(conn: &Connection) -> Result<Vec<Decided>, StoreError> {
    let mut st = conn.prepare_cached(
        "SELECT trip_id, device_id, decided_through FROM leg_detection ORDER BY trip_id, device_id",
    )?;
    let v = st
        .query_map([], |r| {
            Ok(Decided {
                trip: TripId(r.get(0)?),
                device: DeviceId(r.get(1)?),
                through: ShotRowId(r.get(2)?),
            })
        })?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(v)
}

/// The stamp (see [`CaveStamp`]).
fn stamp(conn: &Connection) -> Result<CaveStamp, StoreError> {
    let sql = format!(
        "SELECT
            (SELECT coalesce(max(id), 0) FROM edits WHERE kind NOT IN {TRIP_STATE_EDITS}),
            (SELECT count(*) FROM edits WHERE undone AND kind NOT IN {TRIP_STATE_EDITS}),
            (SELECT coalesce(max(id), 0) FROM stations), (SELECT count(*) FROM stations),
            (SELECT coalesce(max(id), 0) FROM fixes), (SELECT count(*) FROM fixes),
            (SELECT coalesce(max(id), 0) FROM trips), (SELECT count(*) FROM trips),
            (SELECT origin_station FROM cave_state WHERE id = 1)"
    );
    let mut st = conn.prepare_cached(&sql)?;
    Ok(st.query_row([], |r| {
        Ok(CaveStamp {
            last_edit: r.get(0)?,
            undone: r.get(1)?,
            stations: (r.get(2)?, r.get(3)?),
            fixes: (r.get(4)?, r.get(5)?),
            trips: (r.get(6)?, r.get(7)?),
            origin: r.get(8)?,
        })
    })?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stamp_moves_with_an_edit_and_not_with_a_trip_state_edit() {
        let dir = std::env::temp_dir().join(format!("hh-cave-stamp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = Store::open(&dir.join("log.sqlite")).unwrap();
        let trip = s
            .create_trip(&super::super::NewTrip {
                name: "t".into(),
                ..Default::default()
            })
            .unwrap();
        let a = s.station_or_new(trip, "A").unwrap();
        let before = s.read_cave(|_| Some(trip)).unwrap();
        s.edit(&super::super::edit::Edit::SetCurrentStation {
            trip,
            station: Some(a),
        })
        .unwrap();
        let after = s.read_cave_changes(ShotRowId(0), &[], Some(trip)).unwrap();
        assert_eq!(after.stamp, before.stamp, "a current-station edit");
        assert_eq!(after.trip.unwrap().current, Some(a));
        s.edit(&super::super::edit::Edit::RenameStation {
            station: a,
            name: "B".into(),
        })
        .unwrap();
        let renamed = s.read_cave_changes(ShotRowId(0), &[], Some(trip)).unwrap();
        assert_ne!(renamed.stamp, before.stamp, "a station renamed");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
