//! `hedgehog memory` end to end, as a caver runs it: a simulated DistoX
//! (`hedgehog sim`) plays 300 shots of a real survey, shots 101–200 with
//! silent mode on at the device (stored in its memory, never sent); a
//! logger stores the 200 it hears; `hedgehog memory --db` then adds exactly
//! the 100 silent shots, placed at no station and marked with their slot,
//! and run again adds nothing.
//!
//! The expected readings are the survey file's rows (the simulator plays
//! them as shot), not the logger's decoding.
#![cfg(target_os = "linux")]

mod log_support;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn hedgehog() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hedgehog-memory-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first `rows` shot rows of a real TopoDroid export as a file of
/// their own; their (distance, azimuth, inclination).
fn survey(d: &Path, rows: usize) -> (PathBuf, Vec<[f64; 3]>) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/testdata/topodroid-csv/plomplom.csv"
    ))
    .unwrap();
    let header: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
    let shots: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .take(rows)
        .collect();
    assert_eq!(shots.len(), rows);
    let values = shots
        .iter()
        .map(|l| {
            let f: Vec<f64> = l
                .split(',')
                .skip(2)
                .take(3)
                .map(|x| x.parse().unwrap())
                .collect();
            [f[0], f[1], f[2]]
        })
        .collect();
    let p = d.join("plomplom-start.csv");
    std::fs::write(&p, [header, shots].concat().join("\n") + "\n").unwrap();
    (p, values)
}

fn sim(survey: &Path, extra: &[&str]) -> (String, Kill) {
    let mut child = hedgehog()
        .args(["sim", "--pty", "--survey"])
        .arg(survey)
        .args(["--order", "table", "--interval", "0.01"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut pty = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut pty)
        .unwrap();
    (pty.trim().to_string(), Kill(child))
}

fn memory(args: &[&str]) -> Output {
    hedgehog().arg("memory").args(args).output().unwrap()
}

fn rows(db: &Path, sql: &str) -> Vec<(f64, f64, f64, Option<i64>)> {
    let c = rusqlite::Connection::open(db).unwrap();
    let mut st = c.prepare(sql).unwrap();
    st.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

#[test]
fn the_silent_shots_are_recovered_from_the_device_once() {
    let d = dir("silent");
    let (file, values) = survey(&d, 300);
    let (pty, _sim) = sim(&file, &["--silent", "101-200", "--start-on-connect"]);
    let db = d.join("log.sqlite");
    log_until(&["--device", &pty], &db, "plom", 200, true);

    let csv = d.join("memory.csv");
    let db_s = db.to_str().unwrap();
    let args = [
        "--device",
        &pty,
        "--db",
        db_s,
        "--trip",
        "plom",
        "--csv",
        csv.to_str().unwrap(),
    ];
    let out = memory(&args);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        said.contains("300 shots in its memory: 200 already in the log, 100 added"),
        "{said}"
    );
    // The recovered ones are shots 101–200 of the file, in order, placed
    // at no station, each marked with its slot (slots 100–199: one X310
    // segment a shot from an empty store).
    let recovered = rows(
        db_s.as_ref(),
        "SELECT distance_m, azimuth_deg, inclination_deg, recovered_slot FROM shots
         WHERE recovered_slot IS NOT NULL AND from_station IS NULL ORDER BY id",
    );
    assert_eq!(recovered.len(), 100);
    for (k, r) in recovered.iter().enumerate() {
        let want = values[100 + k];
        assert!(
            (r.0 - want[0]).abs() < 0.0011,
            "shot {}: {r:?} {want:?}",
            101 + k
        );
        let daz = (r.1 - want[1]).rem_euclid(360.0);
        assert!(
            daz.min(360.0 - daz) < 0.01,
            "shot {}: {r:?} {want:?}",
            101 + k
        );
        assert!(
            (r.2 - want[2]).abs() < 0.01,
            "shot {}: {r:?} {want:?}",
            101 + k
        );
        assert_eq!(r.3, Some(100 + k as i64));
    }
    let all: i64 = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row("SELECT count(*) FROM shots", [], |r| r.get(0))
        .unwrap();
    assert_eq!(all, 300);
    // The CSV lists every shot of the store, its slot first.
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().filter(|l| l.contains(",shot,")).count(), 300);
    assert!(
        text.lines().nth(101).unwrap().starts_with("100,shot,"),
        "{text}"
    );

    // Again: nothing new.
    let out = memory(&args);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("300 already in the log, 0 added"), "{said}");
    // Both dumps are kept, whole.
    let dumps: i64 = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row(
            "SELECT count(*) FROM memory_dumps WHERE complete = 1 AND length(bytes) = 19456",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(dumps, 2);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_a3_dump_gives_back_the_shots_it_took() {
    let d = dir("a3");
    let (file, values) = survey(&d, 40);
    let (pty, _sim) = sim(&file, &["--model", "a3", "--silent", "1-40"]);
    // The surveyor shoots with no host: until the device's memory holds
    // all 40 (a read that names fewer is the device still shooting).
    until_memory_holds(&["--device", &pty, "--model", "a3"], 40);
    let db = d.join("log.sqlite");
    let out = memory(&[
        "--device",
        &pty,
        "--model",
        "a3",
        "--db",
        db.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("40 shots in its memory: 0 already in the log, 40 added"),
        "{said}"
    );
    let got = rows(
        &db,
        "SELECT distance_m, azimuth_deg, inclination_deg, recovered_slot FROM shots ORDER BY id",
    );
    for (r, want) in got.iter().zip(&values) {
        assert!(
            (r.0 - want[0]).abs() < 0.0011 && (r.2 - want[2]).abs() < 0.01,
            "{r:?} {want:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_device_with_no_data_store_is_a_clear_error() {
    // Refused before any connection is tried.
    let out = memory(&["--tcp", "127.0.0.1:9", "--model", "sap6"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("keeps no data store this command reads"),
        "{err}"
    );
}

/// A simulated `model` on a free TCP port playing `survey`, with `extra`
/// arguments; where to connect, and the guard that stops it.
fn tcp_sim(model: &str, survey: &Path, extra: &[&str]) -> (String, Kill) {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let mut child = hedgehog()
        .args(["sim", "--model", model, "--listen", &addr, "--survey"])
        .arg(survey)
        .args(["--order", "table", "--interval", "0.01"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    (addr, Kill(child))
}

/// Runs `hedgehog log` on `device` (connection arguments) into `db`, trip
/// `trip`, until `count` shots are stored (and, with `decided`, their leg
/// decisions), then stops it as a caver does.
fn log_until(device: &[&str], db: &Path, trip: &str, count: usize, decided: bool) {
    let logger = hedgehog()
        .arg("log")
        .args(device)
        .args(["--quiet", "--trip", trip, "--db"])
        .arg(db)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        let (stored, done) = log_support::progress(db);
        if stored >= count && (done || !decided) {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "waited 90 s for {count} shots; {stored} stored, decisions stored: {done}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    log_support::terminate(logger);
}

/// Waits until `hedgehog memory` on `device` says it holds `count` shots
/// (the simulated surveyor shoots with no host listening).
fn until_memory_holds(device: &[&str], count: usize) {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let out = memory(device);
        let said = String::from_utf8_lossy(&out.stdout).to_string();
        if said.contains(&format!(": {count} shots in its memory")) {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "waited 60 s for {count} shots; last: {said}{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn a_bric_sends_everything_it_keeps_and_what_the_log_has_is_not_added_again() {
    let d = dir("bric");
    let (file, values) = survey(&d, 30);
    let (addr, _sim) = tcp_sim("bric", &file, &[]);
    // A logger takes all 30.
    let db = d.join("log.sqlite");
    log_until(&["--tcp", &addr, "--model", "bric"], &db, "b", 30, false);
    let db_s = db.to_str().unwrap();
    let out = memory(&[
        "--tcp", &addr, "--model", "bric", "--db", db_s, "--trip", "b",
    ]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("30 shots in its memory: 30 already in the log, 0 added"),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Into a log that has none of them: all 30, with the file's readings.
    let fresh = d.join("fresh.sqlite");
    let out = memory(&[
        "--tcp",
        &addr,
        "--model",
        "bric",
        "--db",
        fresh.to_str().unwrap(),
    ]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("30 added"), "{said}");
    let got = rows(
        &fresh,
        "SELECT distance_m, azimuth_deg, inclination_deg, recovered_slot FROM shots ORDER BY id",
    );
    assert_eq!(got.len(), 30);
    for (k, (r, want)) in got.iter().zip(&values).enumerate() {
        assert!(
            (r.0 - want[0]).abs() < 0.001 && (r.2 - want[2]).abs() < 0.01,
            "{r:?} {want:?}"
        );
        // The BRIC numbers its shots from 1.
        assert_eq!(r.3, Some(k as i64 + 1));
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bric_shots_numbered_from_one_again_after_a_memory_clear_are_told_apart_by_what_they_are() {
    use distox_protocol::ble::bric::{self, BricMetadata, BricShot, BricTime};
    let at = |second: u8| BricTime {
        year: 2026,
        month: 12,
        day: 24,
        hour: 10,
        minute: 0,
        second,
        centisecond: 0,
    };
    // Shot 1 before the clear, shot 1 after it (another time, other
    // readings), and shot 2 after it.
    let make = |index: u32, t: BricTime, d: f32| {
        let meta = BricMetadata {
            index,
            dip_deg: 62.0,
            roll_deg: 10.0,
            temperature_c: 9.5,
            samples: 8,
            kind: 0,
        };
        let raw = [
            bric::encode_primary(t, d, 40.0, 5.0),
            bric::encode_metadata(&meta),
        ]
        .concat();
        let shot = BricShot {
            time: t,
            distance_m: d,
            azimuth_deg: 40.0,
            inclination_deg: 5.0,
            metadata: Some(meta),
            errors: None,
        };
        (raw, shot)
    };
    let shots = [
        make(1, at(1), 2.0),
        make(1, at(30), 3.5),
        make(2, at(31), 4.25),
    ];
    let d = dir("bric-clear");
    let mut store = hedgehog::store::Store::open(&d.join("log.sqlite")).unwrap();
    let raws: Vec<_> = shots
        .iter()
        .map(|(raw, shot)| hedgehog::store::BricShotRaw { raw, shot: *shot })
        .collect();
    let target = hedgehog::recovery::TripTarget::Named("b");
    // The first as logged before the clear; the device then sends all three.
    let first = hedgehog::recovery::fold_bric(&mut store, target, &raws[..1]).unwrap();
    assert_eq!((first.known, first.added), (0, 1));
    let all = hedgehog::recovery::fold_bric(&mut store, target, &raws).unwrap();
    // Index 1 again is a new shot: neither dropped nor doubled.
    assert_eq!((all.known, all.added), (1, 2));
    let again = hedgehog::recovery::fold_bric(&mut store, target, &raws).unwrap();
    assert_eq!((again.known, again.added), (3, 0));
    let distances: Vec<f64> = store
        .all_shots()
        .unwrap()
        .iter()
        .map(|r| r.distance_m)
        .collect();
    assert_eq!(distances, vec![2.0, 3.5, 4.25]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_distox_ble_dump_is_read_through_its_block_command() {
    let d = dir("xble");
    let (file, values) = survey(&d, 20);
    let (addr, _sim) = tcp_sim("xble", &file, &["--silent", "1-20"]);
    until_memory_holds(&["--tcp", &addr, "--model", "xble"], 20);
    let db = d.join("log.sqlite");
    let out = memory(&[
        "--tcp",
        &addr,
        "--model",
        "xble",
        "--db",
        db.to_str().unwrap(),
    ]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("20 added"), "{said}");
    let got = rows(
        &db,
        "SELECT distance_m, azimuth_deg, inclination_deg, recovered_slot FROM shots ORDER BY id",
    );
    assert_eq!(got.len(), 20);
    for (r, want) in got.iter().zip(&values) {
        assert!(
            (r.0 - want[0]).abs() < 0.0011 && (r.2 - want[2]).abs() < 0.01,
            "{r:?} {want:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_device_that_stops_answering_mid_dump_is_an_error_and_what_was_read_is_kept() {
    let d = dir("stops");
    let (file, _) = survey(&d, 5);
    let (pty, sim) = sim(&file, &["--model", "a3"]);
    let db = d.join("log.sqlite");
    let mut reader = hedgehog()
        .args(["memory", "--device", &pty, "--model", "a3", "--db"])
        .arg(&db)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Once the first tenth is read, the device goes away.
    let mut err = BufReader::new(reader.stderr.take().unwrap());
    let mut seen = String::new();
    loop {
        let mut l = String::new();
        assert!(
            err.read_line(&mut l).unwrap() > 0,
            "no progress line: {seen}"
        );
        seen.push_str(&l);
        if l.contains(" bytes") && l.contains("read ") {
            break;
        }
    }
    drop(sim);
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = reader.wait().unwrap();
    assert!(!status.success());
    assert!(
        rest.contains("the data store read stopped at")
            && rest.contains("what was read is kept in the log's memory_dumps"),
        "{rest}"
    );
    let (complete, len): (i64, i64) = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row(
            "SELECT complete, length(bytes) FROM memory_dumps",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert_eq!(complete, 0);
    assert!((3276..32768).contains(&len), "{len}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bric_cleared_at_the_device_numbers_from_one_again_and_nothing_is_dropped_or_doubled() {
    let d = dir("bric-cleared");
    let (file, values) = survey(&d, 40);
    // The surveyor clears the BRIC's memory after shot 25: shots 26–40
    // are numbered 1–15 again.
    let (addr, _sim) = tcp_sim("bric", &file, &["--clear-memory-after", "25"]);
    // A logger takes all 40 as they come.
    let db = d.join("log.sqlite");
    log_until(&["--tcp", &addr, "--model", "bric"], &db, "b", 40, false);
    let logged = rows(
        &db,
        "SELECT distance_m, azimuth_deg, inclination_deg, NULL FROM shots ORDER BY id",
    );
    assert_eq!(logged.len(), 40, "every shot once");
    // The device sends everything again: the log has all of it.
    let db_s = db.to_str().unwrap();
    let out = memory(&[
        "--tcp", &addr, "--model", "bric", "--db", db_s, "--trip", "b",
    ]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("40 shots in its memory: 40 already in the log, 0 added"),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Into a fresh log: all 40, indices 1–25 then 1–15, the file's readings.
    let fresh = d.join("fresh.sqlite");
    let out = memory(&[
        "--tcp",
        &addr,
        "--model",
        "bric",
        "--db",
        fresh.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("40 added"));
    let got = rows(
        &fresh,
        "SELECT distance_m, azimuth_deg, inclination_deg, recovered_slot FROM shots ORDER BY id",
    );
    let slots: Vec<i64> = got.iter().map(|r| r.3.unwrap()).collect();
    let want: Vec<i64> = (1..=25).chain(1..=15).collect();
    assert_eq!(slots, want);
    for (r, v) in got.iter().zip(&values) {
        assert!((r.0 - v[0]).abs() < 0.001, "{r:?} {v:?}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
