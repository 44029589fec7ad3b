//! One device's run across its connections: what the device loop keeps
//! (the device's row, the journal, the scan driver, leg detection's clock
//! for the shots it stores) and its placement stage, opened from what the
//! station log holds.
//!
//! It does not talk to the device (`link_loop`), write the station log
//! itself (`storing` and the store thread do) or place shots (the
//! placement stage does, `placement`).

use std::time::Instant;

use distox_protocol::link::{Link, LinkConfig};

use super::placement::{Placement, StageOut};
use super::replay::LegClock;
use super::{DaemonError, DeviceCommand, DeviceSpec, RunSummary, Status};
use crate::store::writer::StoreWriter;
use crate::store::{DeviceId, JournalEntry, SessionId, TripId};

/// One device's logging run: what persists across its connections.
pub(super) struct DeviceRun<'a> {
    /// What to log.
    pub(super) spec: &'a DeviceSpec,
    /// The store thread.
    pub(super) writer: StoreWriter,
    /// The device's row.
    pub(super) device: DeviceId,
    /// The trip shots go into.
    pub(super) trip: TripId,
    /// The connection's session (the journal's unit); `None` before the
    /// first connection.
    pub(super) session: Option<SessionId>,
    /// When the session began (journal times count from it).
    pub(super) session_start: Instant,
    /// Chunks in and out not yet stored.
    pub(super) journal: Vec<JournalEntry>,
    /// When the journal was last stored.
    pub(super) last_flush: Instant,
    /// What the run did so far.
    pub(super) summary: RunSummary,
    /// Leg detection's clock: Unix time less the time loggers on this trip
    /// were down (see [`LegClock`]); each shot is stored with its time.
    pub(super) clock: LegClock,
    /// Where committed shots go.
    pub(super) placement: Placement,
    /// What the placement stage says.
    pub(super) placed: std::sync::mpsc::Receiver<StageOut>,
    /// The trip's scan run as the placement stage last told it.
    pub(super) scan_told: Option<(i64, Option<u32>)>,
    /// The scan run the driver was set up for.
    pub(super) scan: Option<(i64, Option<u32>)>,
    /// Triggers the shots of a driven scan run.
    pub(super) driver: Option<distox_protocol::scan::ScanDriver>,
    /// The surveyor's commands (the live view); `None` from the CLI.
    pub(super) commands: Option<std::sync::mpsc::Receiver<DeviceCommand>>,
    /// The read of the device's data store under way, and whether its
    /// shots are to be added ([`DeviceCommand::RecoverShots`]) or only
    /// compared with the log ([`DeviceCommand::CheckMemory`]).
    pub(super) recovering: Option<(distox_protocol::link::RequestId, bool)>,
    /// A recovery asked for while a check's read was under way: a new
    /// read starts when that one ends (the shots taken since are in it).
    pub(super) recover_next: bool,
}

impl<'a> DeviceRun<'a> {
    /// Opens a run: the device's row, the trip, the link's duplicate
    /// memory, and the placement stage standing where the last run on this
    /// trip left it (see `placement` and `replay`).
    pub(super) fn open(
        spec: &'a DeviceSpec,
        writer: StoreWriter,
        commands: Option<std::sync::mpsc::Receiver<DeviceCommand>>,
    ) -> Result<(DeviceRun<'a>, Link), DaemonError> {
        let model = spec.model;
        let (placement, o, placed) = Placement::open(&writer, spec)?;
        let mut link = Link::new(model, LinkConfig::for_model(model));
        if let Some(d) = o.dedupe {
            link.restore_dedupe(d);
        }
        let run = DeviceRun {
            spec,
            writer,
            device: o.device,
            trip: o.trip,
            session: None,
            session_start: Instant::now(),
            journal: Vec::new(),
            last_flush: Instant::now(),
            summary: RunSummary::default(),
            clock: LegClock::resuming(&o.inputs),
            placement,
            placed,
            scan_told: None,
            scan: None,
            driver: None,
            commands,
            recovering: None,
            recover_next: false,
        };
        Ok((run, link))
    }

    /// Says what the placement stage said, and keeps the scan run it told
    /// of for the device loop to drive.
    pub(super) fn hear_placement(&mut self, status: &mut impl FnMut(Status)) {
        for m in self.placed.try_iter() {
            match m {
                StageOut::Status(s) => status(s),
                StageOut::Scan(state) => self.scan_told = state,
            }
        }
    }
}
