//! Leg detection end to end: the simulator plays a synthetic cave whose legs
//! are clean triple shots over a pseudo-terminal, `hedgehog log` stores the
//! shots and finds the legs and stations, and the coordinates it computes
//! match the simulator's ground truth.
#![cfg(target_os = "linux")]

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

mod log_support;
mod testdata_support;

use distox_sim::device::{Device, DeviceConfig};
use distox_sim::run::{Pacing, Runner};
use distox_sim::synthetic::{CaveSpec, Noise, Quality, SyntheticCave};
use distox_sim::transport::PtyEndpoint;
use hedgehog::store::Store;
use hedgehog::survey::snapshot::Snapshot;
use log_support::decided;
use testdata_support::testdata;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-legs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn log_cave(cave: &SyntheticCave, name: &str) -> (Snapshot, PathBuf) {
    let pacing = Pacing::Every {
        interval: Duration::from_millis(3),
        speed: 1.0,
    };
    log_shots(cave, &cave.shots, pacing, name)
}

/// Logs `shots` (the cave's, in some order) played at `pacing`.
fn log_shots(
    cave: &SyntheticCave,
    shots: &[distox_sim::scenario::ScenarioShot],
    pacing: Pacing,
    name: &str,
) -> (Snapshot, PathBuf) {
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(shots.iter().cloned());
    let mut runner = Runner::new(device, Box::new(PtyEndpoint::open().unwrap()), pacing, None);
    let path = runner.describe();
    let stop = runner.stop_flag();
    let sim = std::thread::spawn(move || runner.run(|_| false).unwrap());
    let db = temp_db(name);
    let child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--quiet",
            "--device",
            &path,
            "--db",
            db.to_str().unwrap(),
            "--trip",
            "synthetic",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(120);
    let want = cave.shots.len();
    while Instant::now() < end {
        let n = Store::open_read_only(&db)
            .and_then(|s| s.all_shots())
            .map(|v| v.len())
            .unwrap_or(0);
        if n >= want {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    // The last leg decisions are stored just after the ack of the shot
    // that completes them: wait until every shot's are (a detector that
    // misses a leg is caught by `check` below).
    let end = Instant::now() + Duration::from_secs(30);
    while !decided(&db) {
        assert!(
            Instant::now() < end,
            "the last shots' decisions were never stored"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    log_support::terminate(child);
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();
    let mut store = Store::open_read_only(&db).unwrap();
    assert_eq!(store.all_shots().unwrap().len(), want);
    let trip = store.trip_by_name("synthetic").unwrap().unwrap();
    (
        hedgehog::cave::snapshot(&mut store, Some(trip.id)).unwrap(),
        db,
    )
}

fn check(cave: &SyntheticCave, snap: &Snapshot, tolerance: impl Fn(f64) -> f64) {
    // Stations are named 0, 1, 2, … along the main line A0, A1, A2, ….
    let truth: Vec<_> = cave.stations.iter().collect();
    assert_eq!(
        snap.coordinates.positions.len(),
        truth.len(),
        "stations found: {:?}",
        snap.coordinates.positions.keys()
    );
    let leg_shots = cave.shots.iter().filter(|s| s.to.is_some()).count();
    assert_eq!(
        snap.legs.len(),
        leg_shots,
        "every leg as its three shots, the dead end's backsight too"
    );
    let origin = truth[0].position;
    for (i, t) in truth.iter().enumerate() {
        let p = snap.coordinates.positions[&i.to_string()];
        let want = [0, 1, 2].map(|k| t.position[k] - origin[k]);
        let err = (0..3).map(|k| (p[k] - want[k]).powi(2)).sum::<f64>().sqrt();
        let reach = (0..3).map(|k| want[k].powi(2)).sum::<f64>().sqrt();
        assert!(
            err <= tolerance(reach),
            "station {i} ({}) off by {err:.3} m at {reach:.1} m",
            t.name
        );
    }
    // Every splay is where the simulator shot it from.
    for (i, t) in truth.iter().enumerate() {
        let want = cave
            .shots
            .iter()
            .filter(|s| s.from == t.name && s.to.is_none())
            .count();
        let got = snap.splays.get(&i.to_string()).map_or(0, |v| v.len());
        assert_eq!(got, want, "splays of station {i} ({})", t.name);
    }
}

fn spec(noise: Noise) -> CaveSpec {
    CaveSpec {
        seed: 11,
        stations: 6,
        side_stations: 0,
        splays_per_station: 60,
        noise,
        ..Default::default()
    }
}

#[test]
fn noiseless_cave_gives_the_true_stations_to_the_centimetre() {
    let cave = spec(Noise::NONE).generate().unwrap();
    let (snap, _) = log_cave(&cave, "clean");
    check(&cave, &snap, |_| 0.02);
}

#[test]
fn noisy_cave_gives_the_true_stations_within_the_reading_noise() {
    let cave = spec(Noise::default()).generate().unwrap();
    let (snap, _) = log_cave(&cave, "noisy");
    // 1.5° of azimuth noise per leg, random-walking along the traverse.
    check(&cave, &snap, |reach| 0.05 + 0.04 * reach);
}

#[test]
fn stations_command_prints_the_coordinates() {
    let cave = spec(Noise::NONE).generate().unwrap();
    let (_, db) = log_cave(&cave, "cli");
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["stations", "--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("trip,station,east_m,north_m,up_m,piece\n"));
    assert!(text.contains("synthetic,0,0.0000,0.0000,0.0000"), "{text}");
    assert_eq!(text.lines().count(), 1 + cave.stations.len());
}

// The synthetic caves played as scan sessions (each station's splays swept
// at scan cadence, its legs as button presses, walks between stations, as
// `distox_sim::surveyor` plays them), logged with no caver action: every
// leg found, no false leg, the stations where they are; `hedgehog check`
// reports the bad cave's isolated crawl station as the classic replay
// does, and the good cave has no alarm.
#[test]
fn the_good_synthetic_cave_as_scan_sessions_gives_its_legs_and_no_alarm() {
    scan_sessions_give_legs_and_checks(Quality::Good);
}

#[test]
fn the_bad_synthetic_cave_as_scan_sessions_gives_its_legs_and_its_isolated_crawl() {
    scan_sessions_give_legs_and_checks(Quality::Bad);
}

fn scan_sessions_give_legs_and_checks(quality: Quality) {
    {
        // The side passage starts at an earlier station: a caver would say
        // so (`hedgehog station --current`); these shots do not.
        let cave = CaveSpec {
            quality,
            seed: 11,
            stations: 6,
            side_stations: 0,
            splays_per_station: 60,
            ..Default::default()
        }
        .generate()
        .unwrap();
        let shots = distox_sim::surveyor::scan_sessions(&cave.shots);
        // The surveyor starts 3 s (at this speed) after the logger: shots
        // taken before it connects come in a burst, with no time to tell
        // a leg by.
        let lead = Duration::from_secs(150);
        let pacing = Pacing::At {
            offsets: distox_sim::surveyor::timing(&shots, 7)
                .into_iter()
                .map(|t| t + lead)
                .collect(),
            // A speed the link carries even on a loaded machine (a scan
            // shot every 20-40 ms): faster, shots queue in the device behind
            // the acks, and the pauses that tell a leg are lost.
            speed: 50.0,
        };
        let (snap, db) = log_shots(&cave, &shots, pacing, &format!("scan-{quality:?}"));
        check(&cave, &snap, |reach| 0.05 + 0.04 * reach);
        let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
            .args(["check", "--json", "--db", db.to_str().unwrap()])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        let alarms: Vec<serde_json::Value> = text
            .lines()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .filter(|v| matches!(v["kind"].as_str(), Some("isolated" | "split")))
            .collect();
        eprintln!("{quality:?}: {alarms:?}");
        match quality {
            Quality::Good => assert!(alarms.is_empty(), "{text}"),
            _ => {
                let short = cave.short_station.clone().unwrap();
                let i = cave.stations.iter().position(|s| s.name == short).unwrap();
                let isolated: Vec<&serde_json::Value> =
                    alarms.iter().filter(|a| a["kind"] == "isolated").collect();
                assert_eq!(isolated.len(), 1, "{text}");
                assert_eq!(isolated[0]["stations"][0], i.to_string(), "{text}");
            }
        }
    }
}

/// `hedgehog sim --synthetic bad` plays the cave as a surveyor shoots it
/// unless told `--order table`: each station's splays scanned along a sweep
/// at scan cadence, each leg three presses with the pauses of a caver, a
/// walk between stations, from when the logger connects. `hedgehog log`
/// over the pty the simulator opened
/// stores every shot once and makes legs of the legs' shots and of nothing
/// else.
#[test]
fn hedgehog_sim_plays_a_synthetic_cave_as_scan_sessions_and_its_legs_are_found() {
    let spec = CaveSpec {
        seed: 5,
        quality: Quality::Bad,
        stations: 4,
        splays_per_station: 60,
        ..Default::default()
    };
    let played = distox_sim::surveyor::scan_sessions(&spec.generate().unwrap().shots);
    // The table order differs: the default really is the sweep.
    assert_ne!(played, spec.generate().unwrap().shots);
    let mut sim = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["sim", "--pty", "--synthetic", "bad", "--seed", "5"])
        .args(["--stations", "4", "--splays", "60", "--speed", "40"])
        // The surveyor shoots once the logger is there: a logger slow to
        // start on a loaded machine would otherwise get the first leg and
        // scan as one burst from the device's memory, with no times of
        // the surveyor's to tell a leg by.
        .arg("--start-on-connect")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    let mut out = std::io::BufReader::new(sim.stdout.take().unwrap());
    std::io::BufRead::read_line(&mut out, &mut line).unwrap();
    // The simulator goes on printing (its surveyor's words): keep reading,
    // or its next line meets a closed pipe and it stops.
    std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
    let path = line.trim().to_string();
    let db = temp_db("sim-sessions");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--quiet",
            "--device",
            &path,
            "--db",
            db.to_str().unwrap(),
        ])
        .args(["--trip", "synthetic"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let legs_want = played.iter().filter(|s| s.is_leg()).count();
    wait_for_legs(&db, played.len(), legs_want, Duration::from_secs(180));
    let _ = child.kill();
    let _ = child.wait();
    let _ = sim.kill();
    let _ = sim.wait();
    let r = stored(&db);
    assert_eq!(r.len(), played.len(), "every shot stored once");
    let missed: Vec<usize> = (0..r.len())
        .filter(|&i| played[i].is_leg() && r[i].to_station.is_none())
        .collect();
    let false_legs: Vec<usize> = (0..r.len())
        .filter(|&i| !played[i].is_leg() && r[i].to_station.is_some())
        .collect();
    assert!(
        missed.is_empty() && false_legs.is_empty(),
        "leg shots missed {missed:?}, splays made legs {false_legs:?}"
    );
    // The stored readings are the played ones, in order.
    for (row, shot) in r.iter().zip(&played) {
        assert!((row.distance_m - shot.distance_m).abs() < 0.002);
    }
}

/// A survey shot by hand, exported by PocketTopo (each leg one averaged
/// row, the shots in the order taken), replayed as it was shot
/// (`--order surveyed`: each leg row three presses, the surveyor's timing)
/// and logged by `hedgehog log --sim`: its legs exactly, and no other.
#[test]
fn a_hand_survey_replayed_as_surveyed_gives_its_legs_exactly() {
    let p = testdata("pockettopo/Demo.txt");
    let table = distox_sim::survey::read_scenario(&p).unwrap();
    let played = distox_sim::surveyor::legs_as_presses(&table, distox_sim::surveyor::Presses(3), 1);
    let legs_want = played.iter().filter(|s| s.is_leg()).count();
    assert_eq!(legs_want, 3 * table.iter().filter(|s| s.is_leg()).count());
    let db = temp_db("demo-surveyed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--quiet",
            "--sim",
            p.to_str().unwrap(),
            "--order",
            "surveyed",
        ])
        .args([
            "--speed",
            "40",
            "--db",
            db.to_str().unwrap(),
            "--trip",
            "demo",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_legs(&db, played.len(), legs_want, Duration::from_secs(120));
    let _ = child.kill();
    let _ = child.wait();
    let r = stored(&db);
    assert_eq!(r.len(), played.len(), "every shot stored once");
    let got: Vec<bool> = r.iter().map(|s| s.to_station.is_some()).collect();
    let want: Vec<bool> = played.iter().map(|s| s.is_leg()).collect();
    assert_eq!(got, want, "legs where the surveyor shot them, no other");
}

/// The shots in the log so far (none while it is being created).
fn stored(db: &std::path::Path) -> Vec<hedgehog::store::ShotRow> {
    Store::open_read_only(db)
        .and_then(|s| s.all_shots())
        .unwrap_or_default()
}

/// Waits (at most `limit`) until the log holds `shots` shots and the
/// decisions of all of them (`legs` leg shots are expected: said if the
/// wait ends without them).
fn wait_for_legs(db: &std::path::Path, shots: usize, legs: usize, limit: Duration) {
    let end = Instant::now() + limit;
    loop {
        let r = stored(db);
        if r.len() >= shots && decided(db) {
            return;
        }
        assert!(
            Instant::now() < end,
            "the log did not settle within {limit:?}: {} of {shots} shots, {} of {legs} leg shots, decisions stored: {}",
            r.len(),
            r.iter().filter(|s| s.to_station.is_some()).count(),
            decided(db)
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// A synthetic cave surveyed as a scan team surveys it and walked
/// (`SyntheticCave::scan_walk`: the first station's scan, then each leg as
/// three presses and the scan of the station it reaches), with scans of
/// `sizes` splays that sweep and rest on spots of the wall (runs of 3 to 6
/// agreeing shots, one at shots 4 to 6 of the stream), played at `speed`
/// over a pty and logged live by `hedgehog log --splays-at to`. Every shot
/// must end on the station it was cast from (station `Ak` is the logger's
/// `k`), every leg a leg, and no splay a leg.
fn walked_scans_logged_live(seed: u64, stations: usize, sizes: &[usize], speed: f64) {
    let cave = CaveSpec {
        seed,
        stations,
        side_stations: 0,
        splays_per_station: 0,
        noise: Noise::NONE,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let walk = cave.scan_walk(&distox_sim::synthetic::ScanWalk {
        seed,
        splays: sizes.to_vec(),
        ..Default::default()
    });
    let played = walk.shots;
    // The stream is hard: rests that agree like a leg's triple shot, the
    // first at shots 4 to 6.
    assert_eq!(walk.rests[0].0, 3);
    assert!(walk.rests.len() >= 20, "{} rests", walk.rests.len());
    let name = |s: &str| s.trim_start_matches('A').to_string();
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(played.iter().cloned());
    let pacing = Pacing::At {
        offsets: distox_sim::surveyor::timing(&played, seed),
        speed,
    };
    let mut runner = Runner::new(device, Box::new(PtyEndpoint::open().unwrap()), pacing, None);
    let path = runner.describe();
    let stop = runner.stop_flag();
    let sim = std::thread::spawn(move || runner.run(|_| false).unwrap());
    let db = temp_db(&format!("walked-scans-{seed}-{speed}"));
    let child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["log", "--quiet", "--device", &path, "--db"])
        .arg(&db)
        .args(["--trip", "scans", "--splays-at", "to"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Every shot stored; the decisions the last ones complete are stored
    // by the time the logger stops (its store thread finishes its queue).
    let limit = Duration::from_secs(120 + (played.len() as f64 * 3.0 / speed) as u64);
    let end = Instant::now() + limit;
    let mut seen = 0;
    while seen < played.len() {
        assert!(
            Instant::now() < end,
            "{seen} of {} shots stored after {limit:?}",
            played.len()
        );
        std::thread::sleep(Duration::from_millis(200));
        seen = Store::open_read_only(&db)
            .and_then(|s| s.all_shots())
            .map_or(0, |v| v.len());
    }
    log_support::terminate(child);
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();
    let mut store = Store::open_read_only(&db).unwrap();
    let rows = store.all_shots().unwrap();
    assert_eq!(rows.len(), played.len(), "every shot stored once");
    let trip = store.trip_by_name("scans").unwrap().unwrap();
    let names: std::collections::BTreeMap<_, _> =
        store.station_names(trip.id).unwrap().into_iter().collect();
    let of = |id: Option<hedgehog::store::StationId>| id.map(|i| names[&i].clone());
    let mut false_legs = Vec::new();
    let mut missed = Vec::new();
    let mut misplaced = Vec::new();
    for (i, (row, shot)) in rows.iter().zip(&played).enumerate() {
        assert!(
            (row.distance_m - shot.distance_m).abs() < 0.002,
            "shot {i} in order"
        );
        match (&shot.to, of(row.to_station)) {
            (None, Some(to)) => false_legs.push(format!("{i} (to {to})")),
            (Some(_), None) => missed.push(i),
            _ => {}
        }
        if of(row.from_station) != Some(name(&shot.from)) {
            misplaced.push(format!(
                "{i}: {:?} not {}",
                of(row.from_station),
                name(&shot.from)
            ));
        }
    }
    eprintln!(
        "walked scans, seed {seed} at {speed}x: {} shots, {} rests, {} legs; false legs {false_legs:?}, missed {missed:?}, {} misplaced",
        played.len(),
        walk.rests.len(),
        cave.legs.len(),
        misplaced.len()
    );
    assert!(
        false_legs.is_empty() && missed.is_empty(),
        "splays made legs: {false_legs:?}; leg shots missed: {missed:?}"
    );
    assert!(
        misplaced.is_empty(),
        "{} shots on the wrong station, the first {:?}",
        misplaced.len(),
        &misplaced[..misplaced.len().min(10)]
    );
    // The legs are the cave's, between its stations in walking order.
    let legs: BTreeSet<(String, String)> = rows
        .iter()
        .filter_map(|r| Some((of(r.from_station)?, of(r.to_station)?)))
        .collect();
    let want: BTreeSet<(String, String)> =
        cave.legs.iter().map(|(a, b)| (name(a), name(b))).collect();
    assert_eq!(legs, want);
}

#[test]
fn big_scan_stations_walked_at_50x_give_every_leg_and_no_false_leg() {
    walked_scans_logged_live(28, 4, &[2000, 500, 1200, 800], 50.0);
}

#[test]
fn big_scan_stations_walked_at_20x_give_every_leg_and_no_false_leg() {
    walked_scans_logged_live(5, 3, &[500, 2000, 600], 20.0);
}
