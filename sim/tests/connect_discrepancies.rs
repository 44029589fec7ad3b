//! One test per discrepancy of issue 14 between the connect sequences
//! and the device documents (each failed on the code before the fix),
//! carried out by the real link against the simulated devices built
//! from `sim/src/wire` (see `connect.rs` for the golden transcripts).

mod connect_support;

use connect_support::*;
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::ble::bric::{self};
use distox_protocol::ble::gatt::GattOp;
use distox_protocol::ble::{sap5, xble};
use distox_protocol::coefficients::{CoefficientBlock, Coefficients, SensorCoefficients};
use distox_protocol::command::Command;
use distox_protocol::connect::{ConnectContext, ConnectStep, connect_steps};
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_protocol::ops::{Operation, OperationOutput};
use distox_sim::bric::BricDevice;
use distox_sim::device::{Device, DeviceConfig};
use distox_sim::sap::{Sap5Device, Sap6Device, SapEvent};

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
    let mut dev = Sap5Device::new([shot(7.0)]);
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
    let mut dev = Sap5Device::new([
        connect_support::shot(1.0),
        connect_support::shot(2.0),
        connect_support::shot(3.0),
    ]);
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
    let p = distox_sim::sap::sap5_packet(&connect_support::shot(40.0), false);
    link.handle_notification(t, &p);
    let Some(Event::Shot { shot, .. }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(shot.distance_m(), 40.0 + 65.536);
}
