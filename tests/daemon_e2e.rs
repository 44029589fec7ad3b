//! The daemon end to end, as a user runs it: `hedgehog log` as a child
//! process against the simulated device over a real pseudo-terminal (the
//! real serialport code) and over TCP, with the real SQLite file; killed
//! with SIGKILL at random moments and restarted; the link dropped at random
//! bytes. Afterwards the station log holds every shot the device saw
//! acknowledged, exactly once, with identical raw bytes.
#![cfg(target_os = "linux")]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod log_support;

use distox_sim::device::{Device, DeviceConfig};
use distox_sim::duplex::Faults;
use distox_sim::dxlog::Recording;
use distox_sim::record::shot_packets;
use distox_sim::run::{Pacing, Runner};
use distox_sim::scenario::ScenarioShot;
use distox_sim::transport::{Endpoint, PtyEndpoint, TcpEndpoint};
use hedgehog::store::Store;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn daemon(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .arg("log")
        .args(args)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hedgehog log")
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

/// Waits until the log holds `n` shots, or until it has gained none for
/// `stalled` (a stopped daemon, a lost device): a loaded machine logs
/// slower but keeps going, so the wait ends on progress, not on a total.
fn wait_for(db: &Path, n: usize, stalled: Duration) -> Vec<Vec<u8>> {
    let mut seen = 0;
    let mut last_progress = Instant::now();
    loop {
        let raws = shot_raws(db);
        if raws.len() > seen {
            seen = raws.len();
            last_progress = Instant::now();
        }
        if raws.len() >= n || last_progress.elapsed() > stalled {
            return raws;
        }
        std::thread::sleep(Duration::from_millis(100));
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

fn ferenc_packets() -> (Recording, Vec<Vec<u8>>) {
    let rec = Recording::read(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sim/recordings/ferenc-x310.dxlog"
    )))
    .unwrap();
    let raws = shot_packets(&rec);
    (rec, raws)
}

fn sim_child(args: &[&str]) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .arg("sim")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.take().unwrap()),
        &mut line,
    )
    .unwrap();
    (child, line.trim().to_string())
}

#[test]
fn ferenc_over_the_pty_lands_in_the_log_exactly_once() {
    let (_, want) = ferenc_packets();
    assert_eq!(want.len(), 9494);
    let rec = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sim/recordings/ferenc-x310.dxlog"
    );
    let (mut sim, path) = sim_child(&["--pty", "--recording", rec, "--speed", "3000"]);
    let db = temp_db("pty");
    let d = daemon(&[
        "--device",
        &path,
        "--db",
        db.to_str().unwrap(),
        "--trip",
        "ferenc",
    ]);
    let got = wait_for(&db, want.len(), Duration::from_secs(30));
    let stderr = terminate(d);
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(stderr.contains("station log closed"), "{stderr}");
    assert_eq!(got.len(), want.len(), "every ferenc shot, once");
    assert_eq!(got, want, "identical raw bytes, in order");
    let s = Store::open_read_only(&db).unwrap();
    let rows = s.all_shots().unwrap();
    assert!(
        rows.iter().all(|r| r.vector_raw.is_some()),
        "each X310 shot joined with its vector"
    );
    assert_eq!(format!("{:.2}", rows[0].azimuth_deg), "225.84");
}

#[test]
fn ferenc_over_tcp_lands_in_the_log_exactly_once() {
    let (_, want) = ferenc_packets();
    let rec = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sim/recordings/ferenc-x310.dxlog"
    );
    let (mut sim, addr) = sim_child(&[
        "--listen",
        "127.0.0.1:0",
        "--recording",
        rec,
        "--speed",
        "3000",
    ]);
    let db = temp_db("tcp");
    let d = daemon(&["--tcp", &addr, "--db", db.to_str().unwrap()]);
    let got = wait_for(&db, want.len(), Duration::from_secs(30));
    terminate(d);
    let _ = sim.kill();
    let _ = sim.wait();
    assert_eq!(got, want);
}

fn scenario(n: usize) -> Vec<ScenarioShot> {
    (0..n)
        .map(|i| {
            ScenarioShot::splay(
                "1",
                0.5 + (i % 997) as f64 * 0.013,
                (i as f64 * 7.77) % 360.0,
                ((i as f64 * 3.3) % 170.0) - 85.0,
            )
        })
        .collect()
}

/// The simulator running in this process, so the test can see what it saw
/// acknowledged.
struct InProcessSim {
    at: String,
    finish: std::sync::Arc<std::sync::Mutex<Option<Instant>>>,
    handle: std::thread::JoinHandle<(Vec<Vec<u8>>, usize)>,
}

impl InProcessSim {
    /// Lets the device run until every packet it sent was acknowledged
    /// and no shot is left to take, or until `within` has passed, then
    /// stops it. Returns the acknowledged measurement packets and how
    /// many shots the device still holds. (An ack leaves the host after
    /// the shot is stored, so "stored" alone does not mean the device has
    /// it yet; waiting for the device's own queue has a reason to end.)
    fn finish(self, within: Duration) -> (Vec<Vec<u8>>, usize) {
        *self.finish.lock().unwrap() = Some(Instant::now() + within);
        self.handle.join().unwrap()
    }
}

fn sim_in_process(
    endpoint: Box<dyn Endpoint>,
    shots: usize,
    interval: Duration,
    faults: Option<Faults>,
) -> InProcessSim {
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(scenario(shots));
    let mut runner = Runner::new(
        device,
        endpoint,
        Pacing::Every {
            interval,
            speed: 1.0,
        },
        faults,
    );
    let at = runner.describe();
    let finish = std::sync::Arc::new(std::sync::Mutex::new(None::<Instant>));
    let until = finish.clone();
    let handle = std::thread::spawn(move || {
        runner
            .run(|d| match *until.lock().unwrap() {
                Some(deadline) => d.unsent() + d.remaining() == 0 || Instant::now() > deadline,
                None => false,
            })
            .unwrap();
        let d = runner.device();
        let acked = d
            .acknowledged()
            .iter()
            .filter(|p| p[0] & 0x3F == 1)
            .cloned()
            .collect();
        (acked, d.unsent() + d.remaining())
    });
    InProcessSim { at, finish, handle }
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

#[test]
fn sigkill_at_random_moments_loses_and_doubles_nothing() {
    const SHOTS: usize = 2000;
    let sim = sim_in_process(
        Box::new(PtyEndpoint::open().unwrap()),
        SHOTS,
        Duration::from_millis(4),
        None,
    );
    let path = sim.at.clone();
    let db = temp_db("kill");
    let dbs = db.to_str().unwrap().to_string();
    let mut rng = Rng(0x5eed_1234_abcd);
    let mut kills = 0;
    let end = Instant::now() + Duration::from_secs(240);
    loop {
        let mut d = daemon(&["--device", &path, "--db", &dbs]);
        let stored = shot_raws(&db).len();
        if stored >= SHOTS || Instant::now() > end {
            terminate(d);
            break;
        }
        // Let it run 20–400 ms, then kill it without warning.
        std::thread::sleep(Duration::from_millis(20 + rng.next() % 380));
        if kills < 25 {
            d.kill().unwrap(); // SIGKILL
            d.wait().unwrap();
            kills += 1;
        } else {
            // Enough kills: let it finish the stream.
            let got = wait_for(&db, SHOTS, Duration::from_secs(60));
            assert_eq!(got.len(), SHOTS);
            terminate(d);
            break;
        }
    }
    // The daemon was stopped cleanly after the last shot: its acks are
    // out, and the device empties its queue.
    let (acked, left) = sim.finish(Duration::from_secs(30));
    let got = shot_raws(&db);
    assert!(kills >= 20, "only {kills} kills");
    assert_eq!(left, 0, "the device still holds unacknowledged shots");
    assert_eq!(acked.len(), SHOTS);
    assert_eq!(
        got.len(),
        SHOTS,
        "each shot exactly once after {kills} kills"
    );
    let acked: Vec<Vec<u8>> = acked;
    assert_eq!(
        got, acked,
        "the log holds what the device saw acknowledged, in order"
    );
}

#[test]
fn link_dropped_at_random_bytes_loses_and_doubles_nothing() {
    const SHOTS: usize = 2000;
    let ep = TcpEndpoint::bind("127.0.0.1:0").unwrap();
    let mut faults = Faults::none(42);
    faults.link_drop = 0.01;
    let sim = sim_in_process(Box::new(ep), SHOTS, Duration::from_millis(4), Some(faults));
    let db = temp_db("drop");
    let d = daemon(&["--tcp", &sim.at, "--db", db.to_str().unwrap()]);
    let got = wait_for(&db, SHOTS, Duration::from_secs(60));
    // The last acks may need the link back (it drops at random): the
    // daemon keeps running until the device holds nothing.
    let (acked, left) = sim.finish(Duration::from_secs(60));
    let stderr = terminate(d);
    assert_eq!(got.len(), SHOTS, "{stderr}");
    assert_eq!(left, 0);
    assert_eq!(shot_raws(&db), acked);
}

#[test]
fn bad_device_path_and_foreign_database_are_clear_errors() {
    let db = temp_db("errors");
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--device",
            "/dev/does-not-exist",
            "--db",
            db.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/dev/does-not-exist: no such device"), "{err}");

    let foreign = db.with_file_name("foreign.sqlite");
    rusqlite::Connection::open(&foreign)
        .unwrap()
        .execute_batch("CREATE TABLE x (y);")
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--device",
            "/dev/null",
            "--db",
            foreign.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a Hedgehog station log"));
}

#[test]
fn ble_without_bluetooth_is_a_clear_error_not_a_panic() {
    let db = temp_db("ble");
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--ble",
            "DistoXBLE-0001",
            "--db",
            db.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("Bluetooth unavailable") || err.contains("no such device"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["devices", "--scan", "0.5"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("ble"));
}

/// What crossed the simulated DistoX-BLE's link, in order, as the device
/// saw it.
#[derive(Debug)]
enum Wire {
    /// A notification the device sent (unframed, as [XB] has them).
    Sent(Vec<u8>),
    /// A write from the host, as it came (its `data:` frame whole).
    Wrote(Vec<u8>),
}

/// The host's ack of a 17-byte shot frame whose packet 1 has its sequence
/// bit clear, and set: `64 61 74 61 3A 01 R 0D 0A` with R = (frame byte 1 &
/// 0x80) | 0x55 (firmware-notes/distox-ble.md, "Ack" and the host writes'
/// "ack, seq 0 / 1" row).
const XBLE_ACK_SEQ_0: [u8; 9] = [0x64, 0x61, 0x74, 0x61, 0x3A, 0x01, 0x55, 0x0D, 0x0A];
const XBLE_ACK_SEQ_1: [u8; 9] = [0x64, 0x61, 0x74, 0x61, 0x3A, 0x01, 0xD5, 0x0D, 0x0A];

/// A simulated DistoX-BLE over TCP logged by `hedgehog log --model xble`:
/// the log holds each shot frame the device sent, byte for byte, once and
/// in order; they are the frames the device saw acknowledged; and each
/// frame was acknowledged with the ack bytes the DistoX-BLE document gives
/// for its sequence bit, and with nothing else.
#[test]
fn distox_ble_stream_over_tcp_lands_in_the_log() {
    use distox_sim::transport::{Presence, frame_message, take_messages};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let cave = distox_sim::synthetic::CaveSpec {
        seed: 1,
        stations: 3,
        splays_per_station: 30,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let total = cave.shots.len();
    let mut ep = TcpEndpoint::bind("127.0.0.1:0").unwrap();
    let addr = ep.describe();
    let stop = Arc::new(AtomicBool::new(false));
    // What the device has seen acknowledged, and what it still holds
    // (shots not taken, frames not acknowledged), as it runs.
    let acked = Arc::new(AtomicUsize::new(0));
    let held = Arc::new(AtomicUsize::new(total));
    let sim = {
        let (stop, acked, held) = (stop.clone(), acked.clone(), held.clone());
        let shots = cave.shots.clone();
        std::thread::spawn(move || {
            let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::XBle));
            dev.load_shots(shots);
            let (mut rx, mut buf) = (Vec::new(), [0u8; 512]);
            let mut wire = Vec::new();
            let mut was_present = false;
            let mut next = Instant::now();
            while !stop.load(Ordering::Relaxed) {
                let present = ep.presence().unwrap() == Presence::Connected;
                let now = Instant::now();
                if present && !was_present {
                    rx.clear();
                    dev.connect(now);
                } else if !present && was_present {
                    dev.disconnect();
                }
                was_present = present;
                let n = ep.read(&mut buf, Duration::from_millis(5)).unwrap();
                rx.extend_from_slice(&buf[..n]);
                let now = Instant::now();
                for m in take_messages(&mut rx) {
                    wire.push(Wire::Wrote(m.clone()));
                    dev.handle_write(now, &m);
                }
                dev.handle_timeout(now);
                // The surveyor shoots every 10 ms while the host is there;
                // the device sends the next frame after the ack [XB].
                if present && now >= next {
                    dev.take_shot(now);
                    next = now + Duration::from_millis(10);
                }
                while dev.poll_event().is_some() {}
                while let Some(m) = dev.poll_transmit() {
                    ep.write_all(&frame_message(&m)).unwrap();
                    wire.push(Wire::Sent(m));
                }
                acked.store(dev.acknowledged().len(), Ordering::Relaxed);
                held.store(dev.remaining() + dev.unsent(), Ordering::Relaxed);
            }
            (dev.acknowledged().to_vec(), wire)
        })
    };
    let db = temp_db("xble");
    let d = daemon(&[
        "--tcp",
        &addr,
        "--model",
        "xble",
        "--db",
        db.to_str().unwrap(),
    ]);
    // Every shot stored, and the device holds nothing: the last ack, which
    // leaves the host after its shot's commit, has reached it.
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        let (stored, a, h) = (
            shot_raws(&db).len(),
            acked.load(Ordering::Relaxed),
            held.load(Ordering::Relaxed),
        );
        if stored == total && a == total && h == 0 {
            break;
        }
        assert!(
            Instant::now() < end,
            "timed out: {stored} of {total} shots stored, {a} acknowledged, {h} held by the device"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    terminate(d);
    stop.store(true, Ordering::Relaxed);
    let (acknowledged, wire) = sim.join().unwrap();
    let got = shot_raws(&db);
    // The shot frames the device sent, each once (a frame resent when its
    // ack was late is the same frame), in order.
    let mut sent: Vec<Vec<u8>> = Vec::new();
    for w in &wire {
        if let Wire::Sent(m) = w
            && m.len() == 17
            && m[0] == 0x01
            && sent.last() != Some(m)
        {
            sent.push(m.clone());
        }
    }
    assert_eq!(sent.len(), total, "one shot frame per shot");
    assert_eq!(got, sent, "the log holds the frames as sent, byte for byte");
    assert_eq!(acknowledged, sent, "the device saw each frame acknowledged");
    // The host wrote the connect steps' reads (firmware, hardware, status
    // word: the host writes' table of the DistoX-BLE document) and acks,
    // nothing else, besides the GATT operations of the test's transport
    // (the subscribe).
    let is_ack = |m: &[u8]| m == XBLE_ACK_SEQ_0 || m == XBLE_ACK_SEQ_1;
    let mut others: Vec<&Vec<u8>> = wire
        .iter()
        .filter_map(|w| match w {
            Wire::Wrote(m) if !is_ack(m) && m[0] != distox_protocol::ble::gatt::CONTROL => Some(m),
            _ => None,
        })
        .collect();
    // A read sent again after its 2 s timeout (a loaded machine) is the
    // same read.
    others.dedup();
    let connect: [&[u8]; 3] = [
        &[
            0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x00, 0xE0, 0x04, 0x0D, 0x0A,
        ],
        &[
            0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x04, 0xE0, 0x04, 0x0D, 0x0A,
        ],
        &[
            0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x44, 0xC0, 0x04, 0x0D, 0x0A,
        ],
    ];
    assert_eq!(
        others, connect,
        "the host's writes other than acks are the connect steps'"
    );
    // Each frame's ack: every ack the host wrote between the frame's first
    // sending and the next frame's (a resent frame is acked again, D15) is
    // that frame's, and there is at least one.
    let first_sent: Vec<usize> = sent
        .iter()
        .map(|f| {
            wire.iter()
                .position(|w| matches!(w, Wire::Sent(m) if m == f))
                .unwrap()
        })
        .collect();
    let before_first = wire[..first_sent[0]]
        .iter()
        .filter(|w| matches!(w, Wire::Wrote(m) if is_ack(m)))
        .count();
    assert_eq!(before_first, 0, "no ack before the first frame");
    for (i, f) in sent.iter().enumerate() {
        let want = if f[1] & 0x80 == 0 {
            XBLE_ACK_SEQ_0
        } else {
            XBLE_ACK_SEQ_1
        };
        let until = first_sent.get(i + 1).copied().unwrap_or(wire.len());
        let acks: Vec<&Vec<u8>> = wire[first_sent[i]..until]
            .iter()
            .filter_map(|w| match w {
                Wire::Wrote(m) if is_ack(m) => Some(m),
                _ => None,
            })
            .collect();
        assert!(
            !acks.is_empty() && acks.iter().all(|m| m.as_slice() == want),
            "shot {i} (frame {f:02X?}) acknowledged with {acks:02X?}, not {want:02X?}"
        );
    }
    // The frames as CaveSurvey's real ones are (firmware-notes D23): the
    // X2's measurement packet with sequence bit 0, its vector packet with
    // bit 1, so the frame's own bit (byte 1, what the ack is built from)
    // stays clear and every frame is acked `55`.
    let not_as_documented: Vec<&Vec<u8>> = sent
        .iter()
        .filter(|f| f[1] & 0x80 != 0 || f[9] & 0x80 == 0)
        .collect();
    assert!(
        not_as_documented.is_empty(),
        "{} of {total} frames without the documented sequence bits (measurement 0, vector 1): {:02X?}",
        not_as_documented.len(),
        not_as_documented.first()
    );
    let rows = Store::open_read_only(&db).unwrap().all_shots().unwrap();
    assert!(
        rows.iter().all(|r| r.vector_raw.is_some()),
        "the vector came in the same notification"
    );
    for (i, (r, s)) in rows.iter().zip(&cave.shots).enumerate() {
        assert!(
            (r.distance_m - s.distance_m).abs() < 0.0015,
            "shot {i}: {} m logged, {} m shot",
            r.distance_m,
            s.distance_m
        );
    }
}

#[test]
fn garbage_on_the_wire_is_logged_and_nothing_stored_is_lost() {
    const SHOTS: usize = 80;
    let ep = PtyEndpoint::open().unwrap();
    let mut faults = Faults::none(7);
    faults.corrupt = 0.03;
    faults.split = 0.3;
    faults.byte_drop = 0.02;
    let sim = sim_in_process(Box::new(ep), SHOTS, Duration::from_millis(5), Some(faults));
    let db = temp_db("garbage");
    let child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["log", "--device", &sim.at, "--db", db.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let got = wait_for(&db, SHOTS, Duration::from_secs(60));
    let (acked, left) = sim.finish(Duration::from_secs(60));
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("discarded bytes"),
        "the garbage is reported"
    );
    assert_eq!(got.len(), SHOTS);
    assert_eq!(left, 0);
    assert_eq!(shot_raws(&db), acked);
    // The journal keeps the discarded bytes' note.
    let c = rusqlite::Connection::open(&db).unwrap();
    let notes: i64 = c
        .query_row(
            "SELECT count(*) FROM journal WHERE note LIKE 'discarded%'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert!(notes > 0);
}

#[test]
fn two_devices_log_into_one_trip_at_once() {
    let a = PtyEndpoint::open().unwrap();
    let b = TcpEndpoint::bind("127.0.0.1:0").unwrap();
    let sim_a = sim_in_process(Box::new(a), 150, Duration::from_millis(5), None);
    let sim_b = sim_in_process(Box::new(b), 120, Duration::from_millis(7), None);
    let db = temp_db("two");
    let d = daemon(&[
        "--device",
        &sim_a.at,
        "--tcp",
        &sim_b.at,
        "--db",
        db.to_str().unwrap(),
        "--trip",
        "together",
    ]);
    let got = wait_for(&db, 270, Duration::from_secs(30));
    let (acked_a, left_a) = sim_a.finish(Duration::from_secs(30));
    let (acked_b, left_b) = sim_b.finish(Duration::from_secs(30));
    terminate(d);
    assert_eq!(got.len(), 270);
    assert_eq!((left_a, left_b), (0, 0), "both devices emptied");
    let s = Store::open_read_only(&db).unwrap();
    let rows = s.all_shots().unwrap();
    let trips: std::collections::BTreeSet<_> = rows.iter().map(|r| r.trip).collect();
    assert_eq!(trips.len(), 1, "one trip");
    let devices: std::collections::BTreeSet<_> = rows.iter().map(|r| r.device).collect();
    assert_eq!(devices.len(), 2, "two devices");
    let by = |dev| {
        rows.iter()
            .filter(|r| r.device == dev)
            .map(|r| r.raw.clone())
            .collect::<Vec<_>>()
    };
    let mut lists = vec![by(rows[0].device)];
    lists.push(by(*devices.iter().find(|d| **d != rows[0].device).unwrap()));
    lists.sort_by_key(|l| l.len());
    assert_eq!(lists[0], acked_b);
    assert_eq!(lists[1], acked_a);
}

#[test]
fn bric_records_over_tcp_land_in_the_log_and_make_legs() {
    let (mut sim, addr) = sim_child(&[
        "--listen",
        "127.0.0.1:0",
        "--model",
        "bric",
        "--synthetic",
        "good",
        "--stations",
        "3",
        "--splays",
        "20",
        "--speed",
        "300",
    ]);
    let db = temp_db("bric");
    let d = daemon(&[
        "--tcp",
        &addr,
        "--model",
        "bric",
        "--db",
        db.to_str().unwrap(),
    ]);
    let mut cave = distox_sim::synthetic::CaveSpec {
        seed: 1,
        stations: 3,
        splays_per_station: 20,
        ..Default::default()
    }
    .generate()
    .unwrap();
    // `hedgehog sim --synthetic` plays a cave as a surveyor scans it.
    cave.shots = distox_sim::surveyor::scan_sessions(&cave.shots);
    let got = wait_for(&db, cave.shots.len(), Duration::from_secs(30));
    // Leg decisions are stored just after the shot that completes them,
    // with the mark of the last shot decided.
    let end = Instant::now() + Duration::from_secs(30);
    while !log_support::decided(&db) {
        assert!(
            Instant::now() < end,
            "the last shots' decisions were never stored"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    terminate(d);
    let _ = sim.kill();
    let _ = sim.wait();
    assert_eq!(got.len(), cave.shots.len());
    assert!(
        got.iter().all(|raw| raw.len() == 20 + 19 + 18),
        "primary, metadata and errors kept raw"
    );
    let rows = Store::open_read_only(&db).unwrap().all_shots().unwrap();
    for (r, s) in rows.iter().zip(&cave.shots) {
        assert!(
            (r.distance_m - s.distance_m).abs() < 1e-5,
            "{} vs {}",
            r.distance_m,
            s.distance_m
        );
    }
    // The leg shots are the played legs' shots.
    let is_leg: Vec<bool> = rows.iter().map(|r| r.to_station.is_some()).collect();
    let want: Vec<bool> = cave.shots.iter().map(|s| s.to.is_some()).collect();
    assert_eq!(is_leg, want, "which shots are legs");
    assert!(
        rows.iter().all(|r| r.from_station.is_some()),
        "every shot has a station"
    );
    // The BRIC says no station names (the daemon numbers its stations), so
    // the stations are matched through the shots: each shot's station in
    // the cave (a leg's both ends) is one logged station, every time it
    // comes; no two of the cave's stations are one logged station; and
    // every logged station is one of the cave's. So the logged network is
    // the cave's, station for station, and each logged leg joins the
    // stations the cave's leg does.
    let mut as_logged: std::collections::BTreeMap<String, i64> = std::collections::BTreeMap::new();
    let mut pairs = Vec::new();
    for (i, (r, s)) in rows.iter().zip(&cave.shots).enumerate() {
        pairs.push((i, s.from.clone(), r.from_station.unwrap().0));
        if let (Some(to), Some(logged)) = (&s.to, r.to_station) {
            pairs.push((i, to.clone(), logged.0));
        }
    }
    for (i, name, logged) in &pairs {
        let first = *as_logged.entry(name.clone()).or_insert(*logged);
        assert_eq!(
            first, *logged,
            "shot {i}: the cave's station {name} is logged station {logged} here and {first} before"
        );
    }
    let mut as_cave: std::collections::BTreeMap<i64, &str> = std::collections::BTreeMap::new();
    for (name, logged) in &as_logged {
        if let Some(other) = as_cave.insert(*logged, name) {
            panic!(
                "the cave's stations {other} and {name} are both logged station {logged}: {as_logged:?}"
            );
        }
    }
    let cave_stations: std::collections::BTreeSet<&str> =
        cave.stations.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        as_logged
            .keys()
            .map(String::as_str)
            .collect::<std::collections::BTreeSet<_>>(),
        cave_stations,
        "every station of the cave is logged"
    );
    let logged_stations: std::collections::BTreeSet<i64> = rows
        .iter()
        .flat_map(|r| std::iter::once(r.from_station.unwrap().0).chain(r.to_station.map(|t| t.0)))
        .collect();
    assert_eq!(
        logged_stations,
        as_cave.keys().copied().collect(),
        "every logged station is one of the cave's: {as_logged:?}"
    );
    // The cave's legs, by their stations, are the logged legs.
    let cave_legs: std::collections::BTreeSet<(i64, i64)> = cave
        .legs
        .iter()
        .map(|l| {
            let (a, b) = (as_logged[&l.0], as_logged[&l.1]);
            (a.min(b), a.max(b))
        })
        .collect();
    let logged_legs: std::collections::BTreeSet<(i64, i64)> = rows
        .iter()
        .filter_map(|r| {
            let (a, b) = (r.from_station?.0, r.to_station?.0);
            Some((a.min(b), a.max(b)))
        })
        .collect();
    assert_eq!(
        logged_legs, cave_legs,
        "the logged legs join the stations the cave's legs do ({as_logged:?})"
    );
    assert_eq!(
        cave_legs.len(),
        cave.legs.len(),
        "no two legs of the cave join the same stations"
    );
}

#[test]
fn a_device_another_logger_has_open_is_busy() {
    let sim = sim_in_process(
        Box::new(PtyEndpoint::open().unwrap()),
        50,
        Duration::from_millis(20),
        None,
    );
    let path = sim.at.clone();
    let db = temp_db("busy");
    let first = daemon(&["--device", &path, "--db", db.to_str().unwrap()]);
    wait_for(&db, 3, Duration::from_secs(20));
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--device",
            &path,
            "--db",
            temp_db("busy2").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("device is busy"), "{err}");
    terminate(first);
    sim.finish(Duration::ZERO);
}

/// A BRIC logs through the same station log as the others: the station the
/// surveyor stands at and the name they gave the next station
/// (`hedgehog station --current/--next`) are followed, so the BRIC's first
/// leg starts at that station and reaches the named one.
#[test]
fn a_bric_follows_the_current_and_the_next_station_the_surveyor_sets() {
    let db = temp_db("bric-names");
    // An earlier day's survey, A → B, imported; the BRIC goes on from B.
    let csv = db.with_file_name("day1.csv");
    std::fs::write(
        &csv,
        "# day 1\n# from to tape compass clino extend flags\nA,B,5.00,10.0,0.0,,,\n",
    )
    .unwrap();
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let dbs = db.to_str().unwrap();
    run(&[
        "import",
        "--format",
        "topodroid-csv",
        csv.to_str().unwrap(),
        "--db",
        dbs,
        "--trip",
        "bric day",
    ]);
    run(&["station", "--db", dbs, "--current", "B", "--next", "K1"]);
    let (mut sim, addr) = sim_child(&[
        "--listen",
        "127.0.0.1:0",
        "--model",
        "bric",
        "--synthetic",
        "good",
        "--order",
        "table",
        "--stations",
        "3",
        "--splays",
        "20",
        "--speed",
        "300",
    ]);
    let d = daemon(&[
        "--tcp", &addr, "--model", "bric", "--db", dbs, "--trip", "bric day",
    ]);
    let end = Instant::now() + Duration::from_secs(30);
    let first_leg = || {
        let s = Store::open_read_only(&db).ok()?;
        let rows = s.all_shots().ok()?;
        let leg = rows
            .iter()
            .find(|r| r.to_station.is_some() && r.device.is_some())?
            .clone();
        let mut s = s;
        Some((
            s.station_name(leg.from_station?).ok()?,
            s.station_name(leg.to_station?).ok()?,
        ))
    };
    let mut got = None;
    while got.is_none() && Instant::now() < end {
        got = first_leg();
        std::thread::sleep(Duration::from_millis(50));
    }
    terminate(d);
    let _ = sim.kill();
    let _ = sim.wait();
    let rows = Store::open_read_only(&db).unwrap().all_shots().unwrap();
    assert_eq!(
        got,
        Some(("B".to_string(), "K1".to_string())),
        "{} rows, {} legs: {:?}",
        rows.len(),
        rows.iter().filter(|r| r.to_station.is_some()).count(),
        rows.iter()
            .take(8)
            .map(|r| (r.device, r.from_station, r.to_station))
            .collect::<Vec<_>>()
    );
}
