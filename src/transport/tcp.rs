//! TCP to the simulator's listener.

use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use super::{Framing, Transport, TransportError};

/// An open TCP connection.
pub struct TcpTransport {
    addr: String,
    stream: TcpStream,
    framing: Framing,
}

impl TcpTransport {
    /// Connects to `addr`.
    pub fn connect(addr: &str, framing: Framing) -> Result<Self, TransportError> {
        let stream = TcpStream::connect(addr).map_err(|e| match e.kind() {
            ErrorKind::ConnectionRefused => TransportError::NoSuchDevice(format!("tcp:{addr}")),
            _ => TransportError::Io {
                what: format!("connecting to {addr}"),
                source: e,
            },
        })?;
        let _ = stream.set_nodelay(true);
        Ok(TcpTransport {
            addr: addr.to_string(),
            stream,
            framing,
        })
    }
}

impl Transport for TcpTransport {
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        let _ = self
            .stream
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))));
        super::read_outcome(self.stream.read(buf), || format!("tcp:{}", self.addr))
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.stream
            .write_all(bytes)
            .map_err(|_| TransportError::Disconnected(format!("tcp:{}", self.addr)))
    }

    fn framing(&self) -> Framing {
        self.framing
    }
}
