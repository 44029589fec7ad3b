//! The station log's schema and its migrations.
//!
//! A file is ours when its SQLite `application_id` is [`APPLICATION_ID`];
//! its `user_version` is the schema version. Opening a file whose version is
//! newer than this build knows, or that is not ours, is an error and the
//! file is left untouched. Migrations run forward only, each in one
//! transaction; what a migration did that the surveyor should know (a
//! station renamed) is said in [`MigrationNote`]s, kept in the file's
//! `migration_notes` table and handed to the program that opened it.

/// `PRAGMA application_id` of a Hedgehog station log ("HHOG").
pub const APPLICATION_ID: i32 = 0x4848_4F47;

/// The schema version this build writes.
pub const VERSION: i32 = 9;

/// One step of the schema.
#[derive(Clone, Copy)]
pub enum Migration {
    /// SQL run as it is.
    Sql(&'static str),
    /// A step that needs code: it reads the rows to decide, and says what
    /// it did.
    Code(fn(&rusqlite::Transaction<'_>) -> Result<Vec<MigrationNote>, rusqlite::Error>),
}

/// Migration `i` takes the schema from version `i` to `i + 1`.
pub const MIGRATIONS: &[Migration] = &[
    Migration::Sql(V1),
    Migration::Sql(V2),
    Migration::Code(v3_one_cave),
    Migration::Sql(V4),
    Migration::Sql(V5),
    Migration::Sql(V6),
    Migration::Sql(V7),
    Migration::Sql(V8),
    Migration::Sql(V9),
];

/// Something a migration did to the surveyor's data, said in words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MigrationNote {
    /// The version the migration led to.
    pub version: i32,
    /// What it did.
    pub text: String,
}

/// Version 1: trips, devices, shots, edits.
pub const V1: &str = r#"
CREATE TABLE trips (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    date TEXT NOT NULL DEFAULT '',
    team TEXT NOT NULL DEFAULT '',
    declination_deg REAL NOT NULL DEFAULT 0,
    instruments TEXT NOT NULL DEFAULT '',
    comment TEXT NOT NULL DEFAULT '',
    created_at TEXT NOT NULL
);

CREATE TABLE devices (
    id INTEGER PRIMARY KEY,
    model TEXT NOT NULL,
    address TEXT NOT NULL,
    firmware TEXT,
    hardware TEXT,
    serial INTEGER,
    UNIQUE (model, address)
);

-- The link's duplicate memory per device: the last stored data packet.
CREATE TABLE link_state (
    device_id INTEGER PRIMARY KEY REFERENCES devices(id),
    last_packet BLOB,
    next_shot INTEGER NOT NULL,
    awaiting_vector INTEGER
);

-- One row per connection of a device.
CREATE TABLE sessions (
    id INTEGER PRIMARY KEY,
    device_id INTEGER NOT NULL REFERENCES devices(id),
    trip_id INTEGER NOT NULL REFERENCES trips(id),
    started_at TEXT NOT NULL
);

-- Every chunk in and out, as it went: the black box.
CREATE TABLE journal (
    id INTEGER PRIMARY KEY,
    session_id INTEGER NOT NULL REFERENCES sessions(id),
    at_ms INTEGER NOT NULL,
    direction TEXT NOT NULL CHECK (direction IN ('D', 'H')),
    bytes BLOB NOT NULL,
    note TEXT
);

CREATE TABLE stations (
    id INTEGER PRIMARY KEY,
    trip_id INTEGER NOT NULL REFERENCES trips(id),
    name TEXT NOT NULL,
    UNIQUE (trip_id, name)
);

CREATE TABLE shots (
    id INTEGER PRIMARY KEY,
    trip_id INTEGER NOT NULL REFERENCES trips(id),
    device_id INTEGER REFERENCES devices(id),
    link_shot INTEGER,
    received_at TEXT NOT NULL,
    model TEXT NOT NULL,
    raw BLOB NOT NULL,
    vector_raw BLOB,
    distance_m REAL NOT NULL,
    azimuth_deg REAL NOT NULL,
    inclination_deg REAL NOT NULL,
    roll_deg REAL,
    abs_g REAL,
    abs_m REAL,
    dip_deg REAL,
    backsight INTEGER NOT NULL DEFAULT 0,
    scan_run INTEGER,
    suspect INTEGER NOT NULL DEFAULT 0,
    from_station INTEGER REFERENCES stations(id),
    to_station INTEGER REFERENCES stations(id),
    deleted INTEGER NOT NULL DEFAULT 0,
    comment TEXT NOT NULL DEFAULT '',
    UNIQUE (device_id, link_shot)
);
CREATE INDEX shots_trip ON shots(trip_id, id);

CREATE TABLE calibration_readings (
    id INTEGER PRIMARY KEY,
    device_id INTEGER REFERENCES devices(id),
    received_at TEXT NOT NULL,
    raw BLOB NOT NULL,
    sensor TEXT NOT NULL CHECK (sensor IN ('G', 'M')),
    x INTEGER NOT NULL,
    y INTEGER NOT NULL,
    z INTEGER NOT NULL,
    shot_index INTEGER NOT NULL
);

-- Data packets of types this build does not know: kept raw.
CREATE TABLE unknown_packets (
    id INTEGER PRIMARY KEY,
    device_id INTEGER REFERENCES devices(id),
    received_at TEXT NOT NULL,
    raw BLOB NOT NULL,
    error TEXT NOT NULL
);

-- Reversible edits: what changed, from what, to what.
CREATE TABLE edits (
    id INTEGER PRIMARY KEY,
    at TEXT NOT NULL,
    kind TEXT NOT NULL,
    target INTEGER NOT NULL,
    before TEXT NOT NULL,
    after TEXT NOT NULL,
    undone INTEGER NOT NULL DEFAULT 0
);

-- The current station per trip.
CREATE TABLE trip_state (
    trip_id INTEGER PRIMARY KEY REFERENCES trips(id),
    current_station INTEGER REFERENCES stations(id)
);
"#;

/// Version 2: scan runs, started and stopped by the surveyor (or driven by
/// the host), marked on every shot that arrives while one is open.
const V2: &str = r#"
CREATE TABLE scan_runs (
    id INTEGER PRIMARY KEY,
    trip_id INTEGER NOT NULL REFERENCES trips(id),
    started_at TEXT NOT NULL,
    stopped_at TEXT,
    drive_ms INTEGER
);
ALTER TABLE trip_state ADD COLUMN scan_run INTEGER REFERENCES scan_runs(id);
"#;

/// Version 3: one cave per station log. Station names belong to the cave,
/// not to a trip: a trip that shoots from or to `4` continues the `4` of
/// any earlier trip. Each station remembers the trip that named it first.
const V3_SQL: &str = r#"
CREATE TABLE stations_v3 (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    first_trip_id INTEGER REFERENCES trips(id)
);
-- The cave's origin station when chosen (PMLS's init_station, a fixed
-- point); without one, the station named 0, else the first named.
CREATE TABLE cave_state (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    origin_station INTEGER REFERENCES stations(id)
);
CREATE TABLE migration_notes (
    id INTEGER PRIMARY KEY,
    version INTEGER NOT NULL,
    at TEXT NOT NULL,
    text TEXT NOT NULL
);
"#;

/// Version 4: a reading that is not a number is kept. The float framings
/// (SAP6, BRIC) can send NaN, which SQLite stores as NULL; the distance,
/// azimuth and inclination columns take NULL for "not a number" (read back
/// as NaN), so such a shot is stored with its raw record, flagged suspect
/// and acked, instead of stopping the device. The table is rebuilt with
/// the same rows and ids (SQLite cannot drop a NOT NULL).
const V4: &str = r#"
CREATE TABLE shots_v4 (
    id INTEGER PRIMARY KEY,
    trip_id INTEGER NOT NULL REFERENCES trips(id),
    device_id INTEGER REFERENCES devices(id),
    link_shot INTEGER,
    received_at TEXT NOT NULL,
    model TEXT NOT NULL,
    raw BLOB NOT NULL,
    vector_raw BLOB,
    distance_m REAL,
    azimuth_deg REAL,
    inclination_deg REAL,
    roll_deg REAL,
    abs_g REAL,
    abs_m REAL,
    dip_deg REAL,
    backsight INTEGER NOT NULL DEFAULT 0,
    scan_run INTEGER,
    suspect INTEGER NOT NULL DEFAULT 0,
    from_station INTEGER REFERENCES stations(id),
    to_station INTEGER REFERENCES stations(id),
    deleted INTEGER NOT NULL DEFAULT 0,
    comment TEXT NOT NULL DEFAULT '',
    UNIQUE (device_id, link_shot)
);
INSERT INTO shots_v4 SELECT id, trip_id, device_id, link_shot, received_at, model, raw,
    vector_raw, distance_m, azimuth_deg, inclination_deg, roll_deg, abs_g, abs_m, dip_deg,
    backsight, scan_run, suspect, from_station, to_station, deleted, comment FROM shots;
DROP TABLE shots;
ALTER TABLE shots_v4 RENAME TO shots;
CREATE INDEX shots_trip ON shots(trip_id, id);
"#;

/// Version 5: the caver can name the station the next leg reaches before
/// shooting it (`hedgehog station --next`, the live view's station bar);
/// the name waits in `trip_state.next_station` until a leg takes it. A
/// name, not a station id: the station need not exist yet.
const V5: &str = r#"
ALTER TABLE trip_state ADD COLUMN next_station TEXT;
"#;

/// Version 6: leg detection continues across restarts. A restarted
/// logger replays the trip's shots through a fresh leg detector to stand
/// where the killed one stood, so the detector's inputs are kept as it was
/// given them: `leg_inputs` (one row per shot a logger received, written in
/// the shot's own transaction: its time on the detector's clock and whether
/// it came in a scan run, which a later `mark_scan` may change on the shot),
/// `leg_detection` (per trip and device: the station it started at, the
/// naming it counted from, the first shot it replays from, and the last
/// shot whose decisions are stored, written in the decisions' own
/// transaction) and `leg_events` (what the caver told it between shots).
const V6: &str = r#"
CREATE TABLE leg_inputs (
    shot_id INTEGER PRIMARY KEY REFERENCES shots(id),
    -- Seconds on the detector's clock (Unix time); NULL: not known (the
    -- first shot after a restart: the logger's down time is no pause).
    at_s REAL,
    scan INTEGER NOT NULL
);
CREATE TABLE leg_detection (
    trip_id INTEGER NOT NULL REFERENCES trips(id),
    device_id INTEGER NOT NULL REFERENCES devices(id),
    start_station TEXT NOT NULL,
    naming_prefix TEXT NOT NULL,
    naming_next INTEGER NOT NULL,
    -- Shots before this one (logged before version 6) are not replayed.
    replay_from INTEGER NOT NULL,
    -- The last shot whose decisions are stored (0: none).
    decided_through INTEGER NOT NULL DEFAULT 0,
    -- The newest edit that set the trip's current station when it started.
    start_edit INTEGER NOT NULL DEFAULT 0,
    PRIMARY KEY (trip_id, device_id)
);
CREATE TABLE leg_events (
    id INTEGER PRIMARY KEY,
    trip_id INTEGER NOT NULL REFERENCES trips(id),
    device_id INTEGER NOT NULL REFERENCES devices(id),
    -- The last shot the detector had been given (0: none).
    after_shot INTEGER NOT NULL,
    kind TEXT NOT NULL CHECK (kind IN ('current', 'next', 'not_a_scan')),
    name TEXT,
    -- For 'current': the edit that set the station, when the caver did.
    edit_id INTEGER
);
CREATE INDEX leg_events_run ON leg_events(trip_id, device_id, id);
"#;

/// Version 7: the cave's fixed points (georeferencing). A station with
/// known coordinates (east, north, up in metres, in whatever frame the
/// surveyor's fixes share: a national grid, UTM, a local one) and where
/// the fix came from: an imported file's name and line
/// (`Demo.txt:2`), or `hedgehog station --fix`. One fix per station;
/// `id` keeps the order the fixes were made in (the first fix of a piece
/// is the one its misfits are measured from). Setting and removing a fix
/// by hand is a reversible edit (`fix`); an import's fixes are stored
/// with its shots, in its transaction.
const V7: &str = r#"
CREATE TABLE fixes (
    id INTEGER PRIMARY KEY,
    station_id INTEGER NOT NULL UNIQUE REFERENCES stations(id),
    east_m REAL NOT NULL,
    north_m REAL NOT NULL,
    up_m REAL NOT NULL,
    source TEXT NOT NULL,
    set_at TEXT NOT NULL
);
"#;

/// Version 8: whether the device held a shot until the logger's ack of the
/// one before (`leg_inputs.held`): it arrived within the held floor of that
/// ack (`daemon/pace.rs`), so its arrival is the logger's pace, not the
/// surveyor's, and leg detection takes its interval as no pause or press.
/// Shots stored before read as not held, as they were taken then.
const V8: &str = r#"
ALTER TABLE leg_inputs ADD COLUMN held INTEGER NOT NULL DEFAULT 0;
"#;

/// Version 9: the check before a trip (`hedgehog calibrate before-trip`):
/// its shots, kept apart from the survey's — never legs or splays. A
/// session is one run of the procedure; `step` is the shot's place in it
/// (1–4 the mark at four rolls, 5 the leg forward, 6 back). And the
/// device's memory read back (`hedgehog memory`): the dumps as read, and
/// the slot each recovered shot came from.
const V9: &str = r#"
CREATE TABLE calibration_checks (
    id INTEGER PRIMARY KEY,
    session INTEGER NOT NULL,
    device_id INTEGER NOT NULL REFERENCES devices(id),
    step INTEGER NOT NULL,
    received_at TEXT NOT NULL,
    model TEXT NOT NULL,
    raw BLOB NOT NULL,
    vector_raw BLOB,
    distance_m REAL,
    azimuth_deg REAL,
    inclination_deg REAL,
    roll_deg REAL,
    UNIQUE (session, step)
);

-- A device's data store as read back (`hedgehog memory`), whole or as far
-- as the device answered: kept so that nothing read is lost.
CREATE TABLE memory_dumps (
    id INTEGER PRIMARY KEY,
    device_id INTEGER NOT NULL REFERENCES devices(id),
    read_at TEXT NOT NULL,
    bytes BLOB NOT NULL,
    complete INTEGER NOT NULL
);

-- The data-store slot a shot was recovered from (NULL: logged as it came).
ALTER TABLE shots ADD COLUMN recovered_slot INTEGER;
"#;

/// The name a later trip's station gets when an earlier trip has its name
/// already: `name@trip`, as Therion writes a station of another survey.
pub fn name_in_trip(name: &str, trip: &str) -> String {
    format!("{name}@{trip}")
}

/// v2 → v3. In a v2 log each trip had its own stations, and the logger
/// numbered each new trip's stations from `0` again, so equal names in two
/// trips are no evidence of one point. The rule: the oldest trip that used
/// a name keeps it; the same name in a later trip becomes `name@trip`
/// (with `#2`, `#3`, … if that is taken too), and a note says so and how
/// to join the two when they are one station. Station ids are kept, so
/// every shot, edit and current station still points where it did.
fn v3_one_cave(tx: &rusqlite::Transaction<'_>) -> Result<Vec<MigrationNote>, rusqlite::Error> {
    tx.execute_batch(V3_SQL)?;
    let rows: Vec<(i64, i64, String, String)> = {
        let mut st = tx.prepare(
            "SELECT s.id, s.trip_id, s.name, t.name FROM stations s JOIN trips t ON t.id = s.trip_id
             ORDER BY s.trip_id, s.id",
        )?;
        st.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?
            .collect::<Result<_, _>>()?
    };
    let mut taken: std::collections::HashMap<String, String> = std::collections::HashMap::new();
    let mut notes = Vec::new();
    // Every name kept as it is first, so a renamed one never takes a name
    // that a later trip's own station has.
    let mut keeps = std::collections::HashSet::new();
    for (id, _, name, trip) in &rows {
        if !taken.contains_key(name) {
            taken.insert(name.clone(), trip.clone());
            keeps.insert(*id);
        }
    }
    for (id, trip_id, name, trip) in &rows {
        let new = if keeps.contains(id) {
            name.clone()
        } else {
            let base = name_in_trip(name, trip);
            let mut n = base.clone();
            let mut k = 2;
            while taken.contains_key(&n) {
                n = format!("{base}#{k}");
                k += 1;
            }
            taken.insert(n.clone(), trip.clone());
            let first = &taken[name];
            notes.push(MigrationNote {
                version: 3,
                text: format!(
                    "station {name:?} of trip {trip:?} is now {n:?}: trip {first:?} has a station {name:?} too, and a v2 log kept each trip's stations apart. If they are one point, join them: hedgehog station --join {n:?} --into {name:?}"
                ),
            });
            n
        };
        tx.execute(
            "INSERT INTO stations_v3 (id, name, first_trip_id) VALUES (?1, ?2, ?3)",
            rusqlite::params![id, new, trip_id],
        )?;
    }
    tx.execute_batch(
        "DROP TABLE stations;
         ALTER TABLE stations_v3 RENAME TO stations;",
    )?;
    let at = super::now_utc();
    for n in &notes {
        tx.execute(
            "INSERT INTO migration_notes (version, at, text) VALUES (?1, ?2, ?3)",
            rusqlite::params![n.version, at, n.text],
        )?;
    }
    Ok(notes)
}
