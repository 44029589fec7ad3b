//! BLE device families end to end: `hedgehog log` as a child process
//! against simulated devices over TCP (the same length-prefixed messages
//! the BLE transport gives the daemon), with the real SQLite file.
#![cfg(target_os = "linux")]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

mod log_support;

use distox_protocol::ble::bric;
use distox_sim::bric::BricRunner;
use distox_sim::scenario::ScenarioShot;
use distox_sim::transport::TcpEndpoint;
use hedgehog::store::Store;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-ble-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn shot_raws(db: &Path) -> Vec<Vec<u8>> {
    match Store::open_read_only(db) {
        Ok(s) => s
            .all_shots()
            .map(|v| v.into_iter().map(|r| r.raw).collect())
            .unwrap_or_default(),
        Err(_) => Vec::new(),
    }
}

/// The BRIC index of each stored shot, in storage order.
fn indices(raws: &[Vec<u8>]) -> Vec<u32> {
    raws.iter()
        .map(|r| bric::decode_metadata(&r[20..]).map_or(0, |m| m.index))
        .collect()
}

/// A simulated BRIC on a TCP port of its own, taking `shots` one every
/// `interval`.
fn bric_on_tcp(shots: Vec<ScenarioShot>, interval: Duration) -> BricRunner {
    BricRunner::new(
        shots,
        Box::new(TcpEndpoint::bind("127.0.0.1:0").unwrap()),
        interval,
    )
}

/// Runs the BRIC on a thread of its own until its stop flag is set; the
/// thread gives back how many shots the BRIC still holds unsent.
fn run_bric(mut runner: BricRunner) -> std::thread::JoinHandle<usize> {
    std::thread::spawn(move || {
        runner.run().unwrap();
        runner.device().unsynced()
    })
}

/// `hedgehog log` of the BRIC at `addr` into `db`, its stderr kept.
fn log_bric(addr: &str, db: &Path, quiet: bool) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hedgehog"));
    c.args(["log", "--tcp", addr, "--model", "bric", "--db"])
        .arg(db)
        .args(quiet.then_some("--quiet"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// Waits (at most 60 s) until `done`, saying `what` and `seen()` if it
/// never comes.
fn wait(what: &str, done: &dyn Fn() -> bool, seen: &dyn Fn() -> String) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !done() {
        assert!(
            Instant::now() < deadline,
            "timed out waiting for {what}; last seen: {}",
            seen()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn bric_gets_three_shots_lost_over_a_link_drop_back_through_last_time() {
    const SHOTS: usize = 10;
    let shots: Vec<ScenarioShot> = (0..SHOTS)
        .map(|i| ScenarioShot::splay("1", 1.0 + i as f64 * 0.25, 10.0 * i as f64, -3.0))
        .collect();
    let mut runner = bric_on_tcp(shots, Duration::from_millis(40));
    // After 3 shots, shots 4–6 are sent (and confirmed by the BLE stack,
    // as far as the BRIC knows) but never reach the daemon; the link drops.
    runner.lose_over_a_drop(3, 3);
    let addr = runner.describe();
    let stop = runner.stop_flag();
    let sim = run_bric(runner);
    let db = temp_db("bric-lost");
    let daemon = log_bric(&addr, &db, true).spawn().unwrap();
    wait(
        "every shot stored",
        &|| shot_raws(&db).len() >= SHOTS,
        &|| format!("{:?}", indices(&shot_raws(&db))),
    );
    let got = shot_raws(&db);
    let stderr = log_support::terminate(daemon);
    stop.store(true, Ordering::Relaxed);
    let unsynced = sim.join().unwrap();
    assert_eq!(
        indices(&got),
        (1..=SHOTS as u32).collect::<Vec<_>>(),
        "every shot once, the lost three through Last Time (last seen: {} shots); daemon said: {stderr}",
        got.len()
    );
    assert_eq!(unsynced, 0, "the BRIC holds nothing unsent");
    assert!(got.iter().all(|r| r.len() == 20 + 19 + 18));
    let rows = Store::open_read_only(&db).unwrap().all_shots().unwrap();
    for (i, r) in rows.iter().enumerate() {
        assert!(
            (r.distance_m - (1.0 + i as f64 * 0.25)).abs() < 1e-5,
            "shot {i}: {}",
            r.distance_m
        );
    }
}

#[test]
fn bric_gap_within_a_connection_is_rewound_and_a_restart_resends_nothing() {
    const SHOTS: usize = 8;
    let shots: Vec<ScenarioShot> = (0..SHOTS)
        .map(|i| ScenarioShot::splay("1", 2.0 + i as f64 * 0.5, 20.0 * i as f64, 4.0))
        .collect();
    let mut runner = bric_on_tcp(shots, Duration::from_millis(40));
    // Shots 4 and 5 never reach the daemon; the link stays up, so the
    // daemon sees 6 after 3 and asks for 4 and 5 through Last Time. They
    // are stored after 6.
    runner.lose_within_connection(3, 2);
    let addr = runner.describe();
    let stop = runner.stop_flag();
    let sync_points = runner.sync_points();
    let sim = run_bric(runner);
    let db = temp_db("bric-gap");
    let first = log_bric(&addr, &db, true).spawn().unwrap();
    wait(
        "all shots stored",
        &|| shot_raws(&db).len() >= SHOTS,
        &|| format!("{:?}", indices(&shot_raws(&db))),
    );
    log_support::terminate(first);
    let got = indices(&shot_raws(&db));
    assert_eq!(
        got,
        vec![1, 2, 3, 6, 4, 5, 7, 8],
        "4 and 5 came back after 6"
    );
    let before = sync_points.lock().unwrap().len();
    assert!(before >= 1, "the gap was rewound through Last Time");
    // A new daemon sets Last Time to the newest stored shot (8), not the
    // last row stored (5): the BRIC has nothing to send again.
    let second = log_bric(&addr, &db, true).spawn().unwrap();
    wait(
        "the second connection's Last Time write",
        &|| sync_points.lock().unwrap().len() > before,
        &|| format!("sync points {:?}", sync_points.lock().unwrap()),
    );
    let moved_to = *sync_points.lock().unwrap().last().unwrap();
    log_support::terminate(second);
    stop.store(true, Ordering::Relaxed);
    assert_eq!(sim.join().unwrap(), 0, "the BRIC holds nothing unsent");
    assert_eq!(moved_to, SHOTS, "the sync point is after the newest shot");
    assert_eq!(indices(&shot_raws(&db)), got, "nothing stored twice");
}

/// A simulated BRIC driven by the test on a thread of its own: it takes a
/// shot every 100 ms while a host is there, up to the number `allowed`
/// says, and shows as it runs how many it has taken, how many of those
/// its tracker has not passed (not sent since the last Last Time write),
/// and where each Last Time write moved the tracker.
struct DrivenBric {
    allowed: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    taken: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    unsynced: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    sync_points: std::sync::Arc<std::sync::Mutex<Vec<usize>>>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    handle: std::thread::JoinHandle<usize>,
}

impl DrivenBric {
    fn start(shots: Vec<ScenarioShot>, allowed: usize) -> (DrivenBric, String) {
        use distox_sim::bric::{BricDevice, BricDeviceEvent};
        use distox_sim::transport::{Endpoint, Presence, frame_message, take_messages};
        use std::sync::Arc;
        use std::sync::atomic::{AtomicBool, AtomicUsize};
        let mut ep = TcpEndpoint::bind("127.0.0.1:0").unwrap();
        let addr = ep.describe();
        let allowed = Arc::new(AtomicUsize::new(allowed));
        let taken = Arc::new(AtomicUsize::new(0));
        let unsynced = Arc::new(AtomicUsize::new(0));
        let sync_points: Arc<std::sync::Mutex<Vec<usize>>> = Arc::default();
        let stop = Arc::new(AtomicBool::new(false));
        let bric = (
            allowed.clone(),
            taken.clone(),
            unsynced.clone(),
            sync_points.clone(),
            stop.clone(),
        );
        let handle = std::thread::spawn(move || {
            let mut dev = BricDevice::new(shots);
            let (mut rx, mut buf) = (Vec::new(), [0u8; 512]);
            let (mut was_present, mut n_taken) = (false, 0);
            let mut next = Instant::now();
            while !stop.load(Ordering::Relaxed) {
                let present = ep.presence().unwrap() == Presence::Connected;
                if was_present && !present {
                    dev.disconnect();
                    rx.clear();
                }
                was_present = present;
                let n = ep.read(&mut buf, Duration::from_millis(5)).unwrap();
                rx.extend_from_slice(&buf[..n]);
                for m in take_messages(&mut rx) {
                    dev.handle_write(&m);
                }
                let now = Instant::now();
                if present && now >= next && n_taken < allowed.load(Ordering::Relaxed) {
                    if dev.take_shot() {
                        n_taken += 1;
                    }
                    next = now + Duration::from_millis(100);
                }
                while let Some(m) = dev.poll_transmit() {
                    ep.write_all(&frame_message(&m)).unwrap();
                }
                while let Some(e) = dev.poll_event() {
                    if let BricDeviceEvent::SyncPointMoved { position } = e {
                        sync_points.lock().unwrap().push(position);
                    }
                }
                taken.store(n_taken, Ordering::Relaxed);
                unsynced.store(dev.unsynced(), Ordering::Relaxed);
            }
            dev.unsynced()
        });
        let (allowed, taken, unsynced, sync_points, stop) = bric;
        let bric = DrivenBric {
            allowed,
            taken,
            unsynced,
            sync_points,
            stop,
            handle,
        };
        (bric, addr)
    }

    /// What it shows now, for a wait's message.
    fn seen(&self) -> String {
        format!(
            "{} shots taken, {} not sent, sync points {:?}",
            self.taken.load(Ordering::Relaxed),
            self.unsynced.load(Ordering::Relaxed),
            self.sync_points.lock().unwrap()
        )
    }

    /// Stops it; how many shots it still holds unsent.
    fn stop(self) -> usize {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

/// The station log is held by another program for longer than the
/// daemon waits (its 5 s busy timeout): the BRIC shot in hand cannot be
/// stored. A BRIC does not resend on its own, so the link asks for it again
/// from just before its time (Last Time); once the log is free, every shot
/// is stored, each once, and the daemon said the log was busy.
#[test]
fn a_bric_shot_the_busy_log_could_not_store_is_asked_for_again_and_stored_once() {
    const SHOTS: usize = 10;
    // The ten, and one more shot taken only once they are all stored.
    let shots: Vec<ScenarioShot> = (0..=SHOTS)
        .map(|i| ScenarioShot::splay("1", 1.5 + i as f64 * 0.1, 30.0 * i as f64, 2.0))
        .collect();
    let (bric, addr) = DrivenBric::start(shots, 3);
    let db = temp_db("bric-busy");
    let mut daemon = log_bric(&addr, &db, false);
    daemon.stdout(Stdio::piped());
    let mut daemon = daemon.spawn().unwrap();
    // The daemon's words, as it says them.
    let said = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let reader = {
        let out = daemon.stdout.take().unwrap();
        let said = said.clone();
        std::thread::spawn(move || {
            use std::io::BufRead;
            for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
                said.lock().unwrap().push(l);
            }
        })
    };
    let stored = || {
        format!(
            "stored {:?}; the BRIC: {}",
            indices(&shot_raws(&db)),
            bric.seen()
        )
    };
    // The first three stored, and their leg decisions too: a decisions
    // write caught by the lock below would be waited out on the log's one
    // write thread (up to two minutes, before any shot behind it is tried),
    // and the daemon would not yet say the log is busy.
    wait(
        "the first three shots stored and decided",
        &|| log_support::progress(&db) == (3, true),
        &|| {
            format!(
                "{:?} (stored, decided); {}",
                log_support::progress(&db),
                stored()
            )
        },
    );
    // Another program takes the log's write lock and holds it until the
    // daemon has said the log is busy (its busy timeout is over: a shot
    // could not be stored) and the BRIC has sent all ten shots.
    let sync_before = bric.sync_points.lock().unwrap().len();
    {
        let conn = rusqlite::Connection::open(&db).unwrap();
        conn.execute_batch("BEGIN EXCLUSIVE").unwrap();
        bric.allowed.store(SHOTS, Ordering::Relaxed);
        wait(
            "the daemon to say the log is busy, and the ten shots sent",
            &|| {
                said.lock()
                    .unwrap()
                    .iter()
                    .any(|l| l.contains("station log busy"))
                    && bric.taken.load(Ordering::Relaxed) == SHOTS
                    && bric.unsynced.load(Ordering::Relaxed) == 0
            },
            &|| {
                format!(
                    "the daemon said {:?}; the BRIC: {}",
                    said.lock().unwrap(),
                    bric.seen()
                )
            },
        );
        conn.execute_batch("COMMIT").unwrap();
    }
    // The link asks for the shot again (the tracker moved back), the BRIC
    // sends everything after it again, and every shot is stored.
    wait(
        "every shot stored, the shot not stored asked for again and sent",
        &|| {
            shot_raws(&db).len() >= SHOTS
                && bric.sync_points.lock().unwrap().len() > sync_before
                && bric.unsynced.load(Ordering::Relaxed) == 0
        },
        &stored,
    );
    // Whatever the BRIC sent again came before the next shot on the link,
    // and is stored before it or dropped: once the next shot is stored, a
    // shot stored twice would be in the log.
    bric.allowed.store(SHOTS + 1, Ordering::Relaxed);
    wait(
        "the shot after the ten stored",
        &|| indices(&shot_raws(&db)).contains(&(SHOTS as u32 + 1)),
        &stored,
    );
    let sync_points = bric.sync_points.lock().unwrap().clone();
    let stderr = log_support::terminate(daemon);
    reader.join().unwrap();
    assert_eq!(bric.stop(), 0, "the BRIC holds nothing unsent");
    let said = said.lock().unwrap().join("\n");
    let stored_order = indices(&shot_raws(&db));
    let mut got = stored_order.clone();
    got.sort_unstable();
    assert_eq!(
        got,
        (1..=SHOTS as u32 + 1).collect::<Vec<_>>(),
        "every shot once (stored in the order {stored_order:?}, sync points {sync_points:?}); daemon said: {said}\n{stderr}"
    );
    assert!(
        said.contains("station log busy"),
        "the surveyor was told the log was busy: {said}"
    );
}

/// A SAP6 whose second record carries a NaN distance (its float framing
/// can): the record is stored with its raw bytes, flagged suspect and
/// acked, so the device goes on to the next; the shot shapes no turtle.
#[test]
fn a_nan_sap6_record_is_stored_acked_and_flagged_and_places_nothing() {
    use distox_sim::sap::Sap6Device;
    use distox_sim::transport::{Endpoint, Presence, frame_message, take_messages};
    let shots = vec![
        ScenarioShot::splay("1", 2.5, 10.0, 1.0),
        ScenarioShot::splay("1", f64::NAN, 20.0, 2.0),
        ScenarioShot::splay("1", 3.5, 30.0, 3.0),
    ];
    let mut ep = TcpEndpoint::bind("127.0.0.1:0").unwrap();
    let addr = ep.describe();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    // How many records the device has seen acknowledged, as it runs.
    let acked_now = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let acked_seen = acked_now.clone();
    // The device's loop: host messages in, a shot every 100 ms while a
    // host is there, notifications out.
    let sim = std::thread::spawn(move || {
        let mut dev = Sap6Device::new(shots);
        let (mut rx, mut buf) = (Vec::new(), [0u8; 512]);
        let mut next = Instant::now();
        while !stop2.load(Ordering::Relaxed) {
            let present = ep.presence().unwrap() == Presence::Connected;
            if !present {
                dev.disconnect();
                rx.clear();
            }
            let n = ep.read(&mut buf, Duration::from_millis(5)).unwrap();
            rx.extend_from_slice(&buf[..n]);
            let now = Instant::now();
            for m in take_messages(&mut rx) {
                dev.handle_write(now, &m);
            }
            dev.handle_timeout(now);
            if present && now >= next {
                dev.take_shot(now);
                next = now + Duration::from_millis(100);
            }
            while let Some(m) = dev.poll_transmit() {
                ep.write_all(&frame_message(&m)).unwrap();
            }
            acked_now.store(dev.acknowledged().len(), Ordering::Relaxed);
        }
        dev.acknowledged().to_vec()
    });
    let db = temp_db("sap6-nan");
    let daemon = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["log", "--tcp", &addr, "--model", "sap6", "--quiet", "--db"])
        .arg(&db)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // All three stored, and the device has seen the three acks (the last
    // leaves the host after its commit).
    wait(
        "three records stored and acknowledged",
        &|| shot_raws(&db).len() >= 3 && acked_seen.load(Ordering::Relaxed) >= 3,
        &|| {
            format!(
                "{} stored, {} acknowledged",
                shot_raws(&db).len(),
                acked_seen.load(Ordering::Relaxed)
            )
        },
    );
    let stderr = log_support::terminate(daemon);
    stop.store(true, Ordering::Relaxed);
    let acked = sim.join().unwrap();
    let mut store = Store::open_read_only(&db).unwrap();
    let rows = store.all_shots().unwrap();
    assert_eq!(rows.len(), 3, "all three stored: {stderr}");
    assert_eq!(acked.len(), 3, "the device saw all three acked: {stderr}");
    assert_eq!(
        rows.iter().map(|r| r.raw.clone()).collect::<Vec<_>>(),
        acked,
        "the raw records, as sent"
    );
    assert!(rows[1].distance_m.is_nan(), "kept as not a number");
    assert!(rows[1].suspect, "flagged");
    assert!(!rows[0].suspect && !rows[2].suspect);
    let trip = store.trips().unwrap()[0].id;
    let snap = hedgehog::cave::snapshot(&mut store, Some(trip)).unwrap();
    let splays: Vec<f64> = snap
        .splays
        .values()
        .flatten()
        .map(|s| s.distance_m)
        .collect();
    assert_eq!(splays.len(), 2, "the NaN places nothing: {splays:?}");
    assert!(splays.iter().all(|d| d.is_finite()));
}
