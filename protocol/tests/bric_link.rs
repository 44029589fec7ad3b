//! The BRIC4/BRIC5 through the link: records joined into shots, no ack,
//! the sync point (Last Time) moved for a gap, at connect and for a shot
//! that could not be stored. Each test is named after what it guards.

use std::time::{Duration, Instant};

use distox_protocol::ble::bric::{
    self, BricErrors, BricMetadata, BricRecord, BricTime, encode_errors, encode_metadata,
    encode_primary,
};
use distox_protocol::ble::gatt::{GattOp, HostMessage};
use distox_protocol::connect::{ConnectStep, connect_steps};
use distox_protocol::link::{Event, Link, LinkConfig, StreamError, TransmitKind};
use distox_protocol::{DeviceModel, Reading};

fn at(second: u8) -> BricTime {
    BricTime {
        year: 2026,
        month: 12,
        day: 15,
        hour: 10,
        minute: 0,
        second,
        centisecond: 0,
    }
}

/// The three tagged messages of a regular shot with `index`, taken at
/// `at(index)`.
fn records(index: u32, distance_m: f32) -> Vec<Vec<u8>> {
    let m = BricMetadata {
        index,
        dip_deg: 61.0,
        roll_deg: 2.0,
        temperature_c: 8.5,
        samples: 4,
        kind: 0,
    };
    let e = BricErrors {
        errors: [(0, 0.0, 0.0); 2],
    };
    vec![
        [
            &[BricRecord::Primary.tag()][..],
            &encode_primary(at(index as u8), distance_m, 120.0, -4.0),
        ]
        .concat(),
        [&[BricRecord::Metadata.tag()][..], &encode_metadata(&m)].concat(),
        [&[BricRecord::Errors.tag()][..], &encode_errors(&e)].concat(),
    ]
}

fn bric() -> Link {
    Link::new(DeviceModel::Bric, LinkConfig::for_model(DeviceModel::Bric))
}

fn send(link: &mut Link, now: Instant, index: u32) {
    for m in records(index, 1.0 + index as f32) {
        link.handle_notification(now, &m);
    }
}

fn events(link: &mut Link) -> Vec<Event> {
    std::iter::from_fn(|| link.poll_event()).collect()
}

/// The Last Time writes among the transmits, as the times written.
fn last_time_writes(link: &mut Link) -> Vec<BricTime> {
    std::iter::from_fn(|| link.poll_transmit())
        .map(|t| {
            assert_eq!(t.kind, TransmitKind::Gatt, "a BRIC is sent no ack: {t:?}");
            match HostMessage::decode(&t.bytes) {
                Ok(HostMessage::Gatt(GattOp::Write {
                    characteristic,
                    value,
                })) if characteristic == bric::LAST_TIME => {
                    bric::decode_last_time(&value).expect("a Last Time value")
                }
                other => panic!("not a Last Time write: {other:?}"),
            }
        })
        .collect()
}

/// Confirms every shot handed on; returns their indices.
fn store_all(link: &mut Link) -> Vec<u32> {
    let mut stored = Vec::new();
    for e in events(link) {
        if let Event::Shot { token, shot, .. } = e {
            let Reading::Bric(b) = shot.reading else {
                panic!("not a BRIC reading: {shot:?}")
            };
            stored.push(b.metadata.expect("metadata").index);
            link.confirm(token).unwrap();
        }
    }
    stored
}

#[test]
fn three_records_are_one_shot_and_confirming_it_sends_nothing() {
    let mut link = bric();
    let now = Instant::now();
    send(&mut link, now, 1);
    let got = events(&mut link);
    assert_eq!(got.len(), 1, "{got:?}");
    let Event::Shot { token, shot, .. } = got.into_iter().next().unwrap() else {
        panic!()
    };
    assert_eq!(shot.model, DeviceModel::Bric);
    assert_eq!(shot.raw.len(), 20 + 19 + 18, "all three records kept raw");
    assert_eq!(shot.distance_m(), 2.0);
    link.confirm(token).unwrap();
    assert_eq!(link.poll_transmit(), None, "the BLE stack is the only ack");
    assert!(!link.has_pending_acks());
}

#[test]
fn a_gap_in_the_index_is_reported_and_asked_for_again_from_the_shot_before_it() {
    let mut link = bric();
    let now = Instant::now();
    send(&mut link, now, 1);
    send(&mut link, now, 2);
    assert_eq!(store_all(&mut link), [1, 2]);
    send(&mut link, now, 5);
    let got = events(&mut link);
    assert!(
        got.contains(&Event::LostShots { first: 3, last: 4 }),
        "{got:?}"
    );
    for e in got {
        if let Event::Shot { token, .. } = e {
            link.confirm(token).unwrap();
        }
    }
    assert_eq!(last_time_writes(&mut link), [at(2)]);
    // The BRIC sends everything after shot 2 again: 3 and 4 are new, 5 a
    // resend.
    for i in 3..=5 {
        send(&mut link, now, i);
    }
    assert_eq!(store_all(&mut link), [3, 4]);
    assert_eq!(link.stats().duplicates, 1);
}

/// The raw records of shot `index` as the log keeps them (no tags).
fn stored_raw(index: u32) -> Vec<u8> {
    records(index, 1.0 + index as f32)
        .into_iter()
        .flat_map(|m| m[1..].to_vec())
        .collect()
}

#[test]
fn shots_asked_back_before_the_link_dropped_are_asked_for_again_at_the_next_connect() {
    let mut link = bric();
    let now = Instant::now();
    for i in [1, 2, 3, 6] {
        send(&mut link, now, i);
    }
    assert_eq!(store_all(&mut link), [1, 2, 3, 6]);
    assert_eq!(last_time_writes(&mut link), [at(3)], "4 and 5 asked back");
    // The link drops before 4 and 5 come. At the next connect the log
    // holds 1, 2, 3 and 6: resuming after 6 would lose 4 and 5.
    let log: Vec<Vec<u8>> = [1, 2, 3, 6].into_iter().map(stored_raw).collect();
    link.reconnected(now);
    link.restore_bric_records(log.iter().map(Vec::as_slice));
    assert_eq!(link.connect_context().bric_last_stored, Some(at(3)));
    for i in 4..=7 {
        send(&mut link, now, i);
    }
    assert_eq!(store_all(&mut link), [4, 5, 7], "6 dropped as a resend");
    // Nothing is missing any more: the next connect resumes after 7.
    let log: Vec<Vec<u8>> = [1, 2, 3, 6, 4, 5, 7].into_iter().map(stored_raw).collect();
    link.restore_bric_records(log.iter().map(Vec::as_slice));
    assert_eq!(link.connect_context().bric_last_stored, Some(at(7)));
}

#[test]
fn at_connect_the_bric_resumes_after_the_newest_stored_shot_by_its_clock() {
    // Stored rows in log order: 7 filled a gap after 9 was stored.
    let stored: Vec<Vec<u8>> = [9, 7, 8]
        .into_iter()
        .map(|i| {
            records(i, 1.0)
                .into_iter()
                .flat_map(|m| m[1..].to_vec())
                .collect()
        })
        .collect();
    let mut link = bric();
    link.restore_bric_records(stored.iter().map(Vec::as_slice));
    assert_eq!(link.connect_context().bric_last_stored, Some(at(9)));
    let steps = connect_steps(DeviceModel::Bric, link.connect_context());
    assert!(
        steps.contains(&ConnectStep::WriteLastTime(at(9))),
        "{steps:?}"
    );
    // The newest stored shot, sent again, is dropped; the next is new.
    let now = Instant::now();
    send(&mut link, now, 9);
    send(&mut link, now, 10);
    assert_eq!(store_all(&mut link), [10]);
    // A family other than the BRIC ignores the records.
    let mut a3 = Link::new(DeviceModel::A3, LinkConfig::for_model(DeviceModel::A3));
    a3.restore_bric_records(stored.iter().map(Vec::as_slice));
    assert_eq!(a3.connect_context().bric_last_stored, None);
}

#[test]
fn a_shot_that_could_not_be_stored_is_asked_for_again_and_handed_on_once_more() {
    let mut link = bric();
    let now = Instant::now();
    send(&mut link, now, 1);
    assert_eq!(store_all(&mut link), [1]);
    send(&mut link, now, 2);
    let Some(Event::Shot { token, .. }) = link.poll_event() else {
        panic!("shot 2")
    };
    // The log was busy.
    link.abandon(token).unwrap();
    let before = at(2).just_before().unwrap();
    assert_eq!(last_time_writes(&mut link), [before]);
    assert!(before > at(1) && before < at(2));
    // The BRIC sends every shot after that time: 2 comes back, once.
    send(&mut link, now, 2);
    send(&mut link, now, 2);
    send(&mut link, now, 3);
    assert_eq!(store_all(&mut link), [2, 3]);
}

#[test]
fn a_record_set_cut_short_is_handed_on_after_two_seconds_of_silence() {
    let mut link = bric();
    let t0 = Instant::now();
    let r = records(1, 3.5);
    link.handle_notification(t0, &r[0]);
    link.handle_notification(t0, &r[1]);
    assert!(
        events(&mut link).is_empty(),
        "the errors record may still come"
    );
    let deadline = link
        .poll_timeout()
        .expect("a deadline while a shot is open");
    assert_eq!(deadline, t0 + Duration::from_secs(2));
    link.handle_timeout(t0 + Duration::from_millis(1500));
    assert!(events(&mut link).is_empty());
    link.handle_timeout(deadline);
    let got = events(&mut link);
    assert!(
        matches!(&got[..], [Event::Shot { shot, .. }] if shot.raw.len() == 20 + 19),
        "{got:?}"
    );
    assert_eq!(link.poll_timeout(), None);
}

#[test]
fn a_message_with_no_record_tag_or_a_bad_record_is_discarded_and_said() {
    let mut link = bric();
    let now = Instant::now();
    link.handle_notification(now, &[9, 1, 2, 3]);
    link.handle_notification(now, &[]);
    link.handle_notification(now, &[BricRecord::Metadata.tag(), 0, 0]);
    let got = events(&mut link);
    assert!(
        matches!(
            &got[..],
            [
                Event::Discarded {
                    reason: StreamError::BricTag { tag: Some(9) },
                    ..
                },
                Event::Discarded {
                    reason: StreamError::BricTag { tag: None },
                    ..
                },
                Event::Discarded {
                    reason: StreamError::BadBric(_),
                    ..
                },
            ]
        ),
        "{got:?}"
    );
    // The stream goes on.
    send(&mut link, now, 1);
    assert_eq!(store_all(&mut link), [1]);
}
