//! What the link hands the application: events, the ack token and the
//! dedupe state it carries, bytes to send, errors and counters.

use crate::ble::{bric, sap6, xble};
use crate::command::Command;
use crate::firmware::Firmware;
use crate::model::DeviceModel;
use crate::ops::{OperationError, OperationOutput};
use crate::packet::{self, Calibration, Vector};
use crate::shot::Shot;

/// Proof that a data packet was handed to the application. Give it back to
/// [`Link::confirm`](super::Link::confirm) once the packet is stored; only then is the ack sent.
#[derive(Debug, PartialEq, Eq, Hash)]
#[must_use = "the device is acknowledged only when the token is confirmed"]
pub struct AckToken {
    pub(super) link: u64,
    pub(super) id: u64,
    pub(super) dedupe: DedupeState,
}

impl AckToken {
    /// The dedupe state the link will hold once this token is confirmed.
    /// Store it in the same transaction as the packet, and give it to
    /// [`Link::restore_dedupe`](super::Link::restore_dedupe) after a restart.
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
        /// The id [`Link::send_command`](super::Link::send_command) returned.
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
        /// The id [`Link::start_operation`](super::Link::start_operation) returned.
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
    /// BRIC: the index of its regular shots jumped, so shots `first..=last`
    /// never arrived; the link has asked for them again (a Last Time write
    /// among the transmits), and each that comes is handed on once.
    LostShots {
        /// First missing index.
        first: u32,
        /// Last missing index.
        last: u32,
    },
    /// BRIC: the index went back (it restarts at 1 after "clear memory").
    IndexReset {
        /// The index before.
        previous: u32,
        /// The index now.
        now: u32,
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
    /// A BRIC message whose first byte names no record.
    #[error("a BRIC message with no record tag (first byte {tag:02x?})")]
    BricTag {
        /// The first byte, if there was one.
        tag: Option<u8>,
    },
    /// A BRIC record that does not decode.
    #[error("bad BRIC record: {0}")]
    BadBric(bric::BricError),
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
    /// The bytes (for DistoX-BLE: one write, already framed; for a
    /// [`TransmitKind::Gatt`], the operation's message).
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
    /// A GATT operation other than a command write
    /// ([`crate::ble::gatt::GattOp::encode`]): the BRIC's Last Time.
    Gatt,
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
