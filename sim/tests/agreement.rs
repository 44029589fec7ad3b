//! The simulated device and the protocol crate's link agree: over the
//! in-memory wire, under every fault kind, every shot of the scenario
//! arrives exactly once, in order, with identical raw values, and the
//! device's queue is empty at the end. Seeded, repeatable, bounded in
//! simulated time.

use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::link::{Event, Link, LinkConfig, TransmitKind};
use distox_sim::device::{Device, DeviceConfig, encode_shot};
use distox_sim::duplex::{Duplex, FaultKind, Faults, LinkFault};
use distox_sim::scenario::ScenarioShot;

/// The simulator's name for a model the link is built for.
fn sim_model(m: DeviceModel) -> distox_sim::Model {
    m.as_str().parse().expect("every model the simulator plays")
}

fn scenario(n: usize) -> Vec<ScenarioShot> {
    (0..n)
        .map(|i| ScenarioShot {
            from: "1".into(),
            to: None,
            distance_m: 0.5 + i as f64 * 0.731,
            azimuth_deg: (i as f64 * 37.3) % 360.0,
            inclination_deg: ((i as f64 * 11.7) % 180.0) - 90.0,
            roll_deg: (i as f64 * 13.0) % 360.0,
            backsight: i % 5 == 0,
        })
        .collect()
}

/// What the device should deliver, with sequence bits cleared.
fn expected(model: DeviceModel, shots: &[ScenarioShot]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for s in shots {
        let (m, v) = encode_shot(sim_model(model), s);
        match (model, v) {
            (DeviceModel::XBle, Some(v)) => out.push([&[0x01][..], &m, &v].concat()),
            (_, Some(v)) => {
                out.push(m.to_vec());
                out.push(v.to_vec());
            }
            (_, None) => out.push(m.to_vec()),
        }
    }
    out
}

fn clear_seq(model: DeviceModel, mut raw: Vec<u8>) -> Vec<u8> {
    if model == DeviceModel::XBle {
        raw[1] &= 0x7F;
        raw[9] &= 0x7F;
    } else {
        raw[0] &= 0x7F;
    }
    raw
}

struct Outcome {
    received: Vec<Vec<u8>>,
    unsent: usize,
    injected: [u64; 7],
    duplicates: u64,
}

fn session(model: DeviceModel, shots: &[ScenarioShot], faults: Faults) -> Outcome {
    let t0 = Instant::now();
    let mut now = t0;
    let limit = t0 + Duration::from_secs(3600);
    let mut device = Device::new(DeviceConfig::new(sim_model(model)));
    device.load_shots(shots.iter().cloned());
    let mut link = Link::new(model, LinkConfig::default());
    let mut wire = Duplex::new(faults);
    let mut received = Vec::new();
    let mut down_until: Option<Instant> = None;
    let mut powered_off = false;
    let mut next_shot = t0;
    device.connect(now);
    let ble = model == DeviceModel::XBle;

    while now < limit {
        // Reconnect after a drop or a power cycle.
        if let Some(t) = down_until
            && now >= t
        {
            if powered_off {
                device.power_on();
                powered_off = false;
            }
            device.connect(now);
            link.reconnected(now);
            down_until = None;
        }
        // The surveyor takes a shot every 1.5 s.
        if now >= next_shot && device.is_powered() {
            device.take_shot(now);
            next_shot = now + Duration::from_millis(1500);
        }
        // Device to wire.
        device.handle_timeout(now);
        while down_until.is_none()
            && let Some(bytes) = device.poll_transmit()
        {
            match wire.device_sends(now, bytes) {
                None => {}
                Some(fault) => {
                    device.disconnect();
                    if fault == LinkFault::PoweredOff {
                        device.power_off();
                        powered_off = true;
                    }
                    down_until = Some(now + Duration::from_secs(3));
                }
            }
        }
        // Wire to host.
        while let Some(bytes) = wire.to_host(now) {
            if ble {
                link.handle_notification(now, &bytes);
            } else {
                link.handle_bytes(now, &bytes);
            }
        }
        link.handle_timeout(now);
        while let Some(e) = link.poll_event() {
            let (token, raw) = match e {
                Event::Shot { token, shot, .. } => (token, shot.raw),
                Event::Vector { token, raw, .. } => (token, raw.to_vec()),
                Event::Calibration { token, raw, .. } => (token, raw),
                Event::UnknownData { token, raw, .. } => (token, raw),
                _ => continue,
            };
            received.push(clear_seq(model, raw));
            link.confirm(token).expect("token from this link");
        }
        while let Some(t) = link.poll_transmit() {
            if down_until.is_none() {
                wire.host_sends(now, t.bytes, t.kind == TransmitKind::Ack);
            }
        }
        // Wire to device.
        while let Some(bytes) = wire.to_device(now) {
            if down_until.is_some() {
                continue;
            }
            if ble {
                device.handle_write(now, &bytes);
            } else {
                device.handle_bytes(now, &bytes);
            }
        }
        if device.remaining() == 0
            && device.unsent() == 0
            && wire.next_delivery().is_none()
            && down_until.is_none()
        {
            break;
        }
        if down_until.is_some() {
            wire.clear();
        }
        now += Duration::from_millis(50);
    }
    Outcome {
        received,
        unsent: device.unsent() + device.remaining(),
        injected: wire.injected,
        duplicates: link.stats().duplicates,
    }
}

fn check(model: DeviceModel, kind: Option<FaultKind>, seed: u64) {
    // BLE sends one notification per shot, the classic link two packets:
    // give the BLE run more shots so every fault strikes.
    let shots = scenario(if model == DeviceModel::XBle { 150 } else { 60 });
    let mut faults = match kind {
        Some(k) => Faults::only(k, seed),
        None => Faults::all(seed),
    };
    if model == DeviceModel::XBle {
        // Notifications arrive whole: a BLE link neither splits nor drops
        // single bytes of them.
        faults.split = 0.0;
        faults.byte_drop = 0.0;
    }
    let out = session(model, &shots, faults);
    let want = expected(model, &shots);
    assert_eq!(
        out.unsent, 0,
        "{model} {kind:?}: the device still holds data"
    );
    assert_eq!(
        out.received.len(),
        want.len(),
        "{model} {kind:?}: {} packets arrived, {} expected",
        out.received.len(),
        want.len()
    );
    for (i, (got, w)) in out.received.iter().zip(&want).enumerate() {
        assert_eq!(got, w, "{model} {kind:?}: packet {i} differs");
    }
    if let Some(k) = kind {
        let i = FaultKind::ALL.iter().position(|x| *x == k).unwrap();
        let applicable =
            !(model == DeviceModel::XBle && matches!(k, FaultKind::Split | FaultKind::ByteDrop));
        if applicable {
            assert!(
                out.injected[i] > 0,
                "{model} {k:?}: the fault never struck: {:?}",
                out.injected
            );
        }
        if k == FaultKind::AckLoss {
            assert!(
                out.duplicates > 0,
                "lost acks must cause recognised resends"
            );
        }
    }
}

#[test]
fn x310_every_fault_kind_nothing_lost_nothing_doubled() {
    for (i, k) in FaultKind::ALL.into_iter().enumerate() {
        check(DeviceModel::X310, Some(k), 100 + i as u64);
    }
    check(DeviceModel::X310, None, 7);
}

#[test]
fn a3_every_fault_kind_nothing_lost_nothing_doubled() {
    for (i, k) in FaultKind::ALL.into_iter().enumerate() {
        check(DeviceModel::A3, Some(k), 200 + i as u64);
    }
    check(DeviceModel::A3, None, 8);
}

#[test]
fn xble_every_fault_kind_nothing_lost_nothing_doubled() {
    for (i, k) in FaultKind::ALL.into_iter().enumerate() {
        check(DeviceModel::XBle, Some(k), 300 + i as u64);
    }
    check(DeviceModel::XBle, None, 9);
}

#[test]
fn sessions_are_repeatable_for_a_seed() {
    let shots = scenario(10);
    let a = session(DeviceModel::X310, &shots, Faults::all(5));
    let b = session(DeviceModel::X310, &shots, Faults::all(5));
    assert_eq!(a.received, b.received);
    assert_eq!(a.injected, b.injected);
}
