//! The README's examples that read a file run as written, from the top of
//! a clone: each line is taken from README.md itself (so an example that
//! changes is run as it then reads) and run by `sh` in a fresh folder that
//! holds the clone's `testdata/` and `sim/recordings/` under the same
//! names, with `hedgehog` on the PATH; what they write stays in that
//! folder.
//!
//! Run: `decode` (its output against the README's), every `import` (then
//! `check` on what they imported, as the README says of ferenc), the
//! `export` of ferenc and `cavern` on it, `reconstruct` of ferenc, `sim
//! --pty` of a survey file and of a recording (the simulator says its
//! pty, then is stopped), and
//! `log --sim` of a survey file (until shots are in the log, then stopped
//! with SIGTERM, as Ctrl-C stops it). Not run here: the lines that need a
//! DistoX, a window or a logged trip of your own (the README says so
//! beside them); `log --sim` to the end of ferenc and Demo.txt is
//! `tests/scan_e2e.rs` and `tests/legs_e2e.rs`.

#![cfg(target_os = "linux")]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use hedgehog::store::Store;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The lines of the README's `sh` blocks, a `$ ` prompt taken off, with
/// their line numbers.
fn readme_lines() -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut out = Vec::new();
    let mut in_sh = false;
    for (i, line) in text.lines().enumerate() {
        if line.starts_with("```") {
            in_sh = !in_sh && line.trim() == "```sh";
            continue;
        }
        if in_sh {
            out.push((i + 1, line.strip_prefix("$ ").unwrap_or(line).to_string()));
        }
    }
    out
}

/// The README's lines that start with `prefix`; at least one (an example
/// this test runs must not vanish unnoticed).
fn examples(prefix: &str) -> Vec<(usize, String)> {
    let found: Vec<_> = readme_lines()
        .into_iter()
        .filter(|(_, l)| l.starts_with(prefix))
        .collect();
    assert!(
        !found.is_empty(),
        "README.md has no example starting with {prefix:?}"
    );
    found
}

/// The one README line that starts with `prefix`.
fn example(prefix: &str) -> (usize, String) {
    let mut found = examples(prefix);
    assert_eq!(
        found.len(),
        1,
        "README.md examples starting with {prefix:?}"
    );
    found.remove(0)
}

/// A folder laid out as the top of a clone for the examples: `testdata/`
/// and `sim/recordings/` (links to the clone's), `bin/hedgehog`.
fn clone_like(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-readme-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("bin")).unwrap();
    std::fs::create_dir_all(dir.join("sim")).unwrap();
    std::os::unix::fs::symlink(root().join("testdata"), dir.join("testdata")).unwrap();
    std::os::unix::fs::symlink(root().join("sim/recordings"), dir.join("sim/recordings")).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_hedgehog"), dir.join("bin/hedgehog")).unwrap();
    dir
}

fn sh(dir: &Path, line: &str) -> Command {
    let mut c = Command::new("sh");
    c.arg("-c").arg(line).current_dir(dir).env(
        "PATH",
        format!(
            "{}:{}",
            dir.join("bin").display(),
            std::env::var("PATH").unwrap_or_default()
        ),
    );
    c
}

/// Runs a README line to its end.
fn run(dir: &Path, (n, line): &(usize, String)) -> Output {
    let out = sh(dir, line).output().unwrap();
    eprintln!(
        "README.md:{n}: {line}\n  exit {:?}\n{}{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn ok(dir: &Path, example: &(usize, String)) -> String {
    let out = run(dir, example);
    assert!(
        out.status.success(),
        "README.md:{} failed: {}\n{}",
        example.0,
        example.1,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The paths under `testdata/` or `sim/recordings/` a line names.
fn files_named(line: &str) -> Vec<String> {
    line.split_whitespace()
        .filter(|w| w.starts_with("testdata/") || w.starts_with("sim/recordings/"))
        .map(str::to_string)
        .collect()
}

#[test]
fn every_file_the_readme_names_is_in_the_repository() {
    let mut named = 0;
    for (n, line) in readme_lines() {
        for f in files_named(&line) {
            assert!(
                root().join(&f).is_file(),
                "README.md:{n} names {f}, which is not in the repository"
            );
            named += 1;
        }
    }
    // The sim and log examples (five), the imports (three).
    assert!(named >= 8, "only {named} files named");
}

#[test]
fn decode_prints_what_the_readme_shows() {
    let dir = clone_like("decode");
    let (n, line) = example("printf ");
    let out = run(&dir, &(n, line.clone()));
    assert_eq!(out.status.code(), Some(1), "one line of two fails");
    let got: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect();
    // The README's output: the lines after the command, up to the block's
    // end; `...` stands for fields left out.
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let shown: Vec<&str> = text
        .lines()
        .skip(n)
        .take_while(|l| !l.starts_with("```"))
        .collect();
    assert_eq!(got.len(), shown.len(), "{got:?}");
    for (g, s) in got.iter().zip(&shown) {
        let first = s.split("...").next().unwrap();
        assert!(
            g.starts_with(first),
            "README.md shows {s}\nbut decode printed {g}"
        );
        let mut at = 0;
        for part in s.split("...") {
            let Some(i) = g[at..].find(part) else {
                panic!("README.md shows {s}\nbut decode printed {g}");
            };
            at += i + part.len();
        }
        assert!(s.ends_with("...") || at == g.len(), "{g} goes on past {s}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_imports_check_and_export_run_as_written() {
    let dir = clone_like("import");
    // Every import example, in the README's order.
    for e in examples("hedgehog import ") {
        for f in files_named(&e.1) {
            assert!(dir.join(&f).is_file(), "{f}");
        }
        let out = ok(&dir, &e);
        assert!(out.contains("imported trip"), "{out}");
    }
    let ferenc = Store::open_read_only(&dir.join("old.sqlite")).unwrap();
    assert!(ferenc.trip_by_name("ferenc").unwrap().is_some());
    let cave = Store::open_read_only(&dir.join("cave.sqlite")).unwrap();
    assert_eq!(
        cave.trips().unwrap().len(),
        3,
        "the Polygon example's two surveys and its hedgehogs' trip"
    );

    // `check` as written, with and without `--json`, on the Polygon cave:
    // its status is 1 exactly when there is an alarm.
    let (n, check) = example("hedgehog check ");
    let plain = check.replace(" [--json]", "");
    let json = check.replace("[--json]", "--json");
    let out = run(&dir, &(n, plain.clone()));
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "README.md:{n}: {plain}"
    );
    let out_json = run(&dir, &(n, json.clone()));
    assert_eq!(out.status.code(), out_json.status.code());
    let summary = summary_of(&out_json);
    let alarms = summary_alarms(&summary);
    assert_eq!(out.status.code(), Some(i32::from(alarms > 0)), "{summary}");
    // ... and on ferenc, what the README says of it: 38 turtles, one
    // piece, no alarm.
    let on_ferenc = json.replace("cave.sqlite", "old.sqlite");
    let out = run(&dir, &(n, on_ferenc));
    assert_eq!(out.status.code(), Some(0), "no alarm on ferenc");
    let summary = summary_of(&out);
    assert_eq!(summary["turtles"], 38, "{summary}");
    assert_eq!(summary["pieces"], 1, "{summary}");
    assert_eq!(summary_alarms(&summary), 0, "{summary}");

    // The export examples, then cavern on the Survex file.
    for e in examples("hedgehog export ") {
        let out = ok(&dir, &e);
        if e.1.contains("--format pmls") && !e.1.contains("--legs measured") {
            // PMLS's rows: each adjusted leg one row, every splay.
            assert!(
                out.contains("legs adjusted") && out.contains("9381 splay(s)"),
                "{out}"
            );
        } else {
            assert!(out.contains("9494 shot(s)"), "{out}");
        }
    }
    assert!(dir.join("ferenc.svx").is_file());
    assert!(dir.join("pmls-input/main.csv").is_file());
    assert!(dir.join("pmls-input/1.csv").is_file());
    let e = example("cavern ");
    let out = match sh(&dir, &e.1).output() {
        Ok(o) if o.status.code() != Some(127) => o,
        _ => panic!("cavern is not installed: `.ci/run` installs it (apt-get install survex)"),
    };
    assert!(
        out.status.success(),
        "README.md:{}: {}\n{}",
        e.0,
        e.1,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("ferenc.3d").is_file(), "cavern wrote ferenc.3d");

    // The reconstruction of ferenc, as written: a model with every station
    // inside (its watertightness is tests/reconstruct_cli.rs's).
    let e = example("hedgehog reconstruct ");
    let out = ok(&dir, &e);
    assert!(out.contains("38 of 38 stations inside"), "{out}");
    let ply = std::fs::read(dir.join("ferenc.ply")).unwrap();
    assert!(ply.starts_with(b"ply"), "a PLY file");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The summary object of `hedgehog check --json`'s output.
fn summary_of(out: &Output) -> serde_json::Value {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|v| v.get("turtles").is_some())
        .unwrap_or_else(|| {
            panic!(
                "no summary in check --json:\n{}",
                String::from_utf8_lossy(&out.stdout)
            )
        })
}

fn summary_alarms(summary: &serde_json::Value) -> u64 {
    ["isolated", "split", "untied"]
        .iter()
        .map(|k| summary["counts"][k].as_u64().unwrap_or(0))
        .sum()
}

/// A README line started as written, its stdout read line by line.
struct Running {
    child: Child,
    lines: std::sync::mpsc::Receiver<String>,
}

fn start(dir: &Path, (n, line): &(usize, String)) -> Running {
    eprintln!("README.md:{n}: {line}");
    let mut child = sh(dir, &format!("exec {line}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let (tx, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    Running { child, lines }
}

impl Running {
    /// Stops it as Ctrl-C would and waits for its end.
    fn stop(mut self) -> std::process::ExitStatus {
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(self.child.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        )
        .unwrap();
        let end = Instant::now() + Duration::from_secs(30);
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                panic!("it did not stop within 30 s of SIGTERM");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

#[test]
fn the_simulator_plays_the_survey_files_and_recordings_as_written() {
    let dir = clone_like("sim");
    let mut lines = examples("hedgehog sim --pty --survey ");
    lines.extend(examples("hedgehog sim --pty --recording "));
    assert!(lines.len() >= 3, "{lines:?}");
    for e in lines {
        let mut r = start(&dir, &e);
        // The first line is the pty to connect to, once the file is read.
        let first = r.lines.recv_timeout(Duration::from_secs(60));
        let status = r.child.try_wait().unwrap();
        let Ok(pty) = first else {
            panic!("README.md:{}: {} printed no pty ({status:?})", e.0, e.1);
        };
        assert!(
            pty.starts_with("/dev/pts/") && Path::new(&pty).exists(),
            "README.md:{}: first line {pty:?}",
            e.0
        );
        assert!(status.is_none(), "README.md:{}: it ended at once", e.0);
        // Stopped as Ctrl-C would stop it (it plays on until then).
        r.stop();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_logger_logs_the_survey_files_as_written() {
    let dir = clone_like("log");
    for e in examples("hedgehog log --sim testdata/") {
        let db =
            e.1.split_whitespace()
                .skip_while(|w| *w != "--db")
                .nth(1)
                .map(|d| dir.join(d))
                .unwrap_or_else(|| panic!("README.md:{} names no --db", e.0));
        let r = start(&dir, &e);
        // Shots come in: the file was read, played and logged.
        let end = Instant::now() + Duration::from_secs(120);
        let mut last = 0;
        while last < 10 {
            last = Store::open_read_only(&db)
                .ok()
                .and_then(|s| s.all_shots().ok())
                .map_or(0, |v| v.len());
            assert!(
                Instant::now() < end,
                "README.md:{}: {} shots in {} after 120 s",
                e.0,
                last,
                db.display()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        let status = r.stop();
        assert!(
            status.success(),
            "README.md:{}: stopped by SIGTERM with {status:?}",
            e.0
        );
        let s = Store::open_read_only(&db).unwrap();
        assert!(s.all_shots().unwrap().len() >= last);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
