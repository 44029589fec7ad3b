//! The BRIC4's records and Last Time value as the device writes and reads
//! them, from the BRIC4 Bluetooth Protocol rev F \[BR\] (offsets 0-based;
//! \[BR\] counts bytes from 1), not from the logger's BRIC codec.
//!
//! Records travel over the simulator's stream as one message each, tagged
//! with the characteristic they were indicated on: [`TAG_PRIMARY`] 1,
//! [`TAG_METADATA`] 2, [`TAG_ERRORS`] 3. The tags are Hedgehog's own
//! framing \[HH\] (the app's BLE transport puts the same bytes before real
//! indications); the BRIC itself sends bare records.

/// Tag of a Primary (0x58D1) record message \[HH\].
pub const TAG_PRIMARY: u8 = 1;
/// Tag of a Metadata (0x58D2) record message \[HH\].
pub const TAG_METADATA: u8 = 2;
/// Tag of an Errors (0x58D3) record message \[HH\].
pub const TAG_ERRORS: u8 = 3;

/// Measurement type of a scan reading in the metadata record: \[BR\] leaves
/// the values to a section rev F does not have; \[TD\] `dev/bric/BricProto`
/// reads 1 as scan (D13, UNCERTAIN).
pub const TYPE_SCAN: u8 = 1;

/// A BRIC time stamp: year (u16), month, day, hour, minute, second,
/// centisecond \[BR\] Primary bytes 1–8. Ordered by time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Stamp {
    /// Year, e.g. 2026.
    pub year: u16,
    /// Month 1–12 (the base is UNCERTAIN: bric4-bric5.md).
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

impl Stamp {
    /// The eight bytes of the stamp.
    pub fn to_bytes(self) -> [u8; 8] {
        let [y0, y1] = self.year.to_le_bytes();
        [
            y0,
            y1,
            self.month,
            self.day,
            self.hour,
            self.minute,
            self.second,
            self.centisecond,
        ]
    }

    /// Reads the first eight bytes of a Last Time write \[BR\] ("the same
    /// timestamp format as the primary measurement"). `None` when shorter.
    pub fn from_last_time(value: &[u8]) -> Option<Stamp> {
        let b = value.get(..8)?;
        Some(Stamp {
            year: u16::from_le_bytes([b[0], b[1]]),
            month: b[2],
            day: b[3],
            hour: b[4],
            minute: b[5],
            second: b[6],
            centisecond: b[7],
        })
    }
}

/// The Primary record, 20 bytes \[BR\]: the stamp, then distance (m),
/// azimuth (0–360°) and inclination (±90°) as little-endian float32.
pub fn primary(t: Stamp, distance_m: f32, azimuth_deg: f32, inclination_deg: f32) -> Vec<u8> {
    let mut v = t.to_bytes().to_vec();
    for f in [distance_m, azimuth_deg, inclination_deg] {
        v.extend(f.to_le_bytes());
    }
    v
}

/// The Metadata record, 19 bytes \[BR\]: reference index (u32), dip, roll,
/// temperature (float32), samples averaged (u16), measurement type (u8).
pub fn metadata(
    index: u32,
    dip: f32,
    roll: f32,
    temperature: f32,
    samples: u16,
    kind: u8,
) -> Vec<u8> {
    let mut v = index.to_le_bytes().to_vec();
    for f in [dip, roll, temperature] {
        v.extend(f.to_le_bytes());
    }
    v.extend(samples.to_le_bytes());
    v.push(kind);
    v
}

/// The Errors record, 18 bytes \[BR\]: two (code u8, data float32, data
/// float32) triples; code 0 is "no error".
pub fn errors(errors: [(u8, f32, f32); 2]) -> Vec<u8> {
    let mut v = Vec::with_capacity(18);
    for (code, a, b) in errors {
        v.push(code);
        v.extend(a.to_le_bytes());
        v.extend(b.to_le_bytes());
    }
    v
}

/// The reference index of a Metadata record (its first four bytes).
pub fn metadata_index(record: &[u8]) -> Option<u32> {
    Some(u32::from_le_bytes(record.get(..4)?.try_into().ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamp() -> Stamp {
        Stamp {
            year: 2026,
            month: 12,
            day: 13,
            hour: 0,
            minute: 0,
            second: 4,
            centisecond: 0,
        }
    }

    #[test]
    fn records_as_drawn() {
        // 2026 = 0x07EA; 1.5 m = 0x3FC00000; 90° = 0x42B40000; 0° = 0.
        assert_eq!(
            primary(stamp(), 1.5, 90.0, 0.0),
            [
                0xEA, 0x07, 12, 13, 0, 0, 4, 0, 0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0xB4, 0x42, 0,
                0, 0, 0
            ]
        );
        let m = metadata(7, 0.0, 0.0, 0.0, 8, TYPE_SCAN);
        assert_eq!(m.len(), 19);
        assert_eq!(m[..4], [7, 0, 0, 0]);
        assert_eq!(m[16..], [8, 0, 1]);
        assert_eq!(metadata_index(&m), Some(7));
        assert_eq!(errors([(0, 0.0, 0.0); 2]), [0; 18]);
    }

    #[test]
    fn last_time_reads_its_first_eight_bytes() {
        let mut v = stamp().to_bytes().to_vec();
        v.extend([0; 12]);
        assert_eq!(Stamp::from_last_time(&v), Some(stamp()));
        assert_eq!(Stamp::from_last_time(&v[..7]), None);
    }
}
