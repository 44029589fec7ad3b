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
//! It does not know leg from splay, does not store anything, and does not
//! speak the SAP5, SAP6 or BRIC framings (see [`crate::ble`]).

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use crate::ble::{sap5, sap6, xble};
use crate::command::{Command, ExpectedReply};
use crate::firmware::Firmware;
use crate::model::DeviceModel;
use crate::ops::{OpStep, Operation, OperationError, OperationOutput, OperationState};
use crate::packet::{self, Calibration, Measurement, MemoryReply, Packet, Vector};
use crate::shot::{Reading, Shot};

/// Timing and retry settings. Use [`LinkConfig::for_model`]: the devices
/// differ (the table per family is in `firmware-notes/`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkConfig {
    /// How long to wait for a read's reply before sending it again.
    pub reply_timeout: Duration,
    /// How long to wait for a write's reply (its echo) before sending it
    /// again.
    pub write_timeout: Duration,
    /// How many times a command is sent before it fails.
    pub attempts: u32,
    /// A partial packet older than this is dropped: the device resends a
    /// whole packet every 5 s, so a stream that lost a byte realigns on the
    /// resend.
    pub resync_gap: Duration,
    /// SAP5 only: undo the firmware's spurious distance bit 16
    /// ([`sap5::correct_bit16`]). On by default; a per-device setting,
    /// since a later firmware may fix the bug (`firmware-notes/sap5.md`).
    pub sap5_bit16_fix: bool,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            reply_timeout: Duration::from_millis(1000),
            write_timeout: Duration::from_millis(1000),
            attempts: 3,
            resync_gap: Duration::from_millis(1000),
            sap5_bit16_fix: true,
        }
    }
}

impl LinkConfig {
    /// The settings for a device family:
    ///
    /// | family | read reply | write reply | source |
    /// |---|---|---|---|
    /// | A3 | 3 s | 3 s | `firmware-notes/distox-a3.md` (TopoDroid polls 16 × 200 ms) |
    /// | X310 | 1 s | 1 s | Hedgehog's choice; the reply comes within one SPP round trip |
    /// | DistoX-BLE | 2 s | 5 s | TopoDroid, `dev/distox_ble/DistoXBLEComm.java` |
    /// | SAP5, SAP6, BRIC | – | – | no command has a reply |
    ///
    /// Each command is sent at most three times.
    pub fn for_model(model: DeviceModel) -> Self {
        let (read, write) = match model {
            DeviceModel::A3 => (3000, 3000),
            DeviceModel::XBle => (2000, 5000),
            _ => (1000, 1000),
        };
        LinkConfig {
            reply_timeout: Duration::from_millis(read),
            write_timeout: Duration::from_millis(write),
            ..LinkConfig::default()
        }
    }

    /// How long to wait for the reply to `command`.
    pub fn timeout_for(&self, command: &Command) -> Duration {
        match command {
            Command::WriteMemory { .. } | Command::WriteBlock { .. } => self.write_timeout,
            _ => self.reply_timeout,
        }
    }
}

/// Proof that a data packet was handed to the application. Give it back to
/// [`Link::confirm`] once the packet is stored; only then is the ack sent.
#[derive(Debug, PartialEq, Eq, Hash)]
#[must_use = "the device is acknowledged only when the token is confirmed"]
pub struct AckToken {
    link: u64,
    id: u64,
    dedupe: DedupeState,
}

impl AckToken {
    /// The dedupe state the link will hold once this token is confirmed.
    /// Store it in the same transaction as the packet, and give it to
    /// [`Link::restore_dedupe`] after a restart.
    pub fn dedupe_state(&self) -> &DedupeState {
        &self.dedupe
    }
}

/// Identifies a shot within one device's stream, across restarts when the
/// dedupe state is restored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ShotId(pub u64);

/// Identifies a command or operation started by the application.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RequestId(pub u64);

/// What the link must remember across a restart to recognise the device's
/// resend of a packet that was already stored.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct DedupeState {
    /// The bytes of the last stored data packet (8 bytes classic, 17 BLE).
    pub last_packet: Option<Vec<u8>>,
    /// The next shot id to give out.
    pub next_shot: u64,
    /// The shot whose vector packet has not arrived yet (classic X310).
    pub awaiting_vector: Option<ShotId>,
}

/// Something the application must act on.
#[derive(Debug, PartialEq)]
#[non_exhaustive]
pub enum Event {
    /// A new shot. Store it (with `shot.raw`), then confirm the token.
    Shot {
        /// Confirm once stored.
        token: AckToken,
        /// This shot's id; a following [`Event::Vector`] names it.
        id: ShotId,
        /// The shot.
        shot: Shot,
        /// The inclination lies outside ±90° (kept, flagged as suspect).
        suspect: bool,
    },
    /// The X310 vector packet that follows a measurement. Store it with
    /// that shot, then confirm the token.
    Vector {
        /// Confirm once stored.
        token: AckToken,
        /// The shot it belongs to; `None` if no measurement preceded it
        /// (kept raw all the same).
        shot: Option<ShotId>,
        /// The vector.
        vector: Vector,
        /// Its 8 bytes.
        raw: [u8; 8],
    },
    /// A calibration reading (G, then M, each its own transaction). On
    /// DistoX-BLE both come at once and `m` is `Some`.
    Calibration {
        /// Confirm once stored.
        token: AckToken,
        /// The G packet, or the M packet on the classic link.
        reading: Calibration,
        /// The M packet when the framing carries both.
        m: Option<Calibration>,
        /// The bytes as received.
        raw: Vec<u8>,
    },
    /// A data packet of a type this crate does not know. It is acknowledged
    /// like any other once stored, so that it never blocks the device.
    UnknownData {
        /// Confirm once stored.
        token: AckToken,
        /// The bytes as received.
        raw: Vec<u8>,
        /// Why it did not decode.
        error: packet::DecodeError,
    },
    /// A command got its reply (or, for one-byte commands, was sent).
    CommandDone {
        /// The id [`Link::send_command`] returned.
        id: RequestId,
        /// The command.
        command: Command,
        /// The bytes the reply held (memory commands).
        reply: Option<Vec<u8>>,
    },
    /// A command or operation failed.
    RequestFailed {
        /// The id returned when it was started.
        id: RequestId,
        /// Why.
        error: OperationError,
    },
    /// An operation finished.
    OperationDone {
        /// The id [`Link::start_operation`] returned.
        id: RequestId,
        /// Its result.
        output: OperationOutput,
    },
    /// SAP5: two packets in a row came with the same sequence bit, so an
    /// odd number of packets was missed on the link (the SAP5 neither
    /// reads acks nor resends; `firmware-notes/sap5.md`). Nothing can
    /// bring them back; the surveyor should know.
    PossibleGap {
        /// The shot that came after the gap.
        after: ShotId,
    },
    /// Bytes were dropped: they are not a packet, or a reply came that no
    /// command asked for. Nothing acknowledged is ever dropped.
    Discarded {
        /// The bytes.
        bytes: Vec<u8>,
        /// Why.
        reason: StreamError,
    },
}

/// Why bytes were discarded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum StreamError {
    /// Byte 0 is no packet type: the stream is out of step until a pause.
    #[error("unknown packet type 0x{type_byte:02x}; skipping until the stream pauses")]
    UnknownType {
        /// The offending byte.
        type_byte: u8,
    },
    /// A packet was cut short and nothing followed.
    #[error("truncated packet: {got} of {expected} bytes, then silence")]
    Truncated {
        /// Bytes received.
        got: usize,
        /// Bytes a packet holds.
        expected: usize,
    },
    /// Skipped while out of step.
    #[error("skipped while out of step")]
    OutOfStep,
    /// A reply arrived that matches no command sent.
    #[error("reply for address 0x{address:04x} to a command that was not sent")]
    UnexpectedReply {
        /// The address it names.
        address: u16,
    },
    /// A reply did not decode.
    #[error("bad reply: {0}")]
    BadReply(packet::DecodeError),
    /// A notification that no DistoX-BLE message matches.
    #[error("bad DistoX-BLE notification: {0}")]
    BadNotification(xble::XbleError),
    /// A notification that is not a SAP6 record.
    #[error("bad SAP6 record: {0}")]
    BadSap6(sap6::Sap6Error),
}

/// Misuse of the link by the application.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The token was already confirmed or abandoned, or is from another link.
    #[error("unknown or already used ack token")]
    UnknownToken,
    /// The device does not support this command.
    #[error("{model} firmware {firmware:?} does not support {command:?}")]
    Unsupported {
        /// The model.
        model: DeviceModel,
        /// The firmware, if known.
        firmware: Option<Firmware>,
        /// The command.
        command: Command,
    },
}

/// Bytes to send to the device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Transmit {
    /// The bytes (for DistoX-BLE: one write, already framed).
    pub bytes: Vec<u8>,
    /// What they are.
    pub kind: TransmitKind,
}

/// What a [`Transmit`] carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransmitKind {
    /// An acknowledgement.
    Ack,
    /// A command (first send or retry).
    Command,
}

/// The link counts what it has seen, for the status line and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Data packets handed to the application.
    pub data_packets: u64,
    /// Resends recognised and not handed on again.
    pub duplicates: u64,
    /// Acknowledgements sent.
    pub acks: u64,
    /// Command retries.
    pub retries: u64,
    /// Bytes discarded.
    pub discarded_bytes: u64,
}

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
/// 1. **Input**: [`handle_bytes`](Link::handle_bytes) (classic stream) or
///    [`handle_notification`](Link::handle_notification) (DistoX-BLE), and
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
}

impl Link {
    /// A link to a device of `model` (A3, X310 or DistoX-BLE).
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
        self.stats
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

    /// Restores what a previous link had stored, so that a packet the
    /// device resends after a restart is acknowledged and not handed on a
    /// second time.
    pub fn restore_dedupe(&mut self, state: DedupeState) {
        self.last_data = state.last_packet.clone().map(|p| (p, LastData::Stored));
        self.next_shot = self.next_shot.max(state.next_shot);
        self.awaiting_vector = state.awaiting_vector;
        self.stored = state;
    }

    /// The dedupe state as of the last confirmed packet.
    pub fn dedupe_state(&self) -> DedupeState {
        self.stored.clone()
    }

    // ---- input -------------------------------------------------------

    /// Bytes from the classic serial stream, in any chunking.
    pub fn handle_bytes(&mut self, now: Instant, bytes: &[u8]) {
        self.expire_partial(now);
        if bytes.is_empty() {
            return;
        }
        self.last_rx = Some(now);
        if self.out_of_step {
            self.discard(bytes.to_vec(), StreamError::OutOfStep);
            return;
        }
        self.rx.extend_from_slice(bytes);
        while let Some(&b0) = self.rx.first() {
            let known = packet::is_data_type(b0) || b0 == packet::kind::MEMORY_REPLY;
            if !known {
                self.out_of_step = true;
                let bytes = std::mem::take(&mut self.rx);
                self.discard(bytes, StreamError::UnknownType { type_byte: b0 });
                return;
            }
            let Some(Ok(raw)) = self.rx.get(..packet::PACKET_LEN).map(<[u8; 8]>::try_from) else {
                return;
            };
            self.rx.drain(..8);
            let ack = vec![packet::ack_byte(raw[0])];
            self.handle_classic_packet(now, raw, ack);
        }
    }

    /// One BLE notification (a whole message): DistoX-BLE, SAP5 or SAP6,
    /// by the link's model.
    pub fn handle_notification(&mut self, now: Instant, notification: &[u8]) {
        self.last_rx = Some(now);
        match self.model {
            DeviceModel::Sap5 => return self.handle_sap5(now, notification),
            DeviceModel::Sap6 => return self.handle_sap6(notification),
            _ => {}
        }
        match xble::Notification::decode(notification) {
            Ok(xble::Notification::Shot {
                measurement,
                vector,
            }) => {
                let raw = notification.to_vec();
                let ack = xble::frame(&[packet::ack_byte(notification[1])]);
                let shot = Shot {
                    model: self.model,
                    raw: raw.clone(),
                    reading: Reading::Distox {
                        measurement,
                        vector: Some(vector),
                    },
                };
                let suspect = measurement.inclination_out_of_range();
                self.data(raw, ack, |token, link| {
                    let id = ShotId(link.next_shot);
                    link.next_shot += 1;
                    Event::Shot {
                        token,
                        id,
                        shot,
                        suspect,
                    }
                });
            }
            Ok(xble::Notification::Calibration { g, m }) => {
                let raw = notification.to_vec();
                let ack = xble::frame(&[packet::ack_byte(notification[1])]);
                self.data(raw.clone(), ack, |token, _| Event::Calibration {
                    token,
                    reading: g,
                    m: Some(m),
                    raw,
                });
            }
            Ok(xble::Notification::MemoryReply(r)) => {
                self.reply(now, r.address, r.data.to_vec(), notification)
            }
            Ok(xble::Notification::BlockReply { address, data }) => {
                self.reply(now, address, data, notification)
            }
            Err(e) => self.discard(notification.to_vec(), StreamError::BadNotification(e)),
        }
    }

    fn handle_sap5(&mut self, now: Instant, notification: &[u8]) {
        let Ok(raw) = <[u8; 8]>::try_from(notification) else {
            let got = notification.len();
            self.discard(
                notification.to_vec(),
                StreamError::Truncated {
                    got,
                    expected: packet::PACKET_LEN,
                },
            );
            return;
        };
        if raw[0] == packet::kind::MEMORY_REPLY || !packet::is_data_type(raw[0]) {
            return self.handle_classic_packet(now, raw, Vec::new());
        }
        let fixed = if self.config.sap5_bit16_fix {
            sap5::correct_bit16(raw).0
        } else {
            raw
        };
        match Measurement::decode(&fixed) {
            Ok(measurement) => {
                let model = self.model;
                let seq = raw[0] & 0x80 != 0;
                let is_repeat = self.last_data.as_ref().is_some_and(|(l, _)| *l == raw);
                let gap = !is_repeat && self.sap5_last_seq == Some(seq);
                if !is_repeat {
                    self.sap5_last_seq = Some(seq);
                }
                self.data(raw.to_vec(), Vec::new(), |token, link| {
                    let id = ShotId(link.next_shot);
                    link.next_shot += 1;
                    if gap {
                        link.events.push_back(Event::PossibleGap { after: id });
                    }
                    Event::Shot {
                        token,
                        id,
                        suspect: measurement.inclination_out_of_range(),
                        shot: Shot {
                            model,
                            raw: raw.to_vec(),
                            reading: Reading::Distox {
                                measurement,
                                vector: None,
                            },
                        },
                    }
                })
            }
            Err(_) => self.handle_classic_packet(now, raw, Vec::new()),
        }
    }

    fn handle_sap6(&mut self, notification: &[u8]) {
        let record = match sap6::Record::decode(notification) {
            Ok(r) => r,
            Err(e) => {
                self.discard(notification.to_vec(), StreamError::BadSap6(e));
                return;
            }
        };
        let raw = notification.to_vec();
        let model = self.model;
        self.data(raw.clone(), vec![record.ack()], |token, link| {
            let id = ShotId(link.next_shot);
            link.next_shot += 1;
            let shot = Shot {
                model,
                raw,
                reading: Reading::Sap6 {
                    seq: record.seq,
                    azimuth_deg: record.azimuth_deg,
                    inclination_deg: record.inclination_deg,
                    roll_deg: record.roll_deg,
                    distance_m: record.distance_m,
                },
            };
            let suspect = !shot.suspect().is_empty();
            Event::Shot {
                token,
                id,
                shot,
                suspect,
            }
        });
    }

    /// A new connection to the same device (after a dropped link): bytes of
    /// a packet cut off by the drop are discarded, a command waiting for its
    /// reply is sent again, and the dedupe memory is kept, so the device's
    /// resend of an unacknowledged packet is recognised.
    pub fn reconnected(&mut self, now: Instant) {
        self.out_of_step = false;
        if !self.rx.is_empty() {
            let bytes = std::mem::take(&mut self.rx);
            let got = bytes.len();
            self.discard(
                bytes,
                StreamError::Truncated {
                    got,
                    expected: packet::PACKET_LEN,
                },
            );
        }
        self.last_rx = None;
        if let Some((flight, _)) = &mut self.in_flight {
            flight.sent_at = now;
            let command = flight.command.clone();
            self.transmit_command(&command);
        }
    }

    /// Lets time pass: drops stale partial packets, retries or fails
    /// commands whose reply is overdue.
    pub fn handle_timeout(&mut self, now: Instant) {
        self.expire_partial(now);
        let overdue = self
            .in_flight
            .as_ref()
            .is_some_and(|(f, _)| now >= f.sent_at + self.config.timeout_for(&f.command));
        if !overdue {
            return;
        }
        let Some((mut flight, op)) = self.in_flight.take() else {
            return;
        };
        if flight.attempts < self.config.attempts {
            flight.attempts += 1;
            flight.sent_at = now;
            self.stats.retries += 1;
            self.transmit_command(&flight.command);
            self.in_flight = Some((flight, op));
        } else {
            self.events.push_back(Event::RequestFailed {
                id: flight.id,
                error: OperationError::Timeout {
                    command: flight.command,
                    attempts: flight.attempts,
                },
            });
            self.start_next(now);
        }
    }

    fn expire_partial(&mut self, now: Instant) {
        let Some(last) = self.last_rx else { return };
        if now < last + self.config.resync_gap {
            return;
        }
        self.out_of_step = false;
        if !self.rx.is_empty() {
            let bytes = std::mem::take(&mut self.rx);
            let got = bytes.len();
            self.discard(
                bytes,
                StreamError::Truncated {
                    got,
                    expected: packet::PACKET_LEN,
                },
            );
        }
    }

    fn discard(&mut self, bytes: Vec<u8>, reason: StreamError) {
        self.stats.discarded_bytes += bytes.len() as u64;
        self.events.push_back(Event::Discarded { bytes, reason });
    }

    fn handle_classic_packet(&mut self, now: Instant, raw: [u8; 8], ack: Vec<u8>) {
        let b0 = raw[0];
        if b0 == packet::kind::MEMORY_REPLY {
            match MemoryReply::decode(&raw) {
                Ok(r) => self.reply(now, r.address, r.data.to_vec(), &raw),
                Err(e) => self.discard(raw.to_vec(), StreamError::BadReply(e)),
            }
            return;
        }
        let model = self.model;
        match Packet::decode(&raw) {
            Ok(Packet::Measurement(measurement)) => {
                let vector_follows = model.sends_vector();
                self.data(raw.to_vec(), ack, |token, link| {
                    let id = ShotId(link.next_shot);
                    link.next_shot += 1;
                    link.awaiting_vector = vector_follows.then_some(id);
                    Event::Shot {
                        token,
                        id,
                        suspect: measurement.inclination_out_of_range(),
                        shot: Shot {
                            model,
                            raw: raw.to_vec(),
                            reading: Reading::Distox {
                                measurement,
                                vector: None,
                            },
                        },
                    }
                })
            }
            Ok(Packet::Vector(vector)) => self.data(raw.to_vec(), ack, |token, link| {
                let shot = link.awaiting_vector.take();
                Event::Vector {
                    token,
                    shot,
                    vector,
                    raw,
                }
            }),
            Ok(Packet::Calibration(reading)) => {
                self.data(raw.to_vec(), ack, |token, _| Event::Calibration {
                    token,
                    reading,
                    m: None,
                    raw: raw.to_vec(),
                })
            }
            // Taken above (with its own decode error); the same if it came here.
            Ok(Packet::MemoryReply(r)) => self.reply(now, r.address, r.data.to_vec(), &raw),
            Err(error) => self.data(raw.to_vec(), ack, |token, _| Event::UnknownData {
                token,
                raw: raw.to_vec(),
                error,
            }),
        }
    }

    /// The common path of every acknowledged packet: dedupe, then hand on
    /// with a token, holding the ack until the token is confirmed.
    fn data(
        &mut self,
        raw: Vec<u8>,
        ack: Vec<u8>,
        make: impl FnOnce(AckToken, &mut Link) -> Event,
    ) {
        if let Some((last, state)) = &self.last_data
            && *last == raw
        {
            self.stats.duplicates += 1;
            if matches!(state, LastData::Stored) && !ack.is_empty() {
                self.stats.acks += 1;
                self.transmits.push_back(Transmit {
                    bytes: ack,
                    kind: TransmitKind::Ack,
                });
            }
            // A resend of a packet still being stored: its ack follows the
            // confirmation.
            return;
        }
        let id = self.next_token;
        self.next_token += 1;
        self.stats.data_packets += 1;
        self.last_data = Some((raw.clone(), LastData::Pending(id)));
        self.pending.insert(
            id,
            PendingAck {
                ack,
                raw: raw.clone(),
            },
        );
        let placeholder = AckToken {
            link: self.link_id,
            id,
            dedupe: DedupeState::default(),
        };
        let mut event = make(placeholder, self);
        let dedupe = DedupeState {
            last_packet: Some(raw),
            next_shot: self.next_shot,
            awaiting_vector: self.awaiting_vector,
        };
        match &mut event {
            Event::Shot { token, .. }
            | Event::Vector { token, .. }
            | Event::Calibration { token, .. }
            | Event::UnknownData { token, .. } => token.dedupe = dedupe,
            _ => {}
        }
        self.events.push_back(event);
    }

    fn reply(&mut self, now: Instant, address: u16, data: Vec<u8>, raw: &[u8]) {
        let matches = self
            .in_flight
            .as_ref()
            .and_then(|(f, _)| match f.command.expected_reply() {
                ExpectedReply::Memory { address: a, verify } if a == address && data.len() == 4 => {
                    Some(verify.map(|v| v.to_vec()))
                }
                ExpectedReply::Block {
                    address: a,
                    len,
                    verify,
                } if a == address && data.len() == len as usize => Some(verify),
                _ => None,
            });
        let Some(verify) = matches else {
            self.discard(raw.to_vec(), StreamError::UnexpectedReply { address });
            return;
        };
        let Some((flight, op)) = self.in_flight.take() else {
            return;
        };
        if let Some(expected) = verify
            && expected != data
        {
            self.events.push_back(Event::RequestFailed {
                id: flight.id,
                error: OperationError::WriteMismatch {
                    address,
                    written: expected,
                    read_back: data,
                },
            });
            self.start_next(now);
            return;
        }
        match op {
            None => self.events.push_back(Event::CommandDone {
                id: flight.id,
                command: flight.command,
                reply: Some(data),
            }),
            Some(mut state) => match state.on_reply(address, &data) {
                OpStep::Next(command) => {
                    self.launch(
                        now,
                        Request {
                            id: flight.id,
                            command,
                            op: Some(state),
                            asked: None,
                        },
                    );
                    return;
                }
                OpStep::Done(output) => {
                    if let OperationOutput::Firmware(f) = output {
                        self.firmware = Some(f);
                    }
                    self.events.push_back(Event::OperationDone {
                        id: flight.id,
                        output,
                    });
                }
                OpStep::Failed(error) => self.events.push_back(Event::RequestFailed {
                    id: flight.id,
                    error,
                }),
            },
        }
        self.start_next(now);
    }

    // ---- application -----------------------------------------------

    /// The packet behind `token` is stored: release its acknowledgement.
    pub fn confirm(&mut self, token: AckToken) -> Result<(), LinkError> {
        if token.link != self.link_id {
            return Err(LinkError::UnknownToken);
        }
        let pending = self
            .pending
            .remove(&token.id)
            .ok_or(LinkError::UnknownToken)?;
        if let Some((raw, state)) = &mut self.last_data
            && matches!(state, LastData::Pending(id) if *id == token.id)
            && *raw == pending.raw
        {
            *state = LastData::Stored;
        }
        // Tokens may be confirmed out of order: the stored state only ever
        // moves forward.
        if self.stored_token.is_none_or(|t| token.id > t) {
            self.stored = token.dedupe;
            self.stored_token = Some(token.id);
        }
        if !pending.ack.is_empty() {
            self.stats.acks += 1;
            self.transmits.push_back(Transmit {
                bytes: pending.ack,
                kind: TransmitKind::Ack,
            });
        }
        Ok(())
    }

    /// Storing the packet behind `token` failed: no ack is sent, and the
    /// device's resend will be handed on again as new.
    pub fn abandon(&mut self, token: AckToken) -> Result<(), LinkError> {
        if token.link != self.link_id {
            return Err(LinkError::UnknownToken);
        }
        self.pending
            .remove(&token.id)
            .ok_or(LinkError::UnknownToken)?;
        if matches!(&self.last_data, Some((_, LastData::Pending(id))) if *id == token.id) {
            self.last_data = self
                .stored
                .last_packet
                .clone()
                .map(|p| (p, LastData::Stored));
            self.awaiting_vector = self.stored.awaiting_vector;
        }
        Ok(())
    }

    /// Queues a command. Commands are sent one at a time; one-byte commands
    /// complete when sent, memory commands when their reply arrives.
    pub fn send_command(&mut self, now: Instant, command: Command) -> Result<RequestId, LinkError> {
        if !command.supported_by(self.model, self.firmware) {
            return Err(LinkError::Unsupported {
                model: self.model,
                firmware: self.firmware,
                command,
            });
        }
        let id = self.request_id();
        self.enqueue(
            now,
            Request {
                id,
                command,
                op: None,
                asked: None,
            },
        );
        Ok(id)
    }

    /// Starts a higher-level operation (a sequence of memory commands).
    pub fn start_operation(&mut self, now: Instant, op: Operation) -> Result<RequestId, LinkError> {
        let asked = Some(op.clone());
        let (state, command) = OperationState::start(op, self.model, self.firmware, self.mtu)
            .map_err(|command| LinkError::Unsupported {
                model: self.model,
                firmware: self.firmware,
                command,
            })?;
        let id = self.request_id();
        self.enqueue(
            now,
            Request {
                id,
                command,
                op: Some(state),
                asked,
            },
        );
        Ok(id)
    }

    fn request_id(&mut self) -> RequestId {
        self.next_request += 1;
        RequestId(self.next_request)
    }

    fn enqueue(&mut self, now: Instant, request: Request) {
        self.queue.push_back(request);
        if self.in_flight.is_none() {
            self.start_next(now);
        }
    }

    fn start_next(&mut self, now: Instant) {
        while self.in_flight.is_none() {
            let Some(mut request) = self.queue.pop_front() else {
                return;
            };
            if let Some(op) = request.asked.take()
                && let Ok((state, command)) =
                    OperationState::start(op, self.model, self.firmware, self.mtu)
            {
                request.command = command;
                request.op = Some(state);
            }
            self.launch(now, request);
        }
    }

    fn launch(&mut self, now: Instant, request: Request) {
        self.transmit_command(&request.command);
        if request.command.expected_reply() == ExpectedReply::None {
            self.events.push_back(Event::CommandDone {
                id: request.id,
                command: request.command,
                reply: None,
            });
            return;
        }
        self.in_flight = Some((
            InFlight {
                id: request.id,
                command: request.command,
                sent_at: now,
                attempts: 1,
            },
            request.op,
        ));
    }

    fn transmit_command(&mut self, command: &Command) {
        // Every command was checked against the model when queued; one that
        // has no bytes on this model is never sent.
        let Some(bytes) = command.encode_for(self.model) else {
            return;
        };
        self.transmits.push_back(Transmit {
            bytes,
            kind: TransmitKind::Command,
        });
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
        let partial = (!self.rx.is_empty() || self.out_of_step)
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
