//! What `hedgehog log` does when the station log gives trouble: another
//! program holding it for longer than SQLite waits (logging goes on
//! afterwards, nothing lost or doubled), and a failure no retry mends (it
//! says so at once and exits non-zero, keeping what was stored). The real
//! binary, the real simulator on a pseudo-terminal, the real SQLite file.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use distox_sim::dxlog::Recording;
use distox_sim::record::shot_packets;
use hedgehog::store::Store;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-trouble-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

/// `hedgehog log` on the bundled scan recording; its output lines come
/// through the channel as they are printed.
fn log(db: &Path) -> (Child, mpsc::Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--sim",
            "synthetic-scan",
            "--speed",
            "60",
            "--quiet",
            "--db",
        ])
        .arg(db)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hedgehog log");
    let (tx, rx) = mpsc::channel();
    for pipe in [
        Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
        Box::new(child.stderr.take().unwrap()),
    ] {
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
    }
    (child, rx)
}

fn raws(db: &Path) -> Vec<Vec<u8>> {
    Store::open_read_only(db)
        .and_then(|s| s.all_shots())
        .map(|v| v.into_iter().map(|r| r.raw).collect())
        .unwrap_or_default()
}

/// Waits until the log holds `n` shots or has gained none for `stalled`.
fn wait_for(db: &Path, n: usize, stalled: Duration) -> Vec<Vec<u8>> {
    let (mut seen, mut moved) = (0, Instant::now());
    loop {
        let r = raws(db);
        if r.len() > seen {
            (seen, moved) = (r.len(), Instant::now());
        }
        if r.len() >= n || moved.elapsed() > stalled {
            return r;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn recording_raws() -> Vec<Vec<u8>> {
    let rec = Recording::read(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sim/recordings/synthetic-scan-x310.dxlog"
    )))
    .unwrap();
    shot_packets(&rec)
}

/// Waits for the child to end by itself, collecting its lines.
fn wait_exit(child: &mut Child, rx: &mpsc::Receiver<String>, within: Duration) -> (i32, String) {
    let end = Instant::now() + within;
    let mut text = String::new();
    loop {
        while let Ok(l) = rx.try_recv() {
            text.push_str(&l);
            text.push('\n');
        }
        if let Some(st) = child.try_wait().unwrap() {
            std::thread::sleep(Duration::from_millis(100));
            text.extend(rx.try_iter().map(|l| l + "\n"));
            return (st.code().unwrap_or(-1), text);
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("hedgehog log did not stop by itself:\n{text}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn logging_goes_on_after_another_program_held_the_log_for_8_s_with_nothing_lost_or_doubled() {
    let want = recording_raws();
    let db = temp_db("held");
    let (mut child, rx) = log(&db);
    let before = wait_for(&db, 40, Duration::from_secs(60));
    assert!(before.len() >= 40, "logging started: {}", before.len());
    // Another program takes the write lock and keeps it 8 s: longer than
    // the 5 s SQLite waits, so the daemon's store calls fail as busy.
    let other = rusqlite::Connection::open(&db).unwrap();
    other.execute_batch("BEGIN IMMEDIATE").unwrap();
    let held = Instant::now();
    let during = raws(&db).len();
    std::thread::sleep(Duration::from_secs(8));
    assert_eq!(
        raws(&db).len(),
        during,
        "nothing stored while the lock is held"
    );
    other.execute_batch("COMMIT").unwrap();
    drop(other);
    let _ = held;
    let got = wait_for(&db, want.len(), Duration::from_secs(30));
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let (code, text) = wait_exit(&mut child, &rx, Duration::from_secs(30));
    assert_eq!(code, 0, "{text}");
    // Whether the daemon said "station log busy" depends on which write
    // met the lock first (a shot says so; a leg decision waits it out on
    // the store thread); what must hold is that nothing is lost.
    assert_eq!(got.len(), want.len(), "every shot stored once:\n{text}");
    assert_eq!(got, want, "the recording's shots, in order, none twice");
    assert!(
        text.contains(&format!("{} shots stored", want.len())),
        "{text}"
    );
}

#[test]
fn a_log_that_fails_for_good_is_said_at_once_and_log_exits_non_zero() {
    let db = temp_db("fails");
    let (mut child, rx) = log(&db);
    assert!(wait_for(&db, 20, Duration::from_secs(60)).len() >= 20);
    // A failure no retry mends (as a full disk or a removed stick would
    // be): another program makes every new shot's insert fail.
    let other = rusqlite::Connection::open(&db).unwrap();
    other
        .execute_batch(
            "CREATE TRIGGER refuse BEFORE INSERT ON shots
             BEGIN SELECT RAISE(ABORT, 'refused by another program'); END;",
        )
        .unwrap();
    let (code, text) = wait_exit(&mut child, &rx, Duration::from_secs(60));
    assert_eq!(code, 2, "{text}");
    assert!(
        text.contains("not logging:") && text.contains("refused by another program"),
        "{text}"
    );
    let stored = raws(&db).len();
    assert!(stored >= 20);
    assert!(
        text.contains(&format!("{stored} shots stored")),
        "the closing line counts what was stored: {stored}\n{text}"
    );
}
