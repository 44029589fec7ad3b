//! Scan runs end to end: `hedgehog scan start --drive` makes the logging
//! daemon trigger shots on the simulated X310; every shot of the run is
//! marked and none becomes a leg, though they agree like a triple shot.
//! Without a scan run the same shots make a leg.
#![cfg(target_os = "linux")]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

mod testdata_support;

use distox_sim::device::{Device, DeviceConfig};
use distox_sim::run::{Pacing, Runner};
use distox_sim::scenario::ScenarioShot;
use distox_sim::transport::PtyEndpoint;
use hedgehog::store::Store;
use testdata_support::testdata;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-scan-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn hedgehog(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap()
}

/// A flat wall: consecutive shots agree within the triple-shot tolerance.
fn wall(n: usize) -> Vec<ScenarioShot> {
    (0..n)
        .map(|i| {
            ScenarioShot::splay(
                "1",
                3.0 + (i % 3) as f64 * 0.01,
                90.0 + (i % 2) as f64 * 0.5,
                0.2,
            )
        })
        .collect()
}

/// The logging daemon as a child process, its output read as it comes.
struct Daemon {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Daemon {
    /// Waits for an output line containing `text` (at most `limit`);
    /// panics with what it printed so far.
    fn wait_for_line(&mut self, text: &str, limit: Duration) -> String {
        let end = Instant::now() + limit;
        if let Some(l) = self.seen.iter().find(|l| l.contains(text)) {
            return l.clone();
        }
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    self.seen.push(l.clone());
                    if l.contains(text) {
                        return l;
                    }
                }
                Err(_) => panic!(
                    "no line with {text:?} from the daemon within {limit:?}; it printed {:?}",
                    self.seen
                ),
            }
        }
    }

    /// Stops it (SIGTERM) and returns everything it printed.
    fn stop(mut self) -> String {
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(self.child.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        )
        .unwrap();
        self.child.wait().unwrap();
        // The reader ends at end of file.
        self.seen.extend(self.lines.iter());
        self.seen.join("\n")
    }
}

/// Waits until `done` holds of what `look` sees (at most `limit`), or
/// panics saying `what` it waited for and what it last saw.
fn wait_until<T: std::fmt::Debug>(
    what: &str,
    limit: Duration,
    mut look: impl FnMut() -> T,
    done: impl Fn(&T) -> bool,
) -> T {
    let end = Instant::now() + limit;
    loop {
        let seen = look();
        if done(&seen) {
            return seen;
        }
        assert!(
            Instant::now() < end,
            "timed out after {limit:?} waiting for {what}; last seen {seen:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn start(
    shots: Vec<ScenarioShot>,
    pacing: Pacing,
    db: &Path,
) -> (
    Daemon,
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::thread::JoinHandle<()>,
) {
    start_with(shots, pacing, db, &[])
}

/// [`start`], with more arguments for `hedgehog log`.
fn start_with(
    shots: Vec<ScenarioShot>,
    pacing: Pacing,
    db: &Path,
    args: &[&str],
) -> (
    Daemon,
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::thread::JoinHandle<()>,
) {
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(shots);
    let mut runner = Runner::new(device, Box::new(PtyEndpoint::open().unwrap()), pacing, None);
    let path = runner.describe();
    let stop = runner.stop_flag();
    let sim = std::thread::spawn(move || {
        runner.run(|_| false).unwrap();
    });
    let mut all = vec![
        "--device",
        &path,
        "--db",
        db.to_str().unwrap(),
        "--trip",
        "wall",
    ];
    all.extend_from_slice(args);
    (spawn_log(&all), stop, sim)
}

/// `hedgehog log ARGS…` as a child process, its output read as it comes.
fn spawn_log(args: &[&str]) -> Daemon {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .arg("log")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let (tx, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    Daemon {
        child,
        lines,
        seen: Vec::new(),
    }
}

fn rows(db: &Path) -> Vec<hedgehog::store::ShotRow> {
    Store::open_read_only(db)
        .and_then(|s| s.all_shots())
        .unwrap_or_default()
}

/// Waits for `n` shots in the log.
fn wait(db: &Path, n: usize) {
    wait_until(
        &format!("{n} shots in the log"),
        Duration::from_secs(60),
        || rows(db).len(),
        |&got| got >= n,
    );
}

/// A simulated X310 on a pty driven by the test on a thread of its own:
/// it takes its first shot when the host connects and then only what the
/// host triggers, or a shot of its own when the test presses (a reading
/// given by the test). It shows as it runs how many triggers it has
/// received and how many of the pressed shots it has seen acknowledged
/// (measurement and vector).
struct PressedX310 {
    path: String,
    press: std::sync::Arc<std::sync::Mutex<Vec<ScenarioShot>>>,
    triggers: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    pressed_acked: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    handle: std::thread::JoinHandle<()>,
}

impl PressedX310 {
    fn start(shots: Vec<ScenarioShot>) -> PressedX310 {
        use distox_sim::device::{DeviceEvent, encode_shot};
        use distox_sim::transport::{Endpoint, Presence};
        use distox_sim::wire::distox::HostCommand;
        use std::sync::Arc;
        use std::sync::atomic::{AtomicBool, AtomicUsize};
        let mut ep = PtyEndpoint::open().unwrap();
        let path = ep.describe();
        let press: Arc<std::sync::Mutex<Vec<ScenarioShot>>> = Arc::default();
        let triggers = Arc::new(AtomicUsize::new(0));
        let pressed_acked = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let handle = {
            let (press, triggers, pressed_acked, stop) = (
                press.clone(),
                triggers.clone(),
                pressed_acked.clone(),
                stop.clone(),
            );
            std::thread::spawn(move || {
                let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::X310));
                dev.load_shots(shots);
                let mut buf = [0u8; 4096];
                let (mut was_present, mut first_taken) = (false, false);
                // Where each pressed shot's vector packet lands in the
                // device's list of acknowledged packets.
                let mut pressed_at: Vec<usize> = Vec::new();
                let mut n_triggers = 0;
                while !stop.load(Ordering::Relaxed) {
                    let present = ep.presence().unwrap() == Presence::Connected;
                    let now = Instant::now();
                    if present && !was_present {
                        dev.connect(now);
                    } else if !present && was_present {
                        dev.disconnect();
                    }
                    was_present = present;
                    let n = ep.read(&mut buf, Duration::from_millis(5)).unwrap();
                    let now = Instant::now();
                    if n > 0 && present {
                        dev.handle_bytes(now, &buf[..n]);
                    }
                    dev.handle_timeout(now);
                    if present && !first_taken {
                        first_taken = dev.take_shot(now);
                    }
                    let asked = press.lock().unwrap().clone();
                    if present && pressed_at.len() < asked.len() {
                        let s = &asked[pressed_at.len()];
                        let (m, v) = encode_shot(distox_sim::Model::X310, s);
                        let v = v.expect("an X310 sends the vector");
                        pressed_at.push(dev.acknowledged().len() + dev.unsent() + 1);
                        dev.load_raw([vec![m.to_vec(), v.to_vec()]]);
                        dev.take_shot(now);
                    }
                    while let Some(e) = dev.poll_event() {
                        if e == DeviceEvent::Command(HostCommand::Trigger) {
                            n_triggers += 1;
                        }
                    }
                    while let Some(b) = dev.poll_transmit() {
                        ep.write_all(&b).unwrap();
                    }
                    // Triggers first: a pressed shot seen acknowledged
                    // means every trigger written before its ack is counted.
                    triggers.store(n_triggers, Ordering::SeqCst);
                    let acked = dev.acknowledged().len();
                    pressed_acked.store(
                        pressed_at.iter().filter(|&&i| i < acked).count(),
                        Ordering::SeqCst,
                    );
                }
            })
        };
        PressedX310 {
            path,
            press,
            triggers,
            pressed_acked,
            stop,
            handle,
        }
    }

    /// The device takes `s` as a shot of its own, and the test waits until
    /// the host has acknowledged it.
    fn press_and_wait_for_ack(&self, s: ScenarioShot) {
        let n = {
            let mut p = self.press.lock().unwrap();
            p.push(s);
            p.len()
        };
        wait_until(
            &format!("the ack of pressed shot {n}"),
            Duration::from_secs(60),
            || {
                (
                    self.pressed_acked.load(Ordering::SeqCst),
                    self.triggers.load(Ordering::SeqCst),
                )
            },
            |&(acked, _)| acked >= n,
        );
    }

    fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap();
    }
}

#[test]
fn driven_scan_is_marked_and_makes_no_legs() {
    let db = temp_db("driven");
    // The device takes no shot by itself but its first: only the host's
    // triggers, and the two the test presses after the run.
    let device = PressedX310::start(wall(40));
    let mut child = spawn_log(&[
        "--device",
        &device.path,
        "--db",
        db.to_str().unwrap(),
        "--trip",
        "wall",
    ]);
    // Wait for the daemon to create the trip, then open a driven scan run.
    wait_until(
        "the trip opened by the daemon",
        Duration::from_secs(20),
        || {
            Store::open_read_only(&db)
                .and_then(|s| s.trip_by_name("wall"))
                .ok()
                .flatten()
                .is_some()
        },
        |&open| open,
    );
    // The device's first shot; let it land first.
    wait(&db, 1);
    let drive = Duration::from_millis(300);
    let out = hedgehog(&[
        "scan",
        "start",
        "--drive",
        "0.3",
        "--db",
        db.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    wait(&db, 13);
    let out = hedgehog(&["scan", "stop", "--db", db.to_str().unwrap()]);
    assert!(out.status.success());
    child.wait_for_line("scan run closed", Duration::from_secs(30));
    // With the run closed, the daemon stops triggering. Had it gone on, it
    // would trigger at least once every two drive intervals (a trigger
    // waits for the last one's shot, or 2 × interval). Two drive intervals
    // after the close the device takes a shot of its own (A); the daemon
    // reads it at a moment when such a trigger was due, and a trigger
    // queued then leaves before its next ack. So once the device has seen
    // the ack of a second shot (B), pressed after A's ack, every trigger
    // due by then has reached it: at most the one the daemon sent before
    // it saw the close has come since.
    let closed = Instant::now();
    let triggers_at_close = device.triggers.load(Ordering::SeqCst);
    let stored_at_close = rows(&db).len();
    wait_until(
        "two drive intervals after the close",
        Duration::from_secs(60),
        Instant::now,
        |now| *now >= closed + 2 * drive,
    );
    device.press_and_wait_for_ack(ScenarioShot::splay("1", 2.0, 200.0, -10.0));
    device.press_and_wait_for_ack(ScenarioShot::splay("1", 4.0, 300.0, 20.0));
    let triggers = device.triggers.load(Ordering::SeqCst);
    assert!(
        triggers <= triggers_at_close + 1,
        "no more triggers after the run closed: {triggers_at_close} when it closed \
         ({stored_at_close} shots stored), then {triggers}"
    );
    let stdout = child.stop();
    device.stop();
    let r = rows(&db);
    assert!(r.len() >= 13 + 2, "{} shots", r.len());
    let scanned = r.iter().filter(|s| s.scan_run.is_some()).count();
    assert!(
        scanned >= 12,
        "driven shots are marked: {scanned} of {}",
        r.len()
    );
    let pressed: Vec<(usize, f64, bool)> = r
        .iter()
        .enumerate()
        .filter(|(_, s)| s.azimuth_deg > 150.0)
        .map(|(i, s)| {
            (
                i,
                (s.azimuth_deg * 10.0).round() / 10.0,
                s.scan_run.is_some(),
            )
        })
        .collect();
    assert!(
        matches!(pressed[..], [(a, 200.0, false), (b, 300.0, false)] if a < b),
        "the pressed shots stored once each, in order, in no scan run: {pressed:?}"
    );
    assert!(
        r.iter().all(|s| s.to_station.is_none()),
        "no legs made of a scanned wall"
    );
    assert!(stdout.contains("host-driven"), "{stdout}");
    assert!(stdout.contains("scan run closed"), "{stdout}");
}

#[test]
fn the_same_shots_outside_a_scan_make_a_leg() {
    let db = temp_db("control");
    let fast = Pacing::Every {
        interval: Duration::from_millis(30),
        speed: 1.0,
    };
    let (mut child, stop, sim) = start(wall(3), fast, &db);
    wait(&db, 3);
    // The leg is decided (and stored) after the third shot's ack.
    child.wait_for_line("leg 0 → 1", Duration::from_secs(30));
    wait_until(
        "the leg in the log",
        Duration::from_secs(30),
        || rows(&db).iter().filter(|s| s.to_station.is_some()).count(),
        |&legs| legs == 3,
    );
    let stdout = child.stop();
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();
    let r = rows(&db);
    assert_eq!(r.len(), 3);
    assert!(
        r.iter().all(|s| s.to_station.is_some()),
        "three agreeing shots are a leg"
    );
    assert!(stdout.contains("leg 0 → 1"), "{stdout}");
}

#[test]
fn the_surveyor_moves_the_current_station_while_logging() {
    let db = temp_db("current");
    let splays: Vec<ScenarioShot> = (0..30)
        .map(|i| {
            ScenarioShot::splay(
                "1",
                1.0 + i as f64 * 0.37,
                i as f64 * 31.0 % 360.0,
                -20.0 + i as f64,
            )
        })
        .collect();
    let pacing = Pacing::Every {
        interval: Duration::from_millis(100),
        speed: 1.0,
    };
    let (mut child, stop, sim) = start(splays, pacing, &db);
    wait(&db, 5);
    let out = hedgehog(&[
        "station",
        "--current",
        "K9",
        "--new",
        "--db",
        db.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The daemon follows the station log (every half second); the shots
    // stored before it said so may still be 0's, none after.
    child.wait_for_line("current station set to K9", Duration::from_secs(30));
    let seen_at_switch = rows(&db).len();
    assert!(
        seen_at_switch < 30,
        "the switch came before the last shot ({seen_at_switch} stored)"
    );
    wait(&db, 30);
    let stdout = child.stop();
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();
    assert!(stdout.contains("current station set to K9"), "{stdout}");
    let mut s = Store::open_read_only(&db).unwrap();
    let trip = s.trip_by_name("wall").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut s, Some(trip.id)).unwrap();
    let at_k9 = snap.splays.get("K9").map_or(0, |v| v.len());
    let at_0 = snap.splays.get("0").map_or(0, |v| v.len());
    assert_eq!(at_k9 + at_0, 30);
    assert!(
        at_0 >= 5 && at_0 <= seen_at_switch,
        "before: {at_0} at 0 (5 before the command, {seen_at_switch} when the daemon said so), after: {at_k9} at K9"
    );
    // The last shots are K9's.
    let rows = s.all_shots().unwrap();
    let k9 = snap
        .stations
        .iter()
        .find(|(_, n)| *n == "K9")
        .map(|(id, _)| *id);
    assert_eq!(rows.last().unwrap().from_station, k9);
}

#[test]
fn a_proposed_scan_confirmed_afterwards_undoes_its_false_legs() {
    let db = temp_db("propose");
    // A flat wall scanned one shot every 1.6 s, nobody pressed "scan".
    // The daemon calls a stream steady when its gaps are 1–2.5 s as they
    // arrive; 1.6 s stays inside that however late a loaded machine
    // delivers one shot (1.1 s did not: one late shot made a 0.9 s gap).
    let pacing = Pacing::Every {
        interval: Duration::from_millis(1600),
        speed: 1.0,
    };
    let (mut child, stop, sim) = start(wall(7), pacing, &db);
    wait(&db, 7);
    let proposal = child.wait_for_line("hedgehog scan mark --from", Duration::from_secs(30));
    wait_until(
        "the wall's false legs in the log",
        Duration::from_secs(30),
        || rows(&db).iter().filter(|r| r.to_station.is_some()).count(),
        |&legs| legs > 0,
    );
    let from: i64 = proposal
        .split("--from ")
        .nth(1)
        .and_then(|t| t.split(['`', ' ', ')']).next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no shot id in {proposal}"));
    let out = hedgehog(&[
        "scan",
        "mark",
        "--from",
        &from.to_string(),
        "--db",
        db.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = rows(&db);
    for s in r.iter().filter(|s| s.id.0 >= from) {
        assert!(
            s.scan_run.is_some() && s.to_station.is_none(),
            "shot {} is a scan splay now",
            s.id.0
        );
    }
    assert!(r.iter().filter(|s| s.id.0 >= from).count() >= 6);
    child.stop();
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();
}

/// `hedgehog log --sim FILE ARGS…` as a child process, until `n` shots are
/// stored; then stopped. Returns what it printed.
fn log_sim(db: &Path, sim: &Path, args: &[&str], n: usize) -> String {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--quiet",
            "--sim",
            sim.to_str().unwrap(),
            "--db",
            db.to_str().unwrap(),
            "--trip",
            "scan",
        ])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let (tx, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    wait_until(
        &format!("{n} shots in the log"),
        Duration::from_secs(240),
        || rows(db).len(),
        |&got| got >= n,
    );
    let daemon = Daemon {
        child,
        lines,
        seen: Vec::new(),
    };
    daemon.stop()
}

/// The ferenc survey's splays alone (9,381 of them, no leg among them),
/// played as one scan station at scan cadence by `hedgehog log --sim`
/// at speed 500, with no caver action: one station, no leg, every shot
/// stored once. The splays hold resting sweeps that agree like a triple
/// shot (see tests/scan_recognition.rs).
#[test]
fn ferenc_splays_alone_logged_live_make_one_station_and_no_leg() {
    let main = testdata("pmls-ferenc/main.csv");
    let db = temp_db("ferenc-splays");
    let out = log_sim(&db, &main, &["--order", "splays", "--speed", "500"], 9381);
    let r = rows(&db);
    assert_eq!(r.len(), 9381, "every shot stored once");
    let legs: Vec<i64> = r
        .iter()
        .filter(|s| s.to_station.is_some())
        .map(|s| s.id.0)
        .collect();
    assert!(
        legs.is_empty(),
        "legs made of a scan: shots {legs:?}; the daemon said {out}"
    );
    let stations: BTreeSet<_> = r.iter().map(|s| s.from_station).collect();
    assert_eq!(stations.len(), 1, "one scan station: {stations:?}");
    assert!(out.contains("scan recognised from shot"), "{out}");
}

/// The same splays around the hardest resting spot (a rest of three shots
/// between two wide steps of the sweep), at speed 1: the same decisions as
/// in the whole replay at speed 500 (all splays of the one station).
#[test]
fn ferenc_splays_at_speed_1_are_decided_as_at_speed_500() {
    let main = testdata("pmls-ferenc/main.csv");
    let table = distox_sim::survey::read_scenario(&main).unwrap();
    let all = distox_sim::surveyor::splays_alone(&table, "0");
    let at = distox_sim::surveyor::timing(&all, 1);
    // Splays 1890..1916: the sweep, the rest at 1906-1908, the flick up.
    let (a, b) = (1890, 1916);
    let slice = all[a..b].to_vec();
    let offsets: Vec<Duration> = at[a..b].iter().map(|t| *t - at[a]).collect();
    let db = temp_db("ferenc-speed-1");
    let (child, stop, sim) = start(
        slice,
        Pacing::At {
            offsets,
            speed: 1.0,
        },
        &db,
    );
    wait(&db, b - a);
    let out = child.stop();
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();
    let r = rows(&db);
    assert_eq!(r.len(), b - a);
    assert!(
        r.iter().all(|s| s.to_station.is_none()),
        "no leg of the rest; the daemon said {out}"
    );
    let stations: BTreeSet<_> = r.iter().map(|s| s.from_station).collect();
    assert_eq!(stations.len(), 1, "{stations:?}");
}

/// ferenc as a team walks it (`--order walk`: each leg shot as three
/// presses between the scans of its stations), logged live: its first
/// 1,200 s as surveyed, played 40 times faster (the whole walk, and at
/// speed 500, is in tests/scan_recognition.rs: over the link at that speed
/// every shot waits for the ack of the one before and the timing is lost).
/// Every leg is found, and no other.
#[test]
fn ferenc_walked_logged_live_finds_its_legs_and_no_other() {
    let main = testdata("pmls-ferenc/main.csv");
    let table = distox_sim::survey::read_scenario(&main).unwrap();
    let (played, _) =
        distox_sim::surveyor::walk_order(&table, "0", distox_sim::surveyor::Presses(3), 1);
    let at = distox_sim::surveyor::timing(&played, 1);
    let n = at.iter().take_while(|t| t.as_secs_f64() <= 1200.0).count();
    let shots = played[..n].to_vec();
    let want: Vec<bool> = shots.iter().map(|s| s.is_leg()).collect();
    let leg_shots = want.iter().filter(|l| **l).count();
    assert!(leg_shots >= 30, "{leg_shots} leg shots in the first {n}");
    let db = temp_db("ferenc-walk");
    let pacing = Pacing::At {
        offsets: at[..n].to_vec(),
        speed: 40.0,
    };
    let (child, stop, sim) = start_with(shots, pacing, &db, &["--splays-at", "to"]);
    wait(&db, n);
    // The last leg's edits land just after the shots' acks: wait for as
    // many leg shots as there are (the assertion says which are missing
    // if they never come).
    let end = Instant::now() + Duration::from_secs(30);
    let mut r = rows(&db);
    while r.iter().filter(|s| s.to_station.is_some()).count() < leg_shots && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(50));
        r = rows(&db);
    }
    let out = child.stop();
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();
    let r = rows(&db);
    assert_eq!(r.len(), n);
    let got: Vec<bool> = r.iter().map(|s| s.to_station.is_some()).collect();
    let missed: Vec<usize> = (0..n).filter(|&i| want[i] && !got[i]).collect();
    let false_legs: Vec<usize> = (0..n).filter(|&i| !want[i] && got[i]).collect();
    assert!(
        missed.is_empty() && false_legs.is_empty(),
        "leg shots missed {missed:?}, splays made legs {false_legs:?}; the daemon said {out}"
    );
}

/// Station coordinates as `hedgehog stations` prints them, by name.
fn stations_of(db: &Path) -> std::collections::BTreeMap<String, [f64; 3]> {
    let out = hedgehog(&["stations", "--db", db.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let xyz = [f[2], f[3], f[4]].map(|v| v.parse::<f64>().unwrap());
            (f[1].to_string(), xyz)
        })
        .collect()
}

/// The check's summary object.
fn check_summary(db: &Path) -> (serde_json::Value, Option<i32>) {
    let out = hedgehog(&["check", "--db", db.to_str().unwrap(), "--json"]);
    let text = String::from_utf8(out.stdout).unwrap();
    let last = text.lines().last().expect("a summary line").to_string();
    (serde_json::from_str(&last).unwrap(), out.status.code())
}

/// ferenc walked as a team shoots it (each leg three presses between scans
/// at scan cadence, `--order walk`), logged live at 500× speed by
/// `hedgehog log` over a pty, with the caver naming each leg's station as
/// they shoot it: `hedgehog station --next` before every leg, and
/// `--current` when the team went back to shoot on from an earlier station.
/// The two loop closures land on their stations. The log then is the
/// imported ferenc: its stations where the import has them, and `hedgehog
/// check` gives what it gives on the import (38 turtles, one piece, no
/// alarm).
#[test]
fn ferenc_walked_with_the_cavers_names_is_the_imported_ferenc() {
    let main = testdata("pmls-ferenc/main.csv");
    let table = distox_sim::survey::read_scenario(&main).unwrap();
    let (played, walked) =
        distox_sim::surveyor::walk_order(&table, "0", distox_sim::surveyor::Presses(3), 1);
    let at = distox_sim::surveyor::timing(&played, 1);
    // Where each leg's first press is.
    let starts: Vec<usize> = (0..played.len())
        .filter(|&i| {
            played[i].is_leg()
                && (i == 0
                    || !played[i - 1].is_leg()
                    || (played[i - 1].from.as_str(), played[i - 1].to.as_deref())
                        != (played[i].from.as_str(), played[i].to.as_deref()))
        })
        .collect();
    assert_eq!(starts.len(), walked.len());
    assert_eq!(walked.len(), 54);

    let db = temp_db("ferenc-named");
    let imported = db.with_file_name("imported.sqlite");
    let out = hedgehog(&[
        "import",
        "--format",
        "pmls",
        main.to_str().unwrap(),
        "--db",
        imported.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let total = played.len();
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(played.clone());
    let mut runner = Runner::new(
        device,
        Box::new(PtyEndpoint::open().unwrap()),
        Pacing::At {
            offsets: at.clone(),
            speed: 500.0,
        },
        None,
    );
    let path = runner.describe();
    let mut daemon = spawn_log(&[
        "--device",
        &path,
        "--db",
        db.to_str().unwrap(),
        "--trip",
        "ferenc",
        "--splays-at",
        "to",
    ]);
    // Waits for a line, after the `from`th, that ends with `text`.
    let wait_said = |daemon: &mut Daemon, from: usize, text: &str| {
        let end = Instant::now() + Duration::from_secs(30);
        loop {
            if daemon.seen[from..].iter().any(|l| l.ends_with(text)) {
                return;
            }
            match daemon
                .lines
                .recv_timeout(end.saturating_duration_since(Instant::now()))
            {
                Ok(l) => daemon.seen.push(l),
                Err(_) => panic!(
                    "the daemon did not say {text:?}; of legs and stations it said {:?}",
                    daemon
                        .seen
                        .iter()
                        .filter(|l| !l.starts_with("shot "))
                        .collect::<Vec<_>>()
                ),
            }
        }
    };
    let dbs = db.to_str().unwrap().to_string();
    // The caver names stations once the logger has opened the trip.
    wait_until(
        "the trip opened by the daemon",
        Duration::from_secs(30),
        || {
            Store::open_read_only(&db)
                .and_then(|s| s.trip_by_name("ferenc"))
                .ok()
                .flatten()
                .is_some()
        },
        |&open| open,
    );
    let mut standing = "0".to_string();
    for (leg, &start) in walked.iter().zip(&starts) {
        // The surveyor shoots up to the leg, and stops to name it (the
        // device sends what it holds meanwhile).
        runner.hold_before(Some(start));
        runner
            .run(|d| total - d.remaining() == start && d.unsent() == 0)
            .unwrap();
        wait(&db, start);
        let from = daemon.seen.len();
        if leg.from != standing {
            let out = hedgehog(&["station", "--db", &dbs, "--current", &leg.from]);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            wait_said(
                &mut daemon,
                from,
                &format!("current station set to {}", leg.from),
            );
        }
        let out = hedgehog(&["station", "--db", &dbs, "--next", &leg.to]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let said = String::from_utf8_lossy(&out.stdout).to_string();
        assert_eq!(
            said.contains("closes a loop"),
            leg.closes_loop,
            "{}: {said}",
            leg.to
        );
        wait_said(
            &mut daemon,
            from,
            &format!("next station will be {}", leg.to),
        );
        standing = leg.to.clone();
    }
    runner.hold_before(None);
    runner
        .run(|d| d.remaining() == 0 && d.unsent() == 0)
        .unwrap();
    wait(&db, total);
    // The last leg's edits land after the acks.
    let leg_shots = played.iter().filter(|s| s.is_leg()).count();
    wait_until(
        "every leg shot stored as a leg",
        Duration::from_secs(30),
        || rows(&db).iter().filter(|s| s.to_station.is_some()).count(),
        |&n| n >= leg_shots,
    );
    let said = daemon.stop();
    let r = rows(&db);
    assert_eq!(r.len(), total, "every shot stored once");
    let got: Vec<bool> = r.iter().map(|s| s.to_station.is_some()).collect();
    let missed: Vec<usize> = (0..total)
        .filter(|&i| played[i].is_leg() && !got[i])
        .collect();
    let false_legs: Vec<usize> = (0..total)
        .filter(|&i| !played[i].is_leg() && got[i])
        .collect();
    assert!(
        missed.is_empty() && false_legs.is_empty(),
        "leg shots missed {missed:?}, splays made legs {false_legs:?}; the daemon said {said}"
    );
    // The same stations where the import has them, within the presses'
    // noise. Each leg is the mean of three presses, each within 5 mm and
    // 0.3° (uniform) of the table's reading: the mean's angles are off by
    // σ = 0.3° / 3 = 0.1° (1.7 mm per metre of leg), its length by 1.7 mm.
    // From station 0 the walk goes up to 17 legs deep (2.7 m long on
    // average, up to 9.8 m), and the errors add up as a random walk: at
    // the deepest stations σ is about 4 cm before the loops are closed.
    // The presses are seeded, so the log is the same every run: the worst
    // station, 2.5, is 3.0 cm from the import's (all 53: RMS 1.7 cm).
    // Legs taken from one press each, not the mean of three, would be
    // about √3 times as far off (some 5 cm).
    let live = stations_of(&db);
    let want = stations_of(&imported);
    assert_eq!(
        live.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>()
    );
    let worst = live
        .iter()
        .map(|(n, p)| {
            let q = want[n];
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            (d, n.clone())
        })
        .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a });
    assert!(
        worst.0 < 0.04,
        "station {} is {:.3} m from the import's",
        worst.1,
        worst.0
    );
    let (live_check, live_code) = check_summary(&db);
    let (want_check, want_code) = check_summary(&imported);
    assert_eq!(live_check["turtles"], 38);
    assert_eq!(live_check["overlap_components"], 1);
    assert_eq!(live_check["counts"]["isolated"], 0);
    assert_eq!(live_check["counts"]["split"], 0);
    assert_eq!(live_check["turtles"], want_check["turtles"]);
    assert_eq!(live_check["stations"], want_check["stations"]);
    assert_eq!((live_code, want_code), (Some(0), Some(0)), "no alarm");
}
