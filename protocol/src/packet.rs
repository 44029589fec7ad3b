//! The classic 8-byte DistoX packets (A3 and X310), device to host.
//!
//! Each packet type has `decode` (from exactly 8 bytes) and `encode` (back to
//! the same 8 bytes). Values stay as the integers the device sent; the
//! conversions to metres and degrees live on the types and take the
//! [`DeviceModel`], because the A3 and the X310 read the same bits
//! differently. Nothing here keeps state: sequencing, acks and dedupe are the
//! link's job ([`crate::link`]).
//!
//! Byte 0 of every packet holds the sequence bit (bit 7) and the type
//! (bits 0–5). For a measurement, bit 6 is bit 16 of the distance; for a
//! vector it is the *reverse* (backsight) flag; for calibration packets and
//! replies it is part of the type and must be clear.

use crate::model::{self, DeviceModel};

/// Length of every classic packet.
pub const PACKET_LEN: usize = 8;

/// Type codes (byte 0, bits 0–5; bits 0–6 for calibration and replies).
pub mod kind {
    /// Measurement data (distance, azimuth, inclination, roll high byte).
    pub const MEASUREMENT: u8 = 0x01;
    /// Calibration data, acceleration sensor (G).
    pub const CALIBRATION_G: u8 = 0x02;
    /// Calibration data, magnetic sensor (M).
    pub const CALIBRATION_M: u8 = 0x03;
    /// X310 vector data (|G|, |M|, dip, roll low byte, reverse bit).
    pub const VECTOR: u8 = 0x04;
    /// Reply to a memory read or write command.
    pub const MEMORY_REPLY: u8 = 0x38;
}

/// Why 8 bytes are not a valid packet.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// Fewer (or more) bytes than a packet holds.
    #[error("packet has {got} bytes, expected {expected}")]
    Length {
        /// Bytes given.
        got: usize,
        /// Bytes a packet has.
        expected: usize,
    },
    /// Byte 0 names no packet type this decoder knows.
    #[error("unknown packet type 0x{type_byte:02x} in byte 0")]
    UnknownType {
        /// Byte 0 as found.
        type_byte: u8,
    },
    /// The packet type is known but not the one this decoder reads.
    #[error("byte 0 is 0x{type_byte:02x}, not a {expected} packet")]
    WrongType {
        /// Byte 0 as found.
        type_byte: u8,
        /// The packet type this decoder reads.
        expected: &'static str,
    },
    /// A byte that the documents say is always zero is not.
    #[error("byte {index} of a {packet} packet must be 0, found 0x{value:02x}")]
    NonZeroPadding {
        /// The packet type.
        packet: &'static str,
        /// Which byte (0 to 7).
        index: usize,
        /// What it holds.
        value: u8,
    },
}

fn check_len(bytes: &[u8]) -> Result<&[u8; 8], DecodeError> {
    bytes.try_into().map_err(|_| DecodeError::Length {
        got: bytes.len(),
        expected: PACKET_LEN,
    })
}

fn le16(b: &[u8; 8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

const SEQ: u8 = 0x80;
const BIT6: u8 = 0x40;

/// A measurement packet (type 0x01): one shot's distance and angles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Measurement {
    /// The sequence bit (byte 0, bit 7).
    pub seq: bool,
    /// 17-bit distance as sent (bit 16 from byte 0, bit 6).
    pub distance_raw: u32,
    /// Azimuth ("declination" in Heeb's documents), full circle = 2¹⁶.
    pub azimuth_raw: u16,
    /// Inclination, signed: 0x4000 = straight up.
    pub inclination_raw: i16,
    /// Roll: the whole roll on an A3, the high byte on an X310.
    pub roll_raw: u8,
}

impl Measurement {
    /// Reads a measurement packet.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let b = check_len(bytes)?;
        if b[0] & 0x3F != kind::MEASUREMENT {
            return Err(DecodeError::WrongType {
                type_byte: b[0],
                expected: "measurement",
            });
        }
        Ok(Measurement {
            seq: b[0] & SEQ != 0,
            distance_raw: le16(b, 1) as u32 | ((b[0] & BIT6) as u32) << 10,
            azimuth_raw: le16(b, 3),
            inclination_raw: le16(b, 5) as i16,
            roll_raw: b[7],
        })
    }

    /// Writes the packet back; `decode(encode(m)) == m` for a distance below
    /// 2¹⁷ (higher bits cannot be sent and are dropped).
    pub fn encode(&self) -> [u8; 8] {
        let d = self.distance_raw;
        let b0 = kind::MEASUREMENT
            | if self.seq { SEQ } else { 0 }
            | if d & 0x1_0000 != 0 { BIT6 } else { 0 };
        let [a0, a1] = self.azimuth_raw.to_le_bytes();
        let [i0, i1] = self.inclination_raw.to_le_bytes();
        [b0, d as u8, (d >> 8) as u8, a0, a1, i0, i1, self.roll_raw]
    }

    /// Distance in metres on `model` (see [`DeviceModel::distance_m`]).
    pub fn distance_m(&self, model: DeviceModel) -> f64 {
        model.distance_m(self.distance_raw)
    }
    /// Azimuth in degrees, 0 ≤ a < 360, as read (no declination applied).
    pub fn azimuth_deg(&self) -> f64 {
        model::angle_deg(self.azimuth_raw)
    }
    /// Inclination in degrees; outside ±90° when the packet is suspect.
    pub fn inclination_deg(&self) -> f64 {
        model::signed_angle_deg(self.inclination_raw)
    }
    /// Whether the inclination lies outside ±90° (raw strictly between
    /// 0x4000 and 0xC000). Such packets are kept and flagged, never dropped.
    pub fn inclination_out_of_range(&self) -> bool {
        !model::inclination_in_range(self.inclination_raw)
    }
}

/// An X310 vector packet (type 0x04), sent after its measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Vector {
    /// The sequence bit.
    pub seq: bool,
    /// Set when the shot was taken with the backsight option (byte 0, bit 6).
    pub reverse: bool,
    /// |G|, unitless: compare only with other |G| of the same device.
    pub abs_g_raw: u16,
    /// |M|, unitless.
    pub abs_m_raw: u16,
    /// Dip of the magnetic field: 0 at the equator, negative in the north.
    pub dip_raw: i16,
    /// Low byte of the roll angle.
    pub roll_low_raw: u8,
}

impl Vector {
    /// Reads a vector packet.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let b = check_len(bytes)?;
        if b[0] & 0x3F != kind::VECTOR {
            return Err(DecodeError::WrongType {
                type_byte: b[0],
                expected: "vector",
            });
        }
        Ok(Vector {
            seq: b[0] & SEQ != 0,
            reverse: b[0] & BIT6 != 0,
            abs_g_raw: le16(b, 1),
            abs_m_raw: le16(b, 3),
            dip_raw: le16(b, 5) as i16,
            roll_low_raw: b[7],
        })
    }

    /// Writes the packet back.
    pub fn encode(&self) -> [u8; 8] {
        let b0 =
            kind::VECTOR | if self.seq { SEQ } else { 0 } | if self.reverse { BIT6 } else { 0 };
        let [g0, g1] = self.abs_g_raw.to_le_bytes();
        let [m0, m1] = self.abs_m_raw.to_le_bytes();
        let [d0, d1] = self.dip_raw.to_le_bytes();
        [b0, g0, g1, m0, m1, d0, d1, self.roll_low_raw]
    }

    /// Dip in degrees.
    pub fn dip_deg(&self) -> f64 {
        model::signed_angle_deg(self.dip_raw)
    }
}

/// Which sensor a calibration packet reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sensor {
    /// The accelerometer (type 0x02).
    G,
    /// The magnetometer (type 0x03).
    M,
}

/// A calibration packet (type 0x02 for G, 0x03 for M): one raw sensor
/// reading. G comes first, then M; each is acknowledged separately.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Calibration {
    /// The sequence bit.
    pub seq: bool,
    /// G or M.
    pub sensor: Sensor,
    /// X, Y, Z as signed 16-bit.
    pub xyz: [i16; 3],
    /// Byte 7: always 0 on the A3; the calibration shot number (1, 2, …)
    /// on the X310.
    pub index: u8,
}

impl Calibration {
    /// Reads a G or M calibration packet.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let b = check_len(bytes)?;
        let sensor = match b[0] & 0x7F {
            kind::CALIBRATION_G => Sensor::G,
            kind::CALIBRATION_M => Sensor::M,
            _ => {
                return Err(DecodeError::WrongType {
                    type_byte: b[0],
                    expected: "calibration",
                });
            }
        };
        Ok(Calibration {
            seq: b[0] & SEQ != 0,
            sensor,
            xyz: [le16(b, 1) as i16, le16(b, 3) as i16, le16(b, 5) as i16],
            index: b[7],
        })
    }

    /// Writes the packet back.
    pub fn encode(&self) -> [u8; 8] {
        let t = match self.sensor {
            Sensor::G => kind::CALIBRATION_G,
            Sensor::M => kind::CALIBRATION_M,
        };
        let mut out = [0u8; 8];
        out[0] = t | if self.seq { SEQ } else { 0 };
        for (i, v) in self.xyz.iter().enumerate() {
            out[1 + 2 * i..3 + 2 * i].copy_from_slice(&v.to_le_bytes());
        }
        out[7] = self.index;
        out
    }
}

/// A memory read reply (type 0x38): four bytes at an address. It answers
/// both read and write commands. Replies carry no sequence bit and are not
/// acknowledged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MemoryReply {
    /// The address the four bytes were read from.
    pub address: u16,
    /// The four bytes.
    pub data: [u8; 4],
}

impl MemoryReply {
    /// Reads a memory reply. Byte 7 must be 0 as the documents say.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let b = check_len(bytes)?;
        if b[0] != kind::MEMORY_REPLY {
            return Err(DecodeError::WrongType {
                type_byte: b[0],
                expected: "memory reply",
            });
        }
        if b[7] != 0 {
            return Err(DecodeError::NonZeroPadding {
                packet: "memory reply",
                index: 7,
                value: b[7],
            });
        }
        Ok(MemoryReply {
            address: le16(b, 1),
            data: [b[3], b[4], b[5], b[6]],
        })
    }

    /// Writes the packet back.
    pub fn encode(&self) -> [u8; 8] {
        let [a0, a1] = self.address.to_le_bytes();
        let [d0, d1, d2, d3] = self.data;
        [kind::MEMORY_REPLY, a0, a1, d0, d1, d2, d3, 0]
    }
}

/// Any classic device-to-host packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Packet {
    /// Type 0x01.
    Measurement(Measurement),
    /// Type 0x04.
    Vector(Vector),
    /// Types 0x02 and 0x03.
    Calibration(Calibration),
    /// Type 0x38.
    MemoryReply(MemoryReply),
}

impl Packet {
    /// Reads any classic packet, dispatching on byte 0.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let b = check_len(bytes)?;
        match b[0] & 0x3F {
            kind::MEASUREMENT => Measurement::decode(b).map(Packet::Measurement),
            kind::VECTOR => Vector::decode(b).map(Packet::Vector),
            kind::CALIBRATION_G | kind::CALIBRATION_M if b[0] & BIT6 == 0 => {
                Calibration::decode(b).map(Packet::Calibration)
            }
            kind::MEMORY_REPLY if b[0] == kind::MEMORY_REPLY => {
                MemoryReply::decode(b).map(Packet::MemoryReply)
            }
            _ => Err(DecodeError::UnknownType { type_byte: b[0] }),
        }
    }

    /// Writes any classic packet.
    pub fn encode(&self) -> [u8; 8] {
        match self {
            Packet::Measurement(p) => p.encode(),
            Packet::Vector(p) => p.encode(),
            Packet::Calibration(p) => p.encode(),
            Packet::MemoryReply(p) => p.encode(),
        }
    }

    /// The sequence bit, for the packets that carry one (all but replies).
    pub fn seq(&self) -> Option<bool> {
        match self {
            Packet::Measurement(p) => Some(p.seq),
            Packet::Vector(p) => Some(p.seq),
            Packet::Calibration(p) => Some(p.seq),
            Packet::MemoryReply(_) => None,
        }
    }
}

/// Whether byte 0 marks a data packet that must be acknowledged (type code
/// below 0x20, as Heeb's sample code has it). Unknown data types are
/// acknowledged too, so that a newer firmware's packet never blocks the
/// device's queue.
pub fn is_data_type(b0: u8) -> bool {
    b0 & 0x3F < 0x20
}

/// The acknowledge byte for a data packet whose byte 0 is `b0`:
/// `(b0 & 0x80) | 0x55`.
pub fn ack_byte(b0: u8) -> u8 {
    (b0 & SEQ) | 0x55
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|h| u8::from_str_radix(h, 16).unwrap())
            .collect()
    }

    #[test]
    fn sexytopo_measurement_vectors_decode_exactly() {
        let m = Measurement::decode(&hex("01 e1 07 a2 32 3a 03 fb")).unwrap();
        assert_eq!(m.distance_raw, 2017);
        assert_eq!(m.distance_m(DeviceModel::X310), 2.017);
        assert_eq!(format!("{:.2}", m.azimuth_deg()), "71.20");
        assert_eq!(format!("{:.2}", m.inclination_deg()), "4.54");
        assert_eq!(m.roll_raw, 0xfb);

        let m = Measurement::decode(&hex("01 54 03 71 a9 ad ca f3")).unwrap();
        assert_eq!(m.distance_m(DeviceModel::A3), 0.852);
        assert_eq!(format!("{:.2}", m.azimuth_deg()), "238.28");
        assert_eq!(format!("{:.2}", m.inclination_deg()), "-74.99");
    }

    #[test]
    fn distance_bit_16_comes_from_byte_0_bit_6() {
        let m = Measurement::decode(&[0x41, 0xa0, 0x86, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(m.distance_raw, 100_000);
        let m = Measurement {
            distance_raw: 110_000,
            ..m
        };
        assert_eq!(
            Measurement::decode(&m.encode()).unwrap().distance_raw,
            110_000
        );
        assert_eq!(m.distance_m(DeviceModel::X310), 200.0);
        assert_eq!(m.distance_m(DeviceModel::A3), 110.0);
    }

    #[test]
    fn calibration_body_decodes_signed() {
        let mut b = vec![0x02];
        b.extend(hex("9a ff 56 fd cc 60"));
        b.push(7);
        let c = Calibration::decode(&b).unwrap();
        assert_eq!(c.xyz, [-102, -682, 24780]);
        assert_eq!(c.sensor, Sensor::G);
        assert_eq!(c.index, 7);
        let mut b = vec![0x83];
        b.extend(hex("30 1f d5 f9 c8 3e"));
        b.push(0);
        let c = Calibration::decode(&b).unwrap();
        assert_eq!(c.xyz, [7984, -1579, 16072]);
        assert_eq!(c.sensor, Sensor::M);
        assert!(c.seq);
    }

    #[test]
    fn vector_reverse_bit() {
        let v = Vector::decode(&[0xC4, 1, 2, 3, 4, 0x00, 0xF0, 9]).unwrap();
        assert!(v.seq && v.reverse);
        assert_eq!(v.abs_g_raw, 0x0201);
        assert_eq!(v.abs_m_raw, 0x0403);
        assert!(v.dip_deg() < 0.0);
        assert_eq!(v.encode(), [0xC4, 1, 2, 3, 4, 0x00, 0xF0, 9]);
    }

    #[test]
    fn typed_errors_for_bad_packets() {
        assert_eq!(
            Packet::decode(&[0x01, 2, 3]),
            Err(DecodeError::Length {
                got: 3,
                expected: 8
            })
        );
        assert_eq!(
            Packet::decode(&[0x05, 0, 0, 0, 0, 0, 0, 0]),
            Err(DecodeError::UnknownType { type_byte: 0x05 })
        );
        assert_eq!(
            Packet::decode(&[0x42, 0, 0, 0, 0, 0, 0, 0]),
            Err(DecodeError::UnknownType { type_byte: 0x42 })
        );
        assert!(matches!(
            Packet::decode(&[0x38, 0, 0, 0, 0, 0, 0, 1]),
            Err(DecodeError::NonZeroPadding { index: 7, .. })
        ));
    }

    #[test]
    fn ack_keeps_the_sequence_bit() {
        assert_eq!(ack_byte(0x01), 0x55);
        assert_eq!(ack_byte(0x81), 0xD5);
        assert_eq!(ack_byte(0xC4), 0xD5);
    }

    #[test]
    fn out_of_range_inclination_is_flagged() {
        let m = Measurement::decode(&[0x01, 1, 0, 0, 0, 0x01, 0x40, 0]).unwrap();
        assert!(m.inclination_out_of_range());
        let m = Measurement::decode(&[0x01, 1, 0, 0, 0, 0x00, 0x40, 0]).unwrap();
        assert!(!m.inclination_out_of_range());
    }
}
