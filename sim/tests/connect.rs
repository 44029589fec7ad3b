//! The connect sequence of every device family (`distox_protocol::connect`),
//! carried out by the real link (or the BRIC decoder) against the simulated
//! devices, which are modelled from the command tables in `firmware-notes/`.
//!
//! For each family a golden test records every byte the host writes from
//! connect to the first acknowledged (or, with no ack, stored) shot, checks
//! it against a literal list, and checks every write against the family's
//! "Host writes" table in `firmware-notes/`. Then one test per discrepancy
//! of issue 14: each failed on the code before the fix.

use std::time::{Duration, Instant};

use distox_protocol::ble::bric::{self, BricDecoder, BricEvent, BricRecord};
use distox_protocol::ble::gatt::{GattOp, HostMessage};
use distox_protocol::ble::{sap5, sap6, xble};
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

/// One thing the host wrote, as the device sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Wrote {
    /// Bytes to the command characteristic (or the serial stream).
    Bytes(Vec<u8>),
    /// A subscription.
    Subscribe(String),
    /// An MTU request.
    Mtu(u16),
    /// A write of another characteristic.
    Char(String, Vec<u8>),
}

fn read_host(msg: &[u8]) -> Wrote {
    match HostMessage::decode(msg).unwrap() {
        HostMessage::Command(b) => Wrote::Bytes(b),
        HostMessage::Gatt(GattOp::Subscribe { characteristic }) => Wrote::Subscribe(characteristic),
        HostMessage::Gatt(GattOp::RequestMtu(m)) => Wrote::Mtu(m),
        HostMessage::Gatt(GattOp::Write {
            characteristic,
            value,
        }) => Wrote::Char(characteristic, value),
    }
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
fn check_against_notes(page: &str, writes: &[Wrote]) {
    let t = table(page);
    let upper = t.to_uppercase();
    for w in writes {
        match w {
            Wrote::Bytes(b) => assert!(
                upper.contains(&format!("`{}`", hex(b))),
                "{page}: `{}` is written but is not in the Host writes table",
                hex(b)
            ),
            Wrote::Subscribe(c) => assert!(
                t.contains(&format!("subscribe `{c}`")),
                "{page}: subscribing {c} is not in the Host writes table"
            ),
            Wrote::Mtu(m) => assert!(
                t.contains(&format!("MTU {m}")),
                "{page}: MTU {m} is not in the Host writes table"
            ),
            Wrote::Char(c, _) => assert!(
                t.contains(&format!("write `{c}`")),
                "{page}: writing {c} is not in the Host writes table"
            ),
        }
    }
}

fn shot(d: f64) -> ScenarioShot {
    ScenarioShot::splay("1", d, 123.0, -4.5)
}

/// Runs the link's connect steps against a classic or DistoX-BLE device,
/// then takes one shot; returns every host write until the device saw the
/// shot acknowledged (measurement and, on a classic X310, vector).
fn distox_connect(model: DeviceModel) -> (Vec<Wrote>, Link, Device) {
    let t0 = Instant::now();
    let ble = model == DeviceModel::XBle;
    let mut link = Link::new(model, LinkConfig::for_model(model));
    let mut dev = Device::new(DeviceConfig::new(model));
    dev.load_shots([shot(2.5)]);
    dev.connect(t0);
    let mut writes = Vec::new();
    let mut ops = 0;
    for step in connect_steps(model, ConnectContext::default()) {
        match step {
            ConnectStep::Operation(op) => {
                link.start_operation(t0, op).unwrap();
                ops += 1;
            }
            other => {
                let msg = other.gatt().unwrap().encode();
                writes.push(read_host(&msg));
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
            if ble {
                writes.push(read_host(&tx.bytes));
                dev.handle_write(now, &tx.bytes);
            } else {
                writes.push(Wrote::Bytes(tx.bytes.clone()));
                dev.handle_bytes(now, &tx.bytes);
            }
        }
        dev.handle_timeout(now);
        while let Some(b) = dev.poll_transmit() {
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
            return (writes, link, dev);
        }
    }
    panic!(
        "{model}: no acknowledged shot; {done}/{ops} operations done, writes {writes:02x?}, device acked {:?}",
        dev.acknowledged()
    );
}

fn b(bytes: &[u8]) -> Wrote {
    Wrote::Bytes(bytes.to_vec())
}

fn framed(payload: &[u8]) -> Wrote {
    Wrote::Bytes(xble::frame(payload))
}

#[test]
fn golden_a3_connect_to_first_acked_shot() {
    let (writes, link, _) = distox_connect(DeviceModel::A3);
    assert_eq!(
        writes,
        vec![
            b(&[0x38, 0x00, 0xE0]),
            b(&[0x38, 0x00, 0x80]),
            b(&[0x38, 0x08, 0x80]),
            b(&[0x55]),
        ]
    );
    assert_eq!(link.firmware(), Some(Firmware::new(1, 4)));
    check_against_notes("distox-a3.md", &writes);
}

#[test]
fn golden_x310_connect_to_first_acked_shot() {
    let (writes, _, _) = distox_connect(DeviceModel::X310);
    assert_eq!(
        writes,
        vec![
            b(&[0x38, 0x00, 0xE0]),
            b(&[0x38, 0x44, 0xC0]),
            b(&[0x38, 0x08, 0x80]),
            b(&[0x55]),
            b(&[0xD5]),
        ]
    );
    check_against_notes("distox2-x310.md", &writes);
}

#[test]
fn golden_distox_ble_connect_to_first_acked_shot() {
    let (writes, link, _) = distox_connect(DeviceModel::XBle);
    assert_eq!(
        writes,
        vec![
            Wrote::Subscribe(xble::NOTIFY.into()),
            Wrote::Mtu(247),
            framed(&[0x3D, 0x00, 0xE0, 0x04]),
            framed(&[0x3D, 0x04, 0xE0, 0x04]),
            framed(&[0x3D, 0x44, 0xC0, 0x04]),
            framed(&[0x55]),
        ]
    );
    assert_eq!(
        link.firmware().map(|f| (f.major, f.minor, f.patch)),
        Some((2, 7, 0))
    );
    check_against_notes("distox-ble.md", &writes);
}

/// SAP5: subscribe, and nothing else is ever written; the shot is stored.
fn sap5_connect() -> (Vec<Wrote>, Link, Sap5Device) {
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
                writes.push(read_host(&msg));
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
        writes.push(read_host(&tx.bytes));
        dev.handle_write(&tx.bytes);
    }
    (writes, link, dev)
}

#[test]
fn golden_sap5_connect_to_first_stored_shot() {
    let (writes, _, _) = sap5_connect();
    assert_eq!(writes, vec![Wrote::Subscribe(sap5::NOTIFY.into())]);
    check_against_notes("sap5.md", &writes);
}

/// SAP6: subscribe, take a shot from the host, ack it.
fn sap6_connect(take: Command) -> (Vec<Wrote>, Sap6Device) {
    let t0 = Instant::now();
    let mut link = Link::new(DeviceModel::Sap6, LinkConfig::for_model(DeviceModel::Sap6));
    let mut dev = Sap6Device::new([shot(3.25)]);
    let mut writes = Vec::new();
    for step in connect_steps(DeviceModel::Sap6, ConnectContext::default()) {
        match step {
            ConnectStep::Operation(op) => {
                let _ = link.start_operation(t0, op);
            }
            other => {
                let msg = other.gatt().unwrap().encode();
                writes.push(read_host(&msg));
                dev.handle_write(t0, &msg);
            }
        }
    }
    let _ = link.send_command(t0, take);
    let mut now = t0;
    for _ in 0..50 {
        now += Duration::from_millis(10);
        while let Some(tx) = link.poll_transmit() {
            writes.push(read_host(&tx.bytes));
            dev.handle_write(now, &tx.bytes);
        }
        dev.handle_timeout(now);
        while let Some(n) = dev.poll_transmit() {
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
    (writes, dev)
}

#[test]
fn golden_sap6_connect_to_first_acked_shot() {
    let (writes, dev) = sap6_connect(Command::TriggerMeasurement);
    assert_eq!(dev.acknowledged().len(), 1, "writes {writes:02x?}");
    assert_eq!(
        writes,
        vec![Wrote::Subscribe(sap6::LEG.into()), b(&[0x38]), b(&[0x55]),]
    );
    check_against_notes("sap6-discox.md", &writes);
}

/// The host side of a BRIC link: the decoder, as the daemon drives it.
struct BricHost {
    decoder: BricDecoder,
    writes: Vec<Wrote>,
    shots: Vec<distox_protocol::Shot>,
}

impl BricHost {
    /// `stored`: the newest shot the host already has (index, time).
    fn new(stored: Option<(u32, bric::BricTime)>) -> Self {
        BricHost {
            decoder: BricDecoder::with_last(stored.map(|h| h.0), stored.map(|h| h.1)),
            writes: Vec::new(),
            shots: Vec::new(),
        }
    }

    fn write(&mut self, dev: &mut BricDevice, msg: &[u8]) {
        self.writes.push(read_host(msg));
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
    assert_eq!(
        host.writes,
        vec![
            Wrote::Subscribe(bric::METADATA.into()),
            Wrote::Subscribe(bric::ERRORS.into()),
            Wrote::Subscribe(bric::PRIMARY.into()),
        ]
    );
    assert_eq!(host.shots.len(), 1);
    assert_eq!(host.shots[0].raw.len(), 20 + 19 + 18);
    check_against_notes("bric4-bric5.md", &host.writes);

    // With shots already stored, Last Time goes before Primary.
    let t = distox_sim::bric::time_of(4);
    let steps = connect_steps(
        DeviceModel::Bric,
        ConnectContext {
            bric_last_stored: Some(t),
        },
    );
    let mut dev = BricDevice::new([shot(1.5)]);
    let mut host = BricHost::new(None);
    host.connect(&mut dev, steps);
    assert_eq!(
        host.writes,
        vec![
            Wrote::Subscribe(bric::METADATA.into()),
            Wrote::Subscribe(bric::ERRORS.into()),
            Wrote::Char(bric::LAST_TIME.into(), bric::encode_last_time(t)),
            Wrote::Subscribe(bric::PRIMARY.into()),
        ]
    );
    check_against_notes("bric4-bric5.md", &host.writes);
}

// ---- one test per row of issue 14 ------------------------------------

/// Row 1: the connect reads of a DistoX-BLE are `3D lo hi 04`; a framed
/// `38 lo hi` (the old read) fires the simulated laser and gets no reply.
#[test]
fn row1_distox_ble_connect_reads_with_3d_and_never_fires_the_laser() {
    let (writes, _, _) = distox_connect(DeviceModel::XBle);
    assert!(
        writes
            .iter()
            .all(|w| !matches!(w, Wrote::Bytes(b) if xble::unframe(b).is_ok_and(|p| p.len() > 1 && p[0] == 0x38))),
        "{writes:02x?}"
    );
    // The device as documented: framed 38 is the trigger, whatever follows.
    let t = Instant::now();
    let mut dev = Device::new(DeviceConfig::new(DeviceModel::XBle));
    dev.load_shots([shot(1.0)]);
    dev.connect(t);
    dev.handle_write(t, &xble::frame(&[0x38, 0x00, 0xE0]));
    let first = dev.poll_transmit().expect("a shot");
    assert_eq!(first[0], xble::SHOT, "the laser fired: {first:02x?}");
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
    let (_, dev) = sap6_connect(Command::TriggerMeasurement);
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
        let mut dev = Device::new(DeviceConfig::new(DeviceModel::XBle));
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
