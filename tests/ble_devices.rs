//! BLE device families end to end: `hedgehog log` as a child process
//! against simulated devices over TCP (the same length-prefixed messages
//! the BLE transport gives the daemon), with the real SQLite file.
#![cfg(target_os = "linux")]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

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
fn log_bric(addr: &str, db: &Path, quiet: bool) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["log", "--tcp", addr, "--model", "bric", "--db"])
        .arg(db)
        .args(quiet.then_some("--quiet"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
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

fn terminate(child: Child) -> String {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "daemon exit: {:?}", out.status);
    String::from_utf8_lossy(&out.stderr).into_owned()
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
    let daemon = log_bric(&addr, &db, true);
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut got = shot_raws(&db);
    while got.len() < SHOTS && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        got = shot_raws(&db);
    }
    let stderr = terminate(daemon);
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
    let first = log_bric(&addr, &db, true);
    wait(
        "all shots stored",
        &|| shot_raws(&db).len() >= SHOTS,
        &|| format!("{:?}", indices(&shot_raws(&db))),
    );
    terminate(first);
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
    let second = log_bric(&addr, &db, true);
    wait(
        "the second connection's Last Time write",
        &|| sync_points.lock().unwrap().len() > before,
        &|| format!("sync points {:?}", sync_points.lock().unwrap()),
    );
    let moved_to = *sync_points.lock().unwrap().last().unwrap();
    terminate(second);
    stop.store(true, Ordering::Relaxed);
    assert_eq!(sim.join().unwrap(), 0, "the BRIC holds nothing unsent");
    assert_eq!(moved_to, SHOTS, "the sync point is after the newest shot");
    assert_eq!(indices(&shot_raws(&db)), got, "nothing stored twice");
}

/// The station log is held by another program for longer than the
/// daemon waits (its 5 s busy timeout): the BRIC shot in hand cannot be
/// stored. A BRIC does not resend on its own, so the link asks for it again
/// from just before its time (Last Time); once the log is free, every shot
/// is stored, each once, and the daemon said the log was busy.
#[test]
fn a_bric_shot_the_busy_log_could_not_store_is_asked_for_again_and_stored_once() {
    const SHOTS: usize = 10;
    let shots: Vec<ScenarioShot> = (0..SHOTS)
        .map(|i| ScenarioShot::splay("1", 1.5 + i as f64 * 0.1, 30.0 * i as f64, 2.0))
        .collect();
    let runner = bric_on_tcp(shots, Duration::from_millis(300));
    let addr = runner.describe();
    let stop = runner.stop_flag();
    let sync_points = runner.sync_points();
    let sim = run_bric(runner);
    let db = temp_db("bric-busy");
    let daemon = log_bric(&addr, &db, false);
    let wait_for = |n: usize, what: &str| {
        wait(what, &|| shot_raws(&db).len() >= n, &|| {
            format!("{:?}", indices(&shot_raws(&db)))
        })
    };
    wait_for(3, "the first three shots");
    // Another program takes the log's write lock and holds it for 7 s.
    let sync_before = sync_points.lock().unwrap().len();
    {
        let conn = rusqlite::Connection::open(&db).unwrap();
        conn.execute_batch("BEGIN EXCLUSIVE").unwrap();
        std::thread::sleep(Duration::from_secs(7));
        conn.execute_batch("COMMIT").unwrap();
    }
    wait_for(SHOTS, "every shot");
    // Let a late resend arrive, if one were to be stored twice.
    std::thread::sleep(Duration::from_millis(800));
    let stderr = terminate(daemon);
    stop.store(true, Ordering::Relaxed);
    assert_eq!(sim.join().unwrap(), 0, "the BRIC holds nothing unsent");
    let mut got = indices(&shot_raws(&db));
    let stored_order = got.clone();
    got.sort_unstable();
    assert_eq!(
        got,
        (1..=SHOTS as u32).collect::<Vec<_>>(),
        "every shot once (stored in the order {stored_order:?}); daemon said: {stderr}"
    );
    assert!(
        sync_points.lock().unwrap().len() > sync_before,
        "the link moved the BRIC's sync point back; daemon said: {stderr}"
    );
    assert!(
        stderr.to_lowercase().contains("busy"),
        "the surveyor was told the log was busy: {stderr}"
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
    let stderr = terminate(daemon);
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
