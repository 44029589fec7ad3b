//! Runs the simulated device in real time on an [`Endpoint`]: paces the
//! scenario's shots, moves bytes both ways (through the fault wire when
//! faults are asked for), follows the host coming and going, and keeps the
//! device on and idle, answering commands, once the scenario is played.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::model::Model;

use crate::device::Device;
use crate::duplex::{Duplex, Faults, LinkFault};
use crate::transport::{Endpoint, Presence, frame_message, take_messages};

/// When shots are taken.
#[derive(Debug, Clone, PartialEq)]
pub enum Pacing {
    /// One shot every `interval / speed` (scan pacing; default 1.5 s).
    Every {
        /// Time between shots at speed 1.
        interval: Duration,
        /// Speed-up factor for demos and tests.
        speed: f64,
    },
    /// At these offsets from the start, divided by `speed` (a recording).
    At {
        /// When each taken item is due.
        offsets: Vec<Duration>,
        /// Speed-up factor.
        speed: f64,
    },
}

impl Pacing {
    /// The default scan pacing, 1.5 s a shot, at `speed`.
    pub fn scan(speed: f64) -> Self {
        Pacing::Every {
            interval: Duration::from_millis(1500),
            speed,
        }
    }

    fn due(&self, k: usize) -> Option<Duration> {
        match self {
            Pacing::Every { interval, speed } => Some(interval.mul_f64(k as f64 / speed.max(1e-6))),
            Pacing::At { offsets, speed } => offsets.get(k).map(|d| d.div_f64(speed.max(1e-6))),
        }
    }
}

/// What a run reports when it stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunSummary {
    /// Shots taken.
    pub taken: usize,
    /// Packets still unacknowledged.
    pub unsent: usize,
    /// Host connections seen.
    pub connections: usize,
}

/// The device on its endpoint.
pub struct Runner {
    device: Device,
    endpoint: Box<dyn Endpoint>,
    pacing: Pacing,
    faults: Option<Duplex>,
    stop: Arc<AtomicBool>,
    presence: Arc<PresenceWatch>,
    /// Where the last [`run`](Runner::run) stopped.
    progress: Progress,
    /// The surveyor waits before this shot.
    hold: Option<usize>,
    /// What the surveyor says at the station, in order, and who hears it.
    actions: Vec<crate::surveyor::StationAction>,
    said: usize,
    hearer: Option<StationHearer>,
}

/// Who hears what the surveyor says at the station (the logger's station
/// bar, or a line on a terminal). Called on the device's thread with the
/// device idle: every shot before it acknowledged, the next not taken.
pub type StationHearer = Box<dyn FnMut(&crate::surveyor::StationAction) + Send>;

/// How far the runs so far got: a run called again goes on from here.
#[derive(Debug, Default)]
struct Progress {
    /// Shots taken.
    next: usize,
    /// Pacing time used, not counting the time between runs.
    paced: Duration,
    was_connected: bool,
    rx_buf: Vec<u8>,
    /// Powered off by a fault until then.
    down_until: Option<Instant>,
    /// Since when the held shot has been due.
    held_since: Option<Instant>,
    summary: RunSummary,
}

/// What the device has seen of its host so far, updated while it runs: a
/// test that closes its end waits on this until the device has noticed,
/// instead of sleeping "long enough".
#[derive(Debug, Default)]
pub struct PresenceWatch {
    connected: AtomicBool,
    connections: AtomicUsize,
}

impl PresenceWatch {
    /// Whether the device sees a host now.
    pub fn connected(&self) -> bool {
        self.connected.load(Ordering::Acquire)
    }

    /// Host connections seen so far.
    pub fn connections(&self) -> usize {
        self.connections.load(Ordering::Acquire)
    }
}

impl Runner {
    /// A runner; `faults` of `None` is a perfect wire.
    pub fn new(
        device: Device,
        endpoint: Box<dyn Endpoint>,
        pacing: Pacing,
        faults: Option<Faults>,
    ) -> Self {
        Runner {
            device,
            endpoint,
            pacing,
            faults: faults.map(Duplex::new),
            stop: Arc::new(AtomicBool::new(false)),
            presence: Arc::default(),
            progress: Progress::default(),
            hold: None,
            actions: Vec::new(),
            said: 0,
            hearer: None,
        }
    }

    /// What the surveyor says at the station while playing (see
    /// [`crate::surveyor::station_actions`]); said only once someone
    /// hears it ([`hear_stations`](Runner::hear_stations)).
    pub fn set_station_actions(&mut self, actions: Vec<crate::surveyor::StationAction>) {
        self.actions = actions;
        self.said = 0;
    }

    /// What the surveyor will say at the station.
    pub fn station_actions(&self) -> &[crate::surveyor::StationAction] {
        &self.actions
    }

    /// Who hears what the surveyor says. Each action is said before its
    /// shot is taken and once every shot before it is acknowledged, so a
    /// logger that hears it (it returns when the logger has it) places
    /// the shots after it by it.
    pub fn hear_stations(&mut self, hearer: StationHearer) {
        self.hearer = Some(hearer);
    }

    /// A flag that stops [`run`](Runner::run) when set.
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// What the device sees of its host, as the run goes.
    pub fn presence_watch(&self) -> Arc<PresenceWatch> {
        self.presence.clone()
    }

    /// The surveyor waits before taking shot `shot` (counted from 0 in
    /// the order loaded), until held before another or `None`: the device
    /// goes on sending and answering meanwhile, and the wait is not counted
    /// in the pacing (the held shot is taken as soon as the hold is lifted,
    /// and the shots after it keep their intervals). A test stands in for
    /// the caver at the station this way, say to name the next station
    /// before the leg.
    pub fn hold_before(&mut self, shot: Option<usize>) {
        self.hold = shot;
    }

    /// Waits, taking no shot, until a host connects (or the run is
    /// stopped): the surveyor starts once the logger is there, as a caver
    /// who connects before shooting, and no shot waits in the device for
    /// the host. The device answers meanwhile, and the wait is no part of
    /// the shots' pacing (a [hold](Runner::hold_before) before the next
    /// shot). Call it before [`run`](Runner::run).
    pub fn wait_for_host(&mut self) -> std::io::Result<()> {
        let presence = self.presence_watch();
        let hold = self.hold;
        self.hold = Some(self.progress.next);
        let waited = self.run(|_| presence.connected());
        self.hold = hold;
        waited.map(|_| ())
    }

    /// Takes these shots (1-based, in the order taken) beside a piece of
    /// steel ([`Device::near_steel`]).
    pub fn near_steel(&mut self, shots: &[usize]) {
        self.device.near_steel(shots.iter().copied());
    }

    /// The device, to set up before [`run`](Runner::run).
    pub fn device_mut(&mut self) -> &mut Device {
        &mut self.device
    }

    /// The device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Where a host connects.
    pub fn describe(&self) -> String {
        self.endpoint.describe()
    }

    /// Runs until the stop flag is set (or `until` returns true), then
    /// returns what happened so far. Errors are the endpoint's.
    ///
    /// Called again, a run goes on where the last one stopped, as a
    /// surveyor who paused: the shots keep their pacing from there (the
    /// time between the runs is not counted, nor the time a
    /// [held](Runner::hold_before) shot waited), and the summary counts
    /// from the first run. Between runs the device neither shoots nor
    /// answers; the host's bytes wait in the endpoint.
    pub fn run(&mut self, mut until: impl FnMut(&Device) -> bool) -> std::io::Result<RunSummary> {
        let mut p = std::mem::take(&mut self.progress);
        let start = Instant::now()
            .checked_sub(p.paced)
            .unwrap_or_else(Instant::now);
        p.held_since = None;
        let r = self.run_from(&mut until, start, &mut p);
        p.paced = p
            .held_since
            .unwrap_or_else(Instant::now)
            .duration_since(start);
        p.summary.unsent = self.device.unsent();
        let summary = p.summary;
        self.progress = p;
        r.map(|()| summary)
    }

    fn run_from(
        &mut self,
        until: &mut impl FnMut(&Device) -> bool,
        start: Instant,
        p: &mut Progress,
    ) -> std::io::Result<()> {
        let ble = self.device.config().model == Model::XBle;
        let mut buf = [0u8; 4096];
        let Progress {
            next,
            was_connected,
            rx_buf,
            down_until,
            held_since,
            summary,
            ..
        } = p;
        while !self.stop.load(Ordering::Relaxed) && !until(&self.device) {
            let now = Instant::now();
            // Take the shots that are due.
            while let Some(d) = self.pacing.due(*next) {
                if start + d > now || self.device.remaining() == 0 {
                    break;
                }
                if self.hold == Some(*next) {
                    held_since.get_or_insert(now);
                    break;
                }
                // The surveyor speaks at the station before the shot,
                // once the shots before it are acknowledged.
                if let Some(hear) = &mut self.hearer
                    && self
                        .actions
                        .get(self.said)
                        .is_some_and(|a| a.before_shot <= *next)
                {
                    if self.device.unsent() > 0 {
                        break;
                    }
                    while let Some(a) = self.actions.get(self.said)
                        && a.before_shot <= *next
                    {
                        hear(a);
                        self.said += 1;
                    }
                }
                self.device.take_shot(now);
                summary.taken += 1;
                *next += 1;
            }
            if let Some(t) = *down_until
                && now >= t
            {
                *down_until = None;
                self.device.power_on();
                *was_connected = false;
            }
            let present = down_until.is_none() && self.endpoint.presence()? == Presence::Connected;
            if present && !*was_connected {
                summary.connections += 1;
                rx_buf.clear();
                self.device.connect(now);
            } else if !present && *was_connected {
                self.device.disconnect();
            }
            *was_connected = present;
            self.presence
                .connections
                .store(summary.connections, Ordering::Release);
            self.presence.connected.store(present, Ordering::Release);
            let n = self.endpoint.read(&mut buf, Duration::from_millis(10))?;
            let now = Instant::now();
            if n > 0 && present {
                let mut incoming = vec![buf[..n].to_vec()];
                if let Some(w) = &mut self.faults {
                    // Host bytes through the fault wire (acks may be lost).
                    let is_ack = n == 1 || (ble && n >= 7);
                    w.host_sends(now, incoming.remove(0), is_ack);
                    while let Some(b) = w.to_device(now) {
                        incoming.push(b);
                    }
                }
                for chunk in incoming {
                    if ble {
                        rx_buf.extend_from_slice(&chunk);
                        for m in take_messages(rx_buf) {
                            self.device.handle_write(now, &m);
                        }
                    } else {
                        self.device.handle_bytes(now, &chunk);
                    }
                }
            }
            self.device.handle_timeout(now);
            while self.device.poll_event().is_some() {}
            let mut out: Vec<Vec<u8>> = Vec::new();
            while let Some(b) = self.device.poll_transmit() {
                out.push(b);
            }
            if let Some(w) = &mut self.faults {
                for b in out.drain(..) {
                    match w.device_sends(now, b) {
                        None => {}
                        Some(LinkFault::Dropped) => {
                            self.endpoint.hang_up();
                            self.device.disconnect();
                            *was_connected = false;
                        }
                        Some(LinkFault::PoweredOff) => {
                            self.device.power_off();
                            self.endpoint.hang_up();
                            *down_until = Some(now + Duration::from_secs(3));
                        }
                    }
                }
                while let Some(b) = w.to_host(now) {
                    out.push(b);
                }
            }
            for b in out {
                if ble {
                    self.endpoint.write_all(&frame_message(&b))?;
                } else {
                    self.endpoint.write_all(&b)?;
                }
            }
        }
        Ok(())
    }
}
