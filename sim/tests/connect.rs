//! The connect sequence of every device family (`distox_protocol::connect`),
//! carried out by the real link (or the BRIC decoder) against the simulated
//! devices, which are built from the command tables in `firmware-notes/`
//! (`sim/src/wire`), not from the logger's codecs.
//!
//! For each family a golden test records every byte the host writes from
//! connect to the first acknowledged (or, with no ack, stored) shot, and
//! every byte the device sends back, and compares both with literal bytes
//! written out here from the documents (each line cites its source; tags
//! as in `firmware-notes/README.md`). Nothing expected is built with the
//! code under test. Every host write is also checked against the family's
//! "Host writes" table in `firmware-notes/`. Then one test per discrepancy
//! of issue 14: each failed on the code before the fix.
//!
//! Over the simulator's stream a BLE write is one message: a command
//! write as it is, a subscription `00 'S' uuid`, a characteristic write
//! `00 'W' uuid value`, an MTU request `00 'M' lo hi` (Hedgehog's own
//! framing [HH], `protocol/src/ble/gatt.rs`); [`sub`], [`char_write`] and
//! [`MTU_247`] spell those out.

use std::time::{Duration, Instant};

use distox_protocol::ble::bric::{self, BricDecoder, BricEvent, BricRecord};
use distox_protocol::ble::gatt::GattOp;
use distox_protocol::ble::{sap5, xble};
use distox_protocol::coefficients::{CoefficientBlock, Coefficients, SensorCoefficients};
use distox_protocol::command::Command;
use distox_protocol::connect::{ConnectContext, ConnectStep, connect_steps};
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_protocol::ops::{Operation, OperationOutput};
use distox_protocol::{DeviceModel, Firmware};
use distox_sim::bric::{BricDevice, TAG_ERRORS, TAG_METADATA, TAG_PRIMARY};
use distox_sim::device::{Device, DeviceConfig, DeviceEvent};
use distox_sim::sap::{Sap5Device, Sap6Device, SapEvent};
use distox_sim::scenario::ScenarioShot;
use distox_sim::wire::gatt::{HostWrite, read_host};

/// The simulator's name for a model the link is built for.
fn sim_model(m: DeviceModel) -> distox_sim::Model {
    m.as_str().parse().expect("every model the simulator plays")
}

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The "Host writes" section of a firmware-notes page.
fn table(page: &str) -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../firmware-notes/").to_string() + page;
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let start = text
        .find("## Host writes")
        .unwrap_or_else(|| panic!("{page} has no \"## Host writes\" section"));
    let rest = &text[start + 3..];
    let end = rest.find("\n## ").unwrap_or(rest.len());
    rest[..end].to_string()
}

/// Every write must be a row of the page's table: bytes as `HEX` in
/// backticks, subscriptions and characteristic writes by UUID.
fn check_against_notes(page: &str, writes: &[Vec<u8>]) {
    let t = table(page);
    let upper = t.to_uppercase();
    for w in writes {
        match read_host(w) {
            HostWrite::Command(b) => assert!(
                upper.contains(&format!("`{}`", hex(b))),
                "{page}: `{}` is written but is not in the Host writes table",
                hex(b)
            ),
            HostWrite::Subscribe(c) => assert!(
                t.contains(&format!("subscribe `{c}`")),
                "{page}: subscribing {c} is not in the Host writes table"
            ),
            HostWrite::Mtu(m) => assert!(
                t.contains(&format!("MTU {m}")),
                "{page}: MTU {m} is not in the Host writes table"
            ),
            HostWrite::Write(c, _) => assert!(
                t.contains(&format!("write `{c}`")),
                "{page}: writing {c} is not in the Host writes table"
            ),
            HostWrite::Malformed => panic!("{page}: a malformed control message {w:02X?}"),
        }
    }
}

/// A subscription message for `uuid` (a literal from the device's document).
fn sub(uuid: &str) -> Vec<u8> {
    [&[0x00, b'S'][..], uuid.as_bytes()].concat()
}

/// A write of `value` to `uuid`.
fn char_write(uuid: &str, value: &[u8]) -> Vec<u8> {
    [&[0x00, b'W'][..], uuid.as_bytes(), value].concat()
}

/// The MTU request: 247 = 0x00F7, low byte first.
const MTU_247: [u8; 4] = [0x00, b'M', 0xF7, 0x00];

fn shot(d: f64) -> ScenarioShot {
    ScenarioShot::splay("1", d, 123.0, -4.5)
}

/// Every byte both ways, from connect to the first acknowledged shot.
struct Transcript {
    /// What the host wrote (serial chunks, or one BLE message each).
    host: Vec<Vec<u8>>,
    /// What the device sent (serial chunks, or one notification each).
    device: Vec<Vec<u8>>,
    link: Link,
}

/// Runs the link's connect steps against a classic or DistoX-BLE device,
/// then takes one shot; returns every byte until the device saw the shot
/// acknowledged (measurement and, on a classic X310, vector).
fn distox_connect(model: DeviceModel) -> Transcript {
    let t0 = Instant::now();
    let ble = model == DeviceModel::XBle;
    let mut link = Link::new(model, LinkConfig::for_model(model));
    let mut dev = Device::new(DeviceConfig::new(sim_model(model)));
    dev.load_shots([shot(2.5)]);
    dev.connect(t0);
    let mut host = Vec::new();
    let mut device = Vec::new();
    let mut ops = 0;
    for step in connect_steps(model, ConnectContext::default()) {
        match step {
            ConnectStep::Operation(op) => {
                link.start_operation(t0, op).unwrap();
                ops += 1;
            }
            other => {
                let msg = other.gatt().unwrap().encode();
                host.push(msg.clone());
                dev.handle_write(t0, &msg);
            }
        }
    }
    let packets = if model.sends_vector() && !ble { 2 } else { 1 };
    let mut done = 0;
    let mut now = t0;
    let mut taken = false;
    for _ in 0..200 {
        now += Duration::from_millis(10);
        while let Some(tx) = link.poll_transmit() {
            host.push(tx.bytes.clone());
            if ble {
                dev.handle_write(now, &tx.bytes);
            } else {
                dev.handle_bytes(now, &tx.bytes);
            }
        }
        dev.handle_timeout(now);
        while let Some(b) = dev.poll_transmit() {
            device.push(b.clone());
            if ble {
                link.handle_notification(now, &b);
            } else {
                link.handle_bytes(now, &b);
            }
        }
        link.handle_timeout(now);
        while let Some(e) = link.poll_event() {
            match e {
                Event::OperationDone { .. } => done += 1,
                Event::Shot { token, .. } | Event::Vector { token, .. } => {
                    link.confirm(token).unwrap()
                }
                Event::RequestFailed { error, .. } => panic!("{model}: {error}"),
                other => panic!("{model}: unexpected {other:?}"),
            }
        }
        if done == ops && !taken {
            taken = true;
            assert!(
                std::iter::from_fn(|| dev.poll_event())
                    .all(|e| !matches!(e, DeviceEvent::ShotTaken { .. })),
                "{model}: the connect sequence made the device take a shot"
            );
            dev.take_shot(now);
        }
        if dev.acknowledged().len() == packets && link.poll_transmit().is_none() {
            return Transcript { host, device, link };
        }
    }
    panic!(
        "{model}: no acknowledged shot; {done}/{ops} operations done, writes {host:02x?}, device acked {:?}",
        dev.acknowledged()
    );
}

// The shot every golden test takes: 2.5 m at 123°, -4.5°, roll 0.
// Distance 2500 mm = 0x09C4 [AI]/[ID2] (below 100 m: millimetres).
// Azimuth 123° × 65536 / 360 = 22391.5 → 0x5777 [AI] (full circle 2^16).
// Inclination -4.5° × 65536 / 360 = -819.2 → -819 = 0xFCCD [AI] (int16).
// Roll 0. Dip -62° → -11287 = 0xD3E9; |G| 16384 = 0x4000, |M| 14500 =
// 0x38A4 (the simulator's fixed field; [ID2] vector layout).

#[test]
fn golden_a3_connect_to_first_acked_shot() {
    let t = distox_connect(DeviceModel::A3);
    assert_eq!(
        t.host,
        vec![
            vec![0x38, 0x00, 0xE0], // [AI] read 0xE000, firmware
            vec![0x38, 0x00, 0x80], // [AI] read 0x8000, mode byte
            vec![0x38, 0x08, 0x80], // [AI] read 0x8008, serial number
            vec![0x55],             // [AI] ack, seq 0
        ]
    );
    assert_eq!(
        t.device,
        vec![
            // [AI] read reply 38 lo hi d0..d3 00: firmware 1.4, 0, 0.
            vec![0x38, 0x00, 0xE0, 0x01, 0x04, 0x00, 0x00, 0x00],
            // Mode byte: Bluetooth (bit 1) and compass (bit 2) on [AI].
            vec![0x38, 0x00, 0x80, 0x06, 0x00, 0x00, 0x00, 0x00],
            // Serial 2017 = 0x07E1, low byte first [AI].
            vec![0x38, 0x08, 0x80, 0xE1, 0x07, 0x00, 0x00, 0x00],
            // [AI] measurement, seq 0: type 1, distance, azimuth,
            // inclination, roll byte.
            vec![0x01, 0xC4, 0x09, 0x77, 0x57, 0xCD, 0xFC, 0x00],
        ]
    );
    assert_eq!(t.link.firmware(), Some(Firmware::new(1, 4)));
    check_against_notes("distox-a3.md", &t.host);
}

#[test]
fn golden_x310_connect_to_first_acked_shot() {
    let t = distox_connect(DeviceModel::X310);
    assert_eq!(
        t.host,
        vec![
            vec![0x38, 0x00, 0xE0], // [ID2] read 0xE000, firmware
            vec![0x38, 0x44, 0xC0], // [TD] status word of fw 2.4+ (D8)
            vec![0x38, 0x08, 0x80], // [ID2] read 0x8008, serial number
            vec![0x55],             // [ID2] ack of the measurement, seq 0
            vec![0xD5],             // [ID2] ack of the vector, seq 1
        ]
    );
    assert_eq!(
        t.device,
        vec![
            // [ID2] firmware 2.5 (major, minor, 0, 0).
            vec![0x38, 0x00, 0xE0, 0x02, 0x05, 0x00, 0x00, 0x00],
            // Status word 0x0200: Bluetooth on (bit 9) [TD].
            vec![0x38, 0x44, 0xC0, 0x00, 0x02, 0x00, 0x00, 0x00],
            vec![0x38, 0x08, 0x80, 0xE1, 0x07, 0x00, 0x00, 0x00],
            // [ID2] measurement, seq 0, byte 7 the roll's high byte.
            vec![0x01, 0xC4, 0x09, 0x77, 0x57, 0xCD, 0xFC, 0x00],
            // [ID2] vector after the ack, seq 1 (0x80 | 0x04): |G|, |M|,
            // dip, roll low byte.
            vec![0x84, 0x00, 0x40, 0xA4, 0x38, 0xE9, 0xD3, 0x00],
        ]
    );
    check_against_notes("distox2-x310.md", &t.host);
}

#[test]
fn golden_distox_ble_connect_to_first_acked_shot() {
    let t = distox_connect(DeviceModel::XBle);
    // [XB]: host writes are framed "data:" LEN payload CR LF.
    assert_eq!(
        t.host,
        vec![
            sub("6e400003-b5a3-f393-e0a9-e50e24dcca9e"), // [XB] read (notify) characteristic
            MTU_247.to_vec(),                            // [HH] distox-ble.md MTU
            // [XB] read memory 3D lo hi N: 0xE000, 4 bytes (firmware).
            vec![
                0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x00, 0xE0, 0x04, 0x0D, 0x0A
            ],
            // 0xE004, hardware [XB] memory map.
            vec![
                0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x04, 0xE0, 0x04, 0x0D, 0x0A
            ],
            // 0xC044, status word [TD] (D8).
            vec![
                0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x44, 0xC0, 0x04, 0x0D, 0x0A
            ],
            // [XB] reply: (2nd byte of the notification & 0x80) | 0x55.
            vec![0x64, 0x61, 0x74, 0x61, 0x3A, 0x01, 0x55, 0x0D, 0x0A],
        ]
    );
    assert_eq!(
        t.device,
        vec![
            // [XB] read reply 3D lo hi data: firmware 2.7.0 (D6).
            vec![0x3D, 0x00, 0xE0, 0x02, 0x07, 0x00, 0x00],
            // Hardware 23 = 0x17 (2.3, major·10 + minor) [ID2].
            vec![0x3D, 0x04, 0xE0, 0x17, 0x00, 0x00, 0x00],
            // Status word 0x0200 [TD].
            vec![0x3D, 0x44, 0xC0, 0x00, 0x02, 0x00, 0x00],
            // [XB] shot notification: 0x01, the X2 measurement (seq 0),
            // the X2 vector (seq 1: per-packet bit, as in CaveSurvey's real
            // frames, D23).
            vec![
                0x01, 0x01, 0xC4, 0x09, 0x77, 0x57, 0xCD, 0xFC, 0x00, 0x84, 0x00, 0x40, 0xA4, 0x38,
                0xE9, 0xD3, 0x00,
            ],
        ]
    );
    assert_eq!(
        t.link.firmware().map(|f| (f.major, f.minor, f.patch)),
        Some((2, 7, 0))
    );
    check_against_notes("distox-ble.md", &t.host);
}

/// SAP5: subscribe, and nothing else is ever written; the shot is stored.
fn sap5_connect() -> (Vec<Vec<u8>>, Vec<Vec<u8>>, Link) {
    let t0 = Instant::now();
    let mut link = Link::new(DeviceModel::Sap5, LinkConfig::for_model(DeviceModel::Sap5));
    let mut dev = Sap5Device::new([shot(40.0)]);
    let mut writes = Vec::new();
    for step in connect_steps(DeviceModel::Sap5, ConnectContext::default()) {
        match step {
            ConnectStep::Operation(op) => {
                let _ = link.start_operation(t0, op);
            }
            other => {
                let msg = other.gatt().unwrap().encode();
                writes.push(msg.clone());
                dev.handle_write(&msg);
            }
        }
    }
    dev.take_shot();
    let n = dev
        .poll_transmit()
        .expect("a subscribed SAP5 notifies its shot");
    link.handle_notification(t0, &n);
    let Some(Event::Shot { token, shot, .. }) = link.poll_event() else {
        panic!("no shot from {n:02x?}")
    };
    assert_eq!(shot.distance_m(), 40.0, "the bit-16 fix, on by default");
    link.confirm(token).unwrap();
    while let Some(tx) = link.poll_transmit() {
        writes.push(tx.bytes.clone());
        dev.handle_write(&tx.bytes);
    }
    (writes, vec![n], link)
}

#[test]
fn golden_sap5_connect_to_first_stored_shot() {
    let (writes, device, _) = sap5_connect();
    // [S5] gatt_db.c: the device notifies on ...0002 ("TX").
    assert_eq!(writes, vec![sub("6e400002-b5a3-f393-e0a9-e50e24dcca9e")]);
    // [S5] make_bt_packet: 40 000 mm > 32 767 sets the long flag (byte 0
    // bit 6, D16) and bytes 1-2 hold 40 000 & 0xFFFF = 0x9C40; angles
    // deg × 32768 / 180 truncated: 123° → 22391 = 0x5777, -4.5° → -819 =
    // 0xFCCD; byte 7 is 0.
    assert_eq!(
        device,
        vec![vec![0x41, 0x40, 0x9C, 0x77, 0x57, 0xCD, 0xFC, 0x00]]
    );
    check_against_notes("sap5.md", &writes);
}

/// SAP6: subscribe, take a shot from the host, ack it.
fn sap6_connect(take: Command) -> (Vec<Vec<u8>>, Vec<Vec<u8>>, Sap6Device) {
    let t0 = Instant::now();
    let mut link = Link::new(DeviceModel::Sap6, LinkConfig::for_model(DeviceModel::Sap6));
    let mut dev = Sap6Device::new([shot(3.25)]);
    let mut writes = Vec::new();
    let mut device = Vec::new();
    for step in connect_steps(DeviceModel::Sap6, ConnectContext::default()) {
        match step {
            ConnectStep::Operation(op) => {
                let _ = link.start_operation(t0, op);
            }
            other => {
                let msg = other.gatt().unwrap().encode();
                writes.push(msg.clone());
                dev.handle_write(t0, &msg);
            }
        }
    }
    let _ = link.send_command(t0, take);
    let mut now = t0;
    for _ in 0..50 {
        now += Duration::from_millis(10);
        while let Some(tx) = link.poll_transmit() {
            writes.push(tx.bytes.clone());
            dev.handle_write(now, &tx.bytes);
        }
        dev.handle_timeout(now);
        while let Some(n) = dev.poll_transmit() {
            device.push(n.clone());
            link.handle_notification(now, &n);
        }
        while let Some(e) = link.poll_event() {
            if let Event::Shot { token, .. } = e {
                link.confirm(token).unwrap();
            }
        }
        if !dev.acknowledged().is_empty() && link.poll_transmit().is_none() {
            break;
        }
    }
    (writes, device, dev)
}

#[test]
fn golden_sap6_connect_to_first_acked_shot() {
    let (writes, device, dev) = sap6_connect(Command::TriggerMeasurement);
    assert_eq!(dev.acknowledged().len(), 1, "writes {writes:02x?}");
    assert_eq!(
        writes,
        vec![
            sub("137c4435-8a64-4bcb-93f1-3792c6bdc968"), // [CB] leg characteristic
            vec![0x38],                                  // [CB] take a reading
            vec![0x55],                                  // [CB] ack: 0x55 + seq 0
        ]
    );
    // [CB] `<Bffff`: seq 0, azimuth 123.0 (0x42F60000), inclination -4.5
    // (0xC0900000), roll 0.0, distance 3.25 m (0x40500000), little endian.
    assert_eq!(
        device,
        vec![vec![
            0x00, 0x00, 0x00, 0xF6, 0x42, 0x00, 0x00, 0x90, 0xC0, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x50, 0x40,
        ]]
    );
    check_against_notes("sap6-discox.md", &writes);
}

/// The host side of a BRIC link: the decoder, as the daemon drives it.
struct BricHost {
    decoder: BricDecoder,
    writes: Vec<Vec<u8>>,
    received: Vec<Vec<u8>>,
    shots: Vec<distox_protocol::Shot>,
}

impl BricHost {
    /// `stored`: the newest shot the host already has (index, time).
    fn new(stored: Option<(u32, bric::BricTime)>) -> Self {
        BricHost {
            decoder: BricDecoder::with_last(stored.map(|h| h.0), stored.map(|h| h.1)),
            writes: Vec::new(),
            received: Vec::new(),
            shots: Vec::new(),
        }
    }

    fn write(&mut self, dev: &mut BricDevice, msg: &[u8]) {
        self.writes.push(msg.to_vec());
        dev.handle_write(msg);
        self.pump(dev);
    }

    /// Carries out `steps`.
    fn connect(&mut self, dev: &mut BricDevice, steps: Vec<ConnectStep>) {
        for step in steps {
            let msg = step.gatt().expect("a BRIC has only GATT steps").encode();
            self.write(dev, &msg);
        }
    }

    /// Takes in what the device sent, and writes Last Time on a rewind.
    fn pump(&mut self, dev: &mut BricDevice) {
        while let Some(m) = dev.poll_transmit() {
            self.received.push(m.clone());
            let record = match m[0] {
                TAG_PRIMARY => BricRecord::Primary,
                TAG_METADATA => BricRecord::Metadata,
                TAG_ERRORS => BricRecord::Errors,
                other => panic!("tag {other}"),
            };
            self.decoder.handle(record, &m[1..]).unwrap();
        }
        // The link goes quiet: a shot cut short is kept as it came.
        self.decoder.flush();
        while let Some(e) = self.decoder.poll_event() {
            match e {
                BricEvent::Shot(s) => self.shots.push(s),
                BricEvent::Rewind(t) => {
                    let msg = GattOp::Write {
                        characteristic: bric::LAST_TIME.into(),
                        value: bric::encode_last_time(t),
                    }
                    .encode();
                    self.write(dev, &msg);
                }
                _ => {}
            }
        }
    }
}

/// [BR] characteristics, 128-bit form `0000xxxx-0000-1000-8000-00805f9b34fb`.
const PRIMARY: &str = "000058d1-0000-1000-8000-00805f9b34fb";
const METADATA: &str = "000058d2-0000-1000-8000-00805f9b34fb";
const ERRORS: &str = "000058d3-0000-1000-8000-00805f9b34fb";
const LAST_TIME: &str = "000058d4-0000-1000-8000-00805f9b34fb";

#[test]
fn golden_bric_connect_to_first_stored_shot() {
    let mut dev = BricDevice::new([shot(1.5)]);
    let mut host = BricHost::new(None);
    host.connect(
        &mut dev,
        connect_steps(DeviceModel::Bric, ConnectContext::default()),
    );
    dev.take_shot();
    host.pump(&mut dev);
    // [BR]: sending starts once Primary is subscribed; [TD] BricComm
    // subscribes it last (D20).
    assert_eq!(host.writes, vec![sub(METADATA), sub(ERRORS), sub(PRIMARY)]);
    // The first measurement, index 1, stamped 2026-12-13 00:00:01.00 (the
    // simulator's clock). Tag 1/2/3 names the characteristic [HH].
    assert_eq!(
        host.received,
        vec![
            // [BR] Primary: year 2026 = 0x07EA, month, day, h, m, s, cs;
            // distance 1.5 (0x3FC00000), azimuth 123.0 (0x42F60000),
            // inclination -4.5 (0xC0900000), float32 little endian.
            vec![
                1, 0xEA, 0x07, 12, 13, 0, 0, 1, 0, 0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0xF6, 0x42,
                0x00, 0x00, 0x90, 0xC0,
            ],
            // [BR] Metadata: index 1 (u32), dip 62.0 (0x42780000), roll 0.0,
            // temperature 9.5 (0x41180000), 8 samples (u16), type 0.
            vec![
                2, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x78, 0x42, 0x00, 0x00, 0x00, 0x00, 0x00,
                0x00, 0x18, 0x41, 0x08, 0x00, 0x00,
            ],
            // [BR] Errors: two (code 0 = no error, 0.0, 0.0).
            [vec![3], vec![0; 18]].concat(),
        ]
    );
    assert_eq!(host.shots.len(), 1);
    assert_eq!(
        host.shots[0].raw,
        [
            &host.received[0][1..],
            &host.received[1][1..],
            &host.received[2][1..]
        ]
        .concat()
    );
    check_against_notes("bric4-bric5.md", &host.writes);

    // With shots already stored, Last Time goes before Primary.
    let stored = bric::BricTime {
        year: 2026,
        month: 12,
        day: 13,
        hour: 0,
        minute: 0,
        second: 4,
        centisecond: 0,
    };
    let steps = connect_steps(
        DeviceModel::Bric,
        ConnectContext {
            bric_last_stored: Some(stored),
        },
    );
    let mut dev = BricDevice::new([shot(1.5)]);
    let mut host = BricHost::new(None);
    host.connect(&mut dev, steps);
    assert_eq!(
        host.writes,
        vec![
            sub(METADATA),
            sub(ERRORS),
            // [BR] Last Time: the Primary record's 8-byte stamp
            // (2026-12-13 00:00:04.00), the rest of the 20 bytes unused.
            char_write(
                LAST_TIME,
                &[
                    0xEA, 0x07, 12, 13, 0, 0, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
                ]
            ),
            sub(PRIMARY),
        ]
    );
    check_against_notes("bric4-bric5.md", &host.writes);
}

// ---- one test per row of issue 14 ------------------------------------

/// Row 1: the connect reads of a DistoX-BLE are `3D lo hi 04`; a framed
/// `38 lo hi` (the old read) fires the simulated laser and gets no reply.
#[test]
fn row1_distox_ble_connect_reads_with_3d_and_never_fires_the_laser() {
    let writes = distox_connect(DeviceModel::XBle).host;
    assert!(
        writes
            .iter()
            .all(|b| !xble::unframe(b).is_ok_and(|p| p.len() > 1 && p[0] == 0x38)),
        "{writes:02x?}"
    );
    // The device as documented: framed 38 is the trigger, whatever follows.
    let t = Instant::now();
    let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::XBle));
    dev.load_shots([shot(1.0)]);
    dev.connect(t);
    dev.handle_write(t, &xble::frame(&[0x38, 0x00, 0xE0]));
    let first = dev.poll_transmit().expect("a shot");
    assert_eq!(first[0], 0x01, "the laser fired: {first:02x?}");
    assert_eq!(dev.poll_transmit(), None, "and no memory reply");
    // The link never queues the 4-byte forms on DistoX-BLE.
    let mut link = Link::new(DeviceModel::XBle, LinkConfig::for_model(DeviceModel::XBle));
    assert!(
        link.send_command(t, Command::ReadMemory { address: 0xE000 })
            .is_err()
    );
    link.start_operation(t, Operation::SerialNumber).unwrap();
    let tx = link.poll_transmit().unwrap();
    assert_eq!(xble::unframe(&tx.bytes).unwrap()[0], 0x3D);
}

/// Row 2: SAP6 takes a shot on `0x38`.
#[test]
fn row2_sap6_take_shot_is_0x38() {
    assert_eq!(
        Command::TriggerMeasurement.encode_for(DeviceModel::Sap6),
        Some(vec![0x38])
    );
    let (_, _, dev) = sap6_connect(Command::TriggerMeasurement);
    assert_eq!(
        dev.acknowledged().len(),
        1,
        "the SAP6 took and sent a reading"
    );
}

/// Row 3: nothing multi-byte goes to a SAP; the SAP6 ignores it anyway.
#[test]
fn row3_sap_devices_get_no_memory_reads() {
    let t = Instant::now();
    for model in [DeviceModel::Sap5, DeviceModel::Sap6] {
        assert!(
            connect_steps(model, ConnectContext::default())
                .iter()
                .all(|s| !matches!(s, ConnectStep::Operation(_))),
            "{model}"
        );
        let mut link = Link::new(model, LinkConfig::for_model(model));
        for op in [
            Operation::FirmwareVersion,
            Operation::Status,
            Operation::SerialNumber,
        ] {
            assert!(
                link.start_operation(t, op.clone()).is_err(),
                "{model} {op:?}"
            );
        }
        assert!(
            link.send_command(t, Command::ReadMemory { address: 0xE000 })
                .is_err()
        );
        assert!(link.send_command(t, Command::SilentOn).is_err());
        assert_eq!(link.poll_transmit(), None, "{model}");
    }
    assert!(!Command::SilentOn.supported_by(DeviceModel::Sap6, None));
    assert!(!Command::ReadMemory { address: 0 }.supported_by(DeviceModel::Sap6, None));
    let mut dev = Sap6Device::new([shot(1.0)]);
    dev.handle_write(t, &[0x38, 0x00, 0xE0]);
    assert!(
        matches!(dev.poll_event(), Some(SapEvent::Ignored(_))),
        "a multi-byte write is ignored"
    );
    assert_eq!(dev.poll_event(), None, "and takes no reading");
    let (writes, _, _) = sap5_connect();
    assert_eq!(writes.len(), 1, "only the subscription: {writes:02x?}");
}

/// Row 4: subscribed in the profile's order, a BRIC that holds a shot at
/// connect delivers it whole (Metadata and Errors subscribed before
/// Primary).
#[test]
fn row4_bric_subscribes_primary_last_so_no_metadata_is_skipped() {
    let mut dev = BricDevice::new([shot(2.0), shot(3.0)]);
    dev.take_shot();
    dev.take_shot();
    let profile = distox_protocol::ble::profile(DeviceModel::Bric).unwrap();
    let mut host = BricHost::new(None);
    host.connect(
        &mut dev,
        profile
            .subscribe
            .iter()
            .map(|c| ConnectStep::Subscribe(c))
            .collect(),
    );
    assert_eq!(host.shots.len(), 2);
    for s in &host.shots {
        let distox_protocol::Reading::Bric(b) = &s.reading else {
            panic!()
        };
        assert!(
            b.metadata.is_some(),
            "metadata skipped: {} bytes",
            s.raw.len()
        );
        assert!(b.errors.is_some());
    }
}

/// Row 5: shots the BRIC counted as sent but the host never stored come
/// back through Last Time at the next connect, each once.
#[test]
fn row5_bric_lost_shots_come_back_through_last_time() {
    let mut dev = BricDevice::new((0..9).map(|i| shot(1.0 + i as f64)));
    let mut host = BricHost::new(None);
    host.connect(
        &mut dev,
        connect_steps(DeviceModel::Bric, ConnectContext::default()),
    );
    for _ in 0..3 {
        dev.take_shot();
        host.pump(&mut dev);
    }
    assert_eq!(host.shots.len(), 3);
    // 4–6 are sent and confirmed by the BLE stack, never stored; the link
    // drops.
    dev.lose_next(3);
    for _ in 0..3 {
        dev.take_shot();
    }
    assert!(dev.take_link_drop(), "the link drops after the lost three");
    assert_eq!(dev.poll_transmit(), None, "nothing of 4–6 reached the host");
    dev.disconnect();
    // Reconnect as the daemon does: from what is stored.
    let last = index_time(host.shots.last().unwrap());
    let mut again = BricHost::new(Some(last));
    again.connect(
        &mut dev,
        connect_steps(
            DeviceModel::Bric,
            ConnectContext {
                bric_last_stored: Some(last.1),
            },
        ),
    );
    dev.take_shot();
    again.pump(&mut dev);
    let indices: Vec<u32> = host
        .shots
        .iter()
        .chain(&again.shots)
        .map(|s| index_time(s).0)
        .collect();
    assert_eq!(indices, vec![1, 2, 3, 4, 5, 6, 7], "each shot once");

    // Lost within a connection (no drop): the gap is rewound at once.
    dev.lose_next(1);
    dev.take_shot();
    let _ = dev.take_link_drop();
    dev.take_shot();
    again.pump(&mut dev);
    let tail: Vec<u32> = again.shots.iter().map(|s| index_time(s).0).collect();
    assert_eq!(tail, vec![4, 5, 6, 7, 9, 8], "8 came back after the rewind");
}

fn index_time(s: &distox_protocol::Shot) -> (u32, bric::BricTime) {
    let distox_protocol::Reading::Bric(b) = &s.reading else {
        panic!()
    };
    (b.metadata.unwrap().index, b.time)
}

/// Row 6: a DistoX-BLE read waits 2 s and a write 5 s before a retry; the
/// A3 waits 3 s.
#[test]
fn row6_reply_timeouts_follow_the_device() {
    let t = Instant::now();
    let mut link = Link::new(DeviceModel::XBle, LinkConfig::for_model(DeviceModel::XBle));
    link.start_operation(t, Operation::FirmwareVersion).unwrap();
    let first = link.poll_transmit().unwrap();
    link.handle_timeout(t + Duration::from_millis(1500));
    assert_eq!(link.poll_transmit(), None, "no retry before 2 s");
    link.handle_timeout(t + Duration::from_millis(2000));
    assert_eq!(link.poll_transmit().map(|t| t.bytes), Some(first.bytes));

    let mut link = Link::new(DeviceModel::XBle, LinkConfig::for_model(DeviceModel::XBle));
    link.set_mtu(247);
    let block = CoefficientBlock::encode(&Coefficients {
        g: SensorCoefficients::IDENTITY,
        m: SensorCoefficients::IDENTITY,
        nonlinear: Some([0.0; 3]),
    });
    link.start_operation(t, Operation::WriteCoefficients(block))
        .unwrap();
    let _ = link.poll_transmit().unwrap();
    link.handle_timeout(t + Duration::from_millis(4900));
    assert_eq!(link.poll_transmit(), None, "no write retry before 5 s");
    link.handle_timeout(t + Duration::from_millis(5000));
    assert!(link.poll_transmit().is_some());

    let mut link = Link::new(DeviceModel::A3, LinkConfig::for_model(DeviceModel::A3));
    link.start_operation(t, Operation::FirmwareVersion).unwrap();
    let _ = link.poll_transmit();
    link.handle_timeout(t + Duration::from_millis(2900));
    assert_eq!(
        link.poll_transmit(),
        None,
        "the A3 is slow: no retry before 3 s"
    );
}

/// Row 7: block writes fit the MTU the stack granted; with the default MTU
/// the 52-byte coefficient write is cut into pieces of one ATT write each,
/// and the simulated device ends up holding the whole block.
#[test]
fn row7_coefficient_write_fits_the_mtu() {
    let coeffs = Coefficients {
        g: SensorCoefficients::IDENTITY,
        m: SensorCoefficients::IDENTITY,
        nonlinear: Some([0.01, -0.02, 0.03]),
    };
    let block = CoefficientBlock::encode(&coeffs);
    for (mtu, writes) in [(23u16, 7usize), (247, 1)] {
        let t = Instant::now();
        let mut link = Link::new(DeviceModel::XBle, LinkConfig::for_model(DeviceModel::XBle));
        link.set_mtu(mtu);
        let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::XBle));
        dev.connect(t);
        link.start_operation(t, Operation::WriteCoefficients(block.clone()))
            .unwrap();
        link.start_operation(t, Operation::ReadCoefficients)
            .unwrap();
        let mut frames = Vec::new();
        let mut outputs = Vec::new();
        for _ in 0..100 {
            while let Some(tx) = link.poll_transmit() {
                assert!(
                    tx.bytes.len() <= mtu as usize - 3,
                    "a {}-byte write at MTU {mtu}",
                    tx.bytes.len()
                );
                frames.push(tx.bytes.clone());
                dev.handle_write(t, &tx.bytes);
            }
            while let Some(n) = dev.poll_transmit() {
                assert!(
                    n.len() <= mtu as usize - 3,
                    "a {}-byte reply at MTU {mtu}",
                    n.len()
                );
                link.handle_notification(t, &n);
            }
            while let Some(e) = link.poll_event() {
                if let Event::OperationDone { output, .. } = e {
                    outputs.push(output);
                }
            }
            if outputs.len() == 2 {
                break;
            }
        }
        let wrote = frames
            .iter()
            .filter(|f| xble::unframe(f).is_ok_and(|p| p[0] == 0x3E))
            .count();
        assert_eq!(wrote, writes, "MTU {mtu}");
        assert_eq!(
            outputs,
            vec![
                OperationOutput::CoefficientsWritten,
                OperationOutput::Coefficients(block.clone())
            ],
            "MTU {mtu}"
        );
    }
}

/// Row 8: the SAP5 behaviours the notes describe: no roll, a flagged
/// sequence gap, the bit-16 fix as a setting.
#[test]
fn row8_sap5_matches_its_notes() {
    let t = Instant::now();
    let mut link = Link::new(DeviceModel::Sap5, LinkConfig::for_model(DeviceModel::Sap5));
    // Roll is absent, not 0°.
    let mut dev = Sap5Device::new([shot_(7.0)]);
    dev.handle_write(
        &GattOp::Subscribe {
            characteristic: sap5::NOTIFY.into(),
        }
        .encode(),
    );
    dev.take_shot();
    let n = dev.poll_transmit().unwrap();
    assert_eq!(n[7], 0, "the SAP5 sends no roll");
    link.handle_notification(t, &n);
    let Some(Event::Shot { token, shot, .. }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(shot.roll_deg(), None);
    link.confirm(token).unwrap();
    // A packet lost on the link: the next one repeats the seq bit.
    let mut dev = Sap5Device::new([shot_(1.0), shot_(2.0), shot_(3.0)]);
    dev.handle_write(
        &GattOp::Subscribe {
            characteristic: sap5::NOTIFY.into(),
        }
        .encode(),
    );
    let mut link = Link::new(DeviceModel::Sap5, LinkConfig::for_model(DeviceModel::Sap5));
    let mut events = Vec::new();
    for keep in [true, false, true] {
        dev.take_shot();
        let n = dev.poll_transmit().unwrap();
        if keep {
            link.handle_notification(t, &n);
        }
        while let Some(e) = link.poll_event() {
            events.push(e);
        }
    }
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::PossibleGap { .. })),
        "{events:?}"
    );
    // The bit-16 fix is a setting.
    let mut off = LinkConfig::for_model(DeviceModel::Sap5);
    off.sap5_bit16_fix = false;
    let mut link = Link::new(DeviceModel::Sap5, off);
    let p = distox_sim::sap::sap5_packet(&shot_(40.0), false);
    link.handle_notification(t, &p);
    let Some(Event::Shot { shot, .. }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(shot.distance_m(), 40.0 + 65.536);
}

fn shot_(d: f64) -> ScenarioShot {
    shot(d)
}
