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
    let mut runner = BricRunner::new(
        shots,
        Box::new(TcpEndpoint::bind("127.0.0.1:0").unwrap()),
        Duration::from_millis(40),
    );
    // After 3 shots, shots 4–6 are sent (and confirmed by the BLE stack,
    // as far as the BRIC knows) but never reach the daemon; the link drops.
    runner.lose_over_a_drop(3, 3);
    let addr = runner.describe();
    let stop = runner.stop_flag();
    let sim = std::thread::spawn(move || {
        runner.run().unwrap();
        runner.device().unsynced()
    });
    let db = temp_db("bric-lost");
    let daemon = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--tcp",
            &addr,
            "--model",
            "bric",
            "--db",
            db.to_str().unwrap(),
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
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
    let mut runner = BricRunner::new(
        shots,
        Box::new(TcpEndpoint::bind("127.0.0.1:0").unwrap()),
        Duration::from_millis(40),
    );
    // Shots 4 and 5 never reach the daemon; the link stays up, so the
    // daemon sees 6 after 3 and asks for 4 and 5 through Last Time. They
    // are stored after 6.
    runner.lose_within_connection(3, 2);
    let addr = runner.describe();
    let stop = runner.stop_flag();
    let sync_points = runner.sync_points();
    let sim = std::thread::spawn(move || {
        runner.run().unwrap();
        runner.device().unsynced()
    });
    let db = temp_db("bric-gap");
    let log = |db: &Path| {
        Command::new(env!("CARGO_BIN_EXE_hedgehog"))
            .args(["log", "--tcp", &addr, "--model", "bric", "--db"])
            .arg(db)
            .arg("--quiet")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let wait = |what: &str, done: &dyn Fn() -> bool, seen: &dyn Fn() -> String| {
        let deadline = Instant::now() + Duration::from_secs(60);
        while !done() {
            assert!(
                Instant::now() < deadline,
                "timed out waiting for {what}; last seen: {}",
                seen()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    let first = log(&db);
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
    let second = log(&db);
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
