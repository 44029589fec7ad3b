//! Byte transports to a device, behind one trait: serial ports
//! (`/dev/rfcommN`, any tty, a simulator's pty, `COMn`) and TCP (the
//! simulator's listener). Each is opened the same way, through an
//! [`Address`].
//!
//! A transport moves bytes and nothing else: no protocol logic here. BLE
//! ([`ble`]) carries notifications as length-prefixed messages; the GATT
//! layouts and framings are in `distox-protocol`.

pub mod ble;
mod serial;
mod tcp;

use std::time::Duration;

pub use serial::SerialTransport;
pub use tcp::TcpTransport;

/// Where a device is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Address {
    /// A serial port path.
    Serial(String),
    /// A TCP address (the simulator's `--listen`).
    Tcp(String),
    /// A BLE device by advertised name or address.
    Ble(String),
}

impl Address {
    /// How the device is named in the station log.
    pub fn describe(&self) -> String {
        match self {
            Address::Serial(p) => p.clone(),
            Address::Tcp(a) => format!("tcp:{a}"),
            Address::Ble(n) => format!("ble:{n}"),
        }
    }
}

/// Whether reads carry whole messages or a byte stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// A byte stream (classic SPP).
    Stream,
    /// Length-prefixed messages over a stream (DistoX-BLE via the
    /// simulator's TCP listener).
    LengthPrefixed,
}

/// A transport failure, with what was being done.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// The path does not exist.
    #[error(
        "{0}: no such device (is the DistoX bound with `rfcomm bind`, or the simulator running?)"
    )]
    NoSuchDevice(String),
    /// Another program has the port open.
    #[error("{0}: device is busy (another program has it open)")]
    Busy(String),
    /// No Bluetooth stack or adapter to use.
    #[error("Bluetooth unavailable: {0}")]
    NoBluetooth(String),
    /// The link went away.
    #[error("{0}: link lost")]
    Disconnected(String),
    /// Anything else.
    #[error("{what}")]
    Io {
        /// What failed, with the device it names.
        what: String,
        /// Why.
        source: std::io::Error,
    },
}

/// An open link to a device.
pub trait Transport: Send {
    /// Reads what arrived, waiting at most `timeout`; `Ok(0)` when nothing.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError>;
    /// Writes all of `bytes`.
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError>;
    /// How reads are framed.
    fn framing(&self) -> Framing {
        Framing::Stream
    }
    /// The ATT MTU the BLE stack granted, when there is one.
    fn mtu(&self) -> Option<u16> {
        None
    }
}

/// What a byte stream's read with a timeout means for the daemon: bytes,
/// nothing yet (the timeout passed, or a signal came), or the device gone
/// (end of stream, or any other error), named by `name`.
fn read_outcome(
    r: std::io::Result<usize>,
    name: impl FnOnce() -> String,
) -> Result<usize, TransportError> {
    use std::io::ErrorKind;
    match r {
        Ok(0) => Err(TransportError::Disconnected(name())),
        Ok(n) => Ok(n),
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
            ) =>
        {
            Ok(0)
        }
        Err(_) => Err(TransportError::Disconnected(name())),
    }
}

/// Opens the transport for an address.
pub fn open(address: &Address, framing: Framing) -> Result<Box<dyn Transport>, TransportError> {
    match address {
        Address::Serial(p) => Ok(Box::new(SerialTransport::open(p)?)),
        Address::Tcp(a) => Ok(Box::new(TcpTransport::connect(a, framing)?)),
        Address::Ble(n) => Ok(Box::new(ble::BleTransport::connect(n)?.0)),
    }
}
