//! The BLE families through btleplug's own code and a real D-Bus: `hedgehog
//! log --ble NAME` as a child process, its `DBUS_SYSTEM_BUS_ADDRESS` on a
//! private bus where the stand-in BlueZ (`sim/bluez/hedgehog_bluez.py`)
//! shows simulated devices by their real names, services and UUIDs. Each
//! device is a simulated instrument (`distox_sim`) on a TCP port of its own
//! on a thread of the test, which the stand-in relays to: StartNotify and
//! WriteValue in, notifications out as PropertiesChanged.
//!
//! For each family a few hundred shots: every one stored once with the raw
//! bytes the instrument sent, and, where the device takes acks (DistoX-BLE,
//! SAP6), none acknowledged before its row was in the log. Then the faults:
//! the device goes out of range mid-stream and comes back; a write the
//! device refuses is said plainly and nothing is lost.
#![cfg(target_os = "linux")]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod bluez_support;

use bluez_support::{Shown, StandIn, wait_for};
use distox_sim::bric::BricDevice;
use distox_sim::device::{Device, DeviceConfig};
use distox_sim::sap::{Sap5Device, Sap6Device};
use distox_sim::scenario::ScenarioShot;
use distox_sim::transport::{Endpoint, Presence, TcpEndpoint, frame_message, take_messages};
use hedgehog::store::Store;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hh-ble-bluez-{}-{name}", std::process::id()));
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

/// `n` shots of a made-up survey: splays with distinct readings.
fn shots(n: usize) -> Vec<ScenarioShot> {
    (0..n)
        .map(|i| {
            ScenarioShot::splay(
                "1",
                1.0 + (i % 97) as f64 * 0.031,
                (i as f64 * 7.3) % 360.0,
                ((i % 61) as f64) - 30.0,
            )
        })
        .collect()
}

/// The characteristics, from the device documents (firmware-notes/), that
/// the host subscribes last: once it has, the surveyor starts shooting.
const XBLE_NOTIFY: &str = "6e400003-b5a3-f393-e0a9-e50e24dcca9e"; // [XB]
const SAP5_NOTIFY: &str = "6e400002-b5a3-f393-e0a9-e50e24dcca9e"; // [S5] gatt_db.c TX
const SAP6_LEG: &str = "137c4435-8a64-4bcb-93f1-3792c6bdc968"; // [CB]
const BRIC_PRIMARY: &str = "000058d1-0000-1000-8000-00805f9b34fb"; // [BR] 0x58D1

/// A simulated instrument of any BLE family, as the test's device loop
/// drives it.
enum Instrument {
    XBle(Box<Device>),
    Sap5(Sap5Device),
    Sap6(Sap6Device),
    Bric(BricDevice),
}

impl Instrument {
    fn new(family: &str, shots: Vec<ScenarioShot>) -> Instrument {
        match family {
            "xble" => {
                let mut d = Device::new(DeviceConfig::new(distox_sim::Model::XBle));
                d.load_shots(shots);
                Instrument::XBle(Box::new(d))
            }
            "sap5" => Instrument::Sap5(Sap5Device::new(shots)),
            "sap6" => Instrument::Sap6(Sap6Device::new(shots)),
            "bric" => Instrument::Bric(BricDevice::new(shots)),
            other => panic!("no such family {other}"),
        }
    }

    /// The characteristic whose subscription starts the surveyor.
    fn last_subscribed(&self) -> &'static str {
        match self {
            Instrument::XBle(_) => XBLE_NOTIFY,
            Instrument::Sap5(_) => SAP5_NOTIFY,
            Instrument::Sap6(_) => SAP6_LEG,
            Instrument::Bric(_) => BRIC_PRIMARY,
        }
    }

    fn connect(&mut self, now: Instant) {
        if let Instrument::XBle(d) = self {
            d.connect(now);
        }
    }

    fn disconnect(&mut self) {
        match self {
            Instrument::XBle(d) => d.disconnect(),
            Instrument::Sap5(d) => d.disconnect(),
            Instrument::Sap6(d) => d.disconnect(),
            Instrument::Bric(d) => d.disconnect(),
        }
    }

    fn write(&mut self, now: Instant, m: &[u8]) {
        match self {
            Instrument::XBle(d) => d.handle_write(now, m),
            Instrument::Sap5(d) => d.handle_write(m),
            Instrument::Sap6(d) => d.handle_write(now, m),
            Instrument::Bric(d) => d.handle_write(m),
        }
    }

    fn tick(&mut self, now: Instant) {
        match self {
            Instrument::XBle(d) => {
                d.handle_timeout(now);
                while d.poll_event().is_some() {}
            }
            Instrument::Sap5(d) => while d.poll_event().is_some() {},
            Instrument::Sap6(d) => {
                d.handle_timeout(now);
                while d.poll_event().is_some() {}
            }
            Instrument::Bric(d) => while d.poll_event().is_some() {},
        }
    }

    /// The surveyor's next shot; false when none is left.
    fn shoot(&mut self, now: Instant) -> bool {
        match self {
            Instrument::XBle(d) => d.take_shot(now),
            Instrument::Sap5(d) => d.take_shot(),
            Instrument::Sap6(d) => d.take_shot(now),
            Instrument::Bric(d) => d.take_shot(),
        }
    }

    fn transmit(&mut self) -> Option<Vec<u8>> {
        match self {
            Instrument::XBle(d) => d.poll_transmit(),
            Instrument::Sap5(d) => d.poll_transmit(),
            Instrument::Sap6(d) => d.poll_transmit(),
            Instrument::Bric(d) => d.poll_transmit(),
        }
    }

    /// The records the device has seen acknowledged, for the families
    /// that take acks.
    fn acknowledged(&self) -> &[Vec<u8>] {
        match self {
            Instrument::XBle(d) => d.acknowledged(),
            Instrument::Sap6(d) => d.acknowledged(),
            Instrument::Sap5(_) | Instrument::Bric(_) => &[],
        }
    }

    /// Shots taken and not yet through (unacknowledged, or unsynced).
    fn backlog(&self, taken: usize) -> usize {
        match self {
            Instrument::XBle(d) => d.unsent(),
            Instrument::Sap5(_) => 0,
            Instrument::Sap6(d) => taken.saturating_sub(d.acknowledged().len()),
            Instrument::Bric(d) => d.unsynced(),
        }
    }
}

/// The shot records among what an instrument sent, once each, in the
/// order first sent (a resend is the same record), as the log stores
/// them: a DistoX-BLE's 17-byte shot frames (type 0x01 [XB]), a SAP5's
/// 8-byte packets [S5], a SAP6's 17-byte legs [CB], a BRIC's Primary,
/// Metadata and Errors records together without their tags [BR].
fn records(family: &str, sent: &[Vec<u8>]) -> Vec<Vec<u8>> {
    let mut out: Vec<Vec<u8>> = Vec::new();
    let mut push = |r: Vec<u8>| {
        if !out.contains(&r) {
            out.push(r);
        }
    };
    match family {
        "xble" => sent
            .iter()
            .filter(|m| m.len() == 17 && m[0] == 0x01)
            .for_each(|m| push(m.clone())),
        "sap5" => sent.iter().for_each(|m| push(m.clone())),
        "sap6" => sent
            .iter()
            .filter(|m| m.len() == 17)
            .for_each(|m| push(m.clone())),
        "bric" => {
            let mut cur: Vec<u8> = Vec::new();
            for m in sent {
                if m[0] == 1 && !cur.is_empty() {
                    push(std::mem::take(&mut cur));
                }
                cur.extend_from_slice(&m[1..]);
            }
            if !cur.is_empty() {
                push(cur);
            }
        }
        other => panic!("no such family {other}"),
    }
    out
}

/// What the device loop shows as it runs.
#[derive(Debug, Default, Clone)]
struct Seen {
    connected: bool,
    connections: usize,
    subscribed: bool,
    taken: usize,
    sent: usize,
    acked: usize,
    /// Acks that reached the device before their record was in the log.
    early_acks: Vec<String>,
}

/// A simulated instrument on a TCP port, on a thread: it takes a shot
/// every 10 ms while a host is subscribed and its backlog is short, up to
/// the number `allowed` says (of `total`); a host write arrives as the
/// device sees it.
struct DeviceLoop {
    addr: String,
    seen: Arc<Mutex<Seen>>,
    /// How many shots the surveyor may have taken by now.
    allowed: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<Vec<Vec<u8>>>,
}

impl DeviceLoop {
    fn start(family: &str, total: usize, allowed: usize, db: &Path) -> DeviceLoop {
        let mut ep = TcpEndpoint::bind("127.0.0.1:0").unwrap();
        let addr = ep.describe();
        let seen = Arc::new(Mutex::new(Seen::default()));
        let allowed = Arc::new(AtomicUsize::new(allowed));
        let stop = Arc::new(AtomicBool::new(false));
        let mut dev = Instrument::new(family, shots(total));
        let (s, a, st, db) = (
            seen.clone(),
            allowed.clone(),
            stop.clone(),
            db.to_path_buf(),
        );
        let handle = std::thread::spawn(move || {
            let (mut rx, mut buf) = (Vec::new(), [0u8; 1024]);
            let mut sent = Vec::new();
            let mut was_present = false;
            let mut subscribed = false;
            let (mut taken, mut acked) = (0usize, 0usize);
            let mut next = Instant::now();
            let last = dev.last_subscribed();
            while !st.load(Ordering::Relaxed) {
                let present = ep.presence().unwrap() == Presence::Connected;
                let now = Instant::now();
                if present && !was_present {
                    rx.clear();
                    dev.connect(now);
                    s.lock().unwrap().connections += 1;
                } else if !present && was_present {
                    dev.disconnect();
                    subscribed = false;
                }
                was_present = present;
                let n = ep.read(&mut buf, Duration::from_millis(2)).unwrap();
                rx.extend_from_slice(&buf[..n]);
                let now = Instant::now();
                for m in take_messages(&mut rx) {
                    if m.len() > 2 && m[0] == 0 && m[1] == b'S' && &m[2..] == last.as_bytes() {
                        subscribed = true;
                    }
                    dev.write(now, &m);
                }
                dev.tick(now);
                if present
                    && subscribed
                    && now >= next
                    && taken < total.min(a.load(Ordering::Relaxed))
                    && dev.backlog(taken) < 3
                    && dev.shoot(now)
                {
                    taken += 1;
                    next = now + Duration::from_millis(10);
                }
                while let Some(m) = dev.transmit() {
                    ep.write_all(&frame_message(&m)).unwrap();
                    sent.push(m);
                }
                // Each ack the device has newly seen: its record must be
                // in the log already.
                let now_acked = dev.acknowledged();
                if now_acked.len() > acked {
                    let stored = shot_raws(&db);
                    let mut s = s.lock().unwrap();
                    for r in &now_acked[acked..] {
                        if !stored.contains(r) {
                            s.early_acks.push(format!("{r:02x?}"));
                        }
                    }
                    acked = now_acked.len();
                }
                let mut s = s.lock().unwrap();
                s.connected = present;
                s.subscribed = subscribed;
                s.taken = taken;
                s.sent = sent.len();
                s.acked = acked;
            }
            sent
        });
        DeviceLoop {
            addr,
            seen,
            allowed,
            stop,
            handle,
        }
    }

    fn seen(&self) -> Seen {
        self.seen.lock().unwrap().clone()
    }

    /// Stops the loop; what the instrument sent, in order.
    fn finish(self) -> Vec<Vec<u8>> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

/// `total` shots of `family` through the stand-in, each stored once with
/// the bytes sent, acks (where the family takes them) only after storage.
fn logs_every_shot_once(family: &str, name: &str, total: usize) {
    let db = temp_db(family);
    let dev = DeviceLoop::start(family, total, total, &db);
    let bluez = StandIn::start(
        family,
        &[Shown {
            name,
            model: family,
            sim: &dev.addr,
        }],
    );
    let logger = bluez.log(name, &db);
    let acks = matches!(family, "xble" | "sap6");
    wait_for(
        &format!("{total} {family} shots stored"),
        120,
        &mut || {
            let s = dev.seen();
            shot_raws(&db).len() >= total && (!acks || s.acked >= total)
        },
        &|| {
            format!(
                "{} stored; device {:?}; stand-in {:?}; logger said: {}; stand-in said: {}",
                shot_raws(&db).len(),
                dev.seen(),
                bluez.stats(name),
                logger.said(),
                bluez.said()
            )
        },
    );
    let said = logger.stop();
    let seen = dev.seen();
    let sent = dev.finish();
    let want = records(family, &sent);
    let got = shot_raws(&db);
    assert_eq!(want.len(), total, "the device sent {total} records");
    assert_eq!(got.len(), total, "each stored once: {said}");
    assert_eq!(
        got, want,
        "stored byte for byte as the device sent them, in order"
    );
    assert!(
        seen.early_acks.is_empty(),
        "acknowledged before stored: {:?}",
        seen.early_acks
    );
    assert_eq!(seen.connections, 1, "one connection, no drop: {said}");
}

#[test]
fn distox_ble_through_bluez_stores_every_shot_once_and_acks_after_storage() {
    logs_every_shot_once("xble", "DistoXBLE-0042", 300);
}

#[test]
fn sap5_through_bluez_stores_every_shot_once() {
    logs_every_shot_once("sap5", "Shetland_AB", 300);
}

#[test]
fn sap6_through_bluez_stores_every_shot_once_and_acks_after_storage() {
    logs_every_shot_once("sap6", "SAP6_0A1B", 300);
}

#[test]
fn bric_through_bluez_stores_every_shot_once() {
    logs_every_shot_once("bric", "BRIC4_0039", 300);
}

/// `hedgehog devices` lists each simulated device by its advertised name
/// and family, through discovery on the stand-in.
#[test]
fn devices_lists_the_simulated_devices_by_name_and_family() {
    let xble = DeviceLoop::start("xble", 1, 1, &temp_db("devices-x"));
    let bric = DeviceLoop::start("bric", 1, 1, &temp_db("devices-b"));
    let bluez = StandIn::start(
        "devices",
        &[
            Shown {
                name: "DistoXBLE-0042",
                model: "xble",
                sim: &xble.addr,
            },
            Shown {
                name: "BRIC4_0039",
                model: "bric",
                sim: &bric.addr,
            },
        ],
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["devices", "--scan", "2"])
        .env("DBUS_SYSTEM_BUS_ADDRESS", &bluez.address)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ble: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.starts_with("ble "))
        .map(|l| l.split_whitespace().collect())
        .collect();
    let named = |n: &str| ble.iter().find(|f| f.get(1) == Some(&n)).cloned();
    assert_eq!(
        named("DistoXBLE-0042").and_then(|f| f.last().map(|s| s.to_string())),
        Some("xble".into()),
        "{text}"
    );
    assert_eq!(
        named("BRIC4_0039").and_then(|f| f.last().map(|s| s.to_string())),
        Some("bric".into()),
        "{text}"
    );
    assert_eq!(ble.len(), 2, "nothing else: {text}");
    xble.finish();
    bric.finish();
}

/// A device goes out of range mid-stream (the stand-in drops the link and
/// removes the device, as BlueZ does) and comes back: the logger sees the
/// drop from BlueZ's events (a SAP5 is never written to, so no failed
/// write would tell), says so, reconnects once the device shows again,
/// and every shot is stored once. A DistoX-BLE goes on shooting up to the
/// drop, so frames are in flight when it comes; a SAP5, which keeps
/// nothing, is held after the first 40 until it is back.
fn out_of_range_and_back(family: &str, name: &str, total: usize) {
    let db = temp_db(&format!("{family}-vanish"));
    let dev = DeviceLoop::start(family, total, 40, &db);
    let bluez = StandIn::start(
        &format!("{family}-vanish"),
        &[Shown {
            name,
            model: family,
            sim: &dev.addr,
        }],
    );
    let logger = bluez.log(name, &db);
    wait_for(
        "the first 40 shots stored",
        60,
        &mut || shot_raws(&db).len() >= 40,
        &|| {
            format!(
                "{} stored; {:?}; {}",
                shot_raws(&db).len(),
                dev.seen(),
                logger.said()
            )
        },
    );
    if family == "xble" {
        dev.allowed.store(total, Ordering::Relaxed);
    }
    bluez.control("Vanish", &[&format!("string:{name}")]);
    // A SAP5 has only BlueZ's events to tell; a DistoX-BLE's next ack may
    // find the device gone first, and says that.
    let lost = if family == "sap5" {
        format!("ble:{name}: the device disconnected: link lost; reconnecting")
    } else {
        "; reconnecting".to_string()
    };
    wait_for(
        "the logger to say the link is lost",
        15,
        &mut || logger.said().contains(&lost),
        &|| {
            format!(
                "logger said: {}; stand-in said: {}",
                logger.said(),
                bluez.said()
            )
        },
    );
    let stored_while_gone = shot_raws(&db).len();
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(
        shot_raws(&db).len(),
        stored_while_gone,
        "nothing comes while gone"
    );
    bluez.control("Return", &[&format!("string:{name}")]);
    dev.allowed.store(total, Ordering::Relaxed);
    let acks = family == "xble" || family == "sap6";
    wait_for(
        "every shot stored after the return",
        90,
        &mut || shot_raws(&db).len() >= total && (!acks || dev.seen().acked >= total),
        &|| {
            format!(
                "{} stored; device {:?}; logger said: {}; stand-in said: {}",
                shot_raws(&db).len(),
                dev.seen(),
                logger.said(),
                bluez.said()
            )
        },
    );
    let said = logger.stop();
    let seen = dev.seen();
    let sent = dev.finish();
    assert_eq!(
        seen.connections, 2,
        "connected again after the return: {said}"
    );
    let got = shot_raws(&db);
    assert_eq!(got.len(), total, "each shot once: {said}");
    assert_eq!(got, records(family, &sent), "byte for byte, in order");
    assert!(seen.early_acks.is_empty(), "{:?}", seen.early_acks);
}

#[test]
fn a_distox_ble_out_of_range_and_back_is_reconnected_and_each_shot_stored_once() {
    out_of_range_and_back("xble", "DistoXBLE-0077", 120);
}

/// Before BlueZ's events were watched, a SAP5 that dropped was never
/// noticed: nothing is written to it, so no write failed, and the logger
/// waited on a dead link for good.
#[test]
fn a_sap5_out_of_range_and_back_is_noticed_and_reconnected() {
    out_of_range_and_back("sap5", "Shetland_CD", 120);
}

/// The device refuses a write (an ATT error from BlueZ): the status names
/// the characteristic and BlueZ's error, the logger connects again, and
/// the shot whose ack was refused comes again and is stored once.
#[test]
fn a_refused_write_is_said_plainly_and_loses_nothing() {
    const TOTAL: usize = 30;
    let name = "SAP6_0C0D";
    let db = temp_db("sap6-refused");
    let dev = DeviceLoop::start("sap6", TOTAL, 0, &db);
    let bluez = StandIn::start(
        "refused",
        &[Shown {
            name,
            model: "sap6",
            sim: &dev.addr,
        }],
    );
    let logger = bluez.log(name, &db);
    wait_for(
        "the logger subscribed",
        60,
        &mut || dev.seen().subscribed,
        &|| format!("{:?}; {}", dev.seen(), logger.said()),
    );
    // The next write, the first shot's ack, is refused.
    bluez.control("RejectWrites", &[&format!("string:{name}"), "uint32:1"]);
    dev.allowed.store(TOTAL, Ordering::Relaxed);
    wait_for(
        "every shot stored and acknowledged",
        90,
        &mut || shot_raws(&db).len() >= TOTAL && dev.seen().acked >= TOTAL,
        &|| {
            format!(
                "{} stored; device {:?}; stand-in {:?}; logger said: {}",
                shot_raws(&db).len(),
                dev.seen(),
                bluez.stats(name),
                logger.said()
            )
        },
    );
    let said = logger.stop();
    assert_eq!(
        bluez.stats(name).get("rejected"),
        Some(&1),
        "one write refused"
    );
    let refusal = said
        .lines()
        .find(|l| l.contains("reconnecting"))
        .unwrap_or_else(|| panic!("no reconnect said: {said}"));
    assert!(
        refusal.contains("writing characteristic 137c4435-8a64-4bcb-93f1-3792c6bdc967")
            && refusal.contains("ATT error: 0x0e"),
        "the status names the characteristic and BlueZ's error: {refusal}"
    );
    let seen = dev.seen();
    let sent = dev.finish();
    let got = shot_raws(&db);
    assert_eq!(got.len(), TOTAL, "each shot once: {said}");
    assert_eq!(got, records("sap6", &sent), "byte for byte, in order");
    assert!(seen.early_acks.is_empty(), "{:?}", seen.early_acks);
}

/// `hedgehog sim --model sap5|sap6 --listen` plays the SAPs for the
/// stand-in as `hedgehog sim --model xble|bric` does the others: logged
/// through it, each reading stored once, a SAP5's as its 8-byte packets
/// with byte 7 zero [S5], a SAP6's as 17-byte legs [CB].
#[test]
fn hedgehog_sim_plays_the_saps_for_the_stand_in() {
    use std::io::BufRead;
    for (model, name, len) in [("sap5", "SAP5_EF", 8), ("sap6", "discox_7", 17)] {
        let mut sim = bluez_support::Proc::spawn(
            "hedgehog sim",
            std::process::Command::new(env!("CARGO_BIN_EXE_hedgehog"))
                .args(["sim", "--listen", "127.0.0.1:0", "--model", model])
                .args(["--synthetic", "good", "--stations", "3", "--splays", "6"])
                .args(["--order", "table", "--interval", "0.05"])
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::null()),
        );
        let mut out = std::io::BufReader::new(sim.take_stdout());
        let mut addr = String::new();
        out.read_line(&mut addr).unwrap();
        let addr = addr.trim().to_string();
        assert!(
            addr.starts_with("127.0.0.1:"),
            "{model}: the sim said {addr:?}"
        );
        let db = temp_db(&format!("cli-{model}"));
        let bluez = StandIn::start(
            &format!("cli-{model}"),
            &[Shown {
                name,
                model,
                sim: &addr,
            }],
        );
        let logger = bluez.log(name, &db);
        wait_for(
            &format!("20 {model} readings stored"),
            60,
            &mut || shot_raws(&db).len() >= 20,
            &|| {
                format!(
                    "{} stored; {}; {}",
                    shot_raws(&db).len(),
                    logger.said(),
                    bluez.said()
                )
            },
        );
        // The device goes (its link with it); then what it sent is all
        // there is to store.
        sim.kill();
        if model == "sap5" {
            wait_for(
                "every SAP5 notification the stand-in relayed stored",
                20,
                &mut || shot_raws(&db).len() == bluez.stats(name)["relayed"] as usize,
                &|| format!("{} stored; {:?}", shot_raws(&db).len(), bluez.stats(name)),
            );
        }
        let said = logger.stop();
        let got = shot_raws(&db);
        assert!(got.iter().all(|r| r.len() == len), "{model}: {got:02x?}");
        if model == "sap5" {
            assert!(got.iter().all(|r| r[7] == 0), "{got:02x?}");
        }
        let mut distinct = got.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(
            distinct.len(),
            got.len(),
            "{model}: none stored twice: {said}"
        );
    }
}
