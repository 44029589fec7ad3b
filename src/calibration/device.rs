//! Talking to a device for calibration: its status (is calibration mode
//! on?), switching calibration mode, taking the G/M readings (or, for the
//! check before a trip, survey shots), and reading and writing the
//! coefficient block — one command at a time, each waited
//! for, through the protocol's [`Link`] on any [`Transport`].
//!
//! This is a short, synchronous conversation for `hedgehog calibrate`, not
//! the logging daemon: it runs the family's connect steps (GATT steps on a
//! message transport, then the reads), then does one thing. A survey shot
//! that arrives meanwhile is left unacknowledged, so the device keeps it
//! for the logger. It stores nothing itself: [`CalibrationLink::collect`]
//! hands each reading to its caller, who stores it before the ack leaves.

use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::coefficients::CoefficientBlock;
use distox_protocol::command::Command;
use distox_protocol::connect::{ConnectStep, connect_steps};
use distox_protocol::firmware::{Firmware, StatusWord};
use distox_protocol::link::{Event, Link, LinkConfig, RequestId};
use distox_protocol::ops::{Operation, OperationError, OperationOutput};
use distox_protocol::packet::{Calibration, Sensor};

use crate::transport::{self, Address, Framing, Transport, TransportError};

/// How long one command may take before the conversation gives up (the
/// link retries within it).
pub const COMMAND_TIMEOUT: Duration = Duration::from_secs(10);

/// How long the board is given to act on `30`/`31` before its status is
/// read back.
pub const MODE_SETTLE: Duration = Duration::from_millis(500);
/// How long its status may take to show the new mode.
pub const MODE_PATIENCE: Duration = Duration::from_secs(3);

/// Why a calibration conversation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationLinkError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The device does not do this.
    #[error("{device}: {what}")]
    Unsupported {
        /// The device.
        device: String,
        /// What it does not do.
        what: String,
    },
    /// A command or operation failed (no reply, a write that did not take).
    #[error("{device}: {error}")]
    Operation {
        /// The device.
        device: String,
        /// Why.
        error: OperationError,
    },
    /// Nothing came in time.
    #[error("{device}: {what} (waited {waited:?})")]
    Timeout {
        /// The device.
        device: String,
        /// What was awaited.
        what: String,
        /// How long.
        waited: Duration,
    },
    /// The device was told to switch calibration mode and its status says
    /// it did not.
    #[error(
        "{device}: told to {} calibration mode, but its status still says {}",
        if *wanted { "enter" } else { "leave" },
        if *wanted { "off" } else { "on" }
    )]
    ModeNotChanged {
        /// The device.
        device: String,
        /// The mode asked for.
        wanted: bool,
    },
    /// The M packet did not follow its G packet.
    #[error("{device}: calibration reading {index}: {what}")]
    Pairing {
        /// The device.
        device: String,
        /// 1-based reading number in this collection.
        index: usize,
        /// What came instead.
        what: String,
    },
    /// The caller could not store a reading or shot; it was not
    /// acknowledged.
    #[error("{device}: storing {what} {index}: {source}")]
    Store {
        /// The device.
        device: String,
        /// What was being stored ("calibration reading", "shot").
        what: &'static str,
        /// 1-based reading number.
        index: usize,
        /// Why.
        source: crate::store::StoreError,
    },
}

/// One G/M reading as the device sent it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceReading {
    /// The G packet.
    pub g: Calibration,
    /// The M packet.
    pub m: Calibration,
    /// The bytes of both, as received (one frame on a DistoX-BLE).
    pub raw: Vec<u8>,
}

/// A device open for calibration.
pub struct CalibrationLink {
    link: Link,
    transport: Box<dyn Transport>,
    messages: bool,
    pending: Vec<u8>,
    name: String,
    events: std::collections::VecDeque<Event>,
}

impl CalibrationLink {
    /// Opens `address` as a `model` and runs the family's connect steps
    /// (so the firmware, which sets the block's length and the status
    /// address, is known).
    pub fn open(address: &Address, model: DeviceModel) -> Result<Self, CalibrationLinkError> {
        // The BLE families' messages keep their bounds, as the daemon's do.
        let framing = if matches!(
            model,
            DeviceModel::XBle | DeviceModel::Sap5 | DeviceModel::Sap6 | DeviceModel::Bric
        ) {
            Framing::LengthPrefixed
        } else {
            Framing::Stream
        };
        let transport = transport::open(address, framing)?;
        Self::over(transport, model, &address.describe())
    }

    /// Runs the connect steps over a transport already open, the device
    /// named `name` in messages.
    pub fn over(
        transport: Box<dyn Transport>,
        model: DeviceModel,
        name: &str,
    ) -> Result<Self, CalibrationLinkError> {
        let mut c = CalibrationLink {
            link: Link::new(model, LinkConfig::for_model(model)),
            messages: transport.framing() == Framing::LengthPrefixed,
            transport,
            pending: Vec::new(),
            name: name.to_string(),
            events: Default::default(),
        };
        let now = Instant::now();
        c.link.reconnected(now);
        let mut started = Vec::new();
        for step in connect_steps(model, c.link.connect_context()) {
            match step {
                ConnectStep::Operation(op) => {
                    if let Ok(id) = c.link.start_operation(now, op) {
                        started.push(id);
                    }
                }
                other => {
                    if let (true, Some(op)) = (c.messages, other.gatt()) {
                        let bytes = framed(&op.encode());
                        c.transport.write(&bytes)?;
                    }
                }
            }
        }
        if let Some(mtu) = c.transport.mtu() {
            c.link.set_mtu(mtu);
        }
        for (k, id) in started.into_iter().enumerate() {
            // The first read, the firmware, must answer: it sets the
            // block's length and the status address, and a device that
            // does not answer it answers nothing. A later one that fails is
            // not fatal.
            let r = c.wait_for(id, "reading the firmware version");
            if k == 0 {
                r?;
            }
        }
        Ok(c)
    }

    /// The device's name as its address says it.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The firmware, as read at connect.
    pub fn firmware(&self) -> Option<Firmware> {
        self.link.firmware()
    }

    /// The model it was opened as.
    pub fn model(&self) -> DeviceModel {
        self.link.model()
    }

    /// Reads and writes once, waiting at most `wait`; new events are queued.
    fn pump(&mut self, wait: Duration) -> Result<(), CalibrationLinkError> {
        let mut buf = [0u8; 4096];
        let n = self.transport.read(&mut buf, wait)?;
        let now = Instant::now();
        if n > 0 {
            if self.messages {
                self.pending.extend_from_slice(&buf[..n]);
                for m in distox_protocol::framing::take_messages(&mut self.pending) {
                    self.link.handle_notification(now, &m);
                }
            } else {
                self.link.handle_bytes(now, &buf[..n]);
            }
        }
        self.link.handle_timeout(now);
        while let Some(e) = self.link.poll_event() {
            self.events.push_back(e);
        }
        while let Some(tx) = self.link.poll_transmit() {
            let bytes = if self.messages {
                framed(&tx.bytes)
            } else {
                tx.bytes
            };
            self.transport.write(&bytes)?;
        }
        Ok(())
    }

    /// Waits for request `id` to finish; its output (`None` for a command
    /// that completes when sent).
    fn wait_for(
        &mut self,
        id: RequestId,
        what: &str,
    ) -> Result<Option<OperationOutput>, CalibrationLinkError> {
        let start = Instant::now();
        loop {
            let mut kept = std::collections::VecDeque::new();
            let mut done = None;
            while let Some(e) = self.events.pop_front() {
                match e {
                    Event::OperationDone { id: i, output } if i == id => done = Some(Some(output)),
                    Event::CommandDone { id: i, .. } if i == id => done = Some(None),
                    Event::RequestFailed { id: i, error } if i == id => {
                        return Err(CalibrationLinkError::Operation {
                            device: self.name.clone(),
                            error,
                        });
                    }
                    other => kept.push_back(other),
                }
            }
            self.events = kept;
            if let Some(d) = done {
                return Ok(d);
            }
            if start.elapsed() > COMMAND_TIMEOUT {
                return Err(CalibrationLinkError::Timeout {
                    device: self.name.clone(),
                    what: what.to_string(),
                    waited: COMMAND_TIMEOUT,
                });
            }
            self.pump(Duration::from_millis(20))?;
        }
    }

    fn operation(
        &mut self,
        op: Operation,
        what: &str,
    ) -> Result<OperationOutput, CalibrationLinkError> {
        let id = self.link.start_operation(Instant::now(), op).map_err(|e| {
            CalibrationLinkError::Unsupported {
                device: self.name.clone(),
                what: e.to_string(),
            }
        })?;
        self.wait_for(id, what)?
            .ok_or_else(|| CalibrationLinkError::Operation {
                device: self.name.clone(),
                error: OperationError::Invalid(format!("{what}: no result")),
            })
    }

    /// Reads the status word (A3: the mode byte).
    pub fn status(&mut self) -> Result<StatusWord, CalibrationLinkError> {
        match self.operation(Operation::Status, "reading the status")? {
            OperationOutput::Status { status, .. } => Ok(status),
            other => Err(self.invalid(format!("status read gave {other:?}"))),
        }
    }

    fn invalid(&self, what: String) -> CalibrationLinkError {
        CalibrationLinkError::Operation {
            device: self.name.clone(),
            error: OperationError::Invalid(what),
        }
    }

    /// Switches calibration mode `on` or off: reads the status first and
    /// sends the command only when the mode differs, then reads it again
    /// and fails if the device did not follow. Returns the mode it was in.
    pub fn set_calibration_mode(&mut self, on: bool) -> Result<bool, CalibrationLinkError> {
        let before = self.status()?.calibration_mode();
        if before == on {
            return Ok(before);
        }
        let command = if on {
            Command::CalibrationOn
        } else {
            Command::CalibrationOff
        };
        let id = self
            .link
            .send_command(Instant::now(), command)
            .map_err(|e| CalibrationLinkError::Unsupported {
                device: self.name.clone(),
                what: e.to_string(),
            })?;
        self.wait_for(id, "switching calibration mode")?;
        // The board acts on the byte in its own time: half a second before
        // the first read-back (0.1 s is too short on an A3,
        // `firmware-notes/distox-a3.md`), then again until it shows.
        let settle = Instant::now();
        while settle.elapsed() < MODE_SETTLE {
            self.pump(Duration::from_millis(20))?;
        }
        loop {
            if self.status()?.calibration_mode() == on {
                return Ok(before);
            }
            if settle.elapsed() > MODE_PATIENCE {
                return Err(CalibrationLinkError::ModeNotChanged {
                    device: self.name.clone(),
                    wanted: on,
                });
            }
            self.pump(Duration::from_millis(100))?;
        }
    }

    /// Reads the coefficient block (52 bytes from firmware 2.3 and on the
    /// DistoX-BLE, 48 on the A3 and older X310s).
    pub fn read_coefficients(&mut self) -> Result<CoefficientBlock, CalibrationLinkError> {
        match self.operation(Operation::ReadCoefficients, "reading the coefficients")? {
            OperationOutput::Coefficients(b) => Ok(b),
            other => Err(self.invalid(format!("coefficient read gave {other:?}"))),
        }
    }

    /// Reads `len` bytes of the device's memory from `address` (four bytes
    /// a command on the classic devices, `3D` blocks on the DistoX-BLE; the
    /// link retries a read that gets no reply or a wrong one).
    pub fn read_memory(&mut self, address: u16, len: u16) -> Result<Vec<u8>, CalibrationLinkError> {
        let what = format!("reading memory at {address:#06x}");
        match self.operation(Operation::ReadMemory { address, len }, &what)? {
            OperationOutput::Memory { data, .. } => Ok(data),
            other => Err(self.invalid(format!("{what} gave {other:?}"))),
        }
    }

    /// Writes the coefficient block (four bytes a write on the classic
    /// devices, each checked against the read reply that answers it; on the
    /// DistoX-BLE in `3E` blocks cut to the link's MTU), then reads the
    /// whole block back and compares. Returns the block read back.
    pub fn write_coefficients(
        &mut self,
        block: &CoefficientBlock,
    ) -> Result<CoefficientBlock, CalibrationLinkError> {
        match self.operation(
            Operation::WriteCoefficients(block.clone()),
            "writing the coefficients",
        )? {
            OperationOutput::CoefficientsWritten => {}
            other => return Err(self.invalid(format!("coefficient write gave {other:?}"))),
        }
        let back = self.read_coefficients()?;
        let n = block.as_bytes().len().min(back.as_bytes().len());
        if back.as_bytes()[..n] != block.as_bytes()[..n] {
            return Err(CalibrationLinkError::Operation {
                device: self.name.clone(),
                error: OperationError::WriteMismatch {
                    address: distox_protocol::firmware::address::COEFFICIENTS,
                    written: block.as_bytes().to_vec(),
                    read_back: back.as_bytes().to_vec(),
                },
            });
        }
        Ok(back)
    }

    /// Takes `count` G/M readings (calibration mode must be on). Each
    /// packet event — a G or an M packet on the classic link, both at once
    /// on the DistoX-BLE — goes to `store` as it comes, and is acknowledged
    /// only once `store` says it is stored (as the logger stores every
    /// data packet). Waits at most `patience` for each packet; `progress`
    /// hears the number of whole readings so far.
    pub fn collect(
        &mut self,
        count: usize,
        patience: Duration,
        mut store: impl FnMut(
            &[Calibration],
            &[u8],
            &distox_protocol::link::DedupeState,
        ) -> Result<(), crate::store::StoreError>,
        mut progress: impl FnMut(usize),
    ) -> Result<Vec<DeviceReading>, CalibrationLinkError> {
        let mut out = Vec::new();
        let mut g: Option<(Calibration, Vec<u8>)> = None;
        let mut since = Instant::now();
        while out.len() < count {
            let Some(e) = self.events.pop_front() else {
                if since.elapsed() > patience {
                    return Err(CalibrationLinkError::Timeout {
                        device: self.name.clone(),
                        what: format!(
                            "calibration reading {} of {count} did not come",
                            out.len() + 1
                        ),
                        waited: patience,
                    });
                }
                self.pump(Duration::from_millis(20))?;
                continue;
            };
            let Event::Calibration {
                token,
                reading,
                m,
                raw,
            } = e
            else {
                // A survey shot (or anything else) is left for the logger.
                if let Some(token) = event_token(e) {
                    let _ = self.link.abandon(token);
                }
                continue;
            };
            let index = out.len() + 1;
            let pairing = |what: &str| CalibrationLinkError::Pairing {
                device: self.name.clone(),
                index,
                what: what.to_string(),
            };
            let done = match (reading.sensor, m, g.take()) {
                (Sensor::G, Some(m), None) => Some(DeviceReading {
                    g: reading,
                    m,
                    raw: raw.clone(),
                }),
                (Sensor::G, None, None) => {
                    g = Some((reading, raw.clone()));
                    None
                }
                (Sensor::M, None, Some((gp, graw))) => Some(DeviceReading {
                    g: gp,
                    m: reading,
                    raw: [graw, raw.clone()].concat(),
                }),
                (Sensor::G, _, Some(_)) => {
                    let _ = self.link.abandon(token);
                    return Err(pairing("a G packet came after a G packet with no M"));
                }
                _ => {
                    let _ = self.link.abandon(token);
                    return Err(pairing("an M packet came with no G before it"));
                }
            };
            let packets: Vec<Calibration> = match &done {
                Some(p) if p.raw == raw => vec![p.g, p.m],
                Some(p) => vec![p.m],
                None => vec![reading],
            };
            if let Err(source) = store(&packets, &raw, token.dedupe_state()) {
                let _ = self.link.abandon(token);
                return Err(CalibrationLinkError::Store {
                    device: self.name.clone(),
                    what: "calibration reading",
                    index,
                    source,
                });
            }
            let _ = self.link.confirm(token);
            if let Some(p) = done {
                out.push(p);
                progress(out.len());
            }
            since = Instant::now();
            // Send the ack now.
            self.pump(Duration::from_millis(1))?;
        }
        Ok(out)
    }
}

/// A survey shot taken during a calibration conversation (the check before
/// a trip), as it arrives: the measurement, then (X310) its vector.
#[derive(Debug, Clone, Copy)]
pub enum TakenPacket<'a> {
    /// Shot `step` (1-based) arrived.
    Shot {
        /// Its place among the shots taken.
        step: usize,
        /// The shot.
        shot: &'a distox_protocol::shot::Shot,
    },
    /// The vector packet of shot `step`, and the roll it completes.
    Vector {
        /// The shot it belongs to.
        step: usize,
        /// The vector.
        vector: &'a distox_protocol::packet::Vector,
        /// The shot's roll with it.
        roll_deg: Option<f64>,
    },
}

impl CalibrationLink {
    /// Takes `count` survey shots (calibration mode off), each handed to
    /// `store` as its packets come — the measurement, then on the X310 its
    /// vector — and acknowledged only once `store` says it is stored. A
    /// shot is complete with its vector where the device sends one apart.
    /// Waits at most `patience` for each packet; `progress` hears the
    /// number of complete shots so far. Calibration readings that come
    /// meanwhile are left unacknowledged.
    pub fn take_shots(
        &mut self,
        count: usize,
        patience: Duration,
        mut store: impl FnMut(
            TakenPacket<'_>,
            &distox_protocol::link::DedupeState,
        ) -> Result<(), crate::store::StoreError>,
        mut progress: impl FnMut(usize),
    ) -> Result<Vec<distox_protocol::shot::Shot>, CalibrationLinkError> {
        let apart = self.link.model().sends_vector();
        let mut out: Vec<distox_protocol::shot::Shot> = Vec::new();
        // A shot waiting for its vector.
        let mut open: Option<distox_protocol::shot::Shot> = None;
        let mut since = Instant::now();
        while out.len() < count {
            let Some(e) = self.events.pop_front() else {
                if since.elapsed() > patience {
                    return Err(CalibrationLinkError::Timeout {
                        device: self.name.clone(),
                        what: format!(
                            "shot {} of {count}{} did not come",
                            out.len() + 1,
                            if open.is_some() {
                                "'s vector packet"
                            } else {
                                ""
                            }
                        ),
                        waited: patience,
                    });
                }
                self.pump(Duration::from_millis(20))?;
                continue;
            };
            let step = out.len() + 1;
            let (token, done) = match e {
                Event::Shot { token, shot, .. } => {
                    if let Some(s) = open.take() {
                        // The vector never came: the shot stands as it is.
                        out.push(s);
                        progress(out.len());
                        if out.len() == count {
                            let _ = self.link.abandon(token);
                            break;
                        }
                    }
                    let step = out.len() + 1;
                    let r = store(
                        TakenPacket::Shot { step, shot: &shot },
                        token.dedupe_state(),
                    );
                    let token = self.kept_or_abandoned(token, step, r)?;
                    if apart && shot.vector().is_none() {
                        open = Some(shot);
                        (token, None)
                    } else {
                        (token, Some(shot))
                    }
                }
                Event::Vector { token, vector, .. } => match open.take() {
                    Some(s) => {
                        let roll_deg = s.roll_deg_with(&vector);
                        let r = store(
                            TakenPacket::Vector {
                                step,
                                vector: &vector,
                                roll_deg,
                            },
                            token.dedupe_state(),
                        );
                        (self.kept_or_abandoned(token, step, r)?, Some(s))
                    }
                    None => {
                        // A vector with no shot of ours before it.
                        let _ = self.link.abandon(token);
                        continue;
                    }
                },
                other => {
                    if let Some(token) = event_token(other) {
                        let _ = self.link.abandon(token);
                    }
                    continue;
                }
            };
            let _ = self.link.confirm(token);
            if let Some(s) = done {
                out.push(s);
                progress(out.len());
            }
            since = Instant::now();
            self.pump(Duration::from_millis(1))?;
        }
        Ok(out)
    }
}

impl CalibrationLink {
    /// `token` back when its packet of shot `step` was stored (`r`); else
    /// the packet is left unacknowledged and the error says which shot.
    fn kept_or_abandoned(
        &mut self,
        token: distox_protocol::AckToken,
        step: usize,
        r: Result<(), crate::store::StoreError>,
    ) -> Result<distox_protocol::AckToken, CalibrationLinkError> {
        match r {
            Ok(()) => Ok(token),
            Err(source) => {
                let _ = self.link.abandon(token);
                Err(CalibrationLinkError::Store {
                    device: self.name.clone(),
                    what: "shot",
                    index: step,
                    source,
                })
            }
        }
    }

    /// BRIC: asks for every shot it keeps (Last Time moved before any
    /// measurement: the device sends its whole memory again, oldest
    /// first), then takes the shots until none has come for `quiet`;
    /// `progress` hears the count. The BLE stack confirms a BRIC's
    /// indications itself, so nothing is held back. Other families: an
    /// error.
    pub fn bric_everything(
        &mut self,
        quiet: Duration,
        mut progress: impl FnMut(usize),
    ) -> Result<Vec<distox_protocol::shot::Shot>, CalibrationLinkError> {
        if self.link.model() != DeviceModel::Bric {
            return Err(CalibrationLinkError::Unsupported {
                device: self.name.clone(),
                what: "only a BRIC is asked for its shots through Last Time".into(),
            });
        }
        let before_any = distox_protocol::ble::bric::BricTime {
            year: 2000,
            month: 1,
            day: 1,
            hour: 0,
            minute: 0,
            second: 0,
            centisecond: 0,
        };
        let op = distox_protocol::ble::gatt::GattOp::Write {
            characteristic: distox_protocol::ble::bric::LAST_TIME.to_string(),
            value: distox_protocol::ble::bric::encode_last_time(before_any),
        };
        self.transport.write(&framed(&op.encode()))?;
        let mut out = Vec::new();
        let mut since = Instant::now();
        loop {
            while let Some(e) = self.events.pop_front() {
                if let Event::Shot { token, shot, .. } = e {
                    let _ = self.link.confirm(token);
                    out.push(shot);
                    progress(out.len());
                    since = Instant::now();
                } else if let Some(token) = event_token(e) {
                    let _ = self.link.abandon(token);
                }
            }
            if since.elapsed() > quiet {
                return Ok(out);
            }
            self.pump(Duration::from_millis(20))?;
        }
    }
}

/// The ack token an event carries, if any.
fn event_token(e: Event) -> Option<distox_protocol::AckToken> {
    match e {
        Event::Shot { token, .. }
        | Event::Vector { token, .. }
        | Event::Calibration { token, .. }
        | Event::UnknownData { token, .. } => Some(token),
        _ => None,
    }
}

/// A message as the length-prefixed framing carries it (a message too
/// long to frame is a protocol bug; it goes as it is, and the device
/// ignores it).
fn framed(bytes: &[u8]) -> Vec<u8> {
    distox_protocol::framing::frame_message(bytes).unwrap_or_else(|| bytes.to_vec())
}
