//! Behaviour of the link state machine, each test named after what it guards.

use std::time::{Duration, Instant};

use distox_protocol::command::Command;
use distox_protocol::link::{Event, Link, LinkConfig, StreamError, TransmitKind};
use distox_protocol::ops::{Operation, OperationError, OperationOutput};
use distox_protocol::packet::{Measurement, MemoryReply, Vector};
use distox_protocol::{DeviceModel, Firmware};

fn meas(seq: bool, mm: u32) -> [u8; 8] {
    Measurement {
        seq,
        distance_raw: mm,
        azimuth_raw: 0x1234,
        inclination_raw: 0x0100,
        roll_raw: 7,
    }
    .encode()
}

fn vect(seq: bool, reverse: bool) -> [u8; 8] {
    Vector {
        seq,
        reverse,
        abs_g_raw: 1000,
        abs_m_raw: 2000,
        dip_raw: -3000,
        roll_low_raw: 9,
    }
    .encode()
}

fn events(link: &mut Link) -> Vec<Event> {
    std::iter::from_fn(|| link.poll_event()).collect()
}

fn sent(link: &mut Link) -> Vec<Vec<u8>> {
    std::iter::from_fn(|| link.poll_transmit())
        .map(|t| t.bytes)
        .collect()
}

fn x310() -> Link {
    Link::new(DeviceModel::X310, LinkConfig::default())
}

#[test]
fn ack_waits_for_confirmation() {
    let t = Instant::now();
    let mut link = x310();
    link.handle_bytes(t, &meas(true, 2017));
    assert!(
        sent(&mut link).is_empty(),
        "no ack before the shot is stored"
    );
    let mut ev = events(&mut link);
    let Event::Shot { token, shot, .. } = ev.remove(0) else {
        panic!("{ev:?}")
    };
    assert_eq!(shot.distance_m(), 2.017);
    link.confirm(token).unwrap();
    assert_eq!(sent(&mut link), vec![vec![0xD5]]);
}

#[test]
fn resend_is_reacked_without_second_event() {
    let t = Instant::now();
    let mut link = x310();
    link.handle_bytes(t, &meas(false, 1000));
    let Some(Event::Shot { token, .. }) = link.poll_event() else {
        panic!()
    };
    // Resend while still being stored: no event, no ack yet.
    link.handle_bytes(t + Duration::from_secs(5), &meas(false, 1000));
    assert_eq!(link.poll_event(), None);
    assert!(sent(&mut link).is_empty());
    link.confirm(token).unwrap();
    assert_eq!(sent(&mut link), vec![vec![0x55]]);
    // The ack was lost: the device resends; re-acked at once, no event.
    link.handle_bytes(t + Duration::from_secs(10), &meas(false, 1000));
    assert_eq!(link.poll_event(), None);
    assert_eq!(sent(&mut link), vec![vec![0x55]]);
    assert_eq!(link.stats().duplicates, 2);
}

#[test]
fn same_contents_with_flipped_sequence_bit_is_a_new_shot() {
    let t = Instant::now();
    let mut link = Link::new(DeviceModel::A3, LinkConfig::default());
    for seq in [false, true] {
        link.handle_bytes(t, &meas(seq, 1500));
        let Some(Event::Shot { token, .. }) = link.poll_event() else {
            panic!()
        };
        link.confirm(token).unwrap();
    }
    assert_eq!(link.stats().data_packets, 2);
}

#[test]
fn x310_vector_joins_the_measurement_before_it() {
    let t = Instant::now();
    let mut link = x310();
    link.handle_bytes(t, &meas(false, 1000));
    let Some(Event::Shot { token, id, .. }) = link.poll_event() else {
        panic!()
    };
    link.confirm(token).unwrap();
    link.handle_bytes(t, &vect(true, true));
    let Some(Event::Vector {
        token,
        shot,
        vector,
        ..
    }) = link.poll_event()
    else {
        panic!()
    };
    assert_eq!(shot, Some(id));
    assert!(vector.reverse);
    link.confirm(token).unwrap();
    assert_eq!(sent(&mut link), vec![vec![0x55], vec![0xD5]]);
}

#[test]
fn missing_vector_does_not_stall_the_stream() {
    let t = Instant::now();
    let mut link = x310();
    link.handle_bytes(t, &meas(false, 1000));
    let Some(Event::Shot { token, .. }) = link.poll_event() else {
        panic!()
    };
    link.confirm(token).unwrap();
    // No vector: the next measurement still arrives as a shot.
    link.handle_bytes(t, &meas(true, 2000));
    let Some(Event::Shot { token, id, .. }) = link.poll_event() else {
        panic!()
    };
    link.confirm(token).unwrap();
    link.handle_bytes(t, &vect(false, false));
    let Some(Event::Vector { shot, token, .. }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(shot, Some(id), "a late vector belongs to the latest shot");
    link.confirm(token).unwrap();
    // A second vector in a row has no shot to belong to, and is kept.
    link.handle_bytes(t, &vect(true, false));
    let Some(Event::Vector { shot, .. }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(shot, None);
}

#[test]
fn memory_reply_matches_by_address_while_shots_arrive() {
    let t = Instant::now();
    let mut link = x310();
    let id = link
        .send_command(t, Command::ReadMemory { address: 0xE000 })
        .unwrap();
    assert_eq!(sent(&mut link), vec![vec![0x38, 0x00, 0xE0]]);
    // A shot arrives before the reply, then a reply for another address.
    link.handle_bytes(t, &meas(false, 1000));
    let other = MemoryReply {
        address: 0x8008,
        data: [1, 2, 0, 0],
    };
    link.handle_bytes(t, &other.encode());
    let reply = MemoryReply {
        address: 0xE000,
        data: [2, 5, 0, 0],
    };
    link.handle_bytes(t, &reply.encode());
    let ev = events(&mut link);
    assert!(matches!(ev[0], Event::Shot { .. }));
    assert!(matches!(
        ev[1],
        Event::Discarded {
            reason: StreamError::UnexpectedReply { address: 0x8008 },
            ..
        }
    ));
    assert_eq!(
        ev[2],
        Event::CommandDone {
            id,
            command: Command::ReadMemory { address: 0xE000 },
            reply: Some(vec![2, 5, 0, 0])
        }
    );
}

#[test]
fn reply_to_a_command_never_sent_is_reported() {
    let t = Instant::now();
    let mut link = x310();
    let reply = MemoryReply {
        address: 0xE000,
        data: [2, 5, 0, 0],
    };
    link.handle_bytes(t, &reply.encode());
    assert!(matches!(
        link.poll_event(),
        Some(Event::Discarded {
            reason: StreamError::UnexpectedReply { address: 0xE000 },
            ..
        })
    ));
}

#[test]
fn command_without_reply_is_retried_then_fails() {
    let t = Instant::now();
    let config = LinkConfig::default();
    let mut link = x310();
    let id = link.start_operation(t, Operation::SerialNumber).unwrap();
    assert_eq!(sent(&mut link).len(), 1);
    let mut now = t;
    for _ in 1..config.attempts {
        now += config.reply_timeout;
        assert_eq!(link.poll_timeout(), Some(now));
        link.handle_timeout(now);
        let tx = link.poll_transmit().unwrap();
        assert_eq!(tx.kind, TransmitKind::Command);
        assert_eq!(tx.bytes, vec![0x38, 0x08, 0x80]);
    }
    now += config.reply_timeout;
    link.handle_timeout(now);
    assert!(matches!(
        link.poll_event(),
        Some(Event::RequestFailed {
            id: failed,
            error: OperationError::Timeout { attempts: 3, .. }
        }) if failed == id
    ));
    assert_eq!(link.poll_timeout(), None);
}

#[test]
fn write_is_verified_by_its_read_reply() {
    let t = Instant::now();
    let mut link = x310();
    let id = link
        .send_command(
            t,
            Command::WriteMemory {
                address: 0x8010,
                data: [1, 2, 3, 4],
            },
        )
        .unwrap();
    let bad = MemoryReply {
        address: 0x8010,
        data: [1, 2, 3, 5],
    };
    link.handle_bytes(t, &bad.encode());
    assert!(matches!(
        link.poll_event(),
        Some(Event::RequestFailed { id: f, error: OperationError::WriteMismatch { address: 0x8010, .. } }) if f == id
    ));
}

#[test]
fn status_operation_reads_firmware_then_its_status_address() {
    let t = Instant::now();
    let mut link = x310();
    let id = link.start_operation(t, Operation::Status).unwrap();
    assert_eq!(sent(&mut link), vec![vec![0x38, 0x00, 0xE0]]);
    link.handle_bytes(
        t,
        &MemoryReply {
            address: 0xE000,
            data: [2, 3, 0, 0],
        }
        .encode(),
    );
    assert_eq!(sent(&mut link), vec![vec![0x38, 0x34, 0xC0]]);
    link.handle_bytes(
        t,
        &MemoryReply {
            address: 0xC034,
            data: [0x20, 0, 0, 0],
        }
        .encode(),
    );
    let Some(Event::OperationDone { id: done, output }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(done, id);
    let OperationOutput::Status { status, firmware } = output else {
        panic!()
    };
    assert_eq!(firmware, Firmware::new(2, 3));
    assert!(status.calibration_mode());
}

#[test]
fn coefficients_read_and_write_in_four_byte_steps() {
    let t = Instant::now();
    let mut link = x310();
    link.set_firmware(Firmware::new(2, 5));
    let id = link
        .start_operation(t, Operation::ReadCoefficients)
        .unwrap();
    let block: Vec<u8> = (0..52).collect();
    for i in 0..13u16 {
        let tx = sent(&mut link);
        assert_eq!(tx.len(), 1);
        let addr = 0x8010 + 4 * i;
        assert_eq!(tx[0], vec![0x38, addr as u8, (addr >> 8) as u8]);
        let d = &block[4 * i as usize..4 * i as usize + 4];
        link.handle_bytes(
            t,
            &MemoryReply {
                address: addr,
                data: [d[0], d[1], d[2], d[3]],
            }
            .encode(),
        );
    }
    let Some(Event::OperationDone {
        id: done,
        output: OperationOutput::Coefficients(b),
    }) = link.poll_event()
    else {
        panic!()
    };
    assert_eq!(done, id);
    assert_eq!(b.as_bytes(), &block[..]);

    let id = link
        .start_operation(t, Operation::WriteCoefficients(b.clone()))
        .unwrap();
    for (addr, data) in b.writes() {
        let tx = sent(&mut link);
        assert_eq!(tx[0][..3], [0x39, addr as u8, (addr >> 8) as u8]);
        link.handle_bytes(
            t,
            &MemoryReply {
                address: addr,
                data,
            }
            .encode(),
        );
    }
    assert_eq!(
        link.poll_event(),
        Some(Event::OperationDone {
            id,
            output: OperationOutput::CoefficientsWritten
        })
    );
}

#[test]
fn out_of_range_inclination_is_acked_and_flagged() {
    let t = Instant::now();
    let mut link = x310();
    let raw = Measurement {
        seq: false,
        distance_raw: 1234,
        azimuth_raw: 0,
        inclination_raw: 0x5000,
        roll_raw: 0,
    }
    .encode();
    link.handle_bytes(t, &raw);
    let Some(Event::Shot {
        token,
        suspect,
        shot,
        ..
    }) = link.poll_event()
    else {
        panic!()
    };
    assert!(suspect);
    assert_eq!(shot.raw, raw);
    link.confirm(token).unwrap();
    assert_eq!(sent(&mut link), vec![vec![0x55]]);
}

#[test]
fn unknown_data_type_is_kept_and_acked() {
    let t = Instant::now();
    let mut link = x310();
    link.handle_bytes(t, &[0x85, 1, 2, 3, 4, 5, 6, 7]);
    let Some(Event::UnknownData { token, raw, .. }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(raw, vec![0x85, 1, 2, 3, 4, 5, 6, 7]);
    link.confirm(token).unwrap();
    assert_eq!(sent(&mut link), vec![vec![0xD5]]);
}

#[test]
fn dedupe_state_survives_a_restart() {
    let t = Instant::now();
    let mut link = x310();
    link.handle_bytes(t, &meas(true, 4242));
    let Some(Event::Shot { token, id, .. }) = link.poll_event() else {
        panic!()
    };
    let saved = token.dedupe_state().clone();
    link.confirm(token).unwrap();
    drop(link); // crash: the ack never left.

    let mut link = x310();
    link.restore_dedupe(saved);
    link.handle_bytes(t, &meas(true, 4242));
    assert_eq!(
        link.poll_event(),
        None,
        "already stored: not handed on again"
    );
    assert_eq!(sent(&mut link), vec![vec![0xD5]]);
    // Its vector follows and names the shot from before the restart.
    link.handle_bytes(t, &vect(false, false));
    let Some(Event::Vector { shot, .. }) = link.poll_event() else {
        panic!()
    };
    assert_eq!(shot, Some(id));
}

#[test]
fn abandoned_token_gets_the_resend_handed_on_again() {
    let t = Instant::now();
    let mut link = x310();
    link.handle_bytes(t, &meas(false, 1000));
    let Some(Event::Shot { token, .. }) = link.poll_event() else {
        panic!()
    };
    link.abandon(token).unwrap();
    assert!(sent(&mut link).is_empty());
    link.handle_bytes(t + Duration::from_secs(5), &meas(false, 1000));
    assert!(matches!(link.poll_event(), Some(Event::Shot { .. })));
}

#[test]
fn truncated_packet_is_dropped_after_a_pause_and_the_resend_realigns() {
    let t = Instant::now();
    let mut link = x310();
    let p = meas(false, 1000);
    link.handle_bytes(t, &p[..5]); // three bytes lost
    assert_eq!(
        link.poll_timeout(),
        Some(t + LinkConfig::default().resync_gap)
    );
    link.handle_timeout(t + Duration::from_secs(2));
    assert!(matches!(
        link.poll_event(),
        Some(Event::Discarded {
            reason: StreamError::Truncated {
                got: 5,
                expected: 8
            },
            ..
        })
    ));
    link.handle_bytes(t + Duration::from_secs(5), &p);
    assert!(matches!(link.poll_event(), Some(Event::Shot { .. })));
}

#[test]
fn garbage_byte_skips_until_the_stream_pauses() {
    let t = Instant::now();
    let mut link = x310();
    // 0x3A has a type code above 0x1F and is not a reply: not a packet.
    let mut bytes = vec![0x3A];
    bytes.extend(meas(false, 1000));
    link.handle_bytes(t, &bytes);
    assert!(matches!(
        link.poll_event(),
        Some(Event::Discarded {
            reason: StreamError::UnknownType { type_byte: 0x3A },
            ..
        })
    ));
    assert_eq!(link.poll_event(), None);
    link.handle_bytes(t + Duration::from_secs(5), &meas(false, 1000));
    assert!(matches!(link.poll_event(), Some(Event::Shot { .. })));
}

#[test]
fn confirming_out_of_order_never_moves_the_dedupe_state_back() {
    let t = Instant::now();
    let mut link = Link::new(DeviceModel::A3, LinkConfig::default());
    link.handle_bytes(t, &meas(false, 1000));
    let Some(Event::Shot { token: first, .. }) = link.poll_event() else {
        panic!()
    };
    link.handle_bytes(t, &meas(true, 2000));
    let Some(Event::Shot { token: second, .. }) = link.poll_event() else {
        panic!()
    };
    let newest = second.dedupe_state().clone();
    link.confirm(second).unwrap();
    link.confirm(first).unwrap();
    assert_eq!(link.dedupe_state(), newest);
}

#[test]
fn token_from_another_link_is_refused() {
    let t = Instant::now();
    let mut a = x310();
    let mut b = x310();
    a.handle_bytes(t, &meas(false, 1000));
    b.handle_bytes(t, &meas(false, 2000));
    let Some(Event::Shot { token, .. }) = a.poll_event() else {
        panic!()
    };
    assert_eq!(
        b.confirm(token),
        Err(distox_protocol::link::LinkError::UnknownToken)
    );
    assert!(
        sent(&mut b).is_empty(),
        "b's own shot was not acked by a's token"
    );
    assert!(b.has_pending_acks());
}

#[test]
fn a3_refuses_x310_only_commands() {
    let t = Instant::now();
    let mut link = Link::new(DeviceModel::A3, LinkConfig::default());
    assert!(link.send_command(t, Command::LaserOn).is_err());
    assert!(link.send_command(t, Command::SilentOn).is_ok());
    assert_eq!(sent(&mut link), vec![vec![0x33]]);
}

mod ble {
    use super::*;
    use distox_protocol::ble::{sap6, xble};

    #[test]
    fn xble_shot_carries_its_vector_and_acks_in_a_frame() {
        let t = Instant::now();
        let mut link = Link::new(DeviceModel::XBle, LinkConfig::default());
        let n = [&[0x01][..], &meas(true, 2017), &vect(false, true)].concat();
        link.handle_notification(t, &n);
        let Some(Event::Shot { token, shot, .. }) = link.poll_event() else {
            panic!()
        };
        assert!(shot.vector().unwrap().reverse);
        assert_eq!(shot.raw, n);
        link.confirm(token).unwrap();
        assert_eq!(sent(&mut link), vec![xble::ack_frame(0x81)]);
        // A repeated identical frame is re-acked (TopoDroid forgets to).
        link.handle_notification(t, &n);
        assert_eq!(link.poll_event(), None);
        assert_eq!(sent(&mut link), vec![xble::ack_frame(0x81)]);
    }

    #[test]
    fn xble_commands_are_framed_and_trigger_is_0x38() {
        let t = Instant::now();
        let mut link = Link::new(DeviceModel::XBle, LinkConfig::default());
        link.send_command(t, Command::TriggerMeasurement).unwrap();
        assert_eq!(sent(&mut link), vec![xble::frame(&[0x38])]);
        assert!(matches!(
            link.poll_event(),
            Some(Event::CommandDone { reply: None, .. })
        ));
        // One block read when the MTU lets the 56-byte reply through.
        link.set_mtu(247);
        link.start_operation(t, Operation::ReadCoefficients)
            .unwrap();
        assert_eq!(sent(&mut link), vec![xble::frame(&[0x3D, 0x10, 0x80, 52])]);
        let mut reply = vec![0x3D, 0x10, 0x80];
        reply.extend(0..52u8);
        link.handle_notification(t, &reply);
        assert!(matches!(
            link.poll_event(),
            Some(Event::OperationDone {
                output: OperationOutput::Coefficients(_),
                ..
            })
        ));
    }

    #[test]
    fn sap5_fixes_bit16_keeps_raw_and_sends_no_ack() {
        let t = Instant::now();
        let mut link = Link::new(DeviceModel::Sap5, LinkConfig::default());
        let raw = [0x41, 0x40, 0x9C, 0, 0, 0, 0, 0];
        link.handle_notification(t, &raw);
        let Some(Event::Shot { token, shot, .. }) = link.poll_event() else {
            panic!()
        };
        assert_eq!(shot.distance_m(), 40.0);
        assert_eq!(shot.raw, raw);
        link.confirm(token).unwrap();
        assert!(sent(&mut link).is_empty());
    }

    #[test]
    fn sap6_acks_0x55_plus_seq_after_storage() {
        let t = Instant::now();
        let mut link = Link::new(DeviceModel::Sap6, LinkConfig::default());
        let r = sap6::Record {
            seq: 1,
            azimuth_deg: 10.0,
            inclination_deg: 5.0,
            roll_deg: 0.0,
            distance_m: 3.5,
        };
        link.handle_notification(t, &r.encode());
        let Some(Event::Shot { token, shot, .. }) = link.poll_event() else {
            panic!()
        };
        assert_eq!(shot.distance_m(), 3.5);
        assert!(sent(&mut link).is_empty());
        link.confirm(token).unwrap();
        assert_eq!(sent(&mut link), vec![vec![0x56]]);
    }
}
