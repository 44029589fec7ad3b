//! BRIC4 / BRIC5 (Bluetooth protocol rev F, 2021): not DistoX packets.
//!
//! A measurement is indicated on three characteristics in order: primary
//! (time, distance, azimuth, inclination), metadata (index, dip, roll,
//! temperature, samples, type) and errors (two code/value/value triples).
//! Indications are confirmed by the BLE stack, which is the only ack; the
//! device resends the three after 2 s when one fails. [`BricDecoder`]
//! joins the three records into one [`Shot`](crate::Shot), drops a resent measurement
//! (an index already stored, with a time no later than the newest stored
//! one), reports gaps in the index of regular shots as lost shots and asks
//! for them back: [`BricEvent::Rewind`] names the time to write to the
//! Last Time characteristic ([`encode_last_time`]), which moves the BRIC's
//! sync point back so it sends everything after it again \[BR\]. Shots that
//! fill a gap are handed on once. Commands are ASCII strings written to the
//! control characteristic. The decoder does no I/O: writing Last Time is the
//! caller's.

//!
//! Its parts: this module holds the records, their codecs, the time stamp
//! and the commands; `decoder` joins the records of a stream into shots.

mod decoder;

pub use decoder::{BricDecoder, BricEvent};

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

/// The time and, when its metadata came, the index of a shot from its
/// records as the decoder hands them on and the log keeps them (primary,
/// then metadata, then errors); `None` when the primary record does not
/// decode.
pub fn time_and_index(raw: &[u8]) -> Option<(BricTime, Option<u32>)> {
    let time = decode_primary(raw.get(..20)?).ok()?.0;
    let index = raw
        .get(20..39)
        .and_then(|m| decode_metadata(m).ok())
        .map(|m| m.index);
    Some((time, index))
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
}
