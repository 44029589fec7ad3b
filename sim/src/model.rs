//! The simulator's own names for the instruments it plays and their
//! firmware: plain types, so that nothing in the simulator's public API is
//! the logger's. The spellings are the ones the command line and the
//! recordings' `# model` and `# firmware` header lines use (`a3`, `x310`,
//! `xble`, `sap5`, `sap6`, `bric`; `2.5`, `2.7.0`); the command that starts
//! a simulator turns the logger's model into one of these.

use std::fmt;
use std::str::FromStr;

/// An instrument family the simulator can play.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Model {
    /// DistoX on a Leica A3 \[AI\].
    A3,
    /// DistoX2 on a Leica X310 \[ID2\].
    X310,
    /// DistoX-BLE \[XB\].
    XBle,
    /// Shetland Attack Pony 5 \[S5\].
    Sap5,
    /// SAP6 / DiscoX \[CB\].
    Sap6,
    /// BRIC4 / BRIC5 \[BR\].
    Bric,
}

impl Model {
    /// Every model, in the order the firmware notes list them.
    pub const ALL: [Model; 6] = [
        Model::A3,
        Model::X310,
        Model::XBle,
        Model::Sap5,
        Model::Sap6,
        Model::Bric,
    ];

    /// The name on the command line and in recordings.
    pub fn as_str(self) -> &'static str {
        match self {
            Model::A3 => "a3",
            Model::X310 => "x310",
            Model::XBle => "xble",
            Model::Sap5 => "sap5",
            Model::Sap6 => "sap6",
            Model::Bric => "bric",
        }
    }

    /// Whether a shot is a measurement and a vector packet (the X310
    /// family \[ID2\] \[XB\]).
    pub fn sends_vector(self) -> bool {
        matches!(self, Model::X310 | Model::XBle)
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The name is none of the simulated models.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown device model {0:?} (expected one of a3, x310, xble, sap5, sap6, bric)")]
pub struct UnknownModel(pub String);

impl FromStr for Model {
    type Err = UnknownModel;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "a3" | "distox" => Ok(Model::A3),
            "x310" | "distox2" => Ok(Model::X310),
            "xble" | "distox-ble" | "distoxble" => Ok(Model::XBle),
            "sap5" => Ok(Model::Sap5),
            "sap6" | "discox" => Ok(Model::Sap6),
            "bric" | "bric4" | "bric5" => Ok(Model::Bric),
            _ => Err(UnknownModel(s.to_string())),
        }
    }
}

/// A firmware version: major, minor and (DistoX-BLE) patch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Firmware {
    /// Major (1 on the A3, 2 on the X310 family).
    pub major: u8,
    /// Minor.
    pub minor: u8,
    /// Patch (the DistoX-BLE's third number, 2.7.0; 0 otherwise).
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

    /// A three-part version.
    pub const fn with_patch(major: u8, minor: u8, patch: u8) -> Self {
        Firmware {
            major,
            minor,
            patch,
        }
    }

    /// The four bytes at 0xE000: major, minor, 0, 0 \[AI\] \[ID2\]; the
    /// DistoX-BLE puts its patch number third (\[TD\] reads three bytes,
    /// firmware-notes D6).
    pub fn to_memory(self) -> [u8; 4] {
        [self.major, self.minor, self.patch, 0]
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

/// The text is not a version like `2.5` or `2.7.0`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid firmware version {0:?} (expected MAJOR.MINOR or MAJOR.MINOR.PATCH)")]
pub struct InvalidFirmware(pub String);

impl FromStr for Firmware {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_back() {
        for m in Model::ALL {
            assert_eq!(m.as_str().parse::<Model>(), Ok(m));
        }
        assert_eq!("DistoX2".parse::<Model>(), Ok(Model::X310));
        assert!("disto".parse::<Model>().is_err());
    }

    #[test]
    fn versions_read_back() {
        assert_eq!("2.5".parse::<Firmware>(), Ok(Firmware::new(2, 5)));
        assert_eq!(
            "2.7.0".parse::<Firmware>().map(|f| f.to_string()),
            Ok("2.7".into())
        );
        assert_eq!(Firmware::with_patch(2, 7, 1).to_string(), "2.7.1");
        assert!("2".parse::<Firmware>().is_err());
        assert!("2.x".parse::<Firmware>().is_err());
        assert!(Firmware::new(2, 3) < Firmware::new(2, 4));
    }
}
