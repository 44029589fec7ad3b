//! BRIC4 / BRIC5 (Bluetooth protocol rev F, 2021): not DistoX packets.
//!
//! A measurement is indicated on three characteristics in order: primary
//! (time, distance, azimuth, inclination), metadata (index, dip, roll,
//! temperature, samples, type) and errors (two code/value/value triples).
//! Indications are confirmed by the BLE stack, which is the only ack; the
//! device resends the three after 2 s when one fails. [`BricDecoder`]
//! joins the three records into one [`Shot`], drops a resent measurement
//! (an index already stored, with a time no later than the newest stored
//! one), reports gaps in the index of regular shots as lost shots and asks
//! for them back: [`BricEvent::Rewind`] names the time to write to the
//! Last Time characteristic ([`encode_last_time`]), which moves the BRIC's
//! sync point back so it sends everything after it again \[BR\]. Shots that
//! fill a gap are handed on once. Commands are ASCII strings written to the
//! control characteristic. The decoder does no I/O: writing Last Time is the
//! caller's.

use std::collections::VecDeque;

use crate::model::DeviceModel;
use crate::shot::{Reading, Shot};

/// Measurement sync service.
pub const MEASUREMENT_SERVICE: &str = "000058d0-0000-1000-8000-00805f9b34fb";
/// Primary measurement characteristic (indicate).
pub const PRIMARY: &str = "000058d1-0000-1000-8000-00805f9b34fb";
/// Metadata characteristic (indicate).
pub const METADATA: &str = "000058d2-0000-1000-8000-00805f9b34fb";
/// Errors characteristic (indicate).
pub const ERRORS: &str = "000058d3-0000-1000-8000-00805f9b34fb";
/// Last-time characteristic (read/write): the sync point.
pub const LAST_TIME: &str = "000058d4-0000-1000-8000-00805f9b34fb";
/// Device control service.
pub const CONTROL_SERVICE: &str = "000058e0-0000-1000-8000-00805f9b34fb";
/// Device control characteristic (write ASCII commands).
pub const CONTROL: &str = "000058e1-0000-1000-8000-00805f9b34fb";

/// Metadata measurement type of a scan shot (UNCERTAIN: from TopoDroid's
/// reading of the BRIC; rev F does not define the types).
pub const TYPE_SCAN: u8 = 1;

/// The time stamp of a BRIC measurement. Ordered by time (the fields are
/// in order of significance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BricTime {
    /// Year, e.g. 2026.
    pub year: u16,
    /// Month 1–12.
    pub month: u8,
    /// Day of month.
    pub day: u8,
    /// Hours.
    pub hour: u8,
    /// Minutes.
    pub minute: u8,
    /// Seconds.
    pub second: u8,
    /// Hundredths of a second.
    pub centisecond: u8,
}

/// The metadata record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BricMetadata {
    /// Reference index, as on the BRIC's display.
    pub index: u32,
    /// Magnetic dip in degrees.
    pub dip_deg: f32,
    /// Roll in degrees.
    pub roll_deg: f32,
    /// Temperature in °C.
    pub temperature_c: f32,
    /// Samples averaged.
    pub samples: u16,
    /// Measurement type (1 = scan, UNCERTAIN).
    pub kind: u8,
}

/// The errors record: two (code, data 1, data 2) triples; code 0 = none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BricErrors {
    /// The two triples.
    pub errors: [(u8, f32, f32); 2],
}

/// A BRIC shot: the primary record and what followed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BricShot {
    /// When it was measured (device clock).
    pub time: BricTime,
    /// Distance in metres.
    pub distance_m: f32,
    /// Azimuth in degrees.
    pub azimuth_deg: f32,
    /// Inclination in degrees.
    pub inclination_deg: f32,
    /// The metadata, when it came.
    pub metadata: Option<BricMetadata>,
    /// The errors, when they came.
    pub errors: Option<BricErrors>,
}

/// Which characteristic an indication came on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BricRecord {
    /// 0x58D1.
    Primary,
    /// 0x58D2.
    Metadata,
    /// 0x58D3.
    Errors,
}

impl BricRecord {
    /// The byte that names the characteristic when indications travel as
    /// messages (the BLE transport's and the simulator's framing, not the
    /// BRIC's): 1 primary, 2 metadata, 3 errors, before the record.
    pub const fn tag(self) -> u8 {
        match self {
            BricRecord::Primary => 1,
            BricRecord::Metadata => 2,
            BricRecord::Errors => 3,
        }
    }

    /// The record a message's first byte names ([`BricRecord::tag`]).
    pub const fn from_tag(tag: u8) -> Option<BricRecord> {
        match tag {
            1 => Some(BricRecord::Primary),
            2 => Some(BricRecord::Metadata),
            3 => Some(BricRecord::Errors),
            _ => None,
        }
    }
}

impl BricTime {
    /// One hundredth of a second earlier, across seconds, days, months
    /// and years (Gregorian leap years). Written to Last Time it makes the
    /// BRIC send this measurement again, since it sends those *after* the
    /// time written \[BR\]. `None` for a time before 1 January of year 0 or
    /// with a month outside 1–12.
    pub fn just_before(self) -> Option<BricTime> {
        let mut t = self;
        if t.centisecond > 0 {
            t.centisecond -= 1;
            return Some(t);
        }
        t.centisecond = 99;
        if t.second > 0 {
            t.second -= 1;
            return Some(t);
        }
        t.second = 59;
        if t.minute > 0 {
            t.minute -= 1;
            return Some(t);
        }
        t.minute = 59;
        if t.hour > 0 {
            t.hour -= 1;
            return Some(t);
        }
        t.hour = 23;
        if !(1..=12).contains(&t.month) {
            return None;
        }
        if t.day > 1 {
            t.day -= 1;
            return Some(t);
        }
        if t.month > 1 {
            t.month -= 1;
        } else {
            t.year = t.year.checked_sub(1)?;
            t.month = 12;
        }
        t.day = days_in_month(t.year, t.month);
        Some(t)
    }
}

fn days_in_month(year: u16, month: u8) -> u8 {
    match month {
        2 if (year.is_multiple_of(4) && !year.is_multiple_of(100)) || year.is_multiple_of(400) => {
            29
        }
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// Why a BRIC record does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BricError {
    /// Too short for its record.
    #[error("BRIC {record:?} record has {got} bytes, expected at least {expected}")]
    Length {
        /// The record.
        record: BricRecord,
        /// Its length.
        got: usize,
        /// The minimum.
        expected: usize,
    },
    /// A Last Time value shorter than its 8-byte time stamp.
    #[error("BRIC Last Time value has {got} bytes, expected at least 8")]
    LastTimeLength {
        /// Its length.
        got: usize,
    },
    /// Metadata or errors arrived with no primary record before them.
    #[error("BRIC {0:?} record with no primary record before it")]
    Orphan(BricRecord),
}

fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

fn need(record: BricRecord, b: &[u8], n: usize) -> Result<(), BricError> {
    if b.len() < n {
        Err(BricError::Length {
            record,
            got: b.len(),
            expected: n,
        })
    } else {
        Ok(())
    }
}

/// Reads a primary record (20 bytes).
pub fn decode_primary(b: &[u8]) -> Result<(BricTime, f32, f32, f32), BricError> {
    need(BricRecord::Primary, b, 20)?;
    Ok((
        BricTime {
            year: u16::from_le_bytes([b[0], b[1]]),
            month: b[2],
            day: b[3],
            hour: b[4],
            minute: b[5],
            second: b[6],
            centisecond: b[7],
        },
        f32_at(b, 8),
        f32_at(b, 12),
        f32_at(b, 16),
    ))
}

/// Reads a metadata record (19 bytes).
pub fn decode_metadata(b: &[u8]) -> Result<BricMetadata, BricError> {
    need(BricRecord::Metadata, b, 19)?;
    Ok(BricMetadata {
        index: u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        dip_deg: f32_at(b, 4),
        roll_deg: f32_at(b, 8),
        temperature_c: f32_at(b, 12),
        samples: u16::from_le_bytes([b[16], b[17]]),
        kind: b[18],
    })
}

/// Reads an errors record (18 bytes).
pub fn decode_errors(b: &[u8]) -> Result<BricErrors, BricError> {
    need(BricRecord::Errors, b, 18)?;
    Ok(BricErrors {
        errors: [
            (b[0], f32_at(b, 1), f32_at(b, 5)),
            (b[9], f32_at(b, 10), f32_at(b, 14)),
        ],
    })
}

/// Writes a primary record.
pub fn encode_primary(
    t: BricTime,
    distance_m: f32,
    azimuth_deg: f32,
    inclination_deg: f32,
) -> Vec<u8> {
    let mut v = t.year.to_le_bytes().to_vec();
    v.extend([t.month, t.day, t.hour, t.minute, t.second, t.centisecond]);
    for f in [distance_m, azimuth_deg, inclination_deg] {
        v.extend(f.to_le_bytes());
    }
    v
}

/// The 20 bytes to write to [`LAST_TIME`]: the time stamp as in the
/// primary record, the rest unused (zero) \[BR\].
pub fn encode_last_time(t: BricTime) -> Vec<u8> {
    let mut v = encode_primary(t, 0.0, 0.0, 0.0);
    v[8..].fill(0);
    v
}

/// Reads a Last Time value (at least its first 8 bytes).
pub fn decode_last_time(b: &[u8]) -> Result<BricTime, BricError> {
    let mut p = b
        .get(..8)
        .map(<[u8]>::to_vec)
        .ok_or(BricError::LastTimeLength { got: b.len() })?;
    p.resize(20, 0);
    Ok(decode_primary(&p)?.0)
}

/// Writes a metadata record.
pub fn encode_metadata(m: &BricMetadata) -> Vec<u8> {
    let mut v = m.index.to_le_bytes().to_vec();
    for f in [m.dip_deg, m.roll_deg, m.temperature_c] {
        v.extend(f.to_le_bytes());
    }
    v.extend(m.samples.to_le_bytes());
    v.push(m.kind);
    v
}

/// Writes an errors record.
pub fn encode_errors(e: &BricErrors) -> Vec<u8> {
    let mut v = Vec::with_capacity(18);
    for (code, a, b) in e.errors {
        v.push(code);
        v.extend(a.to_le_bytes());
        v.extend(b.to_le_bytes());
    }
    v
}

/// The BRIC's ASCII commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BricCommand {
    /// Continuous readings streamed at about 1 Hz; any other command ends it.
    Scan,
    /// Laser on, or a shot if it is on.
    Shot,
    /// Toggle the laser.
    Laser,
    /// Switch off (cannot be switched on over BLE).
    PowerOff,
    /// Clear the memory; the index restarts at 1.
    ClearMemory,
}

impl BricCommand {
    /// The bytes to write to [`CONTROL`].
    pub fn as_bytes(self) -> &'static [u8] {
        match self {
            BricCommand::Scan => b"scan",
            BricCommand::Shot => b"shot",
            BricCommand::Laser => b"laser",
            BricCommand::PowerOff => b"power off",
            BricCommand::ClearMemory => b"clear memory",
        }
    }
}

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

    /// The newest shot's time the decoder knows (given at the start, or
    /// handed on since).
    pub fn last_time(&self) -> Option<BricTime> {
        self.last_time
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
        let Some(time) = raw
            .get(..20)
            .and_then(|p| decode_primary(p).ok())
            .map(|p| p.0)
        else {
            return;
        };
        if let Some(m) = raw.get(20..39).and_then(|m| decode_metadata(m).ok()) {
            self.missing.push((m.index, m.index));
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
    fn just_before_steps_back_across_seconds_days_months_and_leap_years() {
        let t = |year, month, day, hour, minute, second, centisecond| BricTime {
            year,
            month,
            day,
            hour,
            minute,
            second,
            centisecond,
        };
        for (from, to) in [
            (t(2026, 12, 15, 10, 0, 5, 40), t(2026, 12, 15, 10, 0, 5, 39)),
            (t(2026, 12, 15, 10, 0, 5, 0), t(2026, 12, 15, 10, 0, 4, 99)),
            (t(2026, 12, 15, 0, 0, 0, 0), t(2026, 12, 14, 23, 59, 59, 99)),
            (t(2026, 3, 1, 0, 0, 0, 0), t(2026, 2, 28, 23, 59, 59, 99)),
            (t(2024, 3, 1, 0, 0, 0, 0), t(2024, 2, 29, 23, 59, 59, 99)),
            (t(1900, 3, 1, 0, 0, 0, 0), t(1900, 2, 28, 23, 59, 59, 99)),
            (t(2000, 3, 1, 0, 0, 0, 0), t(2000, 2, 29, 23, 59, 59, 99)),
            (t(2026, 5, 1, 0, 0, 0, 0), t(2026, 4, 30, 23, 59, 59, 99)),
            (t(2027, 1, 1, 0, 0, 0, 0), t(2026, 12, 31, 23, 59, 59, 99)),
        ] {
            assert_eq!(from.just_before(), Some(to), "{from:?}");
            assert!(to < from);
        }
        assert_eq!(t(0, 1, 1, 0, 0, 0, 0).just_before(), None);
        assert_eq!(t(2026, 13, 1, 0, 0, 0, 0).just_before(), None);
    }

    #[test]
    fn record_tags_read_back() {
        for r in [
            BricRecord::Primary,
            BricRecord::Metadata,
            BricRecord::Errors,
        ] {
            assert_eq!(BricRecord::from_tag(r.tag()), Some(r));
        }
        assert_eq!(BricRecord::from_tag(0), None);
        assert_eq!(BricRecord::from_tag(4), None);
    }

    #[test]
    fn last_time_reads_back() {
        let b = encode_last_time(at(7));
        assert_eq!(b.len(), 20);
        assert_eq!(decode_last_time(&b), Ok(at(7)));
        assert!(decode_last_time(&b[..5]).is_err());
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
