//! Firmware and hardware versions, the memory map, and the status word.
//!
//! Addresses come from Heeb's documents; the status word's location and bits
//! come from reading TopoDroid and are UNCERTAIN (see
//! `firmware-notes/distox2-x310.md`). This module only interprets bytes that
//! were read; the reads themselves are [`crate::ops`].

use crate::model::DeviceModel;
use std::fmt;

/// Addresses in the device's 16-bit memory space.
pub mod address {
    /// A3: the user-set operation mode byte (PIC EEPROM 0x00).
    pub const A3_MODE: u16 = 0x8000;
    /// Serial number, low byte then high byte.
    pub const SERIAL_NUMBER: u16 = 0x8008;
    /// Start of the calibration coefficients (G then M, then non-linear).
    pub const COEFFICIENTS: u16 = 0x8010;
    /// Firmware version: major, minor (DistoX-BLE: a third byte, patch).
    pub const FIRMWARE: u16 = 0xE000;
    /// Hardware version: major·10 + minor (X310, DistoX-BLE).
    pub const HARDWARE: u16 = 0xE004;
    /// A3 queue head/tail in RAM (UNCERTAIN, from TopoDroid and malc0/distox).
    pub const A3_HEAD_TAIL: u16 = 0xC020;
    /// X310 status word, firmware 2.0–2.2 (UNCERTAIN).
    pub const X310_STATUS_2_0: u16 = 0xC006;
    /// X310 status word, firmware 2.3 (UNCERTAIN).
    pub const X310_STATUS_2_3: u16 = 0xC034;
    /// X310 status word, firmware 2.4 and later, and DistoX-BLE (UNCERTAIN).
    pub const X310_STATUS_2_4: u16 = 0xC044;
}

/// A firmware version as read at 0xE000.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Firmware {
    /// Major version (1 on the A3, 2 on the X310).
    pub major: u8,
    /// Minor version.
    pub minor: u8,
    /// Patch (DistoX-BLE reports three numbers, e.g. 2.7.0); 0 otherwise.
    pub patch: u8,
}

impl Firmware {
    /// A two-part version.
    pub const fn new(major: u8, minor: u8) -> Self {
        Firmware {
            major,
            minor,
            patch: 0,
        }
    }

    /// Reads the four bytes at 0xE000. Classic devices send major, minor,
    /// 0, 0; DistoX-BLE sends major, minor, patch.
    pub fn from_memory(data: [u8; 4]) -> Self {
        Firmware {
            major: data[0],
            minor: data[1],
            patch: data[2],
        }
    }

    /// The four bytes a device holds at 0xE000 for this version.
    pub fn to_memory(self) -> [u8; 4] {
        [self.major, self.minor, self.patch, 0]
    }

    /// Where this firmware keeps its status word (X310 family), or the A3's
    /// mode byte.
    pub fn status_address(self, model: DeviceModel) -> Option<u16> {
        match model {
            DeviceModel::A3 => Some(address::A3_MODE),
            DeviceModel::XBle => Some(address::X310_STATUS_2_4),
            DeviceModel::X310 => Some(if self < Firmware::new(2, 3) {
                address::X310_STATUS_2_0
            } else if self < Firmware::new(2, 4) {
                address::X310_STATUS_2_3
            } else {
                address::X310_STATUS_2_4
            }),
            _ => None,
        }
    }
}

impl fmt::Display for Firmware {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.patch != 0 {
            write!(f, "{}.{}.{}", self.major, self.minor, self.patch)
        } else {
            write!(f, "{}.{}", self.major, self.minor)
        }
    }
}

/// The text is not a firmware version like `2.5` or `2.7.0`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid firmware version {0:?} (expected MAJOR.MINOR or MAJOR.MINOR.PATCH)")]
pub struct InvalidFirmware(pub String);

impl std::str::FromStr for Firmware {
    type Err = InvalidFirmware;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || InvalidFirmware(s.to_string());
        let parts: Vec<&str> = s.split('.').collect();
        if !(2..=3).contains(&parts.len()) {
            return Err(bad());
        }
        let n = |p: &str| p.parse::<u8>().map_err(|_| bad());
        Ok(Firmware {
            major: n(parts[0])?,
            minor: n(parts[1])?,
            patch: parts.get(2).map(|p| n(p)).transpose()?.unwrap_or(0),
        })
    }
}

/// A hardware version as read at 0xE004 (major·10 + minor in byte 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Hardware {
    /// Major version.
    pub major: u8,
    /// Minor version.
    pub minor: u8,
}

impl Hardware {
    /// Reads the four bytes at 0xE004.
    pub fn from_memory(data: [u8; 4]) -> Self {
        Hardware {
            major: data[0] / 10,
            minor: data[0] % 10,
        }
    }
}

impl fmt::Display for Hardware {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.major, self.minor)
    }
}

/// The device's mode as read from its status word (X310 family) or mode
/// byte (A3). The raw value is kept; only the bits the host acts on are
/// decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatusWord {
    /// The family the bits were read for.
    pub model: DeviceModel,
    /// The word as read (A3: the mode byte).
    pub raw: u16,
}

impl StatusWord {
    /// Reads the status from the four bytes at [`Firmware::status_address`].
    pub fn from_memory(model: DeviceModel, data: [u8; 4]) -> Self {
        let raw = match model {
            DeviceModel::A3 => data[0] as u16,
            _ => u16::from_le_bytes([data[0], data[1]]),
        };
        StatusWord { model, raw }
    }

    fn bit(&self, a3: u32, x310: u32) -> bool {
        let n = if self.model == DeviceModel::A3 {
            a3
        } else {
            x310
        };
        self.raw & (1 << n) != 0
    }

    /// Calibration mode (A3 mode bit 3; X310 status bit 5).
    pub fn calibration_mode(&self) -> bool {
        self.bit(3, 5)
    }
    /// Silent mode (A3 mode bit 4; X310 status bit 13).
    pub fn silent_mode(&self) -> bool {
        self.bit(4, 13)
    }
    /// Bluetooth on (A3 bit 1; X310 bit 9).
    pub fn bluetooth_on(&self) -> bool {
        self.bit(1, 9)
    }
    /// Backsight ("reverse") measurements selected (X310 bit 14; never on an A3).
    pub fn reverse(&self) -> bool {
        self.model != DeviceModel::A3 && self.raw & (1 << 14) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_address_depends_on_firmware() {
        let x = DeviceModel::X310;
        assert_eq!(Firmware::new(2, 1).status_address(x), Some(0xC006));
        assert_eq!(Firmware::new(2, 3).status_address(x), Some(0xC034));
        assert_eq!(Firmware::new(2, 4).status_address(x), Some(0xC044));
        assert_eq!(Firmware::new(2, 5).status_address(x), Some(0xC044));
        assert_eq!(
            Firmware::new(1, 4).status_address(DeviceModel::A3),
            Some(0x8000)
        );
    }

    #[test]
    fn firmware_parses_and_orders() {
        let f: Firmware = "2.7.0".parse().unwrap();
        assert_eq!(f, Firmware::new(2, 7));
        assert!("2.x".parse::<Firmware>().is_err());
        assert!(Firmware::new(2, 10) > Firmware::new(2, 9));
        assert_eq!(Firmware::from_memory([2, 5, 0, 0]).to_string(), "2.5");
        assert_eq!(Hardware::from_memory([23, 0, 0, 0]).to_string(), "2.3");
    }

    #[test]
    fn status_bits_per_family() {
        let s = StatusWord::from_memory(DeviceModel::X310, [0x20, 0x20, 0, 0]);
        assert!(s.calibration_mode() && s.silent_mode());
        let s = StatusWord::from_memory(DeviceModel::A3, [0x08, 0, 0, 0]);
        assert!(s.calibration_mode() && !s.silent_mode());
    }
}
