//! Joins a BRIC's indications into shots: three records per measurement
//! (primary, metadata, errors), resent measurements dropped, gaps in the
//! index of regular shots reported and asked back through Last Time, and
//! where a new connection must resume. No I/O: writing Last Time is the
//! caller's.

use std::collections::VecDeque;

use super::*;
use crate::model::DeviceModel;
use crate::shot::{Reading, Shot};

/// What the decoder reports.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum BricEvent {
    /// A whole shot.
    Shot(Shot),
    /// The index jumped: shots `first..=last` never arrived.
    LostShots {
        /// First missing index.
        first: u32,
        /// Last missing index.
        last: u32,
    },
    /// Write this time to the Last Time characteristic: the BRIC then sends
    /// again every measurement after it, which brings back the lost shots
    /// just reported (the ones already stored are dropped as resends).
    Rewind(BricTime),
    /// The index went back (after "clear memory" it restarts at 1).
    IndexReset {
        /// The index before.
        previous: u32,
        /// The index now.
        now: u32,
    },
}

#[derive(Debug)]
struct Open {
    raw: Vec<u8>,
    shot: BricShot,
}

/// Joins BRIC indications into shots.
#[derive(Debug, Default)]
pub struct BricDecoder {
    open: Option<Open>,
    last_index: Option<u32>,
    last_time: Option<BricTime>,
    /// Index ranges reported lost and asked back, not yet filled.
    missing: Vec<(u32, u32)>,
    /// The earliest time asked back from while shots are missing: where a
    /// new connection must resume for them to come.
    asked_from: Option<BricTime>,
    events: VecDeque<BricEvent>,
    duplicates: u64,
}

impl BricDecoder {
    /// A decoder; `last_index` is the last index already stored, if any.
    pub fn new(last_index: Option<u32>) -> Self {
        BricDecoder {
            last_index,
            ..Default::default()
        }
    }

    /// A decoder that knows the newest stored shot's index and time (from
    /// its raw records): resends of it and of older shots are dropped.
    pub fn with_last(last_index: Option<u32>, last_time: Option<BricTime>) -> Self {
        BricDecoder {
            last_index,
            last_time,
            ..Default::default()
        }
    }

    /// Where the BRIC should resume on a new connection (the time to write
    /// to Last Time): just after the newest shot known, or, while shots
    /// asked back have not come, from where they were asked.
    pub fn resume_after(&self) -> Option<BricTime> {
        match self.asked_from {
            Some(t) if !self.missing.is_empty() => Some(self.last_time.map_or(t, |l| l.min(t))),
            _ => self.last_time,
        }
    }

    /// Takes over what `old` still waits for (the shots asked back and
    /// where from), for a decoder made anew from the log at a new
    /// connection.
    pub fn carry_missing(&mut self, old: &BricDecoder) {
        for &r in &old.missing {
            if !self.missing.contains(&r) {
                self.missing.push(r);
            }
        }
        self.asked_from = match (self.asked_from, old.asked_from) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
    }

    fn ask_from(&mut self, t: BricTime) {
        self.asked_from = Some(self.asked_from.map_or(t, |a| a.min(t)));
        self.events.push_back(BricEvent::Rewind(t));
    }

    /// Index ranges reported lost that have not come back yet.
    pub fn missing(&self) -> &[(u32, u32)] {
        &self.missing
    }

    fn take_missing(&mut self, index: u32) -> bool {
        let Some(i) = self
            .missing
            .iter()
            .position(|&(a, b)| (a..=b).contains(&index))
        else {
            return false;
        };
        let (a, b) = self.missing.remove(i);
        if a < index {
            self.missing.push((a, index - 1));
        }
        if index < b {
            self.missing.push((index + 1, b));
        }
        true
    }

    /// Resent measurements recognised and dropped.
    pub fn duplicates(&self) -> u64 {
        self.duplicates
    }

    /// Whether a primary record waits for its metadata and errors.
    pub fn holds_partial(&self) -> bool {
        self.open.is_some()
    }

    /// A shot handed on could not be stored: it is asked for again. Its
    /// index (from `raw`, the shot's records as handed on) counts as lost,
    /// so its resend is handed on once more, and a [`BricEvent::Rewind`] to
    /// just before its time follows; the shots after it that were stored
    /// come again and are dropped as resends.
    pub fn ask_again(&mut self, raw: &[u8]) {
        let Some((time, index)) = time_and_index(raw) else {
            return;
        };
        if let Some(i) = index {
            self.missing.push((i, i));
        }
        if let Some(before) = time.just_before() {
            self.ask_from(before);
        }
    }

    /// One indication.
    pub fn handle(&mut self, record: BricRecord, bytes: &[u8]) -> Result<(), BricError> {
        match record {
            BricRecord::Primary => {
                let (time, d, a, i) = decode_primary(bytes)?;
                self.flush();
                self.open = Some(Open {
                    raw: bytes.to_vec(),
                    shot: BricShot {
                        time,
                        distance_m: d,
                        azimuth_deg: a,
                        inclination_deg: i,
                        metadata: None,
                        errors: None,
                    },
                });
            }
            BricRecord::Metadata => {
                let m = decode_metadata(bytes)?;
                let open = self.open.as_mut().ok_or(BricError::Orphan(record))?;
                open.raw.extend_from_slice(bytes);
                open.shot.metadata = Some(m);
            }
            BricRecord::Errors => {
                let e = decode_errors(bytes)?;
                let open = self.open.as_mut().ok_or(BricError::Orphan(record))?;
                open.raw.extend_from_slice(bytes);
                open.shot.errors = Some(e);
                self.flush();
            }
        }
        Ok(())
    }

    /// Finishes the shot in hand (call when the link goes quiet, for a
    /// device whose metadata or errors are not subscribed).
    pub fn flush(&mut self) {
        let Some(open) = self.open.take() else { return };
        let time = open.shot.time;
        if let Some(m) = open.shot.metadata {
            // Not later than the newest stored shot: the BRIC is sending old
            // measurements again (its 2 s resend, or after a Last Time
            // write). Keep only those that fill a reported gap.
            let resend = self.last_time.is_some_and(|t| time <= t);
            let fills_gap = resend && self.take_missing(m.index);
            if self.missing.is_empty() {
                self.asked_from = None;
            }
            match self.last_index {
                _ if fills_gap => {}
                Some(last) if m.index == last || (resend && m.index < last) => {
                    self.duplicates += 1;
                    return;
                }
                // TopoDroid checks gaps only for regular shots: a scan's
                // readings are not known to take part in the index sequence
                // (firmware-notes/bric4-bric5.md).
                Some(last)
                    if m.kind != TYPE_SCAN
                        && last.checked_add(1).is_some_and(|next| m.index > next) =>
                {
                    let (first, lost) = (last + 1, m.index - 1);
                    self.events
                        .push_back(BricEvent::LostShots { first, last: lost });
                    self.missing.push((first, lost));
                    if let Some(t) = self.last_time {
                        self.ask_from(t);
                    }
                    self.last_index = Some(m.index);
                    self.last_time = Some(time);
                }
                Some(last) if m.index < last => {
                    self.events.push_back(BricEvent::IndexReset {
                        previous: last,
                        now: m.index,
                    });
                    self.missing.clear();
                    self.asked_from = None;
                    self.last_index = Some(m.index);
                    self.last_time = Some(time);
                }
                _ => {
                    self.last_index = Some(m.index);
                    self.last_time = Some(self.last_time.map_or(time, |t| t.max(time)));
                }
            }
        }
        self.events.push_back(BricEvent::Shot(Shot {
            model: DeviceModel::Bric,
            raw: open.raw,
            reading: Reading::Bric(open.shot),
        }));
    }

    /// The next event.
    pub fn poll_event(&mut self) -> Option<BricEvent> {
        self.events.pop_front()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(second: u8) -> BricTime {
        BricTime {
            year: 2026,
            month: 12,
            day: 13,
            hour: 1,
            minute: 2,
            second,
            centisecond: 4,
        }
    }

    fn send(d: &mut BricDecoder, index: u32, dist: f32) {
        send_at(d, index, dist, at(index.min(59) as u8));
    }

    fn send_at(d: &mut BricDecoder, index: u32, dist: f32, t: BricTime) {
        d.handle(BricRecord::Primary, &encode_primary(t, dist, 10.0, -5.0))
            .unwrap();
        let m = BricMetadata {
            index,
            dip_deg: 60.0,
            roll_deg: 1.0,
            temperature_c: 9.5,
            samples: 8,
            kind: 0,
        };
        d.handle(BricRecord::Metadata, &encode_metadata(&m))
            .unwrap();
        let e = BricErrors {
            errors: [(0, 0.0, 0.0), (0, 0.0, 0.0)],
        };
        d.handle(BricRecord::Errors, &encode_errors(&e)).unwrap();
    }

    #[test]
    fn three_records_make_one_shot_and_gaps_are_lost_shots() {
        let mut d = BricDecoder::new(None);
        send(&mut d, 1, 2.5);
        let Some(BricEvent::Shot(s)) = d.poll_event() else {
            panic!()
        };
        assert_eq!(s.distance_m(), 2.5);
        assert_eq!(s.raw.len(), 20 + 19 + 18);
        send(&mut d, 1, 2.5);
        assert_eq!(d.poll_event(), None, "a resend is dropped");
        assert_eq!(d.duplicates(), 1);
        send(&mut d, 4, 3.0);
        assert_eq!(
            d.poll_event(),
            Some(BricEvent::LostShots { first: 2, last: 3 })
        );
        assert_eq!(d.poll_event(), Some(BricEvent::Rewind(at(1))));
        assert!(matches!(d.poll_event(), Some(BricEvent::Shot(_))));
        // After "clear memory" the index restarts, at a later time.
        send_at(&mut d, 1, 1.0, at(50));
        assert_eq!(
            d.poll_event(),
            Some(BricEvent::IndexReset {
                previous: 4,
                now: 1
            })
        );
    }

    #[test]
    fn index_after_u32_max_is_a_reset_not_an_overflow() {
        // Found by the bric_decoder fuzz target: last index u32::MAX, then
        // any other index, overflowed `last + 1`.
        let mut d = BricDecoder::new(Some(u32::MAX));
        send(&mut d, 0, 1.0);
        assert_eq!(
            d.poll_event(),
            Some(BricEvent::IndexReset {
                previous: u32::MAX,
                now: 0
            })
        );
        let mut d = BricDecoder::new(None);
        send_at(&mut d, u32::MAX, 1.0, at(1));
        send_at(&mut d, 5, 1.0, at(2));
        assert!(matches!(d.poll_event(), Some(BricEvent::Shot(_))));
        assert_eq!(
            d.poll_event(),
            Some(BricEvent::IndexReset {
                previous: u32::MAX,
                now: 5
            })
        );
    }

    #[test]
    fn a_rewind_brings_the_lost_shots_back_once() {
        let mut d = BricDecoder::with_last(Some(3), Some(at(3)));
        send(&mut d, 3, 1.0);
        assert_eq!(d.poll_event(), None, "the stored shot, resent, is dropped");
        send(&mut d, 7, 1.0);
        assert_eq!(
            d.poll_event(),
            Some(BricEvent::LostShots { first: 4, last: 6 })
        );
        assert_eq!(d.poll_event(), Some(BricEvent::Rewind(at(3))));
        assert!(matches!(d.poll_event(), Some(BricEvent::Shot(_))));
        // The BRIC resends everything after 01:02:03: 4..=7.
        for i in 4..=7 {
            send(&mut d, i, 1.0);
        }
        let got: Vec<_> = std::iter::from_fn(|| d.poll_event()).collect();
        assert_eq!(got.len(), 3, "4, 5 and 6 once each, 7 dropped: {got:?}");
        assert!(d.missing().is_empty());
        send(&mut d, 8, 1.0);
        assert!(matches!(d.poll_event(), Some(BricEvent::Shot(_))));
    }

    #[test]
    fn scan_readings_raise_no_gap() {
        let mut d = BricDecoder::new(Some(1));
        let t = at(9);
        d.handle(BricRecord::Primary, &encode_primary(t, 1.0, 1.0, 1.0))
            .unwrap();
        let m = BricMetadata {
            index: 9,
            dip_deg: 0.0,
            roll_deg: 0.0,
            temperature_c: 0.0,
            samples: 1,
            kind: TYPE_SCAN,
        };
        d.handle(BricRecord::Metadata, &encode_metadata(&m))
            .unwrap();
        d.flush();
        assert!(matches!(d.poll_event(), Some(BricEvent::Shot(_))));
        assert_eq!(d.poll_event(), None);
    }

    #[test]
    fn orphan_metadata_is_an_error() {
        let mut d = BricDecoder::new(None);
        assert_eq!(
            d.handle(BricRecord::Metadata, &[0; 19]),
            Err(BricError::Orphan(BricRecord::Metadata))
        );
        assert!(matches!(
            d.handle(BricRecord::Primary, &[0; 5]),
            Err(BricError::Length { got: 5, .. })
        ));
    }
}
