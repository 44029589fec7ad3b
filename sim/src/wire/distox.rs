//! The DistoX family (A3, X310, DistoX-BLE) on the wire as the device sees
//! it, written from the documents and not from the logger's codecs: what
//! the host's bytes mean, which board and firmware obey them, what the
//! device sends back, and where it keeps what the host reads.
//!
//! Every row names its source with the tags of `firmware-notes/README.md`
//! (\[AI\] *DistoX Advanced Information*, \[ID2\] *Inside DistoX2*, \[XB\]
//! the DistoX-BLE sheet, \[TD\] TopoDroid, \[CN\] the calibration notes,
//! \[HH\] our own choice); `firmware-notes/simulator.md` lists the rows and
//! where the logger reads the same bytes differently. No I/O and no state:
//! the device model ([`crate::device`]) keeps the state.

use crate::model::Firmware;

/// The board inside the instrument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Board {
    /// DistoX on a Leica A3, firmware 1.x \[AI\].
    A3,
    /// DistoX2 on a Leica X310, firmware 2.x \[ID2\].
    X310,
    /// Siwei Tian's DistoX-BLE board in an X310, firmware 2.7 \[XB\].
    XBle,
}

/// A host write, as the board reads it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HostCommand {
    /// `55` / `D5`: the ack of the packet with that sequence bit \[AI\].
    Ack {
        /// Bit 7 of the ack byte.
        seq: bool,
    },
    /// `30`: leave calibration mode \[AI\] \[ID2\] \[XB\].
    CalibrationOff,
    /// `31`: enter calibration mode.
    CalibrationOn,
    /// `32`: leave silent mode (D3: \[TD\] names it the other way).
    SilentOff,
    /// `33`: enter silent mode.
    SilentOn,
    /// `34`: switch off \[ID2\] \[XB\]; not on the A3.
    PowerOff,
    /// `35` on an X310 ≥ 2.3 \[ID2\]; a one-byte `38` on a DistoX-BLE \[XB\].
    Trigger,
    /// `36`: laser on (X310 ≥ 2.3, DistoX-BLE).
    LaserOn,
    /// `37`: laser off.
    LaserOff,
    /// `38 lo hi`: read four bytes (classic boards) \[AI\] \[ID2\].
    Read {
        /// The address.
        address: u16,
    },
    /// `39 lo hi d0 d1 d2 d3`: write four bytes (classic boards).
    Write {
        /// The address.
        address: u16,
        /// The bytes.
        data: [u8; 4],
    },
    /// `3D lo hi N`: read N bytes, N a multiple of 4 (DistoX-BLE) \[XB\].
    ReadBlock {
        /// The address.
        address: u16,
        /// How many bytes.
        len: u8,
    },
    /// `3E lo hi N data[N]`: write N bytes (DistoX-BLE) \[XB\].
    WriteBlock {
        /// The address.
        address: u16,
        /// The bytes.
        data: Vec<u8>,
    },
}

/// One row of the classic command table.
#[derive(Debug, Clone, Copy)]
pub struct CommandRow {
    /// The first byte.
    pub code: u8,
    /// The whole command's length.
    pub len: usize,
    /// Obeyed by the A3.
    pub a3: bool,
    /// The first X310 firmware that obeys it (`None`: no X310 does).
    pub x310_from: Option<Firmware>,
    /// Where the row comes from.
    pub source: &'static str,
}

const ALL_X310: Option<Firmware> = Some(Firmware::new(2, 0));
const X310_2_3: Option<Firmware> = Some(Firmware::new(2, 3));

/// The classic boards' commands (serial link). A byte that starts no row
/// is no command: the board drops it.
pub const CLASSIC_COMMANDS: [CommandRow; 12] = [
    row(0x55, 1, true, ALL_X310, "[AI] ack, [ID2] ack"),
    row(0xD5, 1, true, ALL_X310, "[AI] ack, [ID2] ack"),
    row(0x30, 1, true, ALL_X310, "[AI] [ID2] stop calibration"),
    row(0x31, 1, true, ALL_X310, "[AI] [ID2] start calibration"),
    row(0x32, 1, true, ALL_X310, "[AI] [ID2] stop silent mode (D3)"),
    row(0x33, 1, true, ALL_X310, "[AI] [ID2] start silent mode"),
    row(0x34, 1, false, ALL_X310, "[ID2] power off; [AI] has none"),
    row(
        0x35,
        1,
        false,
        X310_2_3,
        "[ID2] trigger measurement, fw ≥ 2.3",
    ),
    row(0x36, 1, false, X310_2_3, "[ID2] laser on, fw ≥ 2.3"),
    row(0x37, 1, false, X310_2_3, "[ID2] laser off, fw ≥ 2.3"),
    row(0x38, 3, true, ALL_X310, "[AI] [ID2] read 4 bytes"),
    row(0x39, 7, true, ALL_X310, "[AI] [ID2] write 4 bytes"),
];

const fn row(
    code: u8,
    len: usize,
    a3: bool,
    x310_from: Option<Firmware>,
    source: &'static str,
) -> CommandRow {
    CommandRow {
        code,
        len,
        a3,
        x310_from,
        source,
    }
}

/// What the front of the host's byte stream holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Classic {
    /// Not enough bytes yet.
    Incomplete,
    /// A command of `used` bytes.
    Command(HostCommand, usize),
    /// A byte that starts no command.
    Garbage(u8),
}

/// Reads the front of the host's stream on a classic board.
pub fn decode_classic(bytes: &[u8]) -> Classic {
    let Some(&b0) = bytes.first() else {
        return Classic::Incomplete;
    };
    let Some(r) = CLASSIC_COMMANDS.iter().find(|r| r.code == b0) else {
        return Classic::Garbage(b0);
    };
    if bytes.len() < r.len {
        return Classic::Incomplete;
    }
    let address = || u16::from_le_bytes([bytes[1], bytes[2]]);
    let c = match b0 {
        0x55 | 0xD5 => HostCommand::Ack {
            seq: b0 & 0x80 != 0,
        },
        0x30 => HostCommand::CalibrationOff,
        0x31 => HostCommand::CalibrationOn,
        0x32 => HostCommand::SilentOff,
        0x33 => HostCommand::SilentOn,
        0x34 => HostCommand::PowerOff,
        0x35 => HostCommand::Trigger,
        0x36 => HostCommand::LaserOn,
        0x37 => HostCommand::LaserOff,
        0x38 => HostCommand::Read { address: address() },
        _ => HostCommand::Write {
            address: address(),
            data: [bytes[3], bytes[4], bytes[5], bytes[6]],
        },
    };
    Classic::Command(c, r.len)
}

/// Whether a classic board with this firmware obeys the command that
/// starts with `code` (the table's A3 and X310 columns).
pub fn classic_obeys(board: Board, firmware: Firmware, code: u8) -> bool {
    CLASSIC_COMMANDS
        .iter()
        .find(|r| r.code == code)
        .is_some_and(|r| match board {
            Board::A3 => r.a3,
            Board::X310 => r.x310_from.is_some_and(|v| firmware >= v),
            Board::XBle => false,
        })
}

/// The DistoX-BLE frame header, `data:` \[XB\].
pub const XBLE_HEADER: [u8; 5] = *b"data:";
/// The DistoX-BLE frame footer, CR LF \[XB\].
pub const XBLE_FOOTER: [u8; 2] = *b"\r\n";

/// The payload of a host write framed as \[XB\] draws it: `data:`, LEN,
/// LEN bytes, CR LF. `None` for anything else.
pub fn xble_unframe(write: &[u8]) -> Option<&[u8]> {
    let rest = write.strip_prefix(&XBLE_HEADER[..])?;
    let (&len, rest) = rest.split_first()?;
    let payload = rest.get(..len as usize)?;
    (rest.get(len as usize..)? == XBLE_FOOTER).then_some(payload)
}

/// A payload framed as \[XB\] frames the host's writes (the device never
/// frames what it sends; this is for tests and recordings of the host's
/// side).
pub fn xble_frame(payload: &[u8]) -> Vec<u8> {
    let len = u8::try_from(payload.len()).unwrap_or(u8::MAX);
    [
        &XBLE_HEADER[..],
        &[len],
        &payload[..len as usize],
        &XBLE_FOOTER[..],
    ]
    .concat()
}

/// Reads a DistoX-BLE payload (\[XB\] command table). The trigger is a
/// framed `38` whatever follows it: \[XB\] defines `38` only as the laser
/// trigger (D17), so a classic `38 lo hi` read fires the laser. `None`:
/// no command of \[XB\].
pub fn decode_xble(payload: &[u8]) -> Option<HostCommand> {
    Some(match payload {
        [b @ (0x55 | 0xD5)] => HostCommand::Ack { seq: b & 0x80 != 0 },
        [0x38, ..] => HostCommand::Trigger,
        [0x30] => HostCommand::CalibrationOff,
        [0x31] => HostCommand::CalibrationOn,
        [0x32] => HostCommand::SilentOff,
        [0x33] => HostCommand::SilentOn,
        [0x34] => HostCommand::PowerOff,
        [0x36] => HostCommand::LaserOn,
        [0x37] => HostCommand::LaserOff,
        [0x3D, lo, hi, n] if n % 4 == 0 => HostCommand::ReadBlock {
            address: u16::from_le_bytes([*lo, *hi]),
            len: *n,
        },
        [0x3E, lo, hi, n, data @ ..] if data.len() == *n as usize && n % 4 == 0 => {
            HostCommand::WriteBlock {
                address: u16::from_le_bytes([*lo, *hi]),
                data: data.to_vec(),
            }
        }
        _ => return None,
    })
}

/// DistoX-BLE notification identifier of a shot \[XB\].
pub const XBLE_SHOT: u8 = 0x01;
/// DistoX-BLE notification identifier of a calibration reading \[XB\].
pub const XBLE_CALIBRATION: u8 = 0x02;
/// The reply code of both DistoX-BLE memory replies: \[XB\]'s tables draw
/// the write reply with `3D` too (D5).
pub const XBLE_MEMORY_REPLY: u8 = 0x3D;

/// Packet type of a measurement \[AI\] \[ID2\].
pub const MEASUREMENT: u8 = 0x01;
/// Packet type of a G calibration reading.
pub const CALIBRATION_G: u8 = 0x02;
/// Packet type of an M calibration reading.
pub const CALIBRATION_M: u8 = 0x03;
/// Packet type of an X310 vector \[ID2\].
pub const VECTOR: u8 = 0x04;
/// Type of a memory reply \[AI\] \[ID2\].
pub const MEMORY_REPLY: u8 = 0x38;

/// The sequence bit: byte 0, bit 7 \[AI\].
pub const SEQ: u8 = 0x80;

/// The largest 17-bit raw distance \[AI\].
const RAW_MAX: u64 = 0x1_FFFF;

/// The raw 17-bit distance the board sends for `mm` millimetres. The A3
/// sends millimetres \[AI\]. The X310 family sends millimetres up to
/// 100 000, and above that centimetres counted from 90 000 (raw 100 001 is
/// 100.010 m, 110 000 is 200 m) \[ID2\], so a distance above 100 m loses
/// its last millimetre digit. Past the 17 bits the board sends the largest
/// raw value \[HH\].
pub fn distance_raw(board: Board, mm: u64) -> u32 {
    let raw = match board {
        Board::X310 | Board::XBle if mm > 100_000 => mm / 10 + 90_000,
        _ => mm,
    };
    raw.min(RAW_MAX) as u32
}

/// The raw unsigned angle for `deg`: full circle = 2¹⁶, 0x4000 east
/// \[AI\], to the nearest unit.
pub fn angle_raw(deg: f64) -> u16 {
    ((deg.rem_euclid(360.0) / 360.0 * 65536.0).round() as i64).rem_euclid(65536) as u16
}

/// The raw signed angle (inclination, dip) for `deg`: 0x4000 straight up,
/// 0xC000 straight down, read as int16 \[AI\].
pub fn signed_angle_raw(deg: f64) -> i16 {
    angle_raw(deg) as i16
}

/// The A3's roll byte: full circle = 2⁸ \[AI\].
pub fn a3_roll_raw(deg: f64) -> u8 {
    ((deg.rem_euclid(360.0) / 360.0 * 256.0).round() as u32 % 256) as u8
}

/// A measurement packet, sequence bit clear \[AI\] \[ID2\]: byte 0 type 1
/// with bit 6 = distance bit 16; distance, azimuth, inclination little
/// endian; byte 7 the roll (A3: all of it; X310: its high byte).
pub fn measurement(distance_raw: u32, azimuth: u16, inclination: i16, roll: u8) -> [u8; 8] {
    let b0 = MEASUREMENT
        | if distance_raw & 0x1_0000 != 0 {
            0x40
        } else {
            0
        };
    let [d0, d1] = (distance_raw as u16).to_le_bytes();
    let [a0, a1] = azimuth.to_le_bytes();
    let [i0, i1] = inclination.to_le_bytes();
    [b0, d0, d1, a0, a1, i0, i1, roll]
}

/// An X310 vector packet, sequence bit clear \[ID2\]: bit 6 = reverse
/// (backsight), then |G|, |M|, dip, and the roll's low byte.
pub fn vector(reverse: bool, abs_g: u16, abs_m: u16, dip: i16, roll_low: u8) -> [u8; 8] {
    let b0 = VECTOR | if reverse { 0x40 } else { 0 };
    let [g0, g1] = abs_g.to_le_bytes();
    let [m0, m1] = abs_m.to_le_bytes();
    let [p0, p1] = dip.to_le_bytes();
    [b0, g0, g1, m0, m1, p0, p1, roll_low]
}

/// A calibration packet (`kind` [`CALIBRATION_G`] or [`CALIBRATION_M`]),
/// sequence bit clear: x, y, z as int16, then the reading's number (0 on
/// the A3 \[AI\]; 1, 2, … on the X310 \[ID2\]).
pub fn calibration(kind: u8, xyz: [i16; 3], number: u8) -> [u8; 8] {
    let [x0, x1] = xyz[0].to_le_bytes();
    let [y0, y1] = xyz[1].to_le_bytes();
    let [z0, z1] = xyz[2].to_le_bytes();
    [kind, x0, x1, y0, y1, z0, z1, number]
}

/// The reply to a four-byte read or write: `38 lo hi d0 d1 d2 d3 00`
/// \[AI\] \[ID2\].
pub fn memory_reply(address: u16, data: [u8; 4]) -> [u8; 8] {
    let [lo, hi] = address.to_le_bytes();
    [MEMORY_REPLY, lo, hi, data[0], data[1], data[2], data[3], 0]
}

/// The DistoX-BLE's memory reply: `3D lo hi data…` as \[XB\]'s reply table
/// draws it (no length byte; D5).
pub fn xble_memory_reply(address: u16, data: &[u8]) -> Vec<u8> {
    let [lo, hi] = address.to_le_bytes();
    [&[XBLE_MEMORY_REPLY, lo, hi][..], data].concat()
}

/// Memory addresses of the DistoX family.
pub mod address {
    /// A3 mode byte (bit 3 calibration, bit 4 silent) \[AI\].
    pub const A3_MODE: u16 = 0x8000;
    /// Serial number, low then high \[AI\] \[ID2\].
    pub const SERIAL_NUMBER: u16 = 0x8008;
    /// Calibration coefficients: G at 0x8010, M at 0x8028, non-linear at
    /// 0x8040 \[AI\] \[ID2\].
    pub const COEFFICIENTS: u16 = 0x8010;
    /// Firmware version \[AI\] \[ID2\] \[XB\].
    pub const FIRMWARE: u16 = 0xE000;
    /// Hardware version, major·10 + minor (X310 family only) \[ID2\] \[XB\];
    /// reserved on the A3 \[AI\].
    pub const HARDWARE: u16 = 0xE004;
}

/// Where an X310-family board keeps its status word (bit 5 calibration,
/// bit 13 silent, bit 9 Bluetooth), by firmware: 0xC006 below 2.3, 0xC034
/// on 2.3, 0xC044 from 2.4 and on every DistoX-BLE. No document names it:
/// \[TD\] `dev/distox2/DeviceX310Details.STATUS_ADDRESS` and
/// `dev/distox_ble/DistoXBLEDetails` (D8, UNCERTAIN). The A3 keeps its mode
/// in the configuration byte [`address::A3_MODE`] \[AI\].
pub fn status_address(board: Board, firmware: Firmware) -> u16 {
    match board {
        Board::A3 => address::A3_MODE,
        Board::XBle => 0xC044,
        Board::X310 if firmware < Firmware::new(2, 3) => 0xC006,
        Board::X310 if firmware < Firmware::new(2, 4) => 0xC034,
        Board::X310 => 0xC044,
    }
}

/// The status the board keeps, as the bytes at [`status_address`]. A3 mode
/// byte \[AI\]: bit 1 Bluetooth, bit 2 compass, bit 3 calibration, bit 4
/// silent. X310 status word, low byte first (\[TD\] `DeviceX310Details`,
/// UNCERTAIN): bit 9 Bluetooth, bit 5 calibration, bit 13 silent.
pub fn status_bytes(board: Board, calibration: bool, silent: bool) -> Vec<u8> {
    match board {
        Board::A3 => vec![0b0110 | (calibration as u8) << 3 | (silent as u8) << 4],
        _ => (1u16 << 9 | (calibration as u16) << 5 | (silent as u16) << 13)
            .to_le_bytes()
            .to_vec(),
    }
}

/// Whether the host may write the four bytes at `at`: the coefficients in
/// the configuration store (0x8010 up to 0x80FF; the mode byte, counter and
/// serial below 0x8010 are left alone \[HH\]) and RAM (A3 0xC000–0xC0FF
/// \[AI\]; X310 family 0xC000–0xDFFF \[ID2\] \[XB\]). The data store and the
/// version words are read-only \[AI\] \[ID2\].
pub fn writable(board: Board, at: u16, len: usize) -> bool {
    let end = at as u32 + len.max(1) as u32 - 1;
    let within = |lo: u32, hi: u32| (lo..=hi).contains(&(at as u32)) && end <= hi;
    let ram_end = if board == Board::A3 { 0xC0FF } else { 0xDFFF };
    within(address::COEFFICIENTS as u32, 0x80FF) || within(0xC000, ram_end)
}

/// The coefficient block of a board fresh from calibration with the
/// identity: per sensor 12 int16, `bX aXX aXY aXZ bY aYX aYY aYZ bZ aZX aZY
/// aZZ`, b = v/24000 and a = v/16384 (so 1.0 is 0x4000) \[CN\] \[TD\]
/// `calib/CalibTransform`; G then M. Boards that take non-linear terms
/// (X310 fw ≥ 2.3, DistoX-BLE: D10, UNCERTAIN) add three bytes n = 0,
/// stored as `round(n × 2796) − 1` = 0xFF, and a pad 0xFF \[CN\].
pub fn identity_coefficients(board: Board, firmware: Firmware) -> Vec<u8> {
    const ONE: [u8; 2] = 0x4000u16.to_le_bytes();
    let sensor: Vec<u8> = (0..12)
        .flat_map(|i| if i % 5 == 1 { ONE } else { [0, 0] })
        .collect();
    let mut block = [sensor.clone(), sensor].concat();
    if board != Board::A3 && firmware >= Firmware::new(2, 3) {
        block.extend([0xFF; 4]);
    }
    block
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_commands_read_as_the_documents_list_them() {
        assert_eq!(
            decode_classic(&[0x38, 0x00, 0xE0]),
            Classic::Command(HostCommand::Read { address: 0xE000 }, 3)
        );
        assert_eq!(decode_classic(&[0x38, 0x00]), Classic::Incomplete);
        assert_eq!(
            decode_classic(&[0x39, 0x10, 0x80, 1, 2, 3, 4, 0x55]),
            Classic::Command(
                HostCommand::Write {
                    address: 0x8010,
                    data: [1, 2, 3, 4]
                },
                7
            )
        );
        assert_eq!(
            decode_classic(&[0xD5]),
            Classic::Command(HostCommand::Ack { seq: true }, 1)
        );
        // 3A/3B are bootloader commands [ID2]: no command in application mode.
        assert_eq!(decode_classic(&[0x3A, 0, 0]), Classic::Garbage(0x3A));
    }

    #[test]
    fn who_obeys_what() {
        let v = |m, n| Firmware::new(m, n);
        assert!(!classic_obeys(Board::A3, v(1, 4), 0x34));
        assert!(!classic_obeys(Board::A3, v(1, 4), 0x35));
        assert!(classic_obeys(Board::A3, v(1, 4), 0x31));
        assert!(!classic_obeys(Board::X310, v(2, 2), 0x35));
        assert!(classic_obeys(Board::X310, v(2, 3), 0x35));
        assert!(classic_obeys(Board::X310, v(2, 2), 0x34));
    }

    #[test]
    fn xble_frames_and_commands() {
        assert_eq!(
            xble_frame(&[0x3D, 0x00, 0xE0, 0x04]),
            [
                0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x00, 0xE0, 0x04, 0x0D, 0x0A
            ]
        );
        let w = [0x64, 0x61, 0x74, 0x61, 0x3A, 0x01, 0x38, 0x0D, 0x0A];
        assert_eq!(xble_unframe(&w), Some(&[0x38][..]));
        assert_eq!(xble_unframe(&w[..8]), None);
        assert_eq!(decode_xble(&[0x38, 0x00, 0xE0]), Some(HostCommand::Trigger));
        assert_eq!(
            decode_xble(&[0x3D, 0x10, 0x80, 6]),
            None,
            "N not a multiple of 4"
        );
        assert_eq!(decode_xble(&[0x35]), None, "0x35 is not in [XB]");
    }

    #[test]
    fn distances_follow_the_hundred_metre_rule_on_the_x310_only() {
        // [ID2]: 99 999 mm is raw 99 999, 100 000 is 100 000, 100.010 m is
        // raw 100 001, 200 m is raw 110 000.
        assert_eq!(distance_raw(Board::X310, 99_999), 99_999);
        assert_eq!(distance_raw(Board::X310, 100_000), 100_000);
        assert_eq!(distance_raw(Board::XBle, 100_010), 100_001);
        assert_eq!(distance_raw(Board::X310, 200_000), 110_000);
        assert_eq!(distance_raw(Board::A3, 110_000), 110_000);
        assert_eq!(distance_raw(Board::A3, 200_000), 0x1_FFFF);
    }

    #[test]
    fn packets_as_drawn() {
        // 40.000 m due east, level, roll 0 on an A3: 40 000 = 0x9C40.
        assert_eq!(
            measurement(distance_raw(Board::A3, 40_000), angle_raw(90.0), 0, 0),
            [0x01, 0x40, 0x9C, 0x00, 0x40, 0x00, 0x00, 0x00]
        );
        // Bit 16 of 100 001: byte 0 bit 6.
        assert_eq!(measurement(100_001, 0, 0, 0)[..3], [0x41, 0xA1, 0x86]);
        assert_eq!(signed_angle_raw(-90.0), -0x4000);
        assert_eq!(
            memory_reply(0xE000, [2, 5, 0, 0]),
            [0x38, 0x00, 0xE0, 2, 5, 0, 0, 0]
        );
        assert_eq!(
            vector(true, 16384, 14500, -0x2C16, 0x80),
            [0x44, 0x00, 0x40, 0xA4, 0x38, 0xEA, 0xD3, 0x80]
        );
    }

    #[test]
    fn identity_block_is_52_bytes_from_2_3() {
        let b = identity_coefficients(Board::X310, Firmware::new(2, 5));
        assert_eq!(b.len(), 52);
        assert_eq!(b[..8], [0x00, 0x00, 0x00, 0x40, 0x00, 0x00, 0x00, 0x00]);
        assert_eq!(b[8..16], [0x00, 0x00, 0x00, 0x00, 0x00, 0x40, 0x00, 0x00]);
        assert_eq!(b[16..24], [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40]);
        assert_eq!(b[24..48], b[..24]);
        assert_eq!(b[48..], [0xFF; 4]);
        assert_eq!(
            identity_coefficients(Board::A3, Firmware::new(1, 4)).len(),
            48
        );
        assert_eq!(
            identity_coefficients(Board::X310, Firmware::new(2, 2)).len(),
            48
        );
    }

    #[test]
    fn memory_that_may_be_written() {
        assert!(writable(Board::X310, 0x8010, 4));
        assert!(writable(Board::X310, 0x80FC, 4));
        assert!(!writable(Board::X310, 0x80FD, 4));
        assert!(!writable(Board::X310, 0x8008, 4));
        assert!(!writable(Board::X310, 0xE000, 4));
        assert!(writable(Board::X310, 0xD000, 4));
        assert!(!writable(Board::A3, 0xD000, 4));
        assert!(writable(Board::XBle, 0x8010, 52));
    }
}
