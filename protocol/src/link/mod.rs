//! The link state machine for the DistoX family: classic SPP (A3, X310) and
//! DistoX-BLE, which shares its transactions.
//!
//! [`Link`] owns no socket, thread or clock. The application feeds it what
//! arrived and the current time, and takes out events and bytes to send,
//! in the manner of quinn-proto. It acknowledges a data packet only after
//! the application has confirmed that the packet is stored
//! ([`Link::confirm`]), recognises the device's resends, joins an X310
//! measurement with the vector that follows it, matches memory replies to
//! their request by address while data keeps arriving, retries commands that
//! got no reply, and reports timeouts. Its bytes and timeouts follow the
//! device family ([`Command::encode_for`], [`LinkConfig::for_model`]);
//! DistoX-BLE block transfers are cut to the MTU ([`Link::set_mtu`]). The
//! steps at connect are [`crate::connect`]'s.
//!
//! It also reads SAP5 and SAP6 notifications, which carry shots the same
//! way, and the BRIC4/BRIC5's three records per shot, whose sync point it
//! moves instead of acknowledging. It does not know leg from splay and does
//! not store anything.
//!
//! Its parts: [`config`](LinkConfig) (timing per family), `events` (what
//! it hands out), `input` (the stream and the framings, one place that
//! makes a shot event), `bric` (the BRIC's records and sync point), `acks`
//! (dedupe and held acks), `requests` (commands, replies, retries).

mod acks;
mod bric;
mod config;
mod events;
mod input;
mod requests;

use std::collections::{BTreeMap, VecDeque};
use std::time::Instant;

pub use config::LinkConfig;
pub use events::{
    AckToken, DedupeState, Event, LinkError, LinkStats, RequestId, ShotId, StreamError, Transmit,
    TransmitKind,
};

use crate::ble::bric::BricDecoder;
use crate::command::Command;
use crate::firmware::Firmware;
use crate::model::DeviceModel;
use crate::ops::{Operation, OperationState};

#[derive(Debug)]
struct PendingAck {
    ack: Vec<u8>,
    raw: Vec<u8>,
}

#[derive(Debug)]
enum LastData {
    Pending(u64),
    Stored,
}

#[derive(Debug)]
struct InFlight {
    id: RequestId,
    command: Command,
    sent_at: Instant,
    attempts: u32,
}

#[derive(Debug)]
struct Request {
    id: RequestId,
    command: Command,
    op: Option<OperationState>,
    /// The operation as asked, planned again when it starts: an operation
    /// queued before the firmware was read (the status word at connect)
    /// then uses the firmware read meanwhile instead of reading it again.
    asked: Option<Operation>,
}

/// The DistoX link state machine.
///
/// Call its methods in these groups:
/// 0. **Start**: [`restore_dedupe`](Link::restore_dedupe) (or, for a BRIC,
///    [`restore_bric_records`](Link::restore_bric_records)) with what the
///    log holds; the steps at connect are
///    [`connect_steps`](crate::connect::connect_steps) of the model and
///    [`connect_context`](Link::connect_context).
/// 1. **Input**: [`handle_bytes`](Link::handle_bytes) (classic stream) or
///    [`handle_notification`](Link::handle_notification) (BLE), and
///    [`handle_timeout`](Link::handle_timeout) when the deadline from
///    [`poll_timeout`](Link::poll_timeout) has passed.
/// 2. **Application**: [`confirm`](Link::confirm) a token once its packet is
///    stored (or [`abandon`](Link::abandon) it when storing failed);
///    [`send_command`](Link::send_command) and
///    [`start_operation`](Link::start_operation).
/// 3. **Output**, after every input or application call: drain
///    [`poll_event`](Link::poll_event) and
///    [`poll_transmit`](Link::poll_transmit), then read
///    [`poll_timeout`](Link::poll_timeout).
/// 4. **Restart**: persist [`AckToken::dedupe_state`] with each packet and
///    give the last one to [`restore_dedupe`](Link::restore_dedupe) on a new
///    link, before any input.
#[derive(Debug)]
pub struct Link {
    link_id: u64,
    model: DeviceModel,
    config: LinkConfig,
    firmware: Option<Firmware>,
    rx: Vec<u8>,
    last_rx: Option<Instant>,
    out_of_step: bool,
    last_data: Option<(Vec<u8>, LastData)>,
    stored: DedupeState,
    stored_token: Option<u64>,
    pending: BTreeMap<u64, PendingAck>,
    next_token: u64,
    next_shot: u64,
    awaiting_vector: Option<ShotId>,
    next_request: u64,
    queue: VecDeque<Request>,
    in_flight: Option<(InFlight, Option<OperationState>)>,
    events: VecDeque<Event>,
    transmits: VecDeque<Transmit>,
    stats: LinkStats,
    mtu: u16,
    sap5_last_seq: Option<bool>,
    /// BRIC: joins its records into shots and knows its sync point.
    bric: Option<BricDecoder>,
}

impl Link {
    /// A link to a device of `model`.
    pub fn new(model: DeviceModel, config: LinkConfig) -> Self {
        static NEXT_LINK: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Link {
            link_id: NEXT_LINK.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            model,
            config,
            firmware: None,
            rx: Vec::new(),
            last_rx: None,
            out_of_step: false,
            last_data: None,
            stored: DedupeState::default(),
            stored_token: None,
            pending: BTreeMap::new(),
            next_token: 0,
            next_shot: 0,
            awaiting_vector: None,
            next_request: 0,
            queue: VecDeque::new(),
            in_flight: None,
            events: VecDeque::new(),
            transmits: VecDeque::new(),
            stats: LinkStats::default(),
            mtu: crate::ops::DEFAULT_ATT_MTU,
            sap5_last_seq: None,
            bric: (model == DeviceModel::Bric).then(BricDecoder::default),
        }
    }

    /// The ATT MTU the BLE stack granted (DistoX-BLE): block reads and
    /// writes are cut so that each fits one notification or one write.
    /// Until it is set, the BLE minimum of 23 is assumed.
    pub fn set_mtu(&mut self, mtu: u16) {
        self.mtu = mtu.max(crate::ops::DEFAULT_ATT_MTU);
    }

    /// The device family.
    pub fn model(&self) -> DeviceModel {
        self.model
    }

    /// What the link has counted.
    pub fn stats(&self) -> LinkStats {
        let mut stats = self.stats;
        if let Some(d) = &self.bric {
            stats.duplicates += d.duplicates();
        }
        stats
    }

    /// Tells the link the device's firmware (read by an operation, or known
    /// from the device record), so it can refuse commands the device lacks.
    /// A [`Operation::FirmwareVersion`] sets it by itself.
    pub fn set_firmware(&mut self, firmware: Firmware) {
        self.firmware = Some(firmware);
    }

    /// The firmware, when known.
    pub fn firmware(&self) -> Option<Firmware> {
        self.firmware
    }

    // ---- output ------------------------------------------------------

    /// The next event, if any.
    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// The next bytes to send, if any.
    pub fn poll_transmit(&mut self) -> Option<Transmit> {
        self.transmits.pop_front()
    }

    /// When [`handle_timeout`](Link::handle_timeout) should next be called.
    pub fn poll_timeout(&self) -> Option<Instant> {
        let reply = self
            .in_flight
            .as_ref()
            .map(|(f, _)| f.sent_at + self.config.timeout_for(&f.command));
        let partial = (!self.rx.is_empty() || self.out_of_step || self.bric_partial())
            .then(|| self.last_rx.map(|t| t + self.config.resync_gap))
            .flatten();
        match (reply, partial) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// Whether any token is still unconfirmed.
    pub fn has_pending_acks(&self) -> bool {
        !self.pending.is_empty()
    }
}
