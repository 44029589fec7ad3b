//! What the connect tests share: the simulated devices' connect runs
//! as the real link (or the BRIC decoder) drives them, the BLE message
//! spellings, and the check of every host write against
//! `firmware-notes/`. The tests are in `connect.rs` (the golden
//! transcripts) and `connect_discrepancies.rs` (one per row of issue 14).
#![allow(dead_code)]

use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::ble::bric::{self, BricDecoder, BricEvent, BricRecord};
use distox_protocol::ble::gatt::GattOp;
use distox_protocol::command::Command;
use distox_protocol::connect::{ConnectContext, ConnectStep, connect_steps};
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_sim::bric::{BricDevice, TAG_ERRORS, TAG_METADATA, TAG_PRIMARY};
use distox_sim::device::{Device, DeviceConfig, DeviceEvent};
use distox_sim::sap::{Sap5Device, Sap6Device};
use distox_sim::scenario::ScenarioShot;
use distox_sim::wire::gatt::{HostWrite, read_host};

/// The simulator's name for a model the link is built for.
pub fn sim_model(m: DeviceModel) -> distox_sim::Model {
    m.as_str().parse().expect("every model the simulator plays")
}

pub fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The "Host writes" section of a firmware-notes page.
pub fn table(page: &str) -> String {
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
pub fn check_against_notes(page: &str, writes: &[Vec<u8>]) {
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
pub fn sub(uuid: &str) -> Vec<u8> {
    [&[0x00, b'S'][..], uuid.as_bytes()].concat()
}

/// A write of `value` to `uuid`.
pub fn char_write(uuid: &str, value: &[u8]) -> Vec<u8> {
    [&[0x00, b'W'][..], uuid.as_bytes(), value].concat()
}

/// The MTU request: 247 = 0x00F7, low byte first.
pub const MTU_247: [u8; 4] = [0x00, b'M', 0xF7, 0x00];

pub fn shot(d: f64) -> ScenarioShot {
    ScenarioShot::splay("1", d, 123.0, -4.5)
}

/// Every byte both ways, from connect to the first acknowledged shot.
pub struct Transcript {
    /// What the host wrote (serial chunks, or one BLE message each).
    pub host: Vec<Vec<u8>>,
    /// What the device sent (serial chunks, or one notification each).
    pub device: Vec<Vec<u8>>,
    pub link: Link,
}

/// Runs the link's connect steps against a classic or DistoX-BLE device,
/// then takes one shot; returns every byte until the device saw the shot
/// acknowledged (measurement and, on a classic X310, vector).
pub fn distox_connect(model: DeviceModel) -> Transcript {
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

/// SAP5: subscribe, and nothing else is ever written; the shot is stored.
pub fn sap5_connect() -> (Vec<Vec<u8>>, Vec<Vec<u8>>, Link) {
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

/// SAP6: subscribe, take a shot from the host, ack it.
pub fn sap6_connect(take: Command) -> (Vec<Vec<u8>>, Vec<Vec<u8>>, Sap6Device) {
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

/// The host side of a BRIC link: the decoder, as the daemon drives it.
pub struct BricHost {
    pub decoder: BricDecoder,
    pub writes: Vec<Vec<u8>>,
    pub received: Vec<Vec<u8>>,
    pub shots: Vec<distox_protocol::Shot>,
}

impl BricHost {
    /// `stored`: the newest shot the host already has (index, time).
    pub fn new(stored: Option<(u32, bric::BricTime)>) -> Self {
        BricHost {
            decoder: BricDecoder::with_last(stored.map(|h| h.0), stored.map(|h| h.1)),
            writes: Vec::new(),
            received: Vec::new(),
            shots: Vec::new(),
        }
    }

    pub fn write(&mut self, dev: &mut BricDevice, msg: &[u8]) {
        self.writes.push(msg.to_vec());
        dev.handle_write(msg);
        self.pump(dev);
    }

    /// Carries out `steps`.
    pub fn connect(&mut self, dev: &mut BricDevice, steps: Vec<ConnectStep>) {
        for step in steps {
            let msg = step.gatt().expect("a BRIC has only GATT steps").encode();
            self.write(dev, &msg);
        }
    }

    /// Takes in what the device sent, and writes Last Time on a rewind.
    pub fn pump(&mut self, dev: &mut BricDevice) {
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
pub const PRIMARY: &str = "000058d1-0000-1000-8000-00805f9b34fb";
pub const METADATA: &str = "000058d2-0000-1000-8000-00805f9b34fb";
pub const ERRORS: &str = "000058d3-0000-1000-8000-00805f9b34fb";
pub const LAST_TIME: &str = "000058d4-0000-1000-8000-00805f9b34fb";
