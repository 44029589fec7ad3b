//! What the device loop hands the store thread: every packet with the
//! journal entries before it, in one call that commits both (the journal
//! comes back only when storing failed); the ack released or held back by
//! the outcome; and a committed shot handed on to the placement stage.
//!
//! It decides nothing: what a shot is comes from the link, where it goes
//! from the placement stage.

use std::time::{Duration, Instant};

use distox_protocol::Shot;
use distox_protocol::link::{DedupeState, Link, ShotId};

use super::placement::Committed;
use super::{ConnectionEnd, DaemonError, DeviceRun, Status};
use crate::store::writer::WriterGone;
use crate::store::{JournalEntry, NewShot, ShotRowId, StoreError, now_utc};

impl DeviceRun<'_> {
    /// Keeps a chunk in or out (or a note) for the journal of this session.
    pub(super) fn journal(&mut self, from_device: bool, bytes: &[u8], note: Option<String>) {
        if let Some(session) = self.session {
            self.journal.push(JournalEntry {
                session,
                at_ms: self.session_start.elapsed().as_millis() as i64,
                from_device,
                bytes: bytes.to_vec(),
                note,
            });
        }
    }

    /// Runs a store call that commits the journal with what it stores:
    /// the journal is given to `f` and cleared only when `f` succeeded, so
    /// a busy log loses none of the raw bytes.
    pub(super) fn stored<T: Send + 'static>(
        &mut self,
        f: impl FnOnce(&mut crate::store::Store, &[JournalEntry]) -> Result<T, StoreError>
        + Send
        + 'static,
    ) -> Result<Result<T, StoreError>, WriterGone> {
        // Moved to the store thread and back only when storing failed: no
        // copy on the packet-to-ack path.
        let journal = std::mem::take(&mut self.journal);
        let (r, back) = self.writer.call(move |s| {
            let r = f(s, &journal);
            let back = if r.is_ok() { Vec::new() } else { journal };
            (r, back)
        })?;
        if r.is_ok() {
            self.last_flush = Instant::now();
        } else {
            self.journal = back;
        }
        Ok(r)
    }

    /// Stores the raw bytes seen since the last flush. When the log is
    /// busy they are kept in memory for the next flush (nothing is lost);
    /// other store errors end the run.
    pub(super) fn flush_journal(&mut self) -> Result<(), DaemonError> {
        let j = std::mem::take(&mut self.journal);
        self.last_flush = Instant::now();
        if j.is_empty() {
            return Ok(());
        }
        match self.writer.call(move |s| match s.store_journal(&j) {
            Ok(()) => Ok(()),
            Err(e) => Err((e, j)),
        })? {
            Ok(()) => Ok(()),
            Err((e, mut j)) if e.is_transient() => {
                j.append(&mut self.journal);
                self.journal = j;
                Ok(())
            }
            Err((e, _)) => Err(e.into()),
        }
    }

    /// Flushes the journal once it holds many chunks or has waited a
    /// second.
    pub(super) fn flush_journal_when_due(&mut self) -> Result<(), DaemonError> {
        if self.journal.len() > 256
            || (!self.journal.is_empty() && self.last_flush.elapsed() > Duration::from_secs(1))
        {
            self.flush_journal()?;
        }
        Ok(())
    }

    /// Stores a new shot of this run's device in its trip, with the journal
    /// before it and (for a link) the link's duplicate memory, in one
    /// transaction: its row and the scan run it fell in. `held`: the device
    /// held it until the logger's last ack (`pace`), kept for leg detection.
    pub(super) fn store_shot(
        &mut self,
        shot: &Shot,
        link_shot: Option<ShotId>,
        suspect: bool,
        dedupe: Option<DedupeState>,
        held: bool,
    ) -> Result<Result<StoredShot, StoreError>, WriterGone> {
        let (trip, device, received_at) = (self.trip, self.device, now_utc());
        // Leg detection's clock: it runs on across restarts.
        let leg_at_s = Some(self.clock.at());
        let shot = shot.clone();
        let r = self.stored(move |s, journal| {
            let row = s.store_shot(&NewShot {
                trip,
                device: Some(device),
                link_shot,
                received_at: &received_at,
                shot: &shot,
                suspect,
                scan_run: None,
                dedupe: dedupe.as_ref(),
                journal,
                leg_at_s,
                leg_held: held,
            })?;
            Ok((row, s.shot_scan_run(row)?, leg_at_s, held))
        })?;
        Ok(r)
    }

    /// A shot is stored (and, on a link, acked): counted, told to the scan
    /// driver, handed to the placement stage, and said. This runs before
    /// the ack's bytes leave, so the shot reaches the placement stage (on
    /// the store thread) before anything the surveyor says once the device
    /// has the ack (see `placement`, "When a caver's word counts").
    pub(super) fn shot_stored(
        &mut self,
        (row, scan_run, leg_at_s, held): StoredShot,
        shot: &Shot,
        suspect: bool,
        status: &mut impl FnMut(Status),
    ) -> Result<(), WriterGone> {
        self.summary.shots += 1;
        if let Some(d) = &mut self.driver {
            d.on_shot();
        }
        self.placement.committed(Committed {
            row,
            scan: scan_run.is_some(),
            at_s: leg_at_s,
            held,
            distance_m: shot.distance_m(),
            azimuth_deg: shot.azimuth_deg(),
            inclination_deg: shot.inclination_deg(),
            arrived: Instant::now(),
        })?;
        status(Status::Shot {
            count: self.summary.shots,
            distance_m: shot.distance_m(),
            azimuth_deg: shot.azimuth_deg(),
            inclination_deg: shot.inclination_deg(),
            suspect,
        });
        Ok(())
    }
}

/// A shot as stored: its row, the scan run it fell in, its time on leg
/// detection's clock, and whether the device held it (`pace`).
pub(super) type StoredShot = (ShotRowId, Option<i64>, Option<f64>, bool);

/// Releases the ack of a stored packet, or, when storing failed, holds it
/// back (the device will resend) and stops: nothing unstored is acked.
pub(super) fn ack_if_stored<T>(
    link: &mut Link,
    token: distox_protocol::AckToken,
    stored: Result<T, StoreError>,
) -> Result<T, ConnectionEnd> {
    match stored {
        Ok(v) => {
            let _ = link.confirm(token);
            Ok(v)
        }
        Err(e) => {
            let _ = link.abandon(token);
            if e.is_transient() {
                Err(ConnectionEnd::Busy(e))
            } else {
                Err(ConnectionEnd::Fatal(e.into()))
            }
        }
    }
}
