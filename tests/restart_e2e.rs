//! A killed logger, restarted, continues as if it had never been killed —
//! tested as storage engines test it: the same recorded stream is logged
//! once with no kill (the reference) and once with `hedgehog log` killed
//! with SIGKILL at random moments and aborted at failpoints (a shot
//! committed and not yet acked; its leg decisions not yet written; a leg
//! decision still open to revision), restarted each time with the same
//! trip. The two station logs must agree on every shot's station, every
//! leg, every station and where the trip stands, not only on the shots.
//!
//! Two streams: a hand survey (legs pressed three times, a few hand splays
//! a station) and a scan survey whose sweeps rest on spots of the wall
//! (runs of agreeing shots inside a sweep, which leg detection weighs and
//! revises eight shots later). Both come from the simulator's synthetic
//! cave with a fixed seed, played over a real pseudo-terminal a few
//! milliseconds a shot: faster than leg detection resolves time (15 ms),
//! so its decisions rest on the readings alone and two runs of the same
//! stream are comparable shot for shot (where the times decide, two runs
//! with no kill can differ too: a loaded machine delays shots at random).
#![cfg(target_os = "linux")]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use distox_sim::device::{Device, DeviceConfig};
use distox_sim::run::{Pacing, Runner};
use distox_sim::scenario::ScenarioShot;
use distox_sim::synthetic::CaveSpec;
use distox_sim::transport::PtyEndpoint;

mod log_support;

const TRIP: &str = "day 1";

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-restart-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

/// A hand survey: 42 stations, 12 splays each (under the scan threshold:
/// shot by hand), legs as three presses.
fn hand_survey() -> Vec<ScenarioShot> {
    let cave = CaveSpec {
        seed: 11,
        stations: 40,
        side_stations: 2,
        splays_per_station: 12,
        outlier_rate: 0.0,
        ..Default::default()
    }
    .generate()
    .unwrap();
    distox_sim::surveyor::legs_as_presses(
        &distox_sim::surveyor::scan_sessions(&cave.shots),
        distox_sim::surveyor::Presses(3),
        11,
    )
}

/// A scan survey: 5 stations of 260 splays scanned along a sweep, legs as
/// three presses, and the sweep resting (the same reading four times)
/// every 41st splay, as a caver's hand rests on one spot of the wall.
fn resting_scans() -> Vec<ScenarioShot> {
    let cave = CaveSpec {
        seed: 5,
        stations: 5,
        side_stations: 0,
        splays_per_station: 260,
        outlier_rate: 0.0,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let played = distox_sim::surveyor::legs_as_presses(
        &distox_sim::surveyor::scan_sessions(&cave.shots),
        distox_sim::surveyor::Presses(3),
        5,
    );
    let mut out = Vec::new();
    let mut splays = 0;
    for s in played {
        let rest = !s.is_leg() && {
            splays += 1;
            splays % 41 == 0
        };
        if rest {
            for k in 0..3 {
                let mut r = s.clone();
                r.distance_m += 0.002 * k as f64;
                out.push(r);
            }
        }
        out.push(s);
    }
    out
}

/// The simulated DistoX2 in this process on a pty, playing `shots` a few
/// milliseconds apart, resending an unacknowledged packet after 150 ms.
struct Sim {
    path: String,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    handle: std::thread::JoinHandle<usize>,
}

fn start_sim(shots: &[ScenarioShot]) -> Sim {
    let mut config = DeviceConfig::new(distox_sim::Model::X310);
    config.resend_interval = Duration::from_millis(150);
    let mut device = Device::new(config);
    device.load_shots(shots.iter().cloned());
    let mut runner = Runner::new(
        device,
        Box::new(PtyEndpoint::open().unwrap()),
        Pacing::Every {
            interval: Duration::from_millis(3),
            speed: 1.0,
        },
        None,
    );
    let path = runner.describe();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let until = stop.clone();
    let handle = std::thread::spawn(move || {
        runner
            .run(|_| until.load(std::sync::atomic::Ordering::Relaxed))
            .unwrap();
        let d = runner.device();
        d.unsent() + d.remaining()
    });
    Sim { path, stop, handle }
}

impl Sim {
    /// Stops the device; how many shots it still held.
    fn finish(self) -> usize {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

fn logger(sim: &str, db: &Path, failpoint: Option<&str>) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hedgehog"));
    c.args(["log", "--device", sim, "--db"])
        .arg(db)
        .args(["--trip", TRIP, "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    match failpoint {
        Some(f) => c.env("HEDGEHOG_FAILPOINT", f),
        None => c.env_remove("HEDGEHOG_FAILPOINT"),
    };
    c.spawn().expect("start hedgehog log")
}

fn terminate(child: Child) -> String {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "logger exit {:?}: {stderr}",
        out.status
    );
    stderr
}

/// A shot: raw bytes, its station, the station it reaches, deleted, in a
/// scan run.
type ShotView = (Vec<u8>, Option<String>, Option<String>, bool, bool);

/// The whole station log as a caver reads it: each shot (in the order
/// stored) with its raw bytes, station, the station it reaches and its
/// scan run; the cave's stations; where the trip stands and what its next
/// station is called.
#[derive(Debug, PartialEq)]
struct LogView {
    shots: Vec<ShotView>,
    stations: BTreeSet<String>,
    current: Option<String>,
    next: Option<String>,
}

impl LogView {
    fn read(db: &Path) -> Option<LogView> {
        let c =
            rusqlite::Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
                .ok()?;
        let shots = {
            let mut st = c
                .prepare(
                    "SELECT s.raw, f.name, t.name, s.deleted, s.scan_run IS NOT NULL FROM shots s
                     LEFT JOIN stations f ON f.id = s.from_station
                     LEFT JOIN stations t ON t.id = s.to_station ORDER BY s.id",
                )
                .ok()?;
            st.query_map([], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))
            })
            .ok()?
            .collect::<Result<Vec<_>, _>>()
            .ok()?
        };
        let stations = {
            let mut st = c.prepare("SELECT name FROM stations").ok()?;
            st.query_map([], |r| r.get(0))
                .ok()?
                .collect::<Result<BTreeSet<String>, _>>()
                .ok()?
        };
        let (current, next) = c
            .query_row(
                "SELECT s.name, ts.next_station FROM trip_state ts
                 JOIN trips t ON t.id = ts.trip_id
                 LEFT JOIN stations s ON s.id = ts.current_station WHERE t.name = ?1",
                [TRIP],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .ok()?;
        Some(LogView {
            shots,
            stations,
            current,
            next,
        })
    }

    /// The legs: each run of consecutive shots from one station to another.
    fn legs(&self) -> Vec<(String, String, usize)> {
        let mut legs: Vec<(String, String, usize)> = Vec::new();
        let mut prev: Option<(&str, &str)> = None;
        for (_, from, to, _, _) in &self.shots {
            match (from.as_deref(), to.as_deref()) {
                (Some(f), Some(t)) if prev == Some((f, t)) => legs.last_mut().unwrap().2 += 1,
                (Some(f), Some(t)) => {
                    legs.push((f.to_string(), t.to_string(), 1));
                    prev = Some((f, t));
                }
                _ => prev = None,
            }
        }
        legs
    }
}

/// Every shot stored, and the decisions of all of them.
fn settled(db: &Path, n: usize) -> bool {
    log_support::progress(db) == (n, true)
}

/// Waits for [`settled`], with a deadline that says what was last seen.
fn wait_settled(db: &Path, n: usize, within: Duration) {
    let end = Instant::now() + within;
    while !settled(db, n) {
        if Instant::now() > end {
            let seen = LogView::read(db).map(|v| v.shots.len());
            panic!(
                "the log did not settle at {n} shots with their decisions; last seen {seen:?} shots"
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn reference(name: &str, shots: &[ScenarioShot]) -> LogView {
    let sim = start_sim(shots);
    let db = temp_db(&format!("{name}-ref"));
    let d = logger(&sim.path, &db, None);
    wait_settled(&db, shots.len(), Duration::from_secs(240));
    terminate(d);
    assert_eq!(sim.finish(), 0, "the device still holds shots");
    LogView::read(&db).unwrap()
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

/// Logs `shots` with at least 24 kills: SIGKILL after 10–150 ms, and
/// every third restart an abort at a failpoint after a random number of
/// shots. Returns the log and the failpoints that fired.
fn killed(name: &str, shots: &[ScenarioShot], seed: u64) -> (LogView, Vec<String>) {
    const POINTS: [&str; 3] = ["after-commit", "before-decisions", "while-revisable"];
    let sim = start_sim(shots);
    let db = temp_db(&format!("{name}-killed"));
    let mut rng = Rng(seed);
    let mut kills = 0;
    let mut fired = Vec::new();
    let end = Instant::now() + Duration::from_secs(300);
    while kills < 24 && Instant::now() < end {
        if settled(&db, shots.len()) {
            break;
        }
        if kills % 3 == 2 {
            let point = POINTS[(kills / 3) % POINTS.len()];
            let spec = format!("{point}:{}", 1 + rng.next() % 25);
            let mut d = logger(&sim.path, &db, Some(&spec));
            // It aborts by itself; a stream that ends first is killed.
            let deadline = Instant::now() + Duration::from_secs(20);
            let status = loop {
                if let Some(s) = d.try_wait().unwrap() {
                    break Some(s);
                }
                if Instant::now() > deadline {
                    break None;
                }
                std::thread::sleep(Duration::from_millis(5));
            };
            if status.is_some() {
                let mut err = String::new();
                std::io::Read::read_to_string(d.stderr.as_mut().unwrap(), &mut err).unwrap();
                if err.contains("failpoint") {
                    fired.push(point.to_string());
                }
            } else {
                d.kill().unwrap();
                d.wait().unwrap();
            }
        } else {
            let mut d = logger(&sim.path, &db, None);
            std::thread::sleep(Duration::from_millis(10 + rng.next() % 140));
            d.kill().unwrap(); // SIGKILL
            d.wait().unwrap();
        }
        kills += 1;
    }
    assert!(kills >= 20, "only {kills} kills before the stream ended");
    let d = logger(&sim.path, &db, None);
    wait_settled(&db, shots.len(), Duration::from_secs(240));
    terminate(d);
    assert_eq!(sim.finish(), 0, "the device still holds shots");
    (LogView::read(&db).unwrap(), fired)
}

/// One comparison at a time: two at once load the machine until the
/// stream's pace is one leg detection resolves, and their decisions would
/// rest on the machine's stalls, not on the restarts.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn compare(name: &str, shots: &[ScenarioShot], seed: u64, min_legs: usize) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let want = reference(name, shots);
    // The reference is a survey, not a heap of splays: it has its legs and
    // places every shot.
    assert!(
        want.legs().len() >= min_legs,
        "the reference found {} legs: {:?}",
        want.legs().len(),
        want.legs()
    );
    assert!(
        want.shots.iter().all(|s| s.1.is_some()),
        "a shot with no station in the reference"
    );
    let (got, fired) = killed(name, shots, seed);
    for point in ["after-commit", "before-decisions", "while-revisable"] {
        assert!(
            fired.iter().any(|p| p == point),
            "failpoint {point} never fired: {fired:?}"
        );
    }
    assert_eq!(got.shots.len(), want.shots.len(), "each shot exactly once");
    for (i, (g, w)) in got.shots.iter().zip(&want.shots).enumerate() {
        assert_eq!(g, w, "shot {} differs from the run with no kill", i + 1);
    }
    assert_eq!(got.legs(), want.legs(), "the legs");
    assert_eq!(got.stations, want.stations, "the stations");
    assert_eq!(
        (&got.current, &got.next),
        (&want.current, &want.next),
        "where the trip stands"
    );
}

#[test]
fn killed_hand_survey_logs_as_if_never_killed() {
    let shots = hand_survey();
    compare("hand", &shots, 0x5eed_0001, 40);
}

#[test]
fn killed_resting_scan_logs_as_if_never_killed() {
    let shots = resting_scans();
    compare("scan", &shots, 0x5eed_0002, 1);
}
