//! `hedgehog calibrate before-trip` end to end against `hedgehog sim
//! --before-trip` in another process: the simulated caver shoots a mark at
//! four rolls and a leg forward and back; a calibrated device passes, one
//! loaded with a calibration that is not its own (`--bad-calibration`) is
//! told to recalibrate. The shots are stored as a check session, never as
//! survey shots, with the bytes the device sent.
//!
//! The expected bytes come from the simulator's own encoder
//! (`distox_sim::device::encode_shot` of `distox_sim::surveyor::
//! before_trip`), not from the logger's codec.
#![cfg(target_os = "linux")]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

use serde_json::Value;

fn hedgehog() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
}

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts the simulated caver's check with `extra` arguments; where to
/// connect, and the guard that stops it.
fn sim(extra: &[&str]) -> (String, Kill) {
    let mut child = hedgehog()
        .args([
            "sim",
            "--before-trip",
            "--interval",
            "0.05",
            "--start-on-connect",
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    (first.trim().to_string(), Kill(child))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "hedgehog-before-trip-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    hedgehog().args(args).output().unwrap()
}

/// Runs the check on `device` (connection arguments) into `db`; its JSON
/// and exit code.
fn before_trip(device: &[&str], db: &Path) -> (Value, i32) {
    let db = db.to_str().unwrap();
    let out = run(&[
        &[
            "calibrate",
            "before-trip",
            "--json",
            "--patience",
            "30",
            "--db",
            db,
        ],
        device,
    ]
    .concat());
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "{e}: {text}; stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (v, out.status.code().unwrap())
}

fn count(db: &Path, table: &str) -> i64 {
    rusqlite::Connection::open(db)
        .unwrap()
        .query_row(&format!("SELECT count(*) FROM {table}"), [], |r| r.get(0))
        .unwrap()
}

/// The stored check shots' measurement bytes, sequence bits cleared.
fn stored_raws(db: &Path) -> Vec<Vec<u8>> {
    let c = rusqlite::Connection::open(db).unwrap();
    let mut st = c
        .prepare("SELECT raw FROM calibration_checks ORDER BY session, step")
        .unwrap();
    st.query_map([], |r| r.get::<_, Vec<u8>>(0))
        .unwrap()
        .map(|r| {
            let mut b = r.unwrap();
            b[0] &= 0x7F;
            b
        })
        .collect()
}

#[test]
fn a_calibrated_x310_passes_and_its_shots_are_a_check_session_not_a_survey() {
    let (pty, _sim) = sim(&["--model", "x310"]);
    let d = dir("x310-good");
    let db = d.join("log.sqlite");
    let (v, code) = before_trip(&["--device", &pty], &db);
    assert_eq!(code, 0, "{v}");
    assert_eq!(v["passed"], true, "{v}");
    // The device reads as aimed: only the packets' angle units (0.0055°).
    assert!(v["roll_spread_degrees"].as_f64().unwrap() < 0.01, "{v}");
    assert!(v["back_degrees"].as_f64().unwrap() < 0.01, "{v}");
    assert_eq!(v["roll_span_degrees"], 270.0, "{v}");
    assert!(v["words"][0].as_str().unwrap().contains("survey on"), "{v}");
    assert_eq!(count(&db, "shots"), 0);
    assert_eq!(count(&db, "calibration_checks"), 6);
    let want: Vec<Vec<u8>> = distox_sim::surveyor::before_trip()
        .iter()
        .map(|s| {
            distox_sim::device::encode_shot(distox_sim::Model::X310, s)
                .0
                .to_vec()
        })
        .collect();
    assert_eq!(stored_raws(&db), want);
    // Every shot's vector came and completed its roll.
    let vectors: i64 = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row(
            "SELECT count(*) FROM calibration_checks WHERE vector_raw IS NOT NULL",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(vectors, 6);

    // Judged again from the log alone, the same figures.
    let out = run(&[
        "calibrate",
        "before-trip",
        "--json",
        "--db",
        db.to_str().unwrap(),
        "--session",
        "1",
    ]);
    assert!(out.status.success());
    let again: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(again["roll_spread_degrees"], v["roll_spread_degrees"]);
    assert_eq!(again["back_degrees"], v["back_degrees"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_x310_with_a_calibration_not_its_own_is_told_to_recalibrate() {
    let (pty, _sim) = sim(&["--model", "x310", "--bad-calibration"]);
    let d = dir("x310-bad");
    let db = d.join("log.sqlite");
    let (v, code) = before_trip(&["--device", &pty], &db);
    assert_eq!(code, 1, "{v}");
    assert_eq!(v["passed"], false, "{v}");
    assert!(v["roll_spread_degrees"].as_f64().unwrap() > 0.5, "{v}");
    assert!(v["back_degrees"].as_f64().unwrap() > 1.0, "{v}");
    let words = v["words"].to_string();
    assert!(words.contains("recalibrate before surveying"), "{words}");
    assert!(words.contains("DISAGREE"), "{words}");
    // The bytes differ from the shots as aimed: the device read them off.
    let aimed: Vec<Vec<u8>> = distox_sim::surveyor::before_trip()
        .iter()
        .map(|s| {
            distox_sim::device::encode_shot(distox_sim::Model::X310, s)
                .0
                .to_vec()
        })
        .collect();
    let stored = stored_raws(&db);
    assert_eq!(stored.len(), 6);
    assert!(stored.iter().zip(&aimed).all(|(a, b)| a[3..5] != b[3..5]));
    // A tolerance wide enough passes the same session.
    let out = run(&[
        "calibrate",
        "before-trip",
        "--db",
        db.to_str().unwrap(),
        "--session",
        "1",
        "--roll-tolerance",
        "20",
        "--back-tolerance",
        "20",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_a3_and_a_distox_ble_take_the_check_too() {
    let (pty, _a3) = sim(&["--model", "a3", "--bad-calibration"]);
    let d = dir("a3");
    let (v, code) = before_trip(&["--device", &pty, "--model", "a3"], &d.join("log.sqlite"));
    assert_eq!((code, &v["passed"]), (1, &Value::Bool(false)), "{v}");

    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let (_, _xble) = sim(&["--model", "xble", "--listen", &addr]);
    let (v, code) = before_trip(&["--tcp", &addr, "--model", "xble"], &d.join("xble.sqlite"));
    assert_eq!((code, &v["passed"]), (0, &Value::Bool(true)), "{v}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_input_is_a_clear_error() {
    let d = dir("bad");
    let db = d.join("log.sqlite");
    let db = db.to_str().unwrap();
    let out = run(&[
        "calibrate",
        "before-trip",
        "--db",
        db,
        "--roll-tolerance=0",
        "--session",
        "1",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--roll-tolerance 0: give a positive angle"),
        "{err}"
    );
    // A log with no such session.
    let (pty, _sim) = sim(&["--model", "x310"]);
    let (_, code) = before_trip(&["--device", &pty], Path::new(db));
    assert_eq!(code, 0);
    let out = run(&["calibrate", "before-trip", "--db", db, "--session", "7"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no check session 7"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
