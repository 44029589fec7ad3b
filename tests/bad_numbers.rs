//! Numbers from the command line and from files that used to panic (a
//! `Duration` overflow, a station counter at u64::MAX, a read error taken
//! for a bad line forever): each is now a clear error, or is handled.
#![cfg(target_os = "linux")]

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-numbers-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `hedgehog` with `args`, killed after 30 s (a run that does not end
/// on bad input is a failure too).
fn hedgehog(args: &[&str], stdin: Stdio) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .stdin(stdin)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(30);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > end {
            let _ = child.kill();
            panic!("hedgehog {args:?} did not end");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn refused(args: &[&str], want: &str) {
    let out = hedgehog(args, Stdio::null());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(err.contains(want), "{args:?}: wanted {want:?} in {err}");
}

#[test]
fn out_of_range_durations_on_the_command_line_are_errors_not_panics() {
    refused(
        &["sim", "--pty", "--synthetic", "good", "--interval", "1e20"],
        "--interval 100000000000000000000: give the time between shots",
    );
    refused(
        &["sim", "--pty", "--synthetic", "good", "--speed", "1e-300"],
        "speed must be a number from 0.001 to 1000000",
    );
    refused(
        &["sim", "--pty", "--synthetic", "good", "--speed", "inf"],
        "speed must be a number",
    );
    refused(
        &["devices", "--scan", "1e20"],
        "give how long to look for BLE devices",
    );
    let db = temp("speed").join("log.sqlite");
    refused(
        &[
            "log",
            "--sim",
            "synthetic-good",
            "--speed",
            "1e-300",
            "--db",
            db.to_str().unwrap(),
        ],
        "speed must be a number from 0.001",
    );
}

#[test]
fn a_recording_time_too_far_on_is_an_error_naming_the_line() {
    let dir = temp("dxlog");
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sim/recordings/calibration-x310.dxlog"
    ))
    .unwrap();
    // The first record's time becomes 1e20 s.
    let mut lines: Vec<String> = src.lines().map(String::from).collect();
    let k = lines.iter().position(|l| l.contains(" D ")).unwrap();
    let rest = lines[k]
        .split_once(char::is_whitespace)
        .unwrap()
        .1
        .to_string();
    lines[k] = format!("1e20 {rest}");
    let p = dir.join("far.dxlog");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    refused(
        &["sim", "--pty", "--recording", p.to_str().unwrap()],
        &format!("far.dxlog:{}: time \"1e20\" is more than a year", k + 1),
    );
}

#[test]
fn decode_of_a_directory_stops_with_the_read_error() {
    let dir = temp("decode");
    let f = std::fs::File::open(&dir).unwrap();
    let out = hedgehog(&["decode", "--model", "x310"], Stdio::from(f));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("decoding standard input"), "{err}");
    assert!(
        out.stdout.len() < 1000,
        "no endless stream of bad lines: {} bytes",
        out.stdout.len()
    );
}
