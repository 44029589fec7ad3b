//! One cave, many trips, as a user meets it: station names belong to the
//! cave, so a second trip continues the stations of the first; an older
//! (v2) station log, whose trips kept their stations apart, is upgraded
//! without joining names silently; checks of a trip look at the earlier
//! turtles around it; a new logged trip starts where the caver says and
//! names its new stations free in the cave.

#![cfg(target_os = "linux")]

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod testdata_support;

use hedgehog::store::Store;
use testdata_support::testdata;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-cave-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn hedgehog(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
}

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// `hedgehog stations` as a map station → (east, north, up), and stderr.
fn stations(db: &Path) -> (BTreeMap<String, [f64; 3]>, String) {
    let out = hedgehog(&["stations", "--db", db.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out));
    let mut m = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let p = [f[2], f[3], f[4]].map(|v| v.parse::<f64>().unwrap());
        assert!(
            m.insert(f[1].to_string(), p).is_none(),
            "station {} listed twice",
            f[1]
        );
    }
    (m, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn v2_log_is_upgraded_keeping_every_shot_and_names_are_not_joined_silently() {
    let dir = temp("migrate");
    let db = dir.join("v2.sqlite");
    std::fs::copy(data("v2-three-trips.sqlite"), &db).unwrap();
    // The v2 names of every shot's ends, by trip, before.
    // (shot id, from, to, raw)
    type Ends = Vec<(i64, Option<String>, Option<String>, Vec<u8>)>;
    let before: Ends = {
        let c = rusqlite::Connection::open(&db).unwrap();
        let v: i32 = c
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap();
        assert_eq!(v, 2, "the fixture is a v2 log");
        let mut st = c
            .prepare(
                "SELECT s.trip_id, f.name, t.name, s.raw FROM shots s
                 LEFT JOIN stations f ON f.id = s.from_station
                 LEFT JOIN stations t ON t.id = s.to_station ORDER BY s.id",
            )
            .unwrap();
        st.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap()
    };
    assert_eq!(before.len(), 708);
    // Read-only opening refuses and says how to upgrade.
    let e = Store::open_read_only(&db).err().unwrap();
    assert!(e.to_string().contains("older"), "{e}");

    // The first writer upgrades it and says what it renamed.
    let out = hedgehog(&[
        "station",
        "--db",
        db.to_str().unwrap(),
        "--join",
        "3@day 2",
        "--into",
        "3",
    ]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    for (name, trip) in [
        ("3", "day 2"),
        ("0", "logged"),
        ("1", "logged"),
        ("2", "logged"),
    ] {
        assert!(
            said.contains(&format!(
                "station \"{name}\" of trip \"{trip}\" is now \"{name}@{trip}\""
            )),
            "{said}"
        );
    }
    assert!(said.contains("joined into 3"), "{said}");
    assert!(
        said.lines().all(|l| !l.trim().contains("  ")),
        "notes read as sentences: {said}"
    );

    // Every shot is still there, raw bytes and all, each end under its
    // v2 name (renamed in the later trips that reused it).
    let c = rusqlite::Connection::open(&db).unwrap();
    let v: i32 = c
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .unwrap();
    assert_eq!(v, hedgehog::store::schema::VERSION);
    let notes: i64 = c
        .query_row("SELECT count(*) FROM migration_notes", [], |r| r.get(0))
        .unwrap();
    assert_eq!(notes, 4, "the notes are kept in the file");
    drop(c);
    let mut store = Store::open(&db).unwrap();
    assert!(
        store.migration_notes().is_empty(),
        "a v3 file is not migrated again"
    );
    let trips: BTreeMap<i64, String> = store
        .trips()
        .unwrap()
        .into_iter()
        .map(|t| (t.id.0, t.details.name))
        .collect();
    let names: BTreeMap<_, _> = store.cave_station_names().unwrap().into_iter().collect();
    let rows = store.all_shots().unwrap();
    assert_eq!(rows.len(), before.len());
    // Day 1 keeps its names; day 2's 3 became "3@day 2" and was joined
    // back into 3 above; the logged trip's 0, 1, 2 are "…@logged".
    let v3_name = |trip: i64, v2: &Option<String>| -> Option<String> {
        v2.as_ref()
            .map(|n| match (trips[&trip].as_str(), n.as_str()) {
                ("logged", "0" | "1" | "2") => format!("{n}@logged"),
                _ => n.clone(),
            })
    };
    for (r, (trip, from, to, raw)) in rows.iter().zip(&before) {
        assert_eq!(&r.raw, raw);
        assert_eq!(r.trip.0, *trip);
        let name = |id: Option<hedgehog::store::StationId>| id.map(|i| names[&i].clone());
        assert_eq!(
            name(r.from_station),
            v3_name(*trip, from),
            "shot {}",
            r.id.0
        );
        assert_eq!(name(r.to_station), v3_name(*trip, to), "shot {}", r.id.0);
    }
    // The logged trip still stands where it stood, under its new name.
    let logged = store.trip_by_name("logged").unwrap().unwrap();
    let cur = store.current_station(logged.id).unwrap().unwrap();
    assert_eq!(store.station_name(cur).unwrap(), "2@logged");

    // Day 2 joined at 3 continues day 1: 3 legs of 4 m east, then 3 m
    // north. Before the join (undone here) it was a piece of its own.
    let (pos, err) = stations(&db);
    assert!(!err.contains("4, 5") && !err.contains("3@day 2"), "{err}");
    let p5 = pos["5"];
    // Day 1 has 2° declination, day 2 2.5°: turn the ideal vectors.
    let rot = |v: [f64; 2], d: f64| {
        let (s, c) = d.to_radians().sin_cos();
        [v[0] * c + v[1] * s, -v[0] * s + v[1] * c]
    };
    let a = rot([12.0, 0.0], 2.0);
    let b = rot([0.0, 6.0 * 5.0_f64.to_radians().cos()], 2.5);
    assert!(
        (p5[0] - (a[0] + b[0])).abs() < 1e-3 && (p5[1] - (a[1] + b[1])).abs() < 1e-3,
        "5 at {p5:?}, want {:?}",
        [a[0] + b[0], a[1] + b[1]]
    );
    let join = {
        let c = rusqlite::Connection::open(&db).unwrap();
        c.query_row(
            "SELECT max(id) FROM edits WHERE kind = 'join_stations'",
            [],
            |r| r.get::<_, i64>(0),
        )
        .unwrap()
    };
    store.undo(hedgehog::store::edit::EditId(join)).unwrap();
    let (_, err) = stations(&db);
    assert!(
        err.contains("not connected to the origin") && err.contains("3@day 2"),
        "undone, day 2 is apart again: {err}"
    );
}

/// ferenc's PMLS table split into two trips at a station of its
/// centreline: trip 2 has its own `main.csv` row, a declination 3° more
/// (its azimuths read 3° less, so the cave is the same), and continues
/// from stations of trip 1. Returns the two-trip main.csv and ferenc's.
fn ferenc_in_two_trips(dir: &Path) -> (PathBuf, PathBuf) {
    let src = testdata("pmls-ferenc");
    let table = std::fs::read_to_string(src.join("1.csv")).unwrap();
    let rows: Vec<Vec<String>> = table
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('|').map(str::to_string).collect())
        .collect();
    // The centreline, walked from 0: the first half of the stations
    // reached is trip 1's.
    let mut graph: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for r in &rows {
        if !r[3].is_empty() && r[3] != r[2] {
            graph.entry(&r[2]).or_default().insert(&r[3]);
            graph.entry(&r[3]).or_default().insert(&r[2]);
        }
    }
    let mut order = Vec::new();
    let mut seen = BTreeSet::from(["0"]);
    let mut queue = VecDeque::from(["0"]);
    while let Some(s) = queue.pop_front() {
        order.push(s);
        for n in graph.get(s).into_iter().flatten() {
            if seen.insert(*n) {
                queue.push_back(*n);
            }
        }
    }
    let first: BTreeSet<&str> = order[..order.len() / 2].iter().copied().collect();
    let (mut one, mut two) = (String::new(), String::new());
    for r in &rows {
        let in_first =
            first.contains(r[2].as_str()) && (r[3].is_empty() || first.contains(r[3].as_str()));
        if in_first {
            one.push_str(&format!("1|{}\n", r[1..].join("|")));
        } else {
            let az: f64 = r[5].parse().unwrap();
            let mut f = r.clone();
            f[0] = "2".into();
            f[5] = format!("{:.9}", (az - 3.0).rem_euclid(360.0));
            two.push_str(&format!("{}\n", f.join("|")));
        }
    }
    assert!(!one.is_empty() && !two.is_empty());
    std::fs::write(dir.join("1.csv"), one).unwrap();
    std::fs::write(dir.join("2.csv"), two).unwrap();
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n\
         1|ferenc day 1|1900.01.01|||0.0|0\n\
         2|ferenc day 2|1900.01.02|||3.0|\n",
    )
    .unwrap();
    (dir.join("main.csv"), src.join("main.csv"))
}

#[test]
fn a_survey_of_two_trips_is_one_cave_placed_and_checked_as_one() {
    let dir = temp("ferenc2");
    let (two, one) = ferenc_in_two_trips(&dir);
    let db1 = dir.join("one.sqlite");
    let db2 = dir.join("two.sqlite");
    for (db, main) in [(&db1, &one), (&db2, &two)] {
        import(db, "pmls", main);
    }
    // Placed as one connected network, where ferenc as one trip places
    // every station (to 1 mm, the declinations accounted for).
    let (p1, _) = stations(&db1);
    let (p2, err) = stations(&db2);
    assert!(!err.contains("not connected"), "{err}");
    assert_eq!(p1.keys().collect::<Vec<_>>(), p2.keys().collect::<Vec<_>>());
    for (name, a) in &p1 {
        let b = p2[name];
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        assert!(d < 1e-3, "station {name}: {a:?} as one trip, {b:?} as two");
    }
    // Day 2's check takes in day 1's turtles beside it.
    let db = db2.to_str().unwrap();
    let out = hedgehog(&["check", "--db", db, "--trip", "ferenc day 2", "--json"]);
    let json = String::from_utf8_lossy(&out.stdout).into_owned();
    let summary: serde_json::Value =
        serde_json::from_str(json.lines().last().expect("a summary")).unwrap();
    let others = summary["stations_of_other_trips"].as_array().unwrap();
    assert!(
        !others.is_empty(),
        "day 1's turtles around day 2 are in scope: {summary}"
    );
    let store = Store::open_read_only(&db2).unwrap();
    let day1 = store.trip_by_name("ferenc day 1").unwrap().unwrap();
    let mut store = store;
    let day1_stations: BTreeSet<String> = store
        .station_names(day1.id)
        .unwrap()
        .into_iter()
        .map(|(_, n)| n)
        .collect();
    assert!(
        others
            .iter()
            .all(|s| day1_stations.contains(s.as_str().unwrap())),
        "{others:?}"
    );
    // The whole cave: ferenc's 38 turtles, one piece, no alarm.
    let out = hedgehog(&["check", "--db", db, "--all", "--json"]);
    let json = String::from_utf8_lossy(&out.stdout).into_owned();
    let summary: serde_json::Value =
        serde_json::from_str(json.lines().last().expect("a summary")).unwrap();
    assert_eq!(summary["turtles"], 38, "{summary}");
    assert_eq!(summary["overlap_components"], 1, "{summary}");
    assert_eq!(summary["counts"]["isolated"], 0, "{summary}");
    assert_eq!(summary["counts"]["split"], 0, "{summary}");
    assert!(out.status.success(), "no alarm: exit {:?}", out.status);
    // A station shot from on both days has one turtle: its splays from
    // both trips.
    let snap = hedgehog::cave::snapshot(&mut store, None).unwrap();
    let both: Vec<_> = snap
        .splays
        .iter()
        .filter(|(_, v)| {
            v.iter().map(|s| s.trip).collect::<BTreeSet<_>>().len() > 1
                || v.iter().any(|s| s.trip != day1.id)
        })
        .collect();
    assert!(!both.is_empty());
}

#[test]
fn importing_a_main_csv_is_all_its_trips_or_none() {
    let dir = temp("atomic");
    let db = dir.join("log.sqlite");
    let survey = data("v2-two-trip-survey/main.csv");
    import(&db, "pmls", &survey);
    // A second survey whose first trip is new but whose second trip's name
    // is taken: refused whole.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(
        other.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n1|day 3|2026.01.12|||0|5\n2|day 2|2026.01.13|||0|5\n",
    )
    .unwrap();
    std::fs::write(other.join("1.csv"), "1|1|5|6|2.000|10.00|0.00\n").unwrap();
    std::fs::write(other.join("2.csv"), "2|1|6|7|2.000|10.00|0.00\n").unwrap();
    let out = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pmls",
        other.join("main.csv").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(text(&out).contains("day 2"), "{}", text(&out));
    let store = Store::open_read_only(&db).unwrap();
    assert!(
        store.trip_by_name("day 3").unwrap().is_none(),
        "nothing stored"
    );
    assert_eq!(store.all_shots().unwrap().len(), 99);
    // The cave's origin is the first trip's init_station; day 2 starts at 3.
    assert_eq!(store.cave_origin().unwrap().as_deref(), Some("0"));
    let mut store = store;
    let day2 = store.trip_by_name("day 2").unwrap().unwrap();
    let cur = store.current_station(day2.id).unwrap().unwrap();
    assert_eq!(store.station_name(cur).unwrap(), "3");
}

#[test]
fn a_new_trip_logged_from_an_earlier_station_names_its_stations_free_in_the_cave() {
    let dir = temp("log");
    let db = dir.join("log.sqlite");
    let survey = data("v2-two-trip-survey/main.csv");
    import(&db, "pmls", &survey);
    // Day 3 plays the same survey from a simulated DistoX2, starting at
    // day 1's station 3: its legs go on from 3, its new stations are not
    // called 1, 2, … again.
    let child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--sim",
            survey.to_str().unwrap(),
            "--speed",
            "400",
            "--quiet",
            "--db",
            db.to_str().unwrap(),
            "--trip",
            "day 3",
            "--start",
            "3",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The simulated device stays on once it has played the survey: stop
    // the logger when every shot is in and the legs are decided (or when
    // the log stops growing).
    let day3_done = || -> (usize, usize) {
        let Ok(s) = Store::open_read_only(&db) else {
            return (0, 0);
        };
        let Ok(Some(t)) = s.trip_by_name("day 3") else {
            return (0, 0);
        };
        let rows: Vec<_> = s
            .all_shots()
            .unwrap_or_default()
            .into_iter()
            .filter(|r| r.trip == t.id)
            .collect();
        (
            rows.len(),
            rows.iter().filter(|r| r.to_station.is_some()).count(),
        )
    };
    let mut last = (0, 0);
    let mut moved = std::time::Instant::now();
    while last != (99, 15) && moved.elapsed() < std::time::Duration::from_secs(30) {
        std::thread::sleep(std::time::Duration::from_millis(100));
        let now = day3_done();
        if now != last {
            last = now;
            moved = std::time::Instant::now();
        }
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(last, (99, 15), "every shot in, 5 legs of 3 shots");
    let mut store = Store::open_read_only(&db).unwrap();
    let day3 = store.trip_by_name("day 3").unwrap().unwrap();
    let names: BTreeSet<String> = store
        .station_names(day3.id)
        .unwrap()
        .into_iter()
        .map(|(_, n)| n)
        .collect();
    assert!(names.contains("3"), "{names:?}");
    for old in ["0", "1", "2", "4", "5"] {
        assert!(!names.contains(old), "day 3 reused {old}: {names:?}");
    }
    let new: Vec<&String> = names.iter().filter(|n| *n != "3").collect();
    assert!(new.len() >= 3, "day 3 made its own stations: {names:?}");
    // And it hangs off the cave: placed, not at the origin apart.
    let (pos, err) = stations(&db);
    assert!(!err.contains("not connected"), "{err}");
    for n in new {
        assert!(pos.contains_key(n.as_str()), "{n} placed");
    }
    // Started at the cave's 3, it is tied: no untied alarm.
    let (_, summary, _) = check_json(&db, &["--trip", "day 3"]);
    assert_eq!(summary["counts"]["untied"], 0, "{summary}");
    assert_eq!(summary["pieces"], 1, "{summary}");
    // Standing at a station of an earlier trip says so; a name the cave
    // does not have is said to be new (a typo shows at once).
    let db_s = db.to_str().unwrap();
    let out = hedgehog(&["station", "--db", db_s, "--trip", "day 3", "--current", "4"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("the station surveyed in trip \"day 2\""),
        "{}",
        text(&out)
    );
    // A name the cave does not have is refused, naming the nearest ones,
    // unless --new says it is new.
    let out = hedgehog(&[
        "station",
        "--db",
        db_s,
        "--trip",
        "day 3",
        "--current",
        "4x",
    ]);
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("no station `4x` in the cave; nearest names: `4`"),
        "{}",
        text(&out)
    );
    let out = hedgehog(&[
        "station",
        "--db",
        db_s,
        "--trip",
        "day 3",
        "--current",
        "4x",
        "--new",
    ]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("4x: a new station; the cave has"),
        "{}",
        text(&out)
    );
}

fn import(db: &Path, format: &str, path: &Path) {
    let out = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        format,
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out));
}

#[test]
fn pmls_in_seven_and_in_seventeen_fields_imports_the_same_shots_and_status_1_comes_in_deleted() {
    let ferenc = testdata("pmls-ferenc");
    let dir = temp("layouts");
    // ferenc's table with TopoDroid's columns after the seven PMLS reads
    // (roll|acc|mag|dip|extend|flag|leg|status|comment|type); shot 5 has
    // status 1, deleted in TopoDroid.
    let table = std::fs::read_to_string(ferenc.join("1.csv")).unwrap();
    let wide: String = table
        .lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            let status = if i == 4 { 1 } else { 0 };
            format!(
                "{l}|{}.5|1.002|0.998|61.{}|1|0|0|{status}||0\n",
                i % 360,
                i % 10
            )
        })
        .collect();
    let d17 = dir.join("wide");
    std::fs::create_dir_all(&d17).unwrap();
    std::fs::write(d17.join("1.csv"), wide).unwrap();
    std::fs::copy(ferenc.join("main.csv"), d17.join("main.csv")).unwrap();
    let (db7, db17) = (dir.join("7.sqlite"), dir.join("17.sqlite"));
    import(&db7, "pmls", &ferenc.join("main.csv"));
    import(&db17, "pmls", &d17.join("main.csv"));
    let rows = |db: &Path| {
        let s = Store::open_read_only(db).unwrap();
        let names: BTreeMap<_, _> = s.cave_station_names().unwrap().into_iter().collect();
        s.all_shots()
            .unwrap()
            .into_iter()
            .map(|r| {
                let n = |id: Option<hedgehog::store::StationId>| id.map(|i| names[&i].clone());
                (
                    r.clone(),
                    (
                        n(r.from_station),
                        n(r.to_station),
                        r.distance_m,
                        r.azimuth_deg,
                        r.inclination_deg,
                    ),
                )
            })
            .collect::<Vec<_>>()
    };
    let (a, b) = (rows(&db7), rows(&db17));
    assert_eq!(a.len(), b.len());
    for ((_, ra), (rb, sb)) in a.iter().zip(&b) {
        assert_eq!(ra, sb, "the same reading and stations");
        assert!(rb.roll_deg.is_some(), "roll kept");
    }
    let deleted: Vec<_> = b
        .iter()
        .filter(|(r, _)| r.deleted)
        .map(|(r, _)| r.id)
        .collect();
    assert_eq!(deleted.len(), 1, "the status-1 shot comes in deleted");
    assert!(a.iter().all(|(r, _)| !r.deleted && r.roll_deg.is_none()));
    // Its raw record is the whole 17-field line; undeleting restores it.
    let raw = String::from_utf8(b[4].0.raw.clone()).unwrap();
    assert_eq!(raw.split('|').count(), 17, "{raw}");
    let mut s = Store::open(&db17).unwrap();
    s.edit(&hedgehog::store::edit::Edit::UndeleteShot(deleted[0]))
        .unwrap();
    assert!(s.all_shots().unwrap().iter().all(|r| !r.deleted));
}

#[test]
fn a_polygon_centreline_and_the_pmls_hedgehogs_on_it_are_one_cave() {
    let (cave, hedgehogs) = (
        testdata("polygon/example.cave"),
        testdata("polygon/pmls/main.csv"),
    );
    let dir = temp("polygon");
    let db = dir.join("log.sqlite");
    import(&db, "polygon", &cave);
    import(&db, "pmls", &hedgehogs);
    let mut store = Store::open_read_only(&db).unwrap();
    assert_eq!(
        store.trips().unwrap().len(),
        3,
        "two surveys and the hedgehogs"
    );
    // The fixed point of the first survey is the origin.
    assert_eq!(store.cave_origin().unwrap().as_deref(), Some("0"));
    let snap = hedgehog::cave::snapshot(&mut store, None).unwrap();
    // The hedgehogs hang off the centreline's stations 2 and 3 (40 splays
    // each; TopoDroid's two deleted ones left out of the survey model).
    let splays = |s: &str| snap.splays.get(s).map_or(0, |v| v.len());
    assert_eq!(splays("2") + splays("3"), 78, "{:?}", snap.splays.keys());
    assert!(splays("2") >= 39 && splays("3") >= 39);
    // The second survey's loop 3–4–5–3 is closed, all in one network.
    assert_eq!(snap.coordinates.loops, 1);
    assert!(snap.coordinates.disconnected.is_empty());
    let out = hedgehog(&["check", "--db", db.to_str().unwrap(), "--all", "--json"]);
    let json = String::from_utf8_lossy(&out.stdout).into_owned();
    let summary: serde_json::Value =
        serde_json::from_str(json.lines().last().expect("a summary")).unwrap();
    assert_eq!(
        summary["turtles"], 2,
        "stations 2 and 3 get turtles: {summary}"
    );
}

/// A bad file is an error naming the file and line, and the station log is
/// left as it was: byte for byte when it exists, not made when it does not.
#[test]
fn bad_survey_files_are_errors_naming_file_and_line_and_store_nothing() {
    let dir = temp("bad-input");
    let db = dir.join("log.sqlite");
    import(&db, "pmls", &data("v2-two-trip-survey/main.csv"));
    let before = std::fs::read(&db).unwrap();
    // A PMLS survey of two trips (names new to the log) with one fault.
    let pmls = |name: &str, main: &str, one: &str, two: &str| -> PathBuf {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("main.csv"), main).unwrap();
        std::fs::write(d.join("1.csv"), one).unwrap();
        std::fs::write(d.join("2.csv"), two).unwrap();
        d.join("main.csv")
    };
    let main = "id|name|day|team|comment|declination|init_station\n\
                1|day 5|2026.02.01|||1.0|\n\
                2|day 6|2026.02.02|||1.0|\n";
    let good1 = "1|1|5|6|3.000|10.00|1.00\n1|2|5|6|3.000|10.00|1.00\n1|3|5|6|3.000|10.00|1.00\n";
    let good2 = "2|1|6||2.000|0.00|-40.00\n2|2|6||2.000|90.00|-40.00\n";
    let mut cases: Vec<(PathBuf, &str, String)> = vec![
        (
            pmls(
                "short",
                main,
                good1,
                "2|1|6||2.000|0.00|-40.00\n2|2|6||2.000|90.00\n",
            ),
            "pmls",
            "2.csv:2: expected at least 7".into(),
        ),
        (
            pmls(
                "nan",
                main,
                good1,
                "2|1|6||2.000|0.00|-40.00\n2|2|6||two|90.00|-40.00\n",
            ),
            "pmls",
            "2.csv:2: distance \"two\" is not a number".into(),
        ),
        (
            pmls(
                "missing",
                &format!("{main}3|day 7|2026.02.03|||1.0|\n"),
                good1,
                good2,
            ),
            "pmls",
            "3.csv".into(),
        ),
    ];
    // TopoDroid's header with a declination that is no number.
    let td = dir.join("td.csv");
    std::fs::write(
        &td,
        "# name: day 8\n# declination: nan\n# from, to, tape, compass, clino\n7, 8, 3.0, 10.0, 1.0\n",
    )
    .unwrap();
    cases.push((td, "topodroid-csv", "td.csv:2: declination".into()));
    // The Polygon example with a table row cut short.
    {
        let polygon = testdata("polygon/example.cave");
        let bytes = std::fs::read(polygon).unwrap();
        let row = b"1\t2\t6.85\t88.0\t-4.5\t";
        let at = bytes
            .windows(row.len())
            .position(|w| w == row)
            .expect("the example's second leg");
        let line = bytes[..at].iter().filter(|b| **b == b'\n').count() + 1;
        let end = at + bytes[at..].iter().position(|b| *b == b'\r').unwrap();
        let mut cut = bytes[..at].to_vec();
        cut.extend_from_slice(b"1\t2\t6.85\t88.0");
        cut.extend_from_slice(&bytes[end..]);
        let p = dir.join("cut.cave");
        std::fs::write(&p, cut).unwrap();
        cases.push((p, "polygon", format!("cut.cave:{line}")));
    }
    for (path, format, want) in &cases {
        for target in [db.clone(), dir.join("new.sqlite")] {
            let out = hedgehog(&[
                "import",
                "--db",
                target.to_str().unwrap(),
                "--format",
                format,
                path.to_str().unwrap(),
            ]);
            let t = text(&out);
            assert!(!out.status.success(), "{}: {t}", path.display());
            assert!(
                t.contains(want.as_str()),
                "{}: wanted {want:?} in {t}",
                path.display()
            );
        }
        assert_eq!(
            std::fs::read(&db).unwrap(),
            before,
            "{}: the log untouched",
            path.display()
        );
        assert!(
            !dir.join("new.sqlite").exists(),
            "{}: no log made",
            path.display()
        );
    }
    // The same survey mended imports both trips.
    let fixed = pmls("fixed", main, good1, good2);
    import(&db, "pmls", &fixed);
    let store = Store::open_read_only(&db).unwrap();
    assert!(store.trip_by_name("day 5").unwrap().is_some());
    assert!(store.trip_by_name("day 6").unwrap().is_some());
}

/// Logs `survey` from a simulated DistoX2 into trip `trip` of `db`
/// (starting at `start` when given), stopping the logger once its 99
/// shots and their 5 legs of 3 shots are in (or the log stops growing).
fn log_survey(db: &Path, survey: &Path, trip: &str, start: Option<&str>) {
    log_survey_until(db, survey, trip, start, (99, 15));
}

/// [`log_survey`], until the trip holds `want` (shots, leg shots).
fn log_survey_until(
    db: &Path,
    survey: &Path,
    trip: &str,
    start: Option<&str>,
    want: (usize, usize),
) {
    let mut args = vec![
        "log",
        "--sim",
        survey.to_str().unwrap(),
        "--speed",
        "400",
        "--quiet",
        "--db",
        db.to_str().unwrap(),
        "--trip",
        trip,
    ];
    if let Some(s) = start {
        args.extend(["--start", s]);
    }
    let child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(&args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let done = || -> (usize, usize) {
        let Ok(s) = Store::open_read_only(db) else {
            return (0, 0);
        };
        let Ok(Some(t)) = s.trip_by_name(trip) else {
            return (0, 0);
        };
        let rows: Vec<_> = s
            .all_shots()
            .unwrap_or_default()
            .into_iter()
            .filter(|r| r.trip == t.id)
            .collect();
        (
            rows.len(),
            rows.iter().filter(|r| r.to_station.is_some()).count(),
        )
    };
    let mut last = (0, 0);
    let mut moved = std::time::Instant::now();
    while last != want && moved.elapsed() < std::time::Duration::from_secs(30) {
        std::thread::sleep(std::time::Duration::from_millis(100));
        let now = done();
        if now != last {
            last = now;
            moved = std::time::Instant::now();
        }
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(last, want, "every shot in, every leg of 3 shots");
}

/// `hedgehog check --json` with `args`: the findings and the summary, and
/// whether it exited 0.
fn check_json(db: &Path, args: &[&str]) -> (Vec<serde_json::Value>, serde_json::Value, bool) {
    let mut all = vec!["check", "--db", db.to_str().unwrap(), "--json"];
    all.extend(args);
    let out = hedgehog(&all);
    let mut lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let summary = lines.pop().expect("a summary");
    assert_eq!(summary["kind"], "summary", "{summary}");
    (lines, summary, out.status.success())
}

/// The stations a trip's shots name.
fn trip_stations(db: &Path, trip: &str) -> BTreeSet<String> {
    let mut store = Store::open_read_only(db).unwrap();
    let t = store.trip_by_name(trip).unwrap().unwrap();
    store
        .station_names(t.id)
        .unwrap()
        .into_iter()
        .map(|(_, n)| n)
        .collect()
}

// The caver forgot *Stand at…*: the two-trip survey logged again into its
// own cave without `--start`. Its shots are the cave's own readings, so,
// placed at the cave's origin as before, every one of its turtles sat on a
// cave turtle and the check took in the cave's stations. Now it is its own
// piece, untied: an alarm saying so, checked alone; joined to the cave, the
// alarm goes and it is checked with the cave.
#[test]
fn a_trip_logged_without_a_start_is_untied_and_checked_alone_until_joined() {
    let dir = temp("untied");
    let db = dir.join("log.sqlite");
    let survey = data("v2-two-trip-survey/main.csv");
    import(&db, "pmls", &survey);
    let cave: BTreeSet<String> = ["0", "1", "2", "3", "4", "5"].map(String::from).into();
    log_survey(&db, &survey, "day 3", None);
    let day3 = trip_stations(&db, "day 3");
    assert_eq!(day3.len(), 6, "{day3:?}");
    assert!(day3.is_disjoint(&cave), "free names: {day3:?}");
    // The 12-splay stations get turtles with --min-splays 10.
    let opts = ["--trip", "day 3", "--min-splays", "10"];
    let (findings, summary, ok) = check_json(&db, &opts);
    assert!(!ok, "an alarm: exit 1");
    let untied: Vec<&serde_json::Value> =
        findings.iter().filter(|f| f["kind"] == "untied").collect();
    assert_eq!(untied.len(), 1, "{findings:?}");
    let named: BTreeSet<String> = untied[0]["stations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    assert_eq!(named, day3, "it covers the trip's stations");
    let root = untied[0]["stations"][0].as_str().unwrap().to_string();
    let message = untied[0]["message"].as_str().unwrap();
    assert!(
        message.contains("trip \"day 3\"")
            && message.contains(&format!("hedgehog station --join {root} --into NAME"))
            && message.contains("hedgehog station --current NAME"),
        "{message}"
    );
    assert_eq!(summary["counts"]["untied"], 1, "{summary}");
    assert_eq!(summary["pieces"], 1, "the trip's piece alone: {summary}");
    assert_eq!(
        summary["stations_of_other_trips"],
        serde_json::json!([]),
        "no cave station in its check: {summary}"
    );
    for f in &findings {
        for s in f["stations"].as_array().unwrap() {
            assert!(
                !cave.contains(s.as_str().unwrap()),
                "a finding names a cave station: {f}"
            );
        }
    }
    assert!(
        summary["turtles"].as_u64().unwrap() >= 4,
        "its turtles are checked: {summary}"
    );
    // The text says it too.
    let out = hedgehog(&[
        "check",
        "--db",
        db.to_str().unwrap(),
        "--trip",
        "day 3",
        "--min-splays",
        "10",
    ]);
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .any(|l| l.starts_with("untied") && l.contains(&root)),
        "{}",
        text(&out)
    );
    // The whole cave: its own piece and day 3's, each checked alone.
    let (findings, summary, _) = check_json(&db, &["--all", "--min-splays", "10"]);
    assert_eq!(summary["pieces"], 2, "{summary}");
    assert_eq!(summary["counts"]["untied"], 1, "{summary}");
    for f in &findings {
        let names: BTreeSet<String> = f["stations"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect();
        assert!(
            names.is_disjoint(&cave) || names.is_disjoint(&day3),
            "a finding relates the pieces: {f}"
        );
    }
    // `hedgehog stations`: day 3 in its own frame, marked.
    let out = hedgehog(&["stations", "--db", db.to_str().unwrap()]);
    let csv = String::from_utf8_lossy(&out.stdout).into_owned();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let want = if day3.contains(f[1]) {
            format!("untied from {root}")
        } else {
            "cave".to_string()
        };
        assert_eq!(f[5], want, "{line}");
    }
    assert!(
        csv.contains(&format!(
            "day 3,{root},0.0000,0.0000,0.0000,untied from {root}"
        )),
        "{csv}"
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains(&format!("untied from {root}")),
        "{}",
        text(&out)
    );
    // Day 3 started at the cave's 0: joined there, it is tied, checked with
    // the cave's turtles around it, and the alarm goes.
    let out = hedgehog(&[
        "station",
        "--db",
        db.to_str().unwrap(),
        "--join",
        &root,
        "--into",
        "0",
    ]);
    assert!(out.status.success(), "{}", text(&out));
    let (findings, summary, _) = check_json(&db, &opts);
    assert!(
        findings.iter().all(|f| f["kind"] != "untied"),
        "{findings:?}"
    );
    assert_eq!(summary["counts"]["untied"], 0, "{summary}");
    assert_eq!(summary["pieces"], 1, "{summary}");
    let others = summary["stations_of_other_trips"].as_array().unwrap();
    assert!(
        !others.is_empty() && others.iter().all(|s| cave.contains(s.as_str().unwrap())),
        "the cave's turtles around it are in scope now: {summary}"
    );
    let (_, summary, _) = check_json(&db, &["--all", "--min-splays", "10"]);
    assert_eq!(
        (
            summary["pieces"].as_u64(),
            summary["counts"]["untied"].as_u64()
        ),
        (Some(1), Some(0)),
        "{summary}"
    );
}

// An imported trip that names no station of the cave is untied too, and a
// survey whose legs really fall in two pieces has the untied alarm for the
// piece away from its origin.
#[test]
fn an_imported_trip_and_a_survey_in_two_pieces_are_untied() {
    let dir = temp("untied-import");
    let db = dir.join("log.sqlite");
    import(&db, "pmls", &data("v2-two-trip-survey/main.csv"));
    let side = data("untied-side-passage/main.csv");
    import(&db, "pmls", &side);
    let (findings, summary, ok) = check_json(&db, &["--trip", "side passage"]);
    assert!(!ok);
    let untied: Vec<&serde_json::Value> =
        findings.iter().filter(|f| f["kind"] == "untied").collect();
    assert_eq!(untied.len(), 2, "S0–S2 and T0–T1 apart: {findings:?}");
    assert_eq!(untied[0]["stations"], serde_json::json!(["S0", "S1", "S2"]));
    assert_eq!(untied[1]["stations"], serde_json::json!(["T0", "T1"]));
    assert_eq!(summary["pieces"], 2, "{summary}");
    assert_eq!(summary["stations_of_other_trips"], serde_json::json!([]));
    // The same file alone is a cave in two pieces: the origin's is tied,
    // the other untied.
    let alone = dir.join("alone.sqlite");
    import(&alone, "pmls", &side);
    let (findings, summary, ok) = check_json(&alone, &["--all"]);
    assert!(!ok);
    let untied: Vec<&serde_json::Value> =
        findings.iter().filter(|f| f["kind"] == "untied").collect();
    assert_eq!(untied.len(), 1, "{findings:?}");
    assert_eq!(untied[0]["stations"], serde_json::json!(["T0", "T1"]));
    assert_eq!(summary["pieces"], 2, "{summary}");
    // Its turtles are checked within each piece: T0's and T1's overlap,
    // S0's, S1's and S2's too; no split across the pieces.
    assert_eq!(summary["counts"]["split"], 0, "{summary}");
    assert_eq!(summary["overlap_components"], 2, "{summary}");
}

// The untied alarm's other advice, followed: stand at the cave's station
// beside the trip's first one and name that first station as the next
// leg's (`hedgehog station --current 3 --next R`); the next leg shot
// reaches it, and the trip is tied by a leg.
#[test]
fn an_untied_trip_is_tied_by_a_leg_to_its_first_station_from_the_cave() {
    let dir = temp("untied-leg");
    let db = dir.join("log.sqlite");
    let survey = data("v2-two-trip-survey/main.csv");
    import(&db, "pmls", &survey);
    log_survey(&db, &survey, "day 3", None);
    let (findings, _, _) = check_json(&db, &["--trip", "day 3"]);
    let untied: Vec<&serde_json::Value> =
        findings.iter().filter(|f| f["kind"] == "untied").collect();
    assert_eq!(untied.len(), 1, "{findings:?}");
    let root = untied[0]["stations"][0].as_str().unwrap().to_string();
    let db_s = db.to_str().unwrap();
    let out = hedgehog(&[
        "station",
        "--db",
        db_s,
        "--trip",
        "day 3",
        "--current",
        "3",
        "--next",
        &root,
    ]);
    assert!(out.status.success(), "{}", text(&out));
    // The survey again, into day 3: its first leg goes from 3 to the
    // trip's first station.
    log_survey_until(&db, &survey, "day 3", None, (198, 30));
    let mut store = Store::open_read_only(&db).unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, None).unwrap();
    assert!(
        snap.legs
            .iter()
            .any(|l| (l.from == "3" && l.to == root) || (l.from == root && l.to == "3")),
        "a leg 3 – {root}"
    );
    assert!(snap.coordinates.pieces.is_tied(&root));
    let (findings, summary, _) = check_json(&db, &["--trip", "day 3"]);
    assert!(
        findings.iter().all(|f| f["kind"] != "untied"),
        "{findings:?}"
    );
    assert_eq!(summary["pieces"], 1, "{summary}");
}
