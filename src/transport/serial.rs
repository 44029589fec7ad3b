//! Serial ports through the `serialport` crate. SPP has no baud rate; the
//! setting is kept at 115200 for ttys that care. Ports open exclusively
//! (serialport takes TIOCEXCL and an exclusive `flock`), so a second logger
//! on the same DistoX gets "busy".

use std::io::{ErrorKind, Read, Write};
use std::time::Duration;

use super::{Transport, TransportError};

/// An open serial port.
pub struct SerialTransport {
    path: String,
    port: Box<dyn serialport::SerialPort>,
}

fn open_error(path: &str, e: serialport::Error) -> TransportError {
    match e.kind {
        // serialport reports a port held by someone else (its exclusive
        // lock or TIOCEXCL failing) as NoDevice; the path exists, so it is busy.
        serialport::ErrorKind::NoDevice if std::path::Path::new(path).exists() => {
            TransportError::Busy(path.to_string())
        }
        serialport::ErrorKind::NoDevice => TransportError::NoSuchDevice(path.to_string()),
        serialport::ErrorKind::Io(ErrorKind::NotFound) => {
            TransportError::NoSuchDevice(path.to_string())
        }
        _ if e.description.to_ascii_lowercase().contains("busy") => {
            TransportError::Busy(path.to_string())
        }
        _ => TransportError::Io {
            what: format!("opening {path}"),
            source: std::io::Error::other(e.description),
        },
    }
}

impl SerialTransport {
    /// Opens `path` exclusively.
    pub fn open(path: &str) -> Result<Self, TransportError> {
        if !std::path::Path::new(path).exists() && !path.to_ascii_uppercase().starts_with("COM") {
            return Err(TransportError::NoSuchDevice(path.to_string()));
        }
        let port = serialport::new(path, 115_200)
            .timeout(Duration::from_millis(20))
            .open()
            .map_err(|e| open_error(path, e))?;
        Ok(SerialTransport {
            path: path.to_string(),
            port,
        })
    }
}

impl Transport for SerialTransport {
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        let _ = self.port.set_timeout(timeout.max(Duration::from_millis(1)));
        super::read_outcome(self.port.read(buf), || self.path.clone())
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.port
            .write_all(bytes)
            .and_then(|_| self.port.flush())
            .map_err(|_| TransportError::Disconnected(self.path.clone()))
    }
}
