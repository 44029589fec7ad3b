//! `BricDecoder` fed a fuzzer-written sequence of indications.
//!
//! Script layout:
//! - byte 0: bit 0 set → the decoder starts with a stored `last_index`
//!   read from the next four bytes (little-endian); otherwise `None`;
//! - then records, each a kind byte `k` and a length byte `n` followed by
//!   `n` bytes: `k % 4` = 0 primary, 1 metadata, 2 errors, 3 `flush()`
//!   (no length byte then).
//!
//! Checks, besides "no panic": the events are consistent (a shot's raw
//! bytes are the records that made it, lost-shot ranges are non-empty and
//! follow the last index, index resets go back), duplicates only grow, and
//! a rejected record changes nothing.
#![no_main]

use distox_protocol::ble::bric::{BricDecoder, BricError, BricEvent, BricRecord};
use distox_protocol::shot::Reading;
use distox_protocol::DeviceModel;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut it = data.iter().copied();
    let Some(b0) = it.next() else { return };
    let mut last_index = None;
    if b0 & 1 != 0 {
        let mut w = [0u8; 4];
        for x in &mut w {
            *x = it.next().unwrap_or(0);
        }
        last_index = Some(u32::from_le_bytes(w));
    }
    let mut d = BricDecoder::new(last_index);
    let mut duplicates = d.duplicates();
    // The raw bytes of the shot being assembled, as the harness sees it.
    let mut open: Option<Vec<u8>> = None;
    let mut steps = 0;

    while let Some(k) = it.next() {
        steps += 1;
        if steps > 4096 {
            break;
        }
        let mut expected_raw = None;
        let kind = match k % 4 {
            0 => BricRecord::Primary,
            1 => BricRecord::Metadata,
            2 => BricRecord::Errors,
            _ => {
                expected_raw = open.take();
                d.flush();
                check_events(&mut d, &mut last_index, expected_raw);
                continue;
            }
        };
        let n = it.next().unwrap_or(0) as usize;
        let bytes: Vec<u8> = it.by_ref().take(n).collect();
        let min = match kind {
            BricRecord::Primary => 20,
            BricRecord::Metadata => 19,
            BricRecord::Errors => 18,
        };
        match d.handle(kind, &bytes) {
            Ok(()) => {
                assert!(bytes.len() >= min);
                match kind {
                    BricRecord::Primary => {
                        expected_raw = open.replace(bytes);
                    }
                    BricRecord::Metadata => {
                        open.as_mut().expect("accepted metadata with no primary").extend(&bytes);
                    }
                    BricRecord::Errors => {
                        let mut raw = open.take().expect("accepted errors with no primary");
                        raw.extend(&bytes);
                        expected_raw = Some(raw);
                    }
                }
            }
            Err(BricError::Length { got, expected, .. }) => {
                assert_eq!(got, bytes.len());
                assert_eq!(expected, min);
                assert!(got < min);
            }
            Err(BricError::Orphan(r)) => {
                assert_eq!(r, kind);
                assert!(open.is_none(), "orphan reported while a shot is open");
            }
            Err(e) => panic!("unexpected error {e:?}"),
        }
        check_events(&mut d, &mut last_index, expected_raw);
        assert!(d.duplicates() >= duplicates);
        duplicates = d.duplicates();
    }
    d.flush();
    check_events(&mut d, &mut last_index, open.take());
});

/// Drains the events. `finished` is the raw bytes of the shot that the last
/// call closed, if any: it must come out as a Shot unless it was a resend.
fn check_events(d: &mut BricDecoder, last_index: &mut Option<u32>, finished: Option<Vec<u8>>) {
    let mut shots = Vec::new();
    let mut reset = false;
    while let Some(ev) = d.poll_event() {
        match ev {
            BricEvent::Shot(s) => {
                assert_eq!(s.model, DeviceModel::Bric);
                let Reading::Bric(b) = s.reading else { panic!("BRIC shot with {:?}", s.reading) };
                if let Some(m) = b.metadata {
                    // A shot below the last index with no reset before it
                    // fills a reported gap: the last index stays.
                    let recovered = !reset && last_index.is_some_and(|p| m.index < p);
                    if !recovered {
                        *last_index = Some(m.index);
                    }
                }
                let _ = (s.distance_m(), s.azimuth_deg(), s.inclination_deg(), s.roll_deg(), s.suspect());
                shots.push(s.raw);
            }
            BricEvent::LostShots { first, last } => {
                assert!(first <= last, "empty lost range {first}..={last}");
                if let Some(prev) = *last_index {
                    assert!(first > prev, "lost range {first}..={last} after index {prev}");
                }
            }
            BricEvent::IndexReset { previous, now } => {
                reset = true;
                assert!(now < previous, "index reset forward {previous} -> {now}");
                if let Some(prev) = *last_index {
                    assert_eq!(previous, prev);
                }
            }
            other => {
                let _ = format!("{other:?}");
            }
        }
    }
    assert!(shots.len() <= 1, "one call finished {} shots", shots.len());
    if let Some(raw) = shots.pop() {
        assert_eq!(Some(raw), finished, "shot raw bytes are not the records that made it");
    }
}
