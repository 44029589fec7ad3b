//! Where the simulated device meets a host program: a TCP listener on
//! loopback and, on Linux, a pseudo-terminal whose `/dev/pts/N` path the
//! host opens exactly as it opens `/dev/rfcomm0`.
//!
//! The device outlives the host, as a real DistoX does when the laptop's
//! program restarts: the pty can be closed and reopened, the listener takes
//! the next connection. An [`Endpoint`] only moves bytes and says whether a
//! host is there; the device model and the pacing are [`crate::run`]'s.
//!
//! DistoX-BLE over these byte streams: BLE keeps message boundaries, a
//! stream does not, so each notification and each write travels as one
//! length byte followed by the message ([`frame_message`]).

use std::io::{self, ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::Duration;

/// A host is there or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Presence {
    /// A host has the link open.
    Connected,
    /// Nobody is connected.
    Waiting,
}

/// The device's end of a byte stream.
pub trait Endpoint: Send {
    /// Checks for a host (accepts a connection, notices a closed one).
    fn presence(&mut self) -> io::Result<Presence>;
    /// Reads what the host sent, waiting at most `timeout`. `Ok(0)` when
    /// nothing came.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
    /// Writes to the host.
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Drops the current connection (a link fault), keeping the endpoint.
    fn hang_up(&mut self);
    /// Where a host connects: the pty path or the listening address.
    fn describe(&self) -> String;
}

/// One message as it travels over a stream for the BLE families
/// ([`crate::wire::gatt::frame_message`]). Every message a simulated
/// device sends fits: the longest, a DistoX-BLE block reply, is 3 + N
/// bytes with N a multiple of 4 below 256, so at most 255.
pub fn frame_message(msg: &[u8]) -> Vec<u8> {
    let n = msg.len().min(255);
    crate::wire::gatt::frame_message(&msg[..n]).unwrap_or_default()
}

pub use crate::wire::gatt::take_messages;

/// A TCP listener that serves one host at a time.
pub struct TcpEndpoint {
    listener: TcpListener,
    stream: Option<TcpStream>,
    addr: SocketAddr,
}

impl TcpEndpoint {
    /// Listens on `addr` (use port 0 for any free port).
    pub fn bind(addr: &str) -> io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        Ok(TcpEndpoint {
            listener,
            stream: None,
            addr,
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Endpoint for TcpEndpoint {
    fn presence(&mut self) -> io::Result<Presence> {
        if self.stream.is_none() {
            match self.listener.accept() {
                Ok((s, _)) => {
                    s.set_nodelay(true)?;
                    self.stream = Some(s);
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                Err(e) => return Err(e),
            }
        }
        Ok(if self.stream.is_some() {
            Presence::Connected
        } else {
            Presence::Waiting
        })
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let Some(s) = &mut self.stream else {
            std::thread::sleep(timeout);
            return Ok(0);
        };
        s.set_read_timeout(Some(timeout.max(Duration::from_millis(1))))?;
        match s.read(buf) {
            Ok(0) => {
                self.stream = None;
                Ok(0)
            }
            Ok(n) => Ok(n),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => Ok(0),
            Err(e) if matches!(e.kind(), ErrorKind::ConnectionReset | ErrorKind::BrokenPipe) => {
                self.stream = None;
                Ok(0)
            }
            Err(e) => Err(e),
        }
    }

    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        let Some(s) = &mut self.stream else {
            return Ok(());
        };
        if let Err(e) = s.write_all(bytes) {
            if matches!(e.kind(), ErrorKind::ConnectionReset | ErrorKind::BrokenPipe) {
                self.stream = None;
                return Ok(());
            }
            return Err(e);
        }
        Ok(())
    }

    fn hang_up(&mut self) {
        if let Some(s) = self.stream.take() {
            let _ = s.shutdown(std::net::Shutdown::Both);
        }
    }

    fn describe(&self) -> String {
        self.addr.to_string()
    }
}

#[cfg(target_os = "linux")]
pub use pty::PtyEndpoint;

#[cfg(target_os = "linux")]
mod pty {
    use super::*;
    use nix::fcntl::{FcntlArg, OFlag, fcntl};
    use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
    use nix::pty::{OpenptyResult, openpty};
    use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};
    use std::os::fd::{AsFd, OwnedFd};
    use std::path::PathBuf;

    /// A pseudo-terminal: the device holds the master, the host opens the
    /// slave path. Closing and reopening the path is a reconnection.
    pub struct PtyEndpoint {
        master: OwnedFd,
        path: PathBuf,
        connected: bool,
    }

    impl PtyEndpoint {
        /// Opens a new pty in raw mode.
        pub fn open() -> io::Result<Self> {
            let OpenptyResult { master, slave } = openpty(None, None).map_err(io::Error::from)?;
            let mut t = tcgetattr(&slave).map_err(io::Error::from)?;
            cfmakeraw(&mut t);
            tcsetattr(&slave, SetArg::TCSANOW, &t).map_err(io::Error::from)?;
            let path = std::fs::read_link(format!(
                "/proc/self/fd/{}",
                std::os::fd::AsRawFd::as_raw_fd(&slave)
            ))?;
            let flags = fcntl(&master, FcntlArg::F_GETFL).map_err(io::Error::from)?;
            fcntl(
                &master,
                FcntlArg::F_SETFL(OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK),
            )
            .map_err(io::Error::from)?;
            // Dropping our slave: from now on the master sees a hang-up
            // until a host opens the path.
            drop(slave);
            Ok(PtyEndpoint {
                master,
                path,
                connected: false,
            })
        }

        /// The path a host opens.
        pub fn path(&self) -> &std::path::Path {
            &self.path
        }

        fn hung_up(&self) -> io::Result<bool> {
            let mut fds = [PollFd::new(self.master.as_fd(), PollFlags::POLLIN)];
            poll(&mut fds, PollTimeout::ZERO).map_err(io::Error::from)?;
            Ok(fds[0]
                .revents()
                .is_some_and(|r| r.contains(PollFlags::POLLHUP)))
        }
    }

    impl Endpoint for PtyEndpoint {
        fn presence(&mut self) -> io::Result<Presence> {
            self.connected = !self.hung_up()?;
            Ok(if self.connected {
                Presence::Connected
            } else {
                Presence::Waiting
            })
        }

        fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
            let ms = timeout.as_millis().min(u16::MAX as u128) as u16;
            let mut fds = [PollFd::new(self.master.as_fd(), PollFlags::POLLIN)];
            poll(&mut fds, PollTimeout::from(ms)).map_err(io::Error::from)?;
            let revents = fds[0].revents().unwrap_or(PollFlags::empty());
            if revents.contains(PollFlags::POLLHUP) && !revents.contains(PollFlags::POLLIN) {
                self.connected = false;
                std::thread::sleep(timeout);
                return Ok(0);
            }
            match nix::unistd::read(&self.master, buf) {
                Ok(n) => Ok(n),
                Err(nix::errno::Errno::EAGAIN) => Ok(0),
                Err(nix::errno::Errno::EIO) => {
                    self.connected = false;
                    Ok(0)
                }
                Err(e) => Err(e.into()),
            }
        }

        fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
            if !self.connected {
                return Ok(());
            }
            let mut rest = bytes;
            while !rest.is_empty() {
                match nix::unistd::write(&self.master, rest) {
                    Ok(n) => rest = &rest[n..],
                    Err(nix::errno::Errno::EAGAIN) => std::thread::sleep(Duration::from_millis(1)),
                    Err(nix::errno::Errno::EIO) => {
                        self.connected = false;
                        return Ok(());
                    }
                    Err(e) => return Err(e.into()),
                }
            }
            Ok(())
        }

        fn hang_up(&mut self) {
            // A pty cannot close the host's end; the device goes quiet and
            // drops what arrives until the run loop reconnects it.
            self.connected = false;
        }

        fn describe(&self) -> String {
            self.path.display().to_string()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_split_off_whole() {
        let mut buf = [frame_message(&[1, 2, 3]), frame_message(&[9])].concat();
        buf.push(5);
        let m = take_messages(&mut buf);
        assert_eq!(m, vec![vec![1, 2, 3], vec![9]]);
        assert_eq!(buf, vec![5]);
    }
}
