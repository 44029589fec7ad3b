//! Host-to-device commands, typed with the reply each one expects.
//!
//! A command knows its bytes on the classic link ([`Command::encode`]) and
//! inside DistoX-BLE's `data:` framing ([`Command::encode_xble`]), and what
//! answer it waits for ([`Command::expected_reply`]). The device side (the
//! simulator) reads the same bytes back with [`HostFrame::decode_prefix`].
//! Retrying, matching replies and timeouts are the link's job.

use crate::firmware::Firmware;
use crate::model::DeviceModel;

/// Command codes (byte 0).
pub mod code {
    /// Stop calibration mode.
    pub const CALIBRATION_OFF: u8 = 0x30;
    /// Start calibration mode.
    pub const CALIBRATION_ON: u8 = 0x31;
    /// Stop silent mode. (TopoDroid's constants have 0x32/0x33 reversed.)
    pub const SILENT_OFF: u8 = 0x32;
    /// Start silent mode.
    pub const SILENT_ON: u8 = 0x33;
    /// Power off (X310, also in bootloader mode; DistoX-BLE).
    pub const POWER_OFF: u8 = 0x34;
    /// Trigger a measurement (X310 firmware 2.3 and later).
    pub const TRIGGER: u8 = 0x35;
    /// Laser on (X310 firmware 2.3 and later).
    pub const LASER_ON: u8 = 0x36;
    /// Laser off (X310 firmware 2.3 and later).
    pub const LASER_OFF: u8 = 0x37;
    /// Read four bytes (classic); on DistoX-BLE, alone, trigger a measurement.
    pub const READ_MEMORY: u8 = 0x38;
    /// Write four bytes.
    pub const WRITE_MEMORY: u8 = 0x39;
    /// SAP6 / DiscoX: take a reading (one byte on the command
    /// characteristic; CaveBLE's `caveble.py`).
    pub const SAP6_TAKE_READING: u8 = 0x38;
    /// DistoX-BLE: read N bytes.
    pub const XBLE_READ_BLOCK: u8 = 0x3D;
    /// DistoX-BLE: write N bytes.
    pub const XBLE_WRITE_BLOCK: u8 = 0x3E;
}

/// A command the host sends to the device.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Command {
    /// Enter calibration mode: shots then arrive as G/M packet pairs.
    CalibrationOn,
    /// Leave calibration mode.
    CalibrationOff,
    /// Enter silent mode: shots are stored as already sent.
    SilentOn,
    /// Leave silent mode.
    SilentOff,
    /// Switch the device off (drops the link).
    PowerOff,
    /// Take a measurement now (X310 ≥ 2.3, DistoX-BLE).
    TriggerMeasurement,
    /// Switch the laser on (X310 ≥ 2.3, DistoX-BLE).
    LaserOn,
    /// Switch the laser off (X310 ≥ 2.3, DistoX-BLE).
    LaserOff,
    /// Read four bytes at an address; answered by a memory reply.
    ReadMemory {
        /// The address.
        address: u16,
    },
    /// Write four bytes; answered by a memory reply of the same address,
    /// which must hold the written bytes.
    WriteMemory {
        /// The address.
        address: u16,
        /// The bytes to write.
        data: [u8; 4],
    },
    /// DistoX-BLE only: read `len` bytes (a multiple of 4) in one reply.
    ReadBlock {
        /// The address.
        address: u16,
        /// How many bytes (a multiple of 4, at most 124).
        len: u8,
    },
    /// DistoX-BLE only: write a block (a multiple of 4 bytes, at most 124);
    /// answered by a block reply echoing the bytes.
    WriteBlock {
        /// The address.
        address: u16,
        /// The bytes.
        data: Vec<u8>,
    },
}

/// What the device answers to a command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ExpectedReply {
    /// No reply: the one-byte commands.
    None,
    /// A memory reply for this address; for a write, holding `verify`.
    Memory {
        /// The address the reply must name.
        address: u16,
        /// The bytes the reply must hold (a write's data).
        verify: Option<[u8; 4]>,
    },
    /// A DistoX-BLE block reply of `len` bytes at `address`; for a write,
    /// echoing the written bytes.
    Block {
        /// The address the reply must name.
        address: u16,
        /// How many bytes it carries.
        len: u8,
        /// For a write: the bytes the echo must hold.
        verify: Option<Vec<u8>>,
    },
}

impl Command {
    /// The bytes on the classic (SPP) link.
    pub fn encode(&self) -> Vec<u8> {
        match *self {
            Command::ReadMemory { address } => {
                let [a0, a1] = address.to_le_bytes();
                vec![code::READ_MEMORY, a0, a1]
            }
            Command::WriteMemory { address, data } => {
                let [a0, a1] = address.to_le_bytes();
                vec![
                    code::WRITE_MEMORY,
                    a0,
                    a1,
                    data[0],
                    data[1],
                    data[2],
                    data[3],
                ]
            }
            Command::ReadBlock { address, len } => {
                let [a0, a1] = address.to_le_bytes();
                vec![code::XBLE_READ_BLOCK, a0, a1, len]
            }
            Command::WriteBlock { address, ref data } => {
                let [a0, a1] = address.to_le_bytes();
                let mut v = vec![code::XBLE_WRITE_BLOCK, a0, a1, data.len() as u8];
                v.extend_from_slice(data);
                v
            }
            ref other => vec![other.single_byte_code(DeviceModel::X310).unwrap_or(0)],
        }
    }

    /// The payload inside DistoX-BLE's `data:` frame (see
    /// [`crate::ble::xble::frame`]). Trigger is 0x38 there.
    pub fn encode_xble(&self) -> Vec<u8> {
        match *self {
            Command::TriggerMeasurement => vec![code::READ_MEMORY],
            _ => self.encode(),
        }
    }

    /// The bytes written for this command on `model`'s link: the classic
    /// stream bytes (A3, X310), a framed DistoX-BLE write, or the one byte
    /// SAP6 takes on its command characteristic (take a reading is `0x38`
    /// there). `None` when the model has no such command (see
    /// [`Command::supported_by`]); nothing is ever sent for it.
    pub fn encode_for(&self, model: DeviceModel) -> Option<Vec<u8>> {
        if !self.supported_by(model, None) {
            return None;
        }
        Some(match model {
            DeviceModel::XBle => crate::ble::xble::frame(&self.encode_xble()),
            DeviceModel::Sap6 => vec![match self {
                Command::TriggerMeasurement => code::SAP6_TAKE_READING,
                other => other.single_byte_code(model)?,
            }],
            _ => self.encode(),
        })
    }

    fn single_byte_code(&self, model: DeviceModel) -> Option<u8> {
        Some(match self {
            Command::CalibrationOn => code::CALIBRATION_ON,
            Command::CalibrationOff => code::CALIBRATION_OFF,
            Command::SilentOn => code::SILENT_ON,
            Command::SilentOff => code::SILENT_OFF,
            Command::PowerOff => code::POWER_OFF,
            Command::TriggerMeasurement if model == DeviceModel::XBle => code::READ_MEMORY,
            Command::TriggerMeasurement => code::TRIGGER,
            Command::LaserOn => code::LASER_ON,
            Command::LaserOff => code::LASER_OFF,
            Command::ReadMemory { .. }
            | Command::WriteMemory { .. }
            | Command::ReadBlock { .. }
            | Command::WriteBlock { .. } => return None,
        })
    }

    /// Whether this is a DistoX-BLE block command.
    pub fn is_block(&self) -> bool {
        matches!(self, Command::ReadBlock { .. } | Command::WriteBlock { .. })
    }

    /// The reply this command waits for.
    pub fn expected_reply(&self) -> ExpectedReply {
        match *self {
            Command::ReadBlock { address, len } => ExpectedReply::Block {
                address,
                len,
                verify: None,
            },
            Command::WriteBlock { address, ref data } => ExpectedReply::Block {
                address,
                len: data.len() as u8,
                verify: Some(data.clone()),
            },
            Command::ReadMemory { address } => ExpectedReply::Memory {
                address,
                verify: None,
            },
            Command::WriteMemory { address, data } => ExpectedReply::Memory {
                address,
                verify: Some(data),
            },
            _ => ExpectedReply::None,
        }
    }

    /// Whether `model` with `firmware` (when known) understands the command,
    /// as the manufacturers' documents list them (the tables in
    /// `firmware-notes/`). The A3 has only calibration, silent mode and
    /// memory access. DistoX-BLE reads and writes memory only with the
    /// block commands: its one-byte `0x38` is the laser trigger, so the
    /// classic `38 lo hi` read is never sent to it. SAP6 takes one-byte
    /// commands only (calibration, power off, laser, take a reading);
    /// SAP5 and BRIC take none of these.
    pub fn supported_by(&self, model: DeviceModel, firmware: Option<Firmware>) -> bool {
        let needs_2_3 = matches!(
            self,
            Command::TriggerMeasurement | Command::LaserOn | Command::LaserOff
        );
        let four_byte_memory = matches!(
            self,
            Command::ReadMemory { .. } | Command::WriteMemory { .. }
        );
        match model {
            _ if self.is_block() => model == DeviceModel::XBle,
            DeviceModel::A3 => !needs_2_3 && *self != Command::PowerOff,
            DeviceModel::X310 => !needs_2_3 || firmware.is_none_or(|f| f >= Firmware::new(2, 3)),
            DeviceModel::XBle => !four_byte_memory,
            DeviceModel::Sap6 => matches!(
                self,
                Command::CalibrationOn
                    | Command::CalibrationOff
                    | Command::PowerOff
                    | Command::LaserOn
                    | Command::LaserOff
                    | Command::TriggerMeasurement
            ),
            DeviceModel::Sap5 | DeviceModel::Bric => false,
        }
    }
}

/// Something the host sends on the classic link, as the device reads it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HostFrame {
    /// An acknowledge byte, with its sequence bit.
    Ack {
        /// Bit 7 of the acknowledge byte.
        seq: bool,
    },
    /// A command.
    Command(Command),
}

/// Host bytes that are neither an ack nor a command.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum HostDecodeError {
    /// Byte 0 is not a command code or an acknowledge byte.
    #[error("unknown host byte 0x{0:02x}")]
    UnknownByte(u8),
}

impl HostFrame {
    /// Reads one frame from the front of `bytes` (the classic link). Returns
    /// `Ok(None)` when more bytes are needed, otherwise the frame and how
    /// many bytes it took.
    pub fn decode_prefix(bytes: &[u8]) -> Result<Option<(HostFrame, usize)>, HostDecodeError> {
        let Some(&b0) = bytes.first() else {
            return Ok(None);
        };
        let one = |c| Ok(Some((HostFrame::Command(c), 1)));
        match b0 {
            0x55 => Ok(Some((HostFrame::Ack { seq: false }, 1))),
            0xD5 => Ok(Some((HostFrame::Ack { seq: true }, 1))),
            code::CALIBRATION_OFF => one(Command::CalibrationOff),
            code::CALIBRATION_ON => one(Command::CalibrationOn),
            code::SILENT_OFF => one(Command::SilentOff),
            code::SILENT_ON => one(Command::SilentOn),
            code::POWER_OFF => one(Command::PowerOff),
            code::TRIGGER => one(Command::TriggerMeasurement),
            code::LASER_ON => one(Command::LaserOn),
            code::LASER_OFF => one(Command::LaserOff),
            code::READ_MEMORY => {
                if bytes.len() < 3 {
                    return Ok(None);
                }
                let address = u16::from_le_bytes([bytes[1], bytes[2]]);
                Ok(Some((
                    HostFrame::Command(Command::ReadMemory { address }),
                    3,
                )))
            }
            code::WRITE_MEMORY => {
                if bytes.len() < 7 {
                    return Ok(None);
                }
                let address = u16::from_le_bytes([bytes[1], bytes[2]]);
                let data = [bytes[3], bytes[4], bytes[5], bytes[6]];
                Ok(Some((
                    HostFrame::Command(Command::WriteMemory { address, data }),
                    7,
                )))
            }
            other => Err(HostDecodeError::UnknownByte(other)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_reads_back_from_its_bytes() {
        let cmds = [
            Command::CalibrationOn,
            Command::CalibrationOff,
            Command::SilentOn,
            Command::SilentOff,
            Command::PowerOff,
            Command::TriggerMeasurement,
            Command::LaserOn,
            Command::LaserOff,
            Command::ReadMemory { address: 0xE000 },
            Command::WriteMemory {
                address: 0x8010,
                data: [1, 2, 3, 4],
            },
        ];
        for c in cmds {
            let c = c.clone();
            let bytes = c.encode();
            let (frame, used) = HostFrame::decode_prefix(&bytes).unwrap().unwrap();
            assert_eq!(frame, HostFrame::Command(c));
            assert_eq!(used, bytes.len());
            if used > 1 {
                assert_eq!(HostFrame::decode_prefix(&bytes[..used - 1]).unwrap(), None);
            }
        }
    }

    #[test]
    fn silent_codes_follow_heeb_not_topodroid() {
        assert_eq!(Command::SilentOn.encode(), vec![0x33]);
        assert_eq!(Command::SilentOff.encode(), vec![0x32]);
    }

    #[test]
    fn trigger_is_0x35_classic_and_0x38_on_xble() {
        assert_eq!(Command::TriggerMeasurement.encode(), vec![0x35]);
        assert_eq!(Command::TriggerMeasurement.encode_xble(), vec![0x38]);
    }

    #[test]
    fn a3_lacks_the_2_3_commands() {
        assert!(!Command::LaserOn.supported_by(DeviceModel::A3, None));
        assert!(Command::SilentOn.supported_by(DeviceModel::A3, None));
        assert!(
            !Command::TriggerMeasurement.supported_by(DeviceModel::X310, Some(Firmware::new(2, 2)))
        );
        assert!(
            Command::TriggerMeasurement.supported_by(DeviceModel::X310, Some(Firmware::new(2, 3)))
        );
    }

    #[test]
    fn acks_read_back() {
        assert_eq!(
            HostFrame::decode_prefix(&[0xD5]).unwrap(),
            Some((HostFrame::Ack { seq: true }, 1))
        );
        assert_eq!(
            HostFrame::decode_prefix(&[0x99]),
            Err(HostDecodeError::UnknownByte(0x99))
        );
    }
}
