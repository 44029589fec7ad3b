//! The logging daemon: one loop per device that drives the protocol link
//! over a transport, hands every data packet to the store thread, and
//! releases the ack only once the store says it is committed.
//!
//! It reconnects by itself with backoff when the link drops, restores the
//! link's duplicate memory from the station log at start (so a packet the
//! device resends after a crash is re-acked, not stored twice; a BRIC is
//! asked to resume after the newest stored shot), journals
//! every chunk in and out, and on stop finishes the packet in hand.
//! The device loop moves bytes between the transport, the `Link` and the
//! store, nothing else: each committed shot is handed to the device's
//! placement stage (`placement`), which owns leg detection and the trip's
//! state as the surveyor sets it, runs on the store thread, and tells the
//! loop which scan run to drive and what to say. It decides no legs itself
//! (`survey::legs` does) and never touches the UI; the live view reaches
//! it through [`DeviceCommand`]s, the trip's state through the store
//! thread (`store::writer`), and reads its [`Status`].
//!
//! Its parts: `status` (what it says and is asked), `run` (one device's
//! run across connections), `storing` (what goes to the store thread, the
//! ack released by the outcome), `link_loop` (the one device loop, through
//! the protocol's `Link`), `pace` (whether the device held a shot until
//! the logger's ack), `placement` (the placement stage), `replay`
//! (where a run's placement starts: a first logging, a restart),
//! `failpoint` (where the restart tests abort it). Several devices and a
//! simulator at once are [`crate::session`]'s.

mod failpoint;
mod link_loop;
mod pace;
mod placement;
mod replay;
mod run;
mod status;
mod storing;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;

use crate::store::StoreError;
use crate::store::writer::{StoreWriter, WriterGone};
use crate::survey::legs::LegRules;
use crate::transport::{self, Address, Framing, TransportError};
use run::DeviceRun;
pub use status::{DeviceCommand, Status};

/// What to log.
#[derive(Debug, Clone)]
pub struct DeviceSpec {
    /// Where the device is.
    pub address: Address,
    /// Its family.
    pub model: DeviceModel,
    /// The trip shots go into.
    pub trip: String,
    /// Leg detection rules.
    pub legs: LegRules,
    /// Prefix of automatic station names (`A` gives A1, A2, …).
    pub station_prefix: String,
}

/// Why the daemon stopped for good.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DaemonError {
    /// The station log failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The store thread is gone.
    #[error(transparent)]
    Writer(#[from] WriterGone),
    /// The device cannot be reached at all (bad path): not worth retrying.
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// What one device's run did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunSummary {
    /// Shots stored.
    pub shots: u64,
    /// Connections made.
    pub connections: u64,
    /// Resends recognised.
    pub duplicates: u64,
}

/// Logs one device until `stop` is set. Transient link failures are retried
/// with backoff; `status` gets a line for each thing worth saying.
pub fn run_device(
    spec: &DeviceSpec,
    writer: StoreWriter,
    stop: Arc<AtomicBool>,
    status: impl FnMut(Status),
) -> Result<RunSummary, DaemonError> {
    run_device_with_commands(spec, writer, stop, None, status)
}

/// [`run_device`], also carrying out the surveyor's [`DeviceCommand`]s
/// (laser, take a shot) while connected. Commands sent while the link is
/// down are dropped with a warning, not kept for later.
pub fn run_device_with_commands(
    spec: &DeviceSpec,
    writer: StoreWriter,
    stop: Arc<AtomicBool>,
    commands: Option<std::sync::mpsc::Receiver<DeviceCommand>>,
    mut status: impl FnMut(Status),
) -> Result<RunSummary, DaemonError> {
    let model = spec.model;
    let address = spec.address.describe();
    let (mut run, mut link) = DeviceRun::open(spec, writer, commands)?;
    let framing = if matches!(
        model,
        DeviceModel::XBle | DeviceModel::Sap5 | DeviceModel::Sap6 | DeviceModel::Bric
    ) {
        Framing::LengthPrefixed
    } else {
        Framing::Stream
    };
    let mut backoff = Duration::from_millis(250);
    let mut first = true;
    while !stop.load(Ordering::Relaxed) {
        let t = match transport::open(&spec.address, framing) {
            Ok(t) => t,
            Err(e) => {
                if first
                    && matches!(
                        e,
                        TransportError::NoSuchDevice(_)
                            | TransportError::Busy(_)
                            | TransportError::NoBluetooth(_)
                    )
                {
                    return Err(e.into());
                }
                status(Status::Reconnecting {
                    reason: e.to_string(),
                    retry_in: backoff,
                });
                sleep_unless(&stop, backoff);
                backoff = (backoff * 2).min(Duration::from_secs(5));
                continue;
            }
        };
        first = false;
        backoff = Duration::from_millis(250);
        run.summary.connections += 1;
        let (dev, trip) = (run.device, run.trip);
        run.session = Some(run.writer.call(move |s| s.start_session(dev, trip))??);
        run.session_start = Instant::now();
        status(Status::Connected {
            address: address.clone(),
        });
        let outcome = link_loop::connected(&mut run, &mut link, t, &stop, &mut status);
        match outcome {
            Ok(()) => break,
            Err(ConnectionEnd::Link(reason)) => {
                run.hear_placement(&mut status);
                run.flush_journal()?;
                drop_commands(&run, &mut status);
                status(Status::Reconnecting {
                    reason: reason.to_string(),
                    retry_in: backoff,
                });
                sleep_unless(&stop, backoff);
            }
            Err(ConnectionEnd::Busy(why)) => {
                // The log was busy at connect (the loop itself says a busy
                // log and goes on): connect again, and what was not stored
                // comes again (unacked, or a BRIC's Last Time).
                status(Status::StoreBusy(why.to_string()));
                run.flush_journal()?;
                drop_commands(&run, &mut status);
                sleep_unless(&stop, backoff);
            }
            Err(ConnectionEnd::Fatal(e)) => {
                run.hear_placement(&mut status);
                let _ = run.flush_journal();
                return Err(e);
            }
        }
    }
    run.flush_journal()?;
    // The last shots' placements are said before the run ends.
    run.placement.settled()?;
    run.hear_placement(&mut status);
    run.summary.duplicates = link.stats().duplicates;
    Ok(run.summary)
}

/// Commands that came while the link was down: said, not kept (a shot
/// taken minutes later would surprise the surveyor).
fn drop_commands(run: &DeviceRun<'_>, status: &mut impl FnMut(Status)) {
    if let Some(rx) = &run.commands {
        while let Ok(c) = rx.try_recv() {
            status(Status::Warning(format!("{c}: not connected")));
        }
    }
}

fn sleep_unless(stop: &AtomicBool, d: Duration) {
    let end = Instant::now() + d;
    while Instant::now() < end && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Why a connection loop returned before `stop` (the loop says a `Busy`
/// and goes on; one that reaches the run, at connect, connects again).
enum ConnectionEnd {
    /// The connection failed; the daemon connects again.
    Link(LinkDropped),
    /// The station log was busy: nothing was acked, the link goes on and
    /// the device sends the shot again (a BRIC is asked for it again).
    Busy(StoreError),
    /// The run cannot go on.
    Fatal(DaemonError),
}

/// Why a connection to the device failed (said in
/// [`Status::Reconnecting`]).
#[derive(Debug, thiserror::Error)]
enum LinkDropped {
    /// The transport failed to read or write.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// A message to send is longer than a length-prefixed frame holds.
    #[error("a message of {len} bytes is too long to frame (at most 255)")]
    TooLongToFrame {
        /// Its length.
        len: usize,
    },
}

impl From<LinkDropped> for ConnectionEnd {
    fn from(e: LinkDropped) -> Self {
        ConnectionEnd::Link(e)
    }
}

impl From<DaemonError> for ConnectionEnd {
    fn from(e: DaemonError) -> Self {
        ConnectionEnd::Fatal(e)
    }
}
impl From<StoreError> for ConnectionEnd {
    fn from(e: StoreError) -> Self {
        if e.is_transient() {
            ConnectionEnd::Busy(e)
        } else {
            ConnectionEnd::Fatal(e.into())
        }
    }
}
impl From<WriterGone> for ConnectionEnd {
    fn from(e: WriterGone) -> Self {
        ConnectionEnd::Fatal(e.into())
    }
}

/// A message framed for a message stream (BLE over TCP); one too long to
/// frame drops the link rather than go out cut short.
fn framed(msg: &[u8]) -> Result<Vec<u8>, ConnectionEnd> {
    distox_protocol::framing::frame_message(msg).ok_or(ConnectionEnd::Link(
        LinkDropped::TooLongToFrame { len: msg.len() },
    ))
}
