//! Magnetic interference, end to end: a simulated X310 (`hedgehog sim
//! --magnet`) takes two shots of a real survey beside a piece of steel; a
//! logger stores every shot; `hedgehog check` names those two shots, and
//! no other, with a `magnetic` note.
//!
//! The expected values come from outside the logger: the shots' numbers
//! from the `--magnet` list (the n-th shot the device takes is the n-th
//! row of a fresh log), the turned azimuth from the steel the simulator
//! adds (`distox_sim::steel`: north turned 8.75° east).
#![cfg(target_os = "linux")]

mod log_support;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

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
    let d = std::env::temp_dir().join(format!("hedgehog-magnetic-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first `rows` shot rows of a real TopoDroid export, as a file of
/// their own, and their azimuths.
fn survey(d: &Path, rows: usize) -> (PathBuf, Vec<f64>) {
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
    let azimuths = shots
        .iter()
        .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    let p = d.join("plomplom-start.csv");
    std::fs::write(&p, [header, shots].concat().join("\n") + "\n").unwrap();
    (p, azimuths)
}

/// Plays `survey` on a simulated X310 with `magnet` shots beside steel
/// into a fresh log; returns the log once all `rows` shots and their leg
/// decisions are stored.
fn log_survey(d: &Path, survey: &Path, rows: usize, magnet: &str) -> PathBuf {
    let mut args = vec![
        "sim",
        "--pty",
        "--survey",
        survey.to_str().unwrap(),
        "--order",
        "table",
        "--interval",
        "0.02",
        "--start-on-connect",
    ];
    if !magnet.is_empty() {
        args.extend(["--magnet", magnet]);
    }
    let mut sim = hedgehog()
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut pty = String::new();
    BufReader::new(sim.stdout.take().unwrap())
        .read_line(&mut pty)
        .unwrap();
    let _sim = Kill(sim);
    let db = d.join("log.sqlite");
    let logger = hedgehog()
        .args([
            "log",
            "--device",
            pty.trim(),
            "--quiet",
            "--trip",
            "plomplom",
            "--db",
        ])
        .arg(&db)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let (stored, decided) = log_support::progress(&db);
        if stored == rows && decided {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "waited 60 s for {rows} shots; {stored} stored, decisions stored: {decided}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    log_support::terminate(logger);
    db
}

fn check(db: &Path, extra: &[&str]) -> Vec<Value> {
    let out = hedgehog()
        .args(["check", "--json", "--db"])
        .arg(db)
        .args(extra)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn magnetic(findings: &[Value]) -> Vec<&Value> {
    findings
        .iter()
        .filter(|f| f["kind"] == "magnetic")
        .collect()
}

/// The stored azimuth of row `id`.
fn azimuth(db: &Path, id: i64) -> f64 {
    rusqlite::Connection::open(db)
        .unwrap()
        .query_row("SELECT azimuth_deg FROM shots WHERE id = ?1", [id], |r| {
            r.get(0)
        })
        .unwrap()
}

#[test]
fn the_shots_taken_beside_steel_are_named_and_no_other() {
    let d = dir("steel");
    let rows = 30;
    let (file, azimuths) = survey(&d, rows);
    let db = log_survey(&d, &file, rows, "7,23");

    let findings = check(&db, &[]);
    let notes = magnetic(&findings);
    let shots: Vec<i64> = notes.iter().map(|f| f["shot"].as_i64().unwrap()).collect();
    assert_eq!(shots, vec![7, 23], "{notes:#?}");
    for f in &notes {
        let m = f["message"].as_str().unwrap();
        // earth + steel is 2.75 % stronger and dips 2.76° less.
        assert!(m.contains("|M| 2.8% stronger"), "{m}");
        assert!(m.contains("dip +2.8° off"), "{m}");
        assert!(m.contains("move the steel away"), "{m}");
    }
    // Their azimuths read turned by the steel; the others as shot.
    for id in 1..=rows as i64 {
        let want = azimuths[id as usize - 1];
        let turn = if id == 7 || id == 23 { 8.755 } else { 0.0 };
        let got = azimuth(&db, id);
        let off = (got - (want - turn)).rem_euclid(360.0);
        assert!(
            off.min(360.0 - off) < 0.02,
            "shot {id}: azimuth {got}, file {want}"
        );
    }
    // Looser limits let both pass; one of them only the dip.
    assert_eq!(
        magnetic(&check(&db, &["--magnetic-pct", "5", "--dip-deg", "5"])).len(),
        0
    );
    let dip_only = check(&db, &["--magnetic-pct", "5"]);
    let dip_only = magnetic(&dip_only);
    assert_eq!(dip_only.len(), 2);
    assert!(!dip_only[0]["message"].as_str().unwrap().contains("|M|"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_survey_shot_away_from_steel_gets_no_magnetic_note() {
    let d = dir("clean");
    let rows = 20;
    let (file, _) = survey(&d, rows);
    let db = log_survey(&d, &file, rows, "");
    let findings = check(&db, &[]);
    assert!(!findings.is_empty(), "check printed nothing");
    assert_eq!(magnetic(&findings), Vec::<&Value>::new());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_limit_that_is_not_a_positive_amount_is_refused() {
    let d = dir("limits");
    let db = d.join("log.sqlite");
    for bad in ["0", "-1", "nan"] {
        let out = hedgehog()
            .args(["check", "--db"])
            .arg(&db)
            .arg(format!("--dip-deg={bad}"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--dip-deg") && err.contains("give a positive amount"),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
