//! `hedgehog calibrate` end to end, as a caver runs it, against `hedgehog
//! sim --calibration` in another process: collect the 56 readings over the
//! wire into a station log, compute (PocketTopo's figure on these
//! readings, which are `testdata/calibration/set1.csv`: delta 0.603272 in
//! 43 rounds, see `testdata/SOURCES.md`), write the block, and read it
//! back from the simulator's memory with a separate command.
#![cfg(target_os = "linux")]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use serde_json::Value;

fn hedgehog() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
}

struct Kill(std::process::Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `hedgehog sim --calibration` with `extra` arguments; where to
/// connect, and the guard that stops it.
fn sim(extra: &[&str]) -> (String, Kill) {
    let mut child = hedgehog()
        .args(["sim", "--calibration", "--interval", "0.02"])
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

fn run(args: &[&str]) -> Output {
    hedgehog().args(args).output().unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "hedgehog {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn json(args: &[&str]) -> Value {
    serde_json::from_str(ok(args).trim()).unwrap()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hedgehog-calibrate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn set1() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/testdata/calibration/set1.csv").to_string()
}

/// Collect, compute, write and read back on one simulated device; `device`
/// is the connection arguments. Returns the block read back.
fn round(device: &[&str], db: &Path, nonlinear: bool) -> String {
    let db = db.to_str().unwrap();
    let collected = ok(&[&["calibrate", "collect", "--db", db], device].concat());
    assert!(
        collected.contains("session 1: 56 readings stored"),
        "{collected}"
    );
    assert!(collected.contains("calibration mode off"), "{collected}");

    // The readings that crossed the wire are the file's: the same figures.
    let linear = json(&["calibrate", "compute", "--db", db, "--json"]);
    let delta = linear["delta"].as_f64().unwrap();
    assert!((delta - 0.603272).abs() < 1e-5, "delta {delta}");
    assert_eq!(linear["iterations"], 43);
    assert_eq!(linear["shots"].as_array().unwrap().len(), 56);
    assert_eq!(linear["groups"].as_array().unwrap().len(), 14);
    assert_eq!(linear["verdict"], "usable");
    let from_file = json(&["calibrate", "compute", "--csv", &set1(), "--json"]);
    assert_eq!(linear["block"], from_file["block"]);

    let mut compute = vec!["calibrate", "compute", "--db", db, "--json"];
    let mut write = [&["calibrate", "write", "--db", db], device].concat();
    if nonlinear {
        compute.push("--nonlinear");
        write.push("--nonlinear");
    }
    let chosen = json(&compute);
    let written = ok(&write);
    assert!(written.contains("read back"), "{written}");
    assert!(written.contains("the same"), "{written}");

    // A separate command, a separate connection: the simulator's memory.
    let read = json(&[&["calibrate", "read", "--json"], device].concat());
    assert_eq!(read["block"], chosen["block"]);
    read["block"].as_str().unwrap().to_string()
}

#[test]
fn x310_collects_computes_writes_and_reads_back_the_block() {
    let (path, _sim) = sim(&["--model", "x310"]);
    assert!(path.starts_with("/dev/pts/"), "{path}");
    let d = dir("x310");
    let block = round(&["--device", &path], &d.join("log.sqlite"), true);
    // 52 bytes: the non-linear part and its 0xFF pad.
    assert_eq!(block.len(), 104);
    assert!(block.ends_with("ff"), "{block}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn check_reports_an_uncalibrated_device_and_passes_a_calibrated_one() {
    let (path, _sim) = sim(&["--model", "x310"]);
    let device = ["--device", path.as_str()];
    let d = dir("check");
    let db = d.join("log.sqlite");
    let db = db.to_str().unwrap();
    ok(&[&["calibrate", "collect", "--db", db], &device[..]].concat());
    // The simulator starts with the identity block: a deliberately bad
    // calibration for these readings.
    let out = run(&[&["calibrate", "check", "--db", db, "--json"], &device[..]].concat());
    assert_eq!(out.status.code(), Some(1), "a poor check exits 1");
    let bad: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(bad["verdict"], "poor");
    assert!(
        bad["summary"]
            .as_str()
            .unwrap()
            .contains("recalibrate before surveying")
    );
    ok(&[&["calibrate", "write", "--db", db], &device[..]].concat());
    let good = json(&[&["calibrate", "check", "--db", db, "--json"], &device[..]].concat());
    // What the device now holds fits the session as well as the fit did
    // (PocketTopo's 0.603272), to the block's resolution.
    let delta = good["delta"].as_f64().unwrap();
    assert!((delta - 0.603272).abs() < 1e-3, "delta {delta}");
    assert_eq!(good["verdict"], "usable");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a3_takes_the_linear_block_only() {
    let (path, _sim) = sim(&["--model", "a3"]);
    let d = dir("a3");
    let db = d.join("log.sqlite");
    let device = ["--device", path.as_str(), "--model", "a3"];
    let block = round(&device, &db, false);
    assert_eq!(block.len(), 96, "48 bytes on an A3");
    // A non-linear block is refused before anything is written.
    let db = db.to_str().unwrap();
    let out = run(&[
        &["calibrate", "write", "--db", db, "--nonlinear"],
        &device[..],
    ]
    .concat());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("only the linear coefficients"), "{err}");
    let read = json(&[&["calibrate", "read", "--json"], &device[..]].concat());
    assert_eq!(read["block"].as_str().unwrap(), block);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn distox_ble_writes_through_its_block_command() {
    // A free port: bind, note, let go.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let (said, _sim) = sim(&["--model", "xble", "--listen", &addr]);
    assert_eq!(said, addr);
    let d = dir("xble");
    let block = round(
        &["--tcp", &addr, "--model", "xble"],
        &d.join("log.sqlite"),
        true,
    );
    assert_eq!(block.len(), 104);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_poor_calibration_is_refused_and_the_device_left_alone() {
    let (path, _sim) = sim(&["--model", "x310"]);
    let device = ["--device", path.as_str()];
    let before = json(&[&["calibrate", "read", "--json"], &device[..]].concat());
    let out = run(&[
        &["calibrate", "write", "--csv", &set1(), "--max-delta", "0.5"],
        &device[..],
    ]
    .concat());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not written"), "{err}");
    assert!(err.contains("--force"), "{err}");
    let after = json(&[&["calibrate", "read", "--json"], &device[..]].concat());
    assert_eq!(before["block"], after["block"]);
    // With --force it goes.
    ok(&[
        &[
            "calibrate",
            "write",
            "--csv",
            &set1(),
            "--max-delta",
            "0.5",
            "--force",
        ],
        &device[..],
    ]
    .concat());
    let forced = json(&[&["calibrate", "read", "--json"], &device[..]].concat());
    assert_ne!(before["block"], forced["block"]);
}

#[test]
fn bad_readings_are_clear_errors() {
    let d = dir("bad");
    let text = std::fs::read_to_string(set1()).unwrap();
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    let cases: [(&str, String, &str); 3] = [
        (
            "letters.csv",
            format!("{}\n1,2,x,4,5,6\n", lines[..4].join("\n")),
            "line 5: field 3 (gz)",
        ),
        (
            "short.csv",
            lines[..18].join("\n"),
            "the last group (from reading 17) has 2",
        ),
        (
            "few.csv",
            lines[..8].join("\n"),
            "8 calibration readings; a calibration needs at least 16",
        ),
    ];
    for (name, body, says) in cases {
        let p = d.join(name);
        std::fs::write(&p, body).unwrap();
        let out = run(&["calibrate", "compute", "--csv", p.to_str().unwrap()]);
        assert!(!out.status.success(), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{name}: {err}");
    }
    let out = run(&[
        "calibrate",
        "compute",
        "--db",
        d.join("none.sqlite").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_device_that_never_answers_is_a_clear_error() {
    // Something listens and accepts, and says nothing.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        let held: Vec<_> = listener.incoming().take(1).collect();
        std::thread::sleep(std::time::Duration::from_secs(60));
        drop(held);
    });
    let started = std::time::Instant::now();
    let out = run(&["calibrate", "read", "--tcp", &addr]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&addr), "{err}");
    assert!(err.contains("no reply") || err.contains("waited"), "{err}");
    assert!(started.elapsed() < std::time::Duration::from_secs(30));
}

#[test]
fn a_shot_taken_beside_steel_is_named() {
    let (path, _sim) = sim(&["--model", "x310", "--magnet", "20"]);
    let d = dir("magnet");
    let db = d.join("log.sqlite");
    let db = db.to_str().unwrap();
    ok(&["calibrate", "collect", "--db", db, "--device", &path]);
    let c = json(&["calibrate", "compute", "--db", db, "--json"]);
    assert_eq!(c["verdict"], "poor", "{c}");
    let reasons = c["reasons"].to_string();
    assert!(reasons.contains("shots 17–20 disagree"), "{reasons}");
    assert!(reasons.contains("shot 20 most"), "{reasons}");
    // Shot 20 is the one most off; every other group agrees within 2°.
    let shots = c["shots"].as_array().unwrap();
    let worst = shots
        .iter()
        .max_by(|a, b| {
            a["error_degrees"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["error_degrees"].as_f64().unwrap())
        })
        .unwrap();
    assert_eq!(worst["shot"], 20);
    for g in c["groups"].as_array().unwrap() {
        if g["first_shot"] != 17 {
            assert!(g["spread_degrees"].as_f64().unwrap() < 2.0, "{g}");
        }
    }
    // And it is not written unless forced, even with a delta limit it
    // passes: the group is the flaw.
    let out = run(&[
        "calibrate",
        "write",
        "--db",
        db,
        "--device",
        &path,
        "--max-delta",
        "5",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not written: shots 17–20 disagree"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
