//! `hedgehog reconstruct` on the terminal, as a caver runs it: on a
//! terminal it draws a progress bar while it works and prints each stage's
//! time and memory as it ends; Ctrl-C (SIGINT, sent to the real process)
//! stops it cleanly: "stopped during …: nothing written", exit code 130,
//! and no file, whole or half, left in the output's folder.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

fn hedgehog() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
}

/// A folder with a station log of ferenc imported.
fn ferenc_log(name: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!(
        "hedgehog-reconstruct-stop-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("log.sqlite");
    let main = Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/pmls-ferenc/main.csv");
    let out = hedgehog()
        .args(["import", "--db"])
        .arg(&db)
        .args(["--format", "pmls"])
        .arg(&main)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (dir, db)
}

/// The files in `dir` other than the station log's.
fn others(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with("log.sqlite"))
        .collect()
}

#[test]
fn ctrl_c_stops_the_reconstruction_with_nothing_written() {
    let (dir, db) = ferenc_log("sigint");
    let model = dir.join("ferenc.ply");
    // 12 cm then 10 cm: tens of seconds, far longer than the test waits
    // after the first stage.
    let mut child = hedgehog()
        .args(["reconstruct", "--db"])
        .arg(&db)
        .args(["--voxel", "0.12,0.1", "--out"])
        .arg(&model)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    // Wait for the first stage to end (its time and memory on a line).
    let mut seen: Vec<String> = Vec::new();
    let end = Instant::now() + Duration::from_secs(120);
    while !seen.iter().any(|l| l.starts_with("voxelising (pass 1): ")) {
        let left = end.saturating_duration_since(Instant::now());
        assert!(
            !left.is_zero(),
            "no stage ended in 120 s; stderr so far: {seen:#?}"
        );
        match rx.recv_timeout(left.min(Duration::from_millis(200))) {
            Ok(l) => seen.push(l),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                assert!(
                    child.try_wait().unwrap().is_none(),
                    "it ended before a stage did; stderr: {seen:#?}"
                );
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                panic!("stderr closed before a stage ended: {seen:#?}")
            }
        }
    }
    let line = seen.last().unwrap();
    assert!(
        line.contains(" s, ") && line.contains(" MiB built, peak ") && line.ends_with(" MiB"),
        "the stage's time and memory: {line}"
    );
    assert!(
        child.try_wait().unwrap().is_none(),
        "still working when Ctrl-C comes"
    );
    kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
    let end = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < end,
            "still running 60 s after SIGINT; stderr: {seen:#?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    reader.join().unwrap();
    seen.extend(rx.try_iter());
    assert_eq!(status.code(), Some(130), "stderr: {seen:#?}");
    let last = seen.last().unwrap();
    assert!(
        last.starts_with("stopped during ") && last.ends_with(": nothing written"),
        "{seen:#?}"
    );
    assert!(!model.exists(), "no model written");
    assert_eq!(others(&dir), Vec::<String>::new(), "no temporary file left");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn on_a_terminal_it_draws_a_progress_bar_and_each_stage_s_time_and_memory() {
    let (dir, db) = ferenc_log("bar");
    let model = dir.join("ferenc.obj");
    // A pseudo-terminal for its stderr (util-linux's `script`, which every
    // Debian has: bsdutils is essential).
    let cmd = format!(
        "{} reconstruct --db {} --voxel 0.3,0.25 --out {}",
        env!("CARGO_BIN_EXE_hedgehog"),
        db.display(),
        model.display()
    );
    let out = Command::new("script")
        .args(["-q", "-e", "-c", &cmd, "/dev/null"])
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("`script` could not be run ({e}): apt-get install bsdutils"));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    // The bar, drawn over itself: a cleared line, then "[###---] stage …".
    let bars: Vec<&str> = text
        .split("\r\x1b[2K")
        .filter(|s| s.starts_with('['))
        .collect();
    assert!(!bars.is_empty(), "no progress bar drawn:\n{text:?}");
    for b in &bars {
        let inside = &b[1..b.find(']').unwrap()];
        assert_eq!(inside.chars().count(), 30, "{b:?}");
        assert!(inside.chars().all(|c| c == '#' || c == '-'), "{b:?}");
        assert!(b.contains("] stage "), "{b:?}");
    }
    // Every stage's line, with its time and memory, then the summary.
    for stage in [
        "voxelising (pass 1): ",
        "meshing (pass 1): ",
        "constraining (pass 1): ",
        "voxelising (pass 2): ",
        "meshing (pass 2): ",
        "constraining (pass 2): ",
        "deforming (pass 2, solve 1): ",
        "untangling (pass 2): ",
    ] {
        let line = text
            .lines()
            .map(|l| l.rsplit("\r\x1b[2K").next().unwrap_or(l))
            .find(|l| l.starts_with(stage))
            .unwrap_or_else(|| panic!("no line for {stage}:\n{text}"));
        assert!(line.contains(" MiB built, peak "), "{line}");
    }
    assert!(text.contains("38 of 38 stations inside"), "{text}");
    assert!(model.is_file());
    let _ = std::fs::remove_dir_all(&dir);
}
