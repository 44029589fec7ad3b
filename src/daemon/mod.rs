//! The logging daemon: one loop per device that drives the protocol link
//! over a transport, hands every data packet to the store thread, and
//! releases the ack only once the store says it is committed.
//!
//! It reconnects by itself with backoff when the link drops, restores the
//! link's duplicate memory from the station log at start (so a packet the
//! device resends after a crash is re-acked, not stored twice), journals
//! every chunk in and out, and on stop finishes the packet in hand.
//! It does not decide legs or stations, and never touches the UI; the live
//! view reaches it through [`DeviceCommand`]s and reads its [`Status`].

pub mod session;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::connect::{ConnectContext, ConnectStep, connect_steps};
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_protocol::ops::OperationOutput;

use crate::store::edit::Edit;
use crate::store::writer::{StoreWriter, WriterGone};
use crate::store::{DeviceId, JournalEntry, NewShot, SessionId, StoreError, TripId, now_utc};
use crate::survey::legs::{Decision, LegDetector, LegRules, Naming, Reading};
use crate::transport::{self, Address, Framing, Transport, TransportError};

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

/// What the daemon tells the surveyor, one line each.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Connected to the device.
    Connected {
        /// Where.
        address: String,
    },
    /// The device said who it is.
    Device {
        /// Firmware.
        firmware: String,
        /// Status word, when read.
        status: Option<String>,
    },
    /// A shot is stored and acknowledged.
    Shot {
        /// How many this run.
        count: u64,
        /// Distance.
        distance_m: f64,
        /// Azimuth.
        azimuth_deg: f64,
        /// Inclination.
        inclination_deg: f64,
        /// Suspect.
        suspect: bool,
    },
    /// The link dropped or could not be opened; retrying.
    Reconnecting {
        /// Why.
        reason: String,
        /// When the next try is.
        retry_in: Duration,
    },
    /// Leg detection made a leg.
    Leg {
        /// From station.
        from: String,
        /// To station.
        to: String,
        /// A backsight of the previous leg.
        backsight: bool,
    },
    /// A scan run opened (`Some`) or closed (`None`).
    Scan {
        /// The run.
        run: Option<i64>,
        /// The host triggers the shots.
        driven: bool,
    },
    /// Shots arrive in a steady stream: perhaps a scan the surveyor has not
    /// marked.
    ScanProposed {
        /// The first shot of the stream.
        first_shot: i64,
    },
    /// Leg detection recognised a scan no one opened (`Some`: from that
    /// shot on, a sweep; its resting spots make no legs), or the stream left
    /// it (`None`).
    ScanRecognised {
        /// The first shot of the sweep.
        first_shot: Option<i64>,
    },
    /// A leg made earlier was a resting sweep after all: its shots are
    /// splays again.
    Unleg {
        /// Its shots.
        shots: Vec<i64>,
        /// Whose splays they are.
        station: String,
    },
    /// Bytes dropped by the link (logged; nothing stored is lost).
    Discarded {
        /// Why.
        reason: String,
    },
    /// The current station was set from outside (live view, CLI).
    CurrentStation(String),
    /// The caver named the station the next leg reaches (`None`: it is
    /// numbered).
    NextStation(Option<String>),
    /// The device's serial number, read at connect.
    Serial(u16),
    /// Something failed that the surveyor should know.
    Warning(String),
    /// The station log is busy (another program holds it): the shot was
    /// not stored and not acknowledged; the device keeps it and sends it
    /// again, and the daemon tries again.
    StoreBusy(String),
    /// This device is no longer logging, for good (the station log failed
    /// in a way that retrying does not mend): the device keeps its last
    /// unacknowledged shots.
    Stopped(String),
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Connected { address } => write!(f, "connected to {address}"),
            Status::Serial(n) => write!(f, "device serial number {n}"),
            Status::Device { firmware, status } => {
                write!(f, "device firmware {firmware}")?;
                if let Some(s) = status {
                    write!(f, ", {s}")?;
                }
                Ok(())
            }
            Status::Shot {
                count,
                distance_m,
                azimuth_deg,
                inclination_deg,
                suspect,
            } => write!(
                f,
                "shot {count:>5}  {distance_m:>8.3} m  {azimuth_deg:>7.2}°  {inclination_deg:>+7.2}°{}",
                if *suspect { "  SUSPECT" } else { "" }
            ),
            Status::Reconnecting { reason, retry_in } => {
                write!(
                    f,
                    "{reason}; reconnecting in {:.1} s",
                    retry_in.as_secs_f64()
                )
            }
            Status::Leg {
                from,
                to,
                backsight,
            } => {
                write!(
                    f,
                    "leg {from} → {to}{}",
                    if *backsight { " (backsight)" } else { "" }
                )
            }
            Status::Scan {
                run: Some(r),
                driven,
            } => {
                write!(
                    f,
                    "scan run {r} open{}: every shot is a splay",
                    if *driven { ", host-driven" } else { "" }
                )
            }
            Status::Scan { run: None, .. } => write!(f, "scan run closed"),
            Status::ScanProposed { first_shot } => write!(
                f,
                "shots arrive every 1-2.5 s since shot {first_shot}: if this is a scan, confirm it with `hedgehog scan mark --from {first_shot}` (no legs are made of it)"
            ),
            Status::ScanRecognised {
                first_shot: Some(s),
            } => write!(
                f,
                "scan recognised from shot {s}: a sweep, whose resting spots make no legs"
            ),
            Status::ScanRecognised { first_shot: None } => write!(f, "recognised scan ended"),
            Status::Unleg { shots, station } => write!(
                f,
                "not a leg after all: shots {} are splays of {station} (a resting sweep)",
                shots
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Status::Discarded { reason } => write!(f, "discarded bytes: {reason}"),
            Status::CurrentStation(c) => write!(f, "current station set to {c}"),
            Status::NextStation(Some(n)) => write!(f, "next station will be {n}"),
            Status::NextStation(None) => write!(f, "next station: numbered"),
            Status::Warning(w) => write!(f, "warning: {w}"),
            Status::StoreBusy(why) => write!(
                f,
                "station log busy ({why}): shot not stored yet; the device keeps it and sends it again"
            ),
            Status::Stopped(why) => {
                write!(f, "not logging: {why}; the device keeps its last shots")
            }
        }
    }
}

/// What the surveyor asks of a connected device (the live view's device
/// panel). The link refuses what the model or firmware cannot do (X310
/// before 2.3, A3), and the daemon says so as a [`Status::Warning`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceCommand {
    /// Switch the laser on.
    LaserOn,
    /// Switch the laser off.
    LaserOff,
    /// Take a measurement now.
    TakeShot,
    /// The scan leg detection recognised is none: its last resting run is
    /// a leg after all (for leg detection, not the device).
    NotAScan,
}

impl std::fmt::Display for DeviceCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DeviceCommand::LaserOn => "laser on",
            DeviceCommand::LaserOff => "laser off",
            DeviceCommand::TakeShot => "take a shot",
            DeviceCommand::NotAScan => "not a scan",
        })
    }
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

struct Run<'a> {
    spec: &'a DeviceSpec,
    writer: StoreWriter,
    device: DeviceId,
    trip: TripId,
    session: Option<SessionId>,
    session_start: Instant,
    journal: Vec<JournalEntry>,
    last_flush: Instant,
    summary: RunSummary,
    detector: LegDetector,
    arrivals: std::collections::VecDeque<(Instant, crate::store::ShotRowId)>,
    /// Arrival times are seconds since this.
    clock: Instant,
    /// The scan leg detection recognises the stream to be in.
    recognised: Option<i64>,
    proposed_scan: bool,
    scan: Option<(i64, Option<u32>)>,
    scan_checked: Instant,
    /// The next station's name as the station log had it when last read
    /// or written.
    next_seen: Option<String>,
    driver: Option<distox_protocol::scan::ScanDriver>,
    commands: Option<std::sync::mpsc::Receiver<DeviceCommand>>,
}

impl Run<'_> {
    /// Feeds a stored shot to leg detection and stores the decisions (after
    /// the ack: they are edits, not the shot).
    fn detect_legs(
        &mut self,
        row: crate::store::ShotRowId,
        scan: bool,
        shot: &distox_protocol::Shot,
        status: &mut impl FnMut(Status),
    ) {
        // A steady stream of shots with no pauses looks like a scan: say so
        // once, and let the surveyor confirm it.
        let now = Instant::now();
        self.arrivals.push_back((now, row));
        while self.arrivals.len() > 6 {
            self.arrivals.pop_front();
        }
        let steady = self.arrivals.len() == 6
            && self
                .arrivals
                .iter()
                .zip(self.arrivals.iter().skip(1))
                .all(|(a, b)| (1.0..=2.5).contains(&(b.0 - a.0).as_secs_f64()));
        if steady && !scan && !self.proposed_scan {
            self.proposed_scan = true;
            status(Status::ScanProposed {
                first_shot: self.arrivals[0].1.0,
            });
        } else if !steady {
            self.proposed_scan = false;
        }
        let decisions = self.detector.push(Reading {
            id: row.0,
            distance_m: shot.distance_m(),
            azimuth_deg: shot.azimuth_deg(),
            inclination_deg: shot.inclination_deg(),
            scan,
            at_s: Some(now.duration_since(self.clock).as_secs_f64()),
        });
        self.follow_next_station();
        let recognised = self.detector.recognised_scan();
        if recognised != self.recognised {
            self.recognised = recognised;
            status(Status::ScanRecognised {
                first_shot: recognised,
            });
        }
        self.store_decisions(decisions, status);
    }

    /// The surveyor says the recognised scan is none (the live view's
    /// "not a scan: the last rest is a leg"): leg detection revises, and
    /// the revisions are stored.
    fn not_a_scan(&mut self, status: &mut impl FnMut(Status)) {
        let decisions = self.detector.not_a_scan();
        self.follow_next_station();
        if decisions.is_empty() {
            status(Status::Warning(
                "not a scan: no resting run to make a leg of; agreeing shots make legs again until this sweep ends".into(),
            ));
        }
        self.store_decisions(decisions, status);
    }

    /// A leg took the next station's name, or a revision gave it back:
    /// the station log follows (unless the caver named another meanwhile).
    fn follow_next_station(&mut self) {
        let now = self.detector.next_station().map(str::to_string);
        if now == self.next_seen {
            return;
        }
        let was = std::mem::replace(&mut self.next_seen, now.clone());
        let trip = self.trip;
        let _ = self.writer.send(move |s| {
            if let Err(e) = s.follow_next_station(trip, was.as_deref(), now.as_deref()) {
                eprintln!("hedgehog: storing the next station's name failed: {e}");
            }
        });
    }

    /// Says and stores leg detection's decisions (after the ack: they are
    /// edits, not the shot).
    fn store_decisions(&mut self, decisions: Vec<Decision>, status: &mut impl FnMut(Status)) {
        for d in &decisions {
            if let Decision::Leg {
                from,
                to,
                backsight,
                ..
            } = d
            {
                status(Status::Leg {
                    from: from.clone(),
                    to: to.clone(),
                    backsight: *backsight,
                });
            }
            if let Decision::Unleg { shots, station, .. } = d {
                status(Status::Unleg {
                    shots: shots.clone(),
                    station: station.clone(),
                });
            }
        }
        let trip = self.trip;
        let _ = self.writer.send(move |s| {
            for d in decisions {
                // A busy log is waited out (the shots are stored already;
                // this is where they go): up to two minutes, then said.
                let give_up = Instant::now() + Duration::from_secs(120);
                let r = loop {
                    let r = store_decision(s, trip, d.clone());
                    match &r {
                        Err(e) if e.is_transient() && Instant::now() < give_up => {
                            std::thread::sleep(Duration::from_millis(200));
                        }
                        _ => break r,
                    }
                };
                if let Err(e) = r {
                    eprintln!("hedgehog: storing a leg decision failed: {e}");
                }
            }
        });
    }

    fn journal(&mut self, from_device: bool, bytes: &[u8], note: Option<String>) {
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
    fn stored<T: Send + 'static>(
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
    fn flush_journal(&mut self) -> Result<(), DaemonError> {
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
}

/// Station numbers the logger counts on from: anything at or above is a
/// name, not a count (no survey reaches it, and `+ 1` cannot overflow).
const NAMING_LIMIT: u64 = 1_000_000_000_000_000_000;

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
    let trip_name = spec.trip.clone();
    let addr2 = address.clone();
    let prefix = spec.station_prefix.clone();
    let (device, trip, dedupe, current, next_number, window) =
        writer.call(move |s| -> Result<_, StoreError> {
            let d = s.device(model, &addr2)?;
            let t = s.trip_for_logging(&trip_name)?;
            // New stations get names free in the whole cave: day 2's
            // logger must not call its first new station day 1's `1`.
            let cave = s.cave_station_names()?;
            let mut next = cave
                .iter()
                .filter_map(|(_, n)| {
                    n.strip_prefix(prefix.as_str())
                        .and_then(|n| n.parse::<u64>().ok())
                })
                // A station named with a number near u64::MAX is not part
                // of the count (counting on from it would overflow).
                .filter(|n| *n < NAMING_LIMIT)
                .max()
                .map_or(1, |m| m + 1);
            let current = match s.current_station(t)? {
                Some(c) => s.station_name(c)?,
                // The first trip of a cave starts at its 0.
                None if !cave.iter().any(|(_, n)| *n == format!("{prefix}0")) => {
                    format!("{prefix}0")
                }
                // A later trip that was not told where it starts: at a new
                // station, not silently at the cave's 0.
                None => {
                    let n = format!("{prefix}{next}");
                    next = next.saturating_add(1);
                    n
                }
            };
            let window = s.open_window(t, d, 4)?;
            Ok((d, t, s.dedupe_state(d)?, current, next, window))
        })??;
    let mut detector = LegDetector::new(
        spec.legs.clone(),
        &current,
        Naming {
            prefix: spec.station_prefix.clone(),
            next: next_number,
        },
    );
    detector.prime(window.iter().map(|r| Reading {
        id: r.id.0,
        distance_m: r.distance_m,
        azimuth_deg: r.azimuth_deg,
        inclination_deg: r.inclination_deg,
        scan: r.scan_run.is_some(),
        at_s: None,
    }));
    let mut link = Link::new(model, LinkConfig::for_model(model));
    if let Some(d) = dedupe {
        link.restore_dedupe(d);
    }
    let mut run = Run {
        spec,
        writer,
        device,
        trip,
        session: None,
        session_start: Instant::now(),
        journal: Vec::new(),
        last_flush: Instant::now(),
        summary: RunSummary::default(),
        detector,
        arrivals: std::collections::VecDeque::new(),
        clock: Instant::now(),
        recognised: None,
        proposed_scan: false,
        scan: None,
        scan_checked: Instant::now() - Duration::from_secs(10),
        next_seen: None,
        driver: None,
        commands,
    };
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
        let outcome = if model == DeviceModel::Bric {
            connected_bric(&mut run, t, &stop, &mut status)
        } else {
            connected(&mut run, &mut link, t, &stop, &mut status)
        };
        match outcome {
            Ok(()) => break,
            Err(Dropped::Link(reason)) => {
                run.flush_journal()?;
                drop_commands(&run, &mut status);
                status(Status::Reconnecting {
                    reason,
                    retry_in: backoff,
                });
                sleep_unless(&stop, backoff);
            }
            Err(Dropped::Busy(why)) => {
                // Only the BRIC loop gets here: its shots come again once
                // it is connected anew (Last Time).
                status(Status::StoreBusy(why));
                run.flush_journal()?;
                drop_commands(&run, &mut status);
                sleep_unless(&stop, backoff);
            }
            Err(Dropped::Fatal(e)) => {
                let _ = run.flush_journal();
                return Err(e);
            }
        }
    }
    run.flush_journal()?;
    run.summary.duplicates = link.stats().duplicates;
    Ok(run.summary)
}

/// Commands that came while the link was down: said, not kept (a shot
/// taken minutes later would surprise the surveyor).
fn drop_commands(run: &Run<'_>, status: &mut impl FnMut(Status)) {
    if let Some(rx) = &run.commands {
        while let Ok(c) = rx.try_recv() {
            status(Status::Warning(format!("{c}: not connected")));
        }
    }
}

/// Sends the surveyor's commands to the device (and carries out those for
/// leg detection).
fn send_commands(
    run: &mut Run<'_>,
    link: &mut Link,
    now: Instant,
    status: &mut impl FnMut(Status),
) {
    use distox_protocol::command::Command;
    let Some(rx) = &run.commands else { return };
    let cmds: Vec<DeviceCommand> = rx.try_iter().collect();
    for c in cmds {
        let cmd = match c {
            DeviceCommand::LaserOn => Command::LaserOn,
            DeviceCommand::LaserOff => Command::LaserOff,
            DeviceCommand::TakeShot => Command::TriggerMeasurement,
            DeviceCommand::NotAScan => {
                run.not_a_scan(status);
                continue;
            }
        };
        if let Err(e) = link.send_command(now, cmd) {
            status(Status::Warning(format!("{c}: {e}")));
        }
    }
}

fn sleep_unless(stop: &AtomicBool, d: Duration) {
    let end = Instant::now() + d;
    while Instant::now() < end && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
}

enum Dropped {
    Link(String),
    /// The station log was busy: nothing was acked, the link goes on and
    /// the device sends the shot again.
    Busy(String),
    Fatal(DaemonError),
}

impl From<DaemonError> for Dropped {
    fn from(e: DaemonError) -> Self {
        Dropped::Fatal(e)
    }
}
impl From<StoreError> for Dropped {
    fn from(e: StoreError) -> Self {
        if e.is_transient() {
            Dropped::Busy(e.to_string())
        } else {
            Dropped::Fatal(e.into())
        }
    }
}
impl From<WriterGone> for Dropped {
    fn from(e: WriterGone) -> Self {
        Dropped::Fatal(e.into())
    }
}

fn connected(
    run: &mut Run<'_>,
    link: &mut Link,
    mut t: Box<dyn Transport>,
    stop: &AtomicBool,
    status: &mut impl FnMut(Status),
) -> Result<(), Dropped> {
    let now = Instant::now();
    link.reconnected(now);
    let messages = t.framing() == Framing::LengthPrefixed;
    // The family's connect steps (distox_protocol::connect): GATT steps
    // through the transport first, then the reads through the link.
    for step in connect_steps(link.model(), ConnectContext::default()) {
        match step {
            ConnectStep::Operation(op) => {
                let _ = link.start_operation(now, op);
            }
            other => {
                if let (true, Some(op)) = (messages, other.gatt()) {
                    let bytes = framed(&op.encode())?;
                    t.write(&bytes).map_err(|e| Dropped::Link(e.to_string()))?;
                    run.journal(false, &bytes, None);
                }
            }
        }
    }
    if let Some(mtu) = t.mtu() {
        link.set_mtu(mtu);
    }
    let mut buf = [0u8; 4096];
    let mut pending = Vec::new();
    let mut firmware: Option<String> = None;
    loop {
        let now = Instant::now();
        let wait = link
            .poll_timeout()
            .map(|d| d.saturating_duration_since(now))
            .unwrap_or(Duration::from_millis(50))
            .clamp(Duration::from_millis(1), Duration::from_millis(50));
        let n = t
            .read(&mut buf, wait)
            .map_err(|e| Dropped::Link(e.to_string()))?;
        let now = Instant::now();
        if n > 0 {
            run.journal(true, &buf[..n], None);
            if messages {
                pending.extend_from_slice(&buf[..n]);
                for m in distox_protocol::framing::take_messages(&mut pending) {
                    link.handle_notification(now, &m);
                }
            } else {
                link.handle_bytes(now, &buf[..n]);
            }
        }
        link.handle_timeout(now);
        send_commands(run, link, now, status);
        while let Some(e) = link.poll_event() {
            busy_is_said(handle_event(run, link, e, &mut firmware, status), status)?;
        }
        while let Some(tx) = link.poll_transmit() {
            let bytes = if messages {
                framed(&tx.bytes)?
            } else {
                tx.bytes
            };
            t.write(&bytes).map_err(|e| Dropped::Link(e.to_string()))?;
            run.journal(false, &bytes, None);
        }
        busy_is_said(poll_scan(run, link, now, status), status)?;
        if run.journal.len() > 256
            || (!run.journal.is_empty() && run.last_flush.elapsed() > Duration::from_secs(1))
        {
            run.flush_journal()?;
        }
        if stop.load(Ordering::Relaxed) && !link.has_pending_acks() {
            return Ok(());
        }
    }
}

/// The BRIC4/BRIC5 loop: its records are joined by `BricDecoder`; the BLE
/// stack has confirmed each indication already, so there is no ack to hold
/// back (see `firmware-notes/bric4-bric5.md`). Instead, at connect the
/// BRIC's Last Time is set to the newest stored shot's time before Primary
/// is subscribed, so whatever the BRIC counted as sent but the log never
/// stored comes again; a gap in the index within a connection is reported
/// and rewound the same way. Resends of stored shots are dropped.
fn connected_bric(
    run: &mut Run<'_>,
    mut t: Box<dyn Transport>,
    stop: &AtomicBool,
    status: &mut impl FnMut(Status),
) -> Result<(), Dropped> {
    use distox_protocol::ble::bric;
    use distox_protocol::ble::bric::{BricDecoder, BricEvent, BricRecord};
    use distox_protocol::ble::gatt::GattOp;
    let device = run.device;
    // The newest stored shot by the BRIC's clock: shots that filled a gap
    // are stored after newer ones, so the last row is not always it.
    let recent = run.writer.call(move |s| s.recent_raws(device, 64))??;
    let newest = recent
        .iter()
        .filter_map(|r| {
            let time = bric::decode_primary(r.get(..20)?).ok()?.0;
            let index = bric::decode_metadata(r.get(20..)?).ok()?.index;
            Some((time, index))
        })
        .max();
    let (last_time, last_index) = (newest.map(|n| n.0), newest.map(|n| n.1));
    let mut decoder = BricDecoder::with_last(last_index, last_time);
    let context = ConnectContext {
        bric_last_stored: last_time,
    };
    let gatt = |run: &mut Run<'_>, t: &mut Box<dyn Transport>, op: GattOp| {
        let bytes = framed(&op.encode())?;
        run.journal(false, &bytes, None);
        t.write(&bytes).map_err(|e| Dropped::Link(e.to_string()))
    };
    for step in connect_steps(DeviceModel::Bric, context) {
        if let Some(op) = step.gatt() {
            gatt(run, &mut t, op)?;
        }
    }
    let mut buf = [0u8; 1024];
    let mut pending = Vec::new();
    let mut last_rx = Instant::now();
    loop {
        let n = t
            .read(&mut buf, Duration::from_millis(50))
            .map_err(|e| Dropped::Link(e.to_string()))?;
        if n > 0 {
            last_rx = Instant::now();
            run.journal(true, &buf[..n], None);
            pending.extend_from_slice(&buf[..n]);
            for m in distox_protocol::framing::take_messages(&mut pending) {
                let record = match m.first() {
                    Some(1) => BricRecord::Primary,
                    Some(2) => BricRecord::Metadata,
                    Some(3) => BricRecord::Errors,
                    _ => {
                        status(Status::Discarded {
                            reason: "a BRIC message with no record tag".into(),
                        });
                        continue;
                    }
                };
                if let Err(e) = decoder.handle(record, &m[1..]) {
                    run.journal(true, &[], Some(format!("discarded: {e}")));
                    status(Status::Discarded {
                        reason: e.to_string(),
                    });
                }
            }
        } else if last_rx.elapsed() > Duration::from_secs(2) {
            // A record set cut short: keep what came.
            decoder.flush();
        }
        if let Some(rx) = &run.commands {
            let cmds: Vec<DeviceCommand> = rx.try_iter().collect();
            for c in cmds {
                if c == DeviceCommand::NotAScan {
                    run.not_a_scan(status);
                } else {
                    status(Status::Warning(format!(
                        "{c}: the BRIC takes no commands from the host"
                    )));
                }
            }
        }
        while let Some(e) = decoder.poll_event() {
            match e {
                BricEvent::Shot(shot) => {
                    let (trip, received_at) = (run.trip, now_utc());
                    let suspect = !shot.suspect().is_empty();
                    let s2 = shot.clone();
                    // Busy: the link is dropped and made again, and the
                    // BRIC's Last Time brings the shot back.
                    let (row, scan_run) = run.stored(move |s, journal| {
                        let row = s.store_shot(&NewShot {
                            trip,
                            device: Some(device),
                            link_shot: None,
                            received_at: &received_at,
                            shot: &s2,
                            suspect,
                            scan_run: None,
                            dedupe: None,
                            journal,
                        })?;
                        Ok::<_, StoreError>((row, s.shot_scan_run(row)?))
                    })??;
                    run.summary.shots += 1;
                    status(Status::Shot {
                        count: run.summary.shots,
                        distance_m: shot.distance_m(),
                        azimuth_deg: shot.azimuth_deg(),
                        inclination_deg: shot.inclination_deg(),
                        suspect,
                    });
                    run.detect_legs(row, scan_run.is_some(), &shot, status);
                }
                BricEvent::LostShots { first, last } => {
                    let msg = format!(
                        "BRIC shots {first} to {last} never arrived (a gap in its index); asking for them again"
                    );
                    run.journal(true, &[], Some(msg.clone()));
                    status(Status::Warning(msg));
                }
                BricEvent::Rewind(at) => {
                    gatt(
                        run,
                        &mut t,
                        GattOp::Write {
                            characteristic: bric::LAST_TIME.to_string(),
                            value: bric::encode_last_time(at),
                        },
                    )?;
                }
                BricEvent::IndexReset { previous, now } => {
                    status(Status::Warning(format!(
                        "BRIC index went back from {previous} to {now} (memory cleared?)"
                    )));
                }
                _ => {}
            }
        }
        if run.journal.len() > 256
            || (!run.journal.is_empty() && run.last_flush.elapsed() > Duration::from_secs(1))
        {
            run.flush_journal()?;
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
    }
}

/// Follows the trip's scan run (opened or closed by `hedgehog scan` or the
/// live view, through the station log) and drives it when asked.
fn poll_scan(
    run: &mut Run<'_>,
    link: &mut Link,
    now: Instant,
    status: &mut impl FnMut(Status),
) -> Result<(), Dropped> {
    if run.scan_checked.elapsed() >= Duration::from_millis(500) {
        run.scan_checked = Instant::now();
        let trip = run.trip;
        let (state, current, next) = run.writer.call(move |s| -> Result<_, StoreError> {
            let current = match s.current_station(trip)? {
                Some(c) => Some(s.station_name(c)?),
                None => None,
            };
            Ok((s.scan_state(trip)?, current, s.next_station(trip)?))
        })??;
        // The caver named the next station (or took the name back). The
        // writer runs jobs in order: the daemon's own use of a name is in
        // `next` already.
        if next != run.next_seen {
            run.detector.set_next_station(next.as_deref());
            run.next_seen = next.clone();
            status(Status::NextStation(next));
        }
        // The surveyor (live view, `hedgehog station --current`) moved the
        // current station: leg detection follows. The writer runs jobs in
        // order, so the daemon's own leg edits are already in `current`.
        let new_run = state.is_some() && state.map(|s| s.0) != run.scan.map(|s| s.0);
        if let Some(c) = current
            && (c != run.detector.current_station() || new_run)
        {
            run.detector.set_current_station(&c);
            status(Status::CurrentStation(c));
        }
        if state != run.scan {
            run.scan = state;
            run.driver = None;
            let (id, drive) = match state {
                Some((id, drive)) => (Some(id), drive),
                None => (None, None),
            };
            let mut driven = false;
            if let (Some(id), Some(ms)) = (id, drive) {
                match distox_protocol::scan::ScanDriver::new(
                    link.model(),
                    link.firmware(),
                    Duration::from_millis(ms as u64),
                ) {
                    Ok(mut d) => {
                        d.start();
                        run.driver = Some(d);
                        driven = true;
                    }
                    Err(e) => status(Status::Warning(format!(
                        "scan run {id} is marked but not driven: {e}"
                    ))),
                }
            }
            status(Status::Scan { run: id, driven });
        }
    }
    if let Some(d) = &mut run.driver
        && let Some(cmd) = d.poll_command(now)
    {
        let _ = link.send_command(now, cmd);
    }
    Ok(())
}

/// Stores one leg-detection decision: a splay's station, or a leg (a
/// reversible edit).
fn store_decision(
    s: &mut crate::store::Store,
    trip: TripId,
    d: Decision,
) -> Result<(), StoreError> {
    match d {
        Decision::Splay { shot, station } => {
            let st = s.station(trip, &station)?;
            s.place_shot(crate::store::ShotRowId(shot), st)?;
        }
        Decision::Leg {
            shots,
            from,
            to,
            current,
            ..
        } => {
            let (from, to, current) = (
                s.station(trip, &from)?,
                s.station(trip, &to)?,
                s.station(trip, &current)?,
            );
            s.edit(&Edit::MakeLeg {
                trip,
                shots: shots.into_iter().map(crate::store::ShotRowId).collect(),
                from,
                to,
                current,
            })?;
        }
        Decision::Unleg {
            shots,
            station,
            current,
        } => {
            let (station, current) = (s.station(trip, &station)?, s.station(trip, &current)?);
            s.edit(&Edit::UnmakeLeg {
                trip,
                shots: shots.into_iter().map(crate::store::ShotRowId).collect(),
                station,
                current,
            })?;
        }
    }
    Ok(())
}

/// A message framed for a message stream (BLE over TCP); one too long to
/// frame drops the link rather than go out cut short.
fn framed(msg: &[u8]) -> Result<Vec<u8>, Dropped> {
    distox_protocol::framing::frame_message(msg).ok_or_else(|| {
        Dropped::Link(format!(
            "a message of {} bytes is too long to frame (at most 255)",
            msg.len()
        ))
    })
}

/// A busy station log is said, and the loop goes on: what was not stored
/// was not acked, and the device sends it again.
fn busy_is_said(r: Result<(), Dropped>, status: &mut impl FnMut(Status)) -> Result<(), Dropped> {
    match r {
        Err(Dropped::Busy(why)) => {
            status(Status::StoreBusy(why));
            Ok(())
        }
        other => other,
    }
}

/// Releases the ack of a stored packet, or, when storing failed, holds it
/// back (the device will resend) and stops: nothing unstored is acked.
fn settle<T>(
    link: &mut Link,
    token: distox_protocol::AckToken,
    stored: Result<T, StoreError>,
) -> Result<T, Dropped> {
    match stored {
        Ok(v) => {
            let _ = link.confirm(token);
            Ok(v)
        }
        Err(e) => {
            let _ = link.abandon(token);
            if e.is_transient() {
                Err(Dropped::Busy(e.to_string()))
            } else {
                Err(Dropped::Fatal(e.into()))
            }
        }
    }
}

fn handle_event(
    run: &mut Run<'_>,
    link: &mut Link,
    e: Event,
    firmware: &mut Option<String>,
    status: &mut impl FnMut(Status),
) -> Result<(), Dropped> {
    let received_at = now_utc();
    let (device, trip) = (run.device, run.trip);
    match e {
        Event::Shot {
            token,
            id,
            shot,
            suspect,
        } => {
            let dedupe = token.dedupe_state().clone();
            let s2 = shot.clone();
            let res = run.stored(move |s, journal| {
                let row = s.store_shot(&NewShot {
                    trip,
                    device: Some(device),
                    link_shot: Some(id),
                    received_at: &received_at,
                    shot: &s2,
                    suspect,
                    scan_run: None,
                    dedupe: Some(&dedupe),
                    journal,
                })?;
                Ok::<_, StoreError>((row, s.shot_scan_run(row)?))
            })?;
            let (row, scan_run) = settle(link, token, res)?;
            run.summary.shots += 1;
            if let Some(d) = &mut run.driver {
                d.on_shot();
            }
            run.detect_legs(row, scan_run.is_some(), &shot, status);
            status(Status::Shot {
                count: run.summary.shots,
                distance_m: shot.distance_m(),
                azimuth_deg: shot.azimuth_deg(),
                inclination_deg: shot.inclination_deg(),
                suspect,
            });
        }
        Event::Vector {
            token,
            shot,
            vector,
            raw,
        } => {
            let dedupe = token.dedupe_state().clone();
            let res = run.stored(move |s, journal| {
                s.store_vector(device, shot, &vector, &raw, &received_at, &dedupe, journal)
            })?;
            settle(link, token, res)?;
        }
        Event::Calibration {
            token,
            reading,
            m,
            raw,
        } => {
            let dedupe = token.dedupe_state().clone();
            let readings: Vec<_> = std::iter::once(reading).chain(m).collect();
            let res = run.stored(move |s, journal| {
                s.store_calibration(device, &readings, &raw, &received_at, &dedupe, journal)
            })?;
            settle(link, token, res)?;
        }
        Event::UnknownData { token, raw, error } => {
            let dedupe = token.dedupe_state().clone();
            let msg = error.to_string();
            let res = run.stored(move |s, journal| {
                s.store_unknown(device, &raw, &msg, &received_at, &dedupe, journal)
            })?;
            settle(link, token, res)?;
        }
        Event::OperationDone { output, .. } => match output {
            OperationOutput::Firmware(f) => {
                *firmware = Some(f.to_string());
                let fw = f.to_string();
                run.writer
                    .call(move |s| s.set_device_info(device, Some(&fw), None, None))??;
                let looks = if f.major == 1 {
                    DeviceModel::A3
                } else {
                    DeviceModel::X310
                };
                if run.spec.model != DeviceModel::XBle && looks != run.spec.model {
                    status(Status::Warning(format!(
                        "firmware {f} looks like a {looks}, but logging as a {} (use --model {looks})",
                        run.spec.model
                    )));
                }
            }
            OperationOutput::SerialNumber(n) => {
                run.writer
                    .call(move |s| s.set_device_info(device, None, None, Some(n)))??;
                status(Status::Serial(n));
            }
            OperationOutput::Status {
                status: st,
                firmware: f,
            } => {
                status(Status::Device {
                    firmware: f.to_string(),
                    status: Some(format!(
                        "calibration mode {}, silent mode {}",
                        if st.calibration_mode() { "on" } else { "off" },
                        if st.silent_mode() { "on" } else { "off" }
                    )),
                });
            }
            _ => {}
        },
        Event::RequestFailed { error, .. } => status(Status::Warning(error.to_string())),
        Event::PossibleGap { .. } => {
            let msg = "SAP5: two packets came with the same sequence bit; shots may have been missed on the link".to_string();
            run.journal(true, &[], Some(msg.clone()));
            status(Status::Warning(msg));
        }
        Event::Discarded { bytes, reason } => {
            run.journal(
                true,
                &[],
                Some(format!("discarded {} bytes: {reason}", bytes.len())),
            );
            status(Status::Discarded {
                reason: reason.to_string(),
            });
        }
        _ => {}
    }
    Ok(())
}
