//! The simulated surveyor says what a caver says at the station (*Stand
//! at…* where a side passage starts or a dead end is walked back from, the
//! next station's name before each leg), through the edits the live view's
//! station bar makes, so the bundled synthetic demos log as the survey
//! was shot: `hedgehog log --sim synthetic-bad` (the session `hedgehog
//! live --sim` runs too) ends with the isolated alarm at the crawl station
//! and a hole, `synthetic-good` with no alarm, and every leg of the cave is
//! a leg between the stations the survey book names.
#![cfg(target_os = "linux")]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use distox_sim::scenario::ScenarioShot;
use distox_sim::surveyor::{SplaysAfterLeg, StationAction, StationSay, station_actions};
use distox_sim::synthetic::{CaveSpec, Quality};

mod log_support;
use log_support::progress;

fn leg(from: &str, to: &str) -> ScenarioShot {
    ScenarioShot {
        to: Some(to.to_string()),
        ..ScenarioShot::splay(from, 5.0, 10.0, 0.0)
    }
}

fn say(before_shot: usize, s: StationSay) -> StationAction {
    StationAction {
        before_shot,
        say: s,
    }
}

#[test]
fn the_surveyor_names_each_new_station_and_says_where_a_side_passage_starts() {
    use StationSay::{NextStation, StandAt};
    // A0 → A1 (pressed twice), A0's splay; A1 → A2, A1 → B1 (a side
    // passage from A1), A1's splay; A2's splay after walking back to it.
    let shots = vec![
        leg("A0", "A1"),
        leg("A0", "A1"),
        ScenarioShot::splay("A0", 2.0, 0.0, 0.0),
        leg("A1", "A2"),
        leg("A1", "B1"),
        ScenarioShot::splay("A1", 2.0, 0.0, 0.0),
        ScenarioShot::splay("A2", 2.0, 0.0, 0.0),
        // Back along the leg just shot (B1 → A1 after A1 → B1 would be
        // one; this is A2 → A1 after standing at A2): a new leg? No: A1 is
        // known, so no name; A2 is where the logger starts it.
        leg("A2", "A1"),
    ];
    let got = station_actions(&shots, SplaysAfterLeg::OfFrom);
    assert_eq!(
        got,
        vec![
            say(0, StandAt("A0".into())),
            say(0, NextStation("A1".into())),
            // The leg A0 → A1 leads to A1: no word needed there.
            say(3, NextStation("A2".into())),
            say(4, StandAt("A1".into())),
            say(4, NextStation("B1".into())),
            say(6, StandAt("A2".into())),
        ]
    );
    // Hedgehog after the leg: the splays after A1 → B1 are B1's, so A1's
    // splay is said to be shot from A1.
    let got = station_actions(&shots[..6], SplaysAfterLeg::OfTo);
    assert_eq!(
        got,
        vec![
            say(0, StandAt("A0".into())),
            say(0, NextStation("A1".into())),
            say(2, StandAt("A0".into())),
            say(3, StandAt("A1".into())),
            say(3, NextStation("A2".into())),
            say(4, StandAt("A1".into())),
            say(4, NextStation("B1".into())),
            say(5, StandAt("A1".into())),
        ]
    );
}

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-surveyor-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

/// Logs the bundled synthetic survey of `quality` with its simulated
/// surveyor, as the README's demo does; returns the log.
fn log_demo(quality: Quality) -> (PathBuf, distox_sim::synthetic::SyntheticCave) {
    let name = match quality {
        Quality::Good => "synthetic-good",
        _ => "synthetic-bad",
    };
    // What `--sim synthetic-bad` plays: the default cave of seed 1.
    let cave = CaveSpec {
        seed: 1,
        quality,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let n = distox_sim::surveyor::scan_sessions(&cave.shots).len();
    let db = temp_db(name);
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log", "--sim", name, "--speed", "300", "--trip", "demo", "--quiet", "--db",
        ])
        .arg(&db)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(240);
    loop {
        let (got, decided) = progress(&db);
        if got == n && decided {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("hedgehog log ended early ({status}) at {got} of {n} shots");
        }
        assert!(
            Instant::now() < end,
            "{name}: {got} of {n} shots logged within 240 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (db, cave)
}

fn findings(db: &Path) -> Vec<serde_json::Value> {
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["check", "--json", "--db"])
        .arg(db)
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v.get("kind").is_some())
        .collect()
}

/// Every leg of the cave is a leg of the log between the same names.
fn legs_as_in_the_book(db: &Path, cave: &distox_sim::synthetic::SyntheticCave) {
    let c = rusqlite::Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
        .unwrap();
    let mut st = c
        .prepare(
            "SELECT DISTINCT f.name, t.name FROM shots s JOIN stations f ON f.id = s.from_station
             JOIN stations t ON t.id = s.to_station",
        )
        .unwrap();
    let logged: BTreeSet<(String, String)> = st
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    let unordered = |a: &str, b: &str| {
        logged.contains(&(a.to_string(), b.to_string()))
            || logged.contains(&(b.to_string(), a.to_string()))
    };
    for (from, to) in &cave.legs {
        assert!(
            unordered(from, to),
            "leg {from} → {to} not logged: {logged:?}"
        );
    }
    let unplaced: i64 = c
        .query_row(
            "SELECT count(*) FROM shots WHERE from_station IS NULL",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(unplaced, 0, "shots with no station");
}

#[test]
fn the_bad_demo_ends_with_its_crawl_isolated_and_a_hole() {
    let (db, cave) = log_demo(Quality::Bad);
    legs_as_in_the_book(&db, &cave);
    let f = findings(&db);
    let crawl = cave.short_station.clone().unwrap();
    let isolated: Vec<&serde_json::Value> = f.iter().filter(|v| v["kind"] == "isolated").collect();
    assert_eq!(isolated.len(), 1, "{f:?}");
    assert_eq!(isolated[0]["stations"][0], crawl.as_str(), "{f:?}");
    assert!(
        !f.iter()
            .any(|v| v["kind"] == "split" || v["kind"] == "untied"),
        "{f:?}"
    );
    assert!(f.iter().any(|v| v["kind"] == "hole"), "no hole: {f:?}");
}

#[test]
fn the_good_demo_ends_with_no_alarm() {
    let (db, cave) = log_demo(Quality::Good);
    legs_as_in_the_book(&db, &cave);
    let f = findings(&db);
    let alarms: Vec<&serde_json::Value> = f
        .iter()
        .filter(|v| matches!(v["kind"].as_str(), Some("isolated" | "split" | "untied")))
        .collect();
    assert!(alarms.is_empty(), "{alarms:?}");
}

/// `hedgehog sim` over a wire says the same words as `surveyor: …` lines,
/// and with `--say-into` applies them to the log a `hedgehog log` in
/// another process writes: the side passage starts where the book says.
#[test]
fn hedgehog_sim_says_its_words_into_the_log_of_another_process() {
    let db = temp_db("say-into");
    let mut sim = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "sim",
            "--pty",
            "--synthetic",
            "bad",
            "--speed",
            "300",
            "--trip",
            "demo",
        ])
        .arg("--say-into")
        .arg(&db)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(sim.stdout.take().unwrap()));
    let path = lines.next().unwrap().unwrap();
    let said = std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<String>>());
    let cave = CaveSpec {
        seed: 1,
        quality: Quality::Bad,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let n = distox_sim::surveyor::scan_sessions(&cave.shots).len();
    let mut log = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log", "--device", &path, "--trip", "demo", "--start", "A0", "--quiet", "--db",
        ])
        .arg(&db)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(240);
    loop {
        let (got, decided) = progress(&db);
        if got == n && decided {
            break;
        }
        assert!(
            Instant::now() < end,
            "{got} of {n} shots logged within 240 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(log.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    assert!(log.wait().unwrap().success());
    let _ = sim.kill();
    let _ = sim.wait();
    let said = said.join().unwrap();
    assert!(
        said.iter().any(|l| l.starts_with("surveyor: stand at A3")),
        "{said:?}"
    );
    assert!(
        said.iter()
            .any(|l| l.starts_with("surveyor: next station B1")),
        "{said:?}"
    );
    legs_as_in_the_book(&db, &cave);
}
