//! GATT operations as messages, for transports that carry whole messages
//! (the app's BLE transport and the simulator's TCP listener, both
//! length-prefixed).
//!
//! A message that does not start with [`CONTROL`] is a write to the
//! family's command characteristic ([`super::GattProfile::write`]), as
//! before: no command of any family starts with 0x00 (DistoX-BLE frames
//! start with `d`, SAP6 commands are 0x30–0x38 and 0x55/0x56, BRIC commands
//! are lower-case ASCII). A message starting with [`CONTROL`] is one of the
//! [`GattOp`]s, naming its characteristic by UUID. The BLE transport carries
//! each out on the device; a simulated device reads it as the real device
//! would see the operation. Nothing here touches a Bluetooth stack.

/// First byte of a GATT operation message.
pub const CONTROL: u8 = 0x00;

const SUBSCRIBE: u8 = b'S';
const WRITE: u8 = b'W';
const MTU: u8 = b'M';
const UUID_LEN: usize = 36;

/// A GATT operation the host performs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GattOp {
    /// Enable notifications or indications on a characteristic.
    Subscribe {
        /// Its UUID (lower-case, 36 characters).
        characteristic: String,
    },
    /// Write a characteristic other than the command one (BRIC Last Time).
    Write {
        /// Its UUID.
        characteristic: String,
        /// The value.
        value: Vec<u8>,
    },
    /// Ask for a larger ATT MTU.
    RequestMtu(u16),
}

/// A message the host writes: a plain command write, or a GATT operation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HostMessage {
    /// Bytes for the command characteristic.
    Command(Vec<u8>),
    /// A GATT operation.
    Gatt(GattOp),
}

/// Why a control message does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum GattError {
    /// The message ends before its fields do.
    #[error("GATT control message of {got} bytes is too short for operation {op:?}")]
    Short {
        /// The operation byte, if present.
        op: Option<u8>,
        /// The message length.
        got: usize,
    },
    /// The operation byte is none of S, W, M.
    #[error("unknown GATT control operation 0x{0:02x}")]
    UnknownOp(u8),
    /// The characteristic is not ASCII.
    #[error("GATT control message names a characteristic that is not ASCII")]
    BadUuid,
}

impl GattOp {
    /// The message bytes.
    pub fn encode(&self) -> Vec<u8> {
        match self {
            GattOp::Subscribe { characteristic } => {
                [&[CONTROL, SUBSCRIBE][..], characteristic.as_bytes()].concat()
            }
            GattOp::Write {
                characteristic,
                value,
            } => [&[CONTROL, WRITE][..], characteristic.as_bytes(), value].concat(),
            GattOp::RequestMtu(m) => {
                let [lo, hi] = m.to_le_bytes();
                vec![CONTROL, MTU, lo, hi]
            }
        }
    }
}

impl HostMessage {
    /// Reads a message the host wrote.
    pub fn decode(bytes: &[u8]) -> Result<HostMessage, GattError> {
        if bytes.first() != Some(&CONTROL) {
            return Ok(HostMessage::Command(bytes.to_vec()));
        }
        let op = bytes.get(1).copied();
        let short = || GattError::Short {
            op,
            got: bytes.len(),
        };
        let uuid = || -> Result<String, GattError> {
            let u = bytes.get(2..2 + UUID_LEN).ok_or_else(short)?;
            std::str::from_utf8(u)
                .map(str::to_string)
                .map_err(|_| GattError::BadUuid)
        };
        let op_byte = op.ok_or_else(short)?;
        Ok(HostMessage::Gatt(match op_byte {
            SUBSCRIBE => GattOp::Subscribe {
                characteristic: uuid()?,
            },
            WRITE => GattOp::Write {
                characteristic: uuid()?,
                value: bytes[2 + UUID_LEN..].to_vec(),
            },
            MTU => {
                let b = bytes.get(2..4).ok_or_else(short)?;
                GattOp::RequestMtu(u16::from_le_bytes([b[0], b[1]]))
            }
            other => return Err(GattError::UnknownOp(other)),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operations_read_back_from_their_bytes() {
        for op in [
            GattOp::Subscribe {
                characteristic: super::super::bric::PRIMARY.into(),
            },
            GattOp::Write {
                characteristic: super::super::bric::LAST_TIME.into(),
                value: vec![0xEA, 0x07, 12, 13],
            },
            GattOp::RequestMtu(247),
        ] {
            assert_eq!(
                HostMessage::decode(&op.encode()),
                Ok(HostMessage::Gatt(op.clone()))
            );
        }
        assert_eq!(
            HostMessage::decode(b"scan"),
            Ok(HostMessage::Command(b"scan".to_vec()))
        );
        assert_eq!(
            HostMessage::decode(&[0, b'S', b'x']),
            Err(GattError::Short {
                op: Some(b'S'),
                got: 3
            })
        );
        assert_eq!(
            HostMessage::decode(&[0, b'Q']),
            Err(GattError::UnknownOp(b'Q'))
        );
        assert!(HostMessage::decode(&[0]).is_err());
    }
}
