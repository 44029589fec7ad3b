//! The station log: one SQLite file per survey project.
//!
//! [`Store`] opens (or creates) the file, checks that it is ours and of a
//! version this build reads, migrates older files forward, and offers the
//! single write path of the daemon: one transaction per shot, committed
//! with `synchronous=FULL` in WAL mode before the device hears its ack, the
//! link's duplicate memory stored in the same transaction. Edits are
//! reversible and never touch the raw packets. Readers open their own
//! connection ([`Store::open_read_only`]) and learn of new rows from
//! [`Store::data_version`] and row ids, without scanning.
//!
//! It does not decide what is a leg or where stations are (see
//! `crate::survey`), and it does no I/O besides its file.

pub mod edit;
pub mod schema;
pub mod writer;

use std::path::{Path, PathBuf};

use distox_protocol::link::{DedupeState, ShotId};
use distox_protocol::packet::{Calibration, Sensor, Vector};
use distox_protocol::{DeviceModel, Shot};
use rusqlite::{Connection, OpenFlags, OptionalExtension, TransactionBehavior, params};

/// A trip's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TripId(pub i64);
/// A device's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DeviceId(pub i64);
/// A connection session's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SessionId(pub i64);
/// A shot's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct ShotRowId(pub i64);
/// A station's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StationId(pub i64);

/// What went wrong with the station log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StoreError {
    /// The file is a SQLite database of another program.
    #[error("{path}: not a Hedgehog station log (application id {found:#x}); left untouched")]
    NotOurs {
        /// The file.
        path: PathBuf,
        /// Its application id.
        found: i32,
    },
    /// The file is not a SQLite database at all, or is damaged.
    #[error("{path}: not a readable SQLite database; left untouched")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// SQLite's words.
        source: rusqlite::Error,
    },
    /// The file was written by a newer Hedgehog.
    #[error(
        "{path}: station log schema version {found} is newer than this Hedgehog reads ({known}); upgrade Hedgehog"
    )]
    TooNew {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: i32,
        /// Ours.
        known: i32,
    },
    /// The file has an older schema and was opened read-only.
    #[error(
        "{path}: station log schema version {found} is older than {known}; open it once with `hedgehog log` to upgrade it"
    )]
    Outdated {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: i32,
        /// Ours.
        known: i32,
    },
    /// A trip of that name exists already.
    #[error("a trip named {0:?} already exists")]
    TripExists(String),
    /// No trip of that name.
    #[error("no trip named {0:?}")]
    NoSuchTrip(String),
    /// No such shot, station or edit.
    #[error("no {what} with id {id}")]
    NotFound {
        /// What was looked for.
        what: &'static str,
        /// Its id.
        id: i64,
    },
    /// A station of that name exists already in the cave.
    #[error("station {0:?} already exists in this cave (to make them one station, join them)")]
    StationExists(String),
    /// An edit with a value the log cannot take.
    #[error("{0}")]
    Invalid(String),
    /// SQLite failed.
    #[error("station log: {0}")]
    Sql(#[from] rusqlite::Error),
}

impl StoreError {
    /// Whether trying again later may succeed: another program holds the
    /// file (`SQLITE_BUSY`, `SQLITE_LOCKED`). A full disk, an I/O error or
    /// a damaged file are not transient.
    pub fn is_transient(&self) -> bool {
        match self {
            StoreError::Sql(rusqlite::Error::SqliteFailure(e, _)) => matches!(
                e.code,
                rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked
            ),
            _ => false,
        }
    }
}

/// A trip to create.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewTrip {
    /// Name (unique).
    pub name: String,
    /// Date as the surveyors write it.
    pub date: String,
    /// Team.
    pub team: String,
    /// Magnetic declination in degrees.
    pub declination_deg: f64,
    /// Instruments.
    pub instruments: String,
    /// Comment.
    pub comment: String,
}

/// A trip as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct Trip {
    /// Row id.
    pub id: TripId,
    /// The rest.
    pub details: NewTrip,
}

/// A stored shot, as readers see it.
#[derive(Debug, Clone, PartialEq)]
pub struct ShotRow {
    /// Row id.
    pub id: ShotRowId,
    /// Trip.
    pub trip: TripId,
    /// Device, if it came from one.
    pub device: Option<DeviceId>,
    /// The link's shot id, if it came from a device.
    pub link_shot: Option<i64>,
    /// When it arrived (UTC, ISO 8601).
    pub received_at: String,
    /// Device family.
    pub model: String,
    /// The measurement packet (or record) exactly as received.
    pub raw: Vec<u8>,
    /// The vector packet, when it came.
    pub vector_raw: Option<Vec<u8>>,
    /// Distance in metres.
    pub distance_m: f64,
    /// Azimuth in degrees as read.
    pub azimuth_deg: f64,
    /// Inclination in degrees.
    pub inclination_deg: f64,
    /// Roll in degrees.
    pub roll_deg: Option<f64>,
    /// Backsight (reverse bit).
    pub backsight: bool,
    /// Scan run, if taken in one.
    pub scan_run: Option<i64>,
    /// Suspect (kept, flagged).
    pub suspect: bool,
    /// From station.
    pub from_station: Option<StationId>,
    /// To station (a leg), or `None` (a splay).
    pub to_station: Option<StationId>,
    /// Deleted by an edit (still stored).
    pub deleted: bool,
    /// Comment.
    pub comment: String,
}

/// The station log.
pub struct Store {
    conn: Connection,
    path: PathBuf,
    migration_notes: Vec<schema::MigrationNote>,
}

/// The current UTC time as ISO 8601 with milliseconds.
pub fn now_utc() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        d.subsec_millis()
    )
}

impl Store {
    /// Opens the station log at `path`, creating it if it does not exist.
    ///
    /// When another program is setting the same file up at this moment
    /// (the daemon and `hedgehog station` started together), waits for it
    /// (up to 5 s) instead of failing.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let give_up = std::time::Instant::now() + std::time::Duration::from_secs(5);
        loop {
            match Self::open_once(path) {
                Err(e) if e.is_transient() && std::time::Instant::now() < give_up => {
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                r => return r,
            }
        }
    }

    fn open_once(path: &Path) -> Result<Store, StoreError> {
        let conn = Connection::open(path).map_err(|source| StoreError::Corrupt {
            path: path.to_path_buf(),
            source,
        })?;
        // Before anything else: another program may be setting the file
        // up at this moment (switching to WAL takes an exclusive lock).
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let mut store = Store {
            conn,
            path: path.to_path_buf(),
            migration_notes: Vec::new(),
        };
        store.check()?;
        store
            .conn
            .execute_batch("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;")?;
        // Off while a migration rebuilds a table (the bundled SQLite turns
        // them on by default); checked before each migration commits.
        store.conn.execute_batch("PRAGMA foreign_keys=OFF;")?;
        store.migrate()?;
        store.conn.execute_batch("PRAGMA foreign_keys=ON;")?;
        Ok(store)
    }

    /// Opens an existing station log for reading (the live view, export).
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        let conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|source| StoreError::Corrupt {
            path: path.to_path_buf(),
            source,
        })?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let store = Store {
            conn,
            path: path.to_path_buf(),
            migration_notes: Vec::new(),
        };
        store.check()?;
        let v = store.user_version()?;
        if v < schema::VERSION {
            return Err(StoreError::Outdated {
                path: path.to_path_buf(),
                found: v,
                known: schema::VERSION,
            });
        }
        Ok(store)
    }

    fn corrupt(&self, source: rusqlite::Error) -> StoreError {
        StoreError::Corrupt {
            path: self.path.clone(),
            source,
        }
    }

    fn user_version(&self) -> Result<i32, StoreError> {
        self.conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(|e| self.corrupt(e))
    }

    fn check(&self) -> Result<(), StoreError> {
        // One statement, one snapshot: a program setting the file up at
        // this moment commits its first step whole or not at all.
        let (app, tables): (i32, i64) = self
            .conn
            .query_row(
                "SELECT (SELECT application_id FROM pragma_application_id),
                        (SELECT count(*) FROM sqlite_master)",
                [],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .map_err(|e| self.corrupt(e))?;
        if app == 0 && tables == 0 {
            // A new (or empty) file: ours to set up.
            return Ok(());
        }
        if app != schema::APPLICATION_ID {
            return Err(StoreError::NotOurs {
                path: self.path.clone(),
                found: app,
            });
        }
        let v = self.user_version()?;
        if v > schema::VERSION {
            return Err(StoreError::TooNew {
                path: self.path.clone(),
                found: v,
                known: schema::VERSION,
            });
        }
        Ok(())
    }

    /// Runs the migrations the file lacks, each in one transaction, with
    /// foreign keys off (a table is rebuilt) and checked before commit.
    ///
    /// The version is read again inside each step's exclusive transaction:
    /// two programs opening a new log at once (the daemon and `hedgehog
    /// station`) do not both run a step.
    fn migrate(&mut self) -> Result<(), StoreError> {
        loop {
            let tx = self
                .conn
                .transaction_with_behavior(TransactionBehavior::Exclusive)?;
            let v: i32 = tx.query_row("PRAGMA user_version", [], |r| r.get(0))?;
            let i = v.max(0) as usize;
            let Some(step) = schema::MIGRATIONS.get(i) else {
                return Ok(());
            };
            match step {
                schema::Migration::Sql(sql) => tx.execute_batch(sql)?,
                schema::Migration::Code(f) => self.migration_notes.extend(f(&tx)?),
            }
            let broken: i64 =
                tx.query_row("SELECT count(*) FROM pragma_foreign_key_check", [], |r| {
                    r.get(0)
                })?;
            if broken > 0 {
                // Rolled back when `tx` drops: the file stays as it was.
                return Err(StoreError::Invalid(format!(
                    "{}: migrating to schema version {} left {broken} broken references; the file is left as it was",
                    self.path.display(),
                    i + 1
                )));
            }
            tx.pragma_update(None, "application_id", schema::APPLICATION_ID)?;
            tx.pragma_update(None, "user_version", (i + 1) as i32)?;
            tx.commit()?;
        }
    }

    /// What the migrations run by this opening did that the surveyor
    /// should hear about (also kept in the file's `migration_notes`).
    pub fn migration_notes(&self) -> &[schema::MigrationNote] {
        &self.migration_notes
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Changes whenever another connection commits: poll it cheaply, then
    /// read only the rows after the last id seen.
    pub fn data_version(&self) -> Result<i64, StoreError> {
        Ok(self
            .conn
            .query_row("PRAGMA data_version", [], |r| r.get(0))?)
    }

    // ---- trips and devices --------------------------------------------

    /// Creates a trip; its name must be new.
    pub fn create_trip(&mut self, trip: &NewTrip) -> Result<TripId, StoreError> {
        if self.trip_by_name(&trip.name)?.is_some() {
            return Err(StoreError::TripExists(trip.name.clone()));
        }
        self.conn.execute(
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
        Ok(TripId(self.conn.last_insert_rowid()))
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

    /// The device row for `model` at `address`, created if new.
    pub fn device(&mut self, model: DeviceModel, address: &str) -> Result<DeviceId, StoreError> {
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

    // ---- the write path ------------------------------------------------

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
    fn packet_tx<R>(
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
        Ok(ShotRowId(tx.last_insert_rowid()))
        })
    }

    /// The scan run a stored shot belongs to, if any.
    pub fn shot_scan_run(&self, shot: ShotRowId) -> Result<Option<i64>, StoreError> {
        Ok(self
            .conn
            .query_row("SELECT scan_run FROM shots WHERE id = ?1", [shot.0], |r| {
                r.get(0)
            })
            .optional()?
            .flatten())
    }

    /// Opens a scan run in a trip (closing any open one): shots that arrive
    /// while it is open are marked with it and are never legs. With
    /// `drive_ms`, a daemon whose device accepts trigger-measurement asks
    /// for a shot at that interval.
    pub fn start_scan(&mut self, trip: TripId, drive_ms: Option<u32>) -> Result<i64, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let at = now_utc();
        tx.execute(
            "UPDATE scan_runs SET stopped_at = ?2 WHERE trip_id = ?1 AND stopped_at IS NULL",
            params![trip.0, at],
        )?;
        tx.execute(
            "INSERT INTO scan_runs (trip_id, started_at, drive_ms) VALUES (?1, ?2, ?3)",
            params![trip.0, at, drive_ms],
        )?;
        let id = tx.last_insert_rowid();
        tx.execute(
            "INSERT INTO trip_state (trip_id, scan_run) VALUES (?1, ?2)
             ON CONFLICT(trip_id) DO UPDATE SET scan_run = ?2",
            params![trip.0, id],
        )?;
        tx.commit()?;
        Ok(id)
    }

    /// Closes the trip's open scan run; returns it.
    pub fn stop_scan(&mut self, trip: TripId) -> Result<Option<i64>, StoreError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let run: Option<i64> = tx
            .query_row(
                "SELECT scan_run FROM trip_state WHERE trip_id = ?1",
                [trip.0],
                |r| r.get(0),
            )
            .optional()?
            .flatten();
        tx.execute(
            "UPDATE scan_runs SET stopped_at = ?2 WHERE trip_id = ?1 AND stopped_at IS NULL",
            params![trip.0, now_utc()],
        )?;
        tx.execute(
            "UPDATE trip_state SET scan_run = NULL WHERE trip_id = ?1",
            [trip.0],
        )?;
        tx.commit()?;
        Ok(run)
    }

    /// The trip's open scan run and its drive interval, if any.
    pub fn scan_state(&self, trip: TripId) -> Result<Option<(i64, Option<u32>)>, StoreError> {
        Ok(self
            .conn
            .query_row(
                "SELECT r.id, r.drive_ms FROM trip_state t JOIN scan_runs r ON r.id = t.scan_run
                 WHERE t.trip_id = ?1",
                [trip.0],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()?)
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
            tx.execute(
                "INSERT INTO trips (name, date, team, declination_deg, instruments, comment, created_at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    t.trip.name,
                    t.trip.date,
                    t.trip.team,
                    t.trip.declination_deg,
                    t.trip.instruments,
                    t.trip.comment,
                    now_utc()
                ],
            )?;
            let id = TripId(tx.last_insert_rowid());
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
        tx.commit()?;
        Ok(out)
    }

    /// Writes journal entries on their own (when the link is quiet).
    pub fn store_journal(&mut self, journal: &[JournalEntry]) -> Result<(), StoreError> {
        if journal.is_empty() {
            return Ok(());
        }
        self.packet_tx(journal, None, |_| Ok(()))
    }

    // ---- reading ------------------------------------------------------

    /// Shots of a trip (deleted ones too, flagged) with id above `after`.
    pub fn shots_after(
        &self,
        trip: Option<TripId>,
        after: ShotRowId,
    ) -> Result<Vec<ShotRow>, StoreError> {
        let mut st = self.conn.prepare_cached(
            "SELECT id, trip_id, device_id, link_shot, received_at, model, raw, vector_raw, distance_m,
                azimuth_deg, inclination_deg, roll_deg, backsight, scan_run, suspect, from_station,
                to_station, deleted, comment
             FROM shots WHERE id > ?1 AND (?2 IS NULL OR trip_id = ?2) ORDER BY id",
        )?;
        let rows = st.query_map(params![after.0, trip.map(|t| t.0)], |r| {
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
                backsight: r.get(12)?,
                scan_run: r.get(13)?,
                suspect: r.get(14)?,
                from_station: r.get::<_, Option<i64>>(15)?.map(StationId),
                to_station: r.get::<_, Option<i64>>(16)?.map(StationId),
                deleted: r.get(17)?,
                comment: r.get(18)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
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

    /// The underlying connection, for the edit and survey modules.
    pub(crate) fn conn(&mut self) -> &mut Connection {
        &mut self.conn
    }

    pub(crate) fn conn_ref(&self) -> &Connection {
        &self.conn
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

/// A trip to import whole (see [`Store::import_trips`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ImportTrip {
    /// The trip.
    pub trip: NewTrip,
    /// Its shots, in order.
    pub shots: Vec<ImportedShot>,
    /// The station it starts at (PMLS `init_station`), if named.
    pub start: Option<String>,
}

/// Tables that can be counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table {
    /// Shots.
    Shots,
    /// Journal entries.
    Journal,
    /// Calibration readings.
    CalibrationReadings,
    /// Unknown packets.
    UnknownPackets,
    /// Stations.
    Stations,
    /// Edits.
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

/// One chunk for the journal.
#[derive(Debug, Clone, PartialEq)]
pub struct JournalEntry {
    /// The session.
    pub session: SessionId,
    /// Milliseconds since the session started.
    pub at_ms: i64,
    /// Device to host (else host to device).
    pub from_device: bool,
    /// The bytes.
    pub bytes: Vec<u8>,
    /// What the link made of it, when it discarded it.
    pub note: Option<String>,
}

/// A shot read from another program's file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImportedShot {
    /// From station.
    pub from: String,
    /// To station (a leg; equal to `from` for a zero-shot), or a splay.
    pub to: Option<String>,
    /// Distance.
    pub distance_m: f64,
    /// Azimuth as read.
    pub azimuth_deg: f64,
    /// Inclination.
    pub inclination_deg: f64,
    /// The source record exactly as read (the raw record of an import).
    pub raw: Vec<u8>,
    /// Where it came from, e.g. `1.csv:17`.
    pub comment: String,
    /// Deleted in the source (TopoDroid status 1): stored deleted, so an
    /// undelete brings it back.
    pub deleted: bool,
    /// Roll, when the file gives it.
    pub roll_deg: Option<f64>,
    /// The G magnitude as the file gives it (TopoDroid's `acc`).
    pub abs_g: Option<f64>,
    /// The M magnitude (TopoDroid's `mag`).
    pub abs_m: Option<f64>,
    /// Magnetic dip in degrees.
    pub dip_deg: Option<f64>,
}

impl From<&distox_sim::scenario::ScenarioShot> for ImportedShot {
    /// A survey or simulator shot's reading, with no raw record or comment
    /// (the importer adds the source line it came from).
    fn from(s: &distox_sim::scenario::ScenarioShot) -> Self {
        ImportedShot {
            from: s.from.clone(),
            to: s.to.clone(),
            distance_m: s.distance_m,
            azimuth_deg: s.azimuth_deg,
            inclination_deg: s.inclination_deg,
            raw: Vec::new(),
            comment: String::new(),
            ..Default::default()
        }
    }
}

/// A shot to store.
#[derive(Debug)]
pub struct NewShot<'a> {
    /// Trip.
    pub trip: TripId,
    /// Device (None for imported shots).
    pub device: Option<DeviceId>,
    /// The link's id for it.
    pub link_shot: Option<ShotId>,
    /// Receive time.
    pub received_at: &'a str,
    /// The shot.
    pub shot: &'a Shot,
    /// Suspect.
    pub suspect: bool,
    /// Scan run.
    pub scan_run: Option<i64>,
    /// The link's duplicate memory after this shot.
    pub dedupe: Option<&'a DedupeState>,
    /// Journal entries to write in the same transaction.
    pub journal: &'a [JournalEntry],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn now_utc_looks_like_iso_8601() {
        let t = now_utc();
        assert_eq!(t.len(), 24, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z') && &t[10..11] == "T");
    }
}
