//! Simulated SAP5 and SAP6 / DiscoX, sans-I/O, each modelled from its page
//! in `firmware-notes/` (the maker's sources: `furbrain/SAP5` for the SAP5,
//! CaveBLE's `caveble.py` for the SAP6), not from the logger's link code.
//!
//! - [`Sap5Device`]: one plain 8-byte packet per notification, sent once
//!   while the host is subscribed, with the firmware's long-distance flag
//!   set above 32 767 mm and byte 7 always 0. It reads nothing the host
//!   writes: no ack, no commands, no resend.
//! - [`Sap6Device`]: 17-byte float records; each leg is notified until the
//!   host writes `0x55 + seq`, again every 5 s; at most 20 legs wait. It
//!   takes one-byte commands only (`0x38` takes a reading, `0x36`/`0x37`
//!   laser, `0x30`/`0x31` calibration, `0x34` off) and ignores any write of
//!   more than one byte.
//! - [`SapRunner`]: either of them on an endpoint, for `hedgehog sim
//!   --model sap5|sap6`.
//!
//! Both take GATT operation messages ([`crate::wire::gatt`]) as the BLE
//! stack would show them: a subscription starts the notifications. Neither
//! uses the logger's codecs: the SAP5 packet follows \[S5\] and the SAP6
//! record \[CB\], written out here.
//! Neither device knows sockets; a test or [`SapRunner`] moves their bytes.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::wire::gatt::{self, HostWrite};

use crate::scenario::ScenarioShot;

/// Something a simulated SAP did.
#[derive(Debug, Clone, PartialEq)]
pub enum SapEvent {
    /// A reading was taken (the key, or `0x38` on a SAP6).
    ShotTaken {
        /// Index of the shot in the order taken.
        index: usize,
    },
    /// A SAP6 leg was acknowledged (its record as sent).
    Acknowledged(Vec<u8>),
    /// A write the device did not act on.
    Ignored(Vec<u8>),
    /// The laser was switched (SAP6).
    Laser(bool),
}

fn subscribes(msg: &[u8], characteristic: &str) -> Option<bool> {
    match gatt::read_host(msg) {
        HostWrite::Subscribe(c) => Some(c == characteristic),
        HostWrite::Write(..) | HostWrite::Mtu(_) => Some(false),
        HostWrite::Command(_) | HostWrite::Malformed => None,
    }
}

/// A SAP6 leg record as \[CB\] `caveble.py` packs it: the sequence byte (0
/// or 1), then azimuth, inclination, roll (degrees) and distance (metres)
/// as little-endian float32; 17 bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Leg {
    seq: u8,
    azimuth_deg: f32,
    inclination_deg: f32,
    roll_deg: f32,
    distance_m: f32,
}

impl Leg {
    fn bytes(&self) -> Vec<u8> {
        let mut v = vec![self.seq];
        for f in [
            self.azimuth_deg,
            self.inclination_deg,
            self.roll_deg,
            self.distance_m,
        ] {
            v.extend(f.to_le_bytes());
        }
        v
    }
}

/// A simulated SAP5.
#[derive(Debug, Default)]
pub struct Sap5Device {
    shots: VecDeque<ScenarioShot>,
    subscribed: bool,
    seq: bool,
    taken: usize,
    out: VecDeque<Vec<u8>>,
    events: VecDeque<SapEvent>,
    writes: Vec<Vec<u8>>,
}

/// The packet a SAP5 sends for a shot, as its firmware builds it
/// (`firmware/measure.c`, make_bt_packet): the long flag (byte 0 bit 6) is
/// set above 32 767 mm, bytes 1–2 hold the low 16 bits of the mm distance,
/// angles are `deg × 32768 / 180`, byte 7 is 0.
pub fn sap5_packet(s: &ScenarioShot, seq: bool) -> [u8; 8] {
    let mm = (s.distance_m * 1000.0).round().max(0.0) as u32;
    let long = mm > 32767;
    let az = (s.azimuth_deg.rem_euclid(360.0) * 32768.0 / 180.0) as i64 as u16;
    let inc = (s.inclination_deg * 32768.0 / 180.0) as i64 as i16 as u16;
    let [d0, d1] = (mm as u16).to_le_bytes();
    let [a0, a1] = az.to_le_bytes();
    let [i0, i1] = inc.to_le_bytes();
    [
        (seq as u8) << 7 | (long as u8) << 6 | 0x01,
        d0,
        d1,
        a0,
        a1,
        i0,
        i1,
        0,
    ]
}

impl Sap5Device {
    /// A SAP5 that will take `shots`.
    pub fn new(shots: impl IntoIterator<Item = ScenarioShot>) -> Self {
        Sap5Device {
            shots: shots.into_iter().collect(),
            ..Default::default()
        }
    }

    /// The surveyor takes the next reading; it is notified at once if the
    /// host is subscribed, and lost otherwise. False when none is left.
    pub fn take_shot(&mut self) -> bool {
        let Some(s) = self.shots.pop_front() else {
            return false;
        };
        self.events
            .push_back(SapEvent::ShotTaken { index: self.taken });
        self.taken += 1;
        if self.subscribed {
            self.out.push_back(sap5_packet(&s, self.seq).to_vec());
            self.seq = !self.seq;
        }
        true
    }

    /// One host message (a GATT operation, or a write to `…0003`).
    pub fn handle_write(&mut self, msg: &[u8]) {
        self.writes.push(msg.to_vec());
        match subscribes(msg, gatt::SAP5_NOTIFY) {
            Some(true) => self.subscribed = true,
            Some(false) => {}
            None => self.events.push_back(SapEvent::Ignored(msg.to_vec())),
        }
    }

    /// The link dropped: the subscription is gone.
    pub fn disconnect(&mut self) {
        self.subscribed = false;
        self.out.clear();
    }

    /// Every host message, in order.
    pub fn writes(&self) -> &[Vec<u8>] {
        &self.writes
    }

    /// The next notification.
    pub fn poll_transmit(&mut self) -> Option<Vec<u8>> {
        self.out.pop_front()
    }

    /// The next event.
    pub fn poll_event(&mut self) -> Option<SapEvent> {
        self.events.pop_front()
    }
}

/// How often a SAP6 notifies an unacknowledged leg again (\[CB\]).
pub const SAP6_RESEND: Duration = Duration::from_secs(5);
/// How many legs a SAP6 keeps waiting (\[CB\]); older ones are dropped.
pub const SAP6_QUEUE: usize = 20;

/// A simulated SAP6 / DiscoX.
#[derive(Debug, Default)]
pub struct Sap6Device {
    shots: VecDeque<ScenarioShot>,
    queue: VecDeque<Leg>,
    in_flight: Option<(Leg, Option<Instant>)>,
    subscribed: bool,
    seq: u8,
    laser: bool,
    calibration: bool,
    powered: bool,
    taken: usize,
    out: VecDeque<Vec<u8>>,
    events: VecDeque<SapEvent>,
    writes: Vec<Vec<u8>>,
    acknowledged: Vec<Vec<u8>>,
}

impl Sap6Device {
    /// A SAP6 that will take `shots`.
    pub fn new(shots: impl IntoIterator<Item = ScenarioShot>) -> Self {
        Sap6Device {
            shots: shots.into_iter().collect(),
            powered: true,
            ..Default::default()
        }
    }

    /// Takes the next reading (the key, or `0x38` from the host). False
    /// when none is left or the device is off.
    pub fn take_shot(&mut self, now: Instant) -> bool {
        if !self.powered {
            return false;
        }
        let Some(s) = self.shots.pop_front() else {
            return false;
        };
        self.events
            .push_back(SapEvent::ShotTaken { index: self.taken });
        self.taken += 1;
        self.queue.push_back(Leg {
            seq: 0,
            azimuth_deg: s.azimuth_deg as f32,
            inclination_deg: s.inclination_deg as f32,
            roll_deg: s.roll_deg as f32,
            distance_m: s.distance_m as f32,
        });
        while self.queue.len() > SAP6_QUEUE {
            self.queue.pop_front();
        }
        self.pump(now);
        true
    }

    /// One host message: a GATT operation, or a write to the command
    /// characteristic `…c967` (one byte; longer writes are ignored).
    pub fn handle_write(&mut self, now: Instant, msg: &[u8]) {
        self.writes.push(msg.to_vec());
        if let Some(sub) = subscribes(msg, gatt::SAP6_LEG) {
            if sub {
                self.subscribed = true;
                // A leg still unacked goes out again on the new subscription.
                if let Some((_, sent)) = &mut self.in_flight {
                    *sent = None;
                }
            }
            self.pump(now);
            return;
        }
        let [b] = msg else {
            self.events.push_back(SapEvent::Ignored(msg.to_vec()));
            return;
        };
        match *b {
            0x55 | 0x56 => {
                if self
                    .in_flight
                    .as_ref()
                    .is_some_and(|(r, _)| 0x55 + r.seq == *b)
                    && let Some((r, _)) = self.in_flight.take()
                {
                    self.seq ^= 1;
                    let bytes = r.bytes();
                    self.acknowledged.push(bytes.clone());
                    self.events.push_back(SapEvent::Acknowledged(bytes));
                }
            }
            0x38 => {
                self.take_shot(now);
            }
            0x36 | 0x37 => {
                self.laser = *b == 0x36;
                self.events.push_back(SapEvent::Laser(self.laser));
            }
            0x30 | 0x31 => self.calibration = *b == 0x31,
            0x34 => {
                self.powered = false;
                self.subscribed = false;
            }
            _ => self.events.push_back(SapEvent::Ignored(msg.to_vec())),
        }
        self.pump(now);
    }

    /// Lets time pass: the unacked leg is notified again after 5 s.
    pub fn handle_timeout(&mut self, now: Instant) {
        self.pump(now);
    }

    /// The link dropped: the subscription is gone, the legs stay.
    pub fn disconnect(&mut self) {
        self.subscribed = false;
        self.out.clear();
    }

    fn pump(&mut self, now: Instant) {
        if !self.subscribed || !self.powered {
            return;
        }
        if self.in_flight.is_none()
            && let Some(mut r) = self.queue.pop_front()
        {
            r.seq = self.seq;
            self.in_flight = Some((r, None));
        }
        if let Some((r, sent)) = &mut self.in_flight
            && sent.is_none_or(|t| now >= t + SAP6_RESEND)
        {
            *sent = Some(now);
            self.out.push_back(r.bytes());
        }
    }

    /// Whether the laser is on.
    pub fn laser_on(&self) -> bool {
        self.laser
    }

    /// Legs acknowledged by the host, in order, as sent.
    pub fn acknowledged(&self) -> &[Vec<u8>] {
        &self.acknowledged
    }

    /// Every host message, in order.
    pub fn writes(&self) -> &[Vec<u8>] {
        &self.writes
    }

    /// The next notification.
    pub fn poll_transmit(&mut self) -> Option<Vec<u8>> {
        self.out.pop_front()
    }

    /// The next event.
    pub fn poll_event(&mut self) -> Option<SapEvent> {
        self.events.pop_front()
    }
}

/// A simulated SAP5 or SAP6 on an endpoint (`hedgehog sim --model
/// sap5|sap6`): while a host is connected it takes a shot every
/// `interval`, the first one `interval` after the host came (a SAP5
/// reading taken before the host has subscribed is lost, as on the
/// device); a SAP6 notifies each leg until acknowledged.
pub struct SapRunner {
    device: SapDevice,
    endpoint: Box<dyn crate::transport::Endpoint>,
    interval: Duration,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

enum SapDevice {
    Five(Sap5Device),
    Six(Sap6Device),
}

impl SapRunner {
    /// A SAP5 (`six` false) or SAP6 that takes `shots`, one every
    /// `interval` while a host is connected.
    pub fn new(
        six: bool,
        shots: Vec<ScenarioShot>,
        endpoint: Box<dyn crate::transport::Endpoint>,
        interval: Duration,
    ) -> Self {
        SapRunner {
            device: if six {
                SapDevice::Six(Sap6Device::new(shots))
            } else {
                SapDevice::Five(Sap5Device::new(shots))
            },
            endpoint,
            interval,
            stop: std::sync::Arc::default(),
        }
    }

    /// A flag that stops [`run`](SapRunner::run).
    pub fn stop_flag(&self) -> std::sync::Arc<std::sync::atomic::AtomicBool> {
        self.stop.clone()
    }

    /// Where a host connects.
    pub fn describe(&self) -> String {
        self.endpoint.describe()
    }

    /// Runs until stopped; returns the shots taken and, for a SAP6, the
    /// legs still unacknowledged.
    pub fn run(&mut self) -> std::io::Result<(usize, usize)> {
        use crate::transport::{Presence, frame_message, take_messages};
        use std::sync::atomic::Ordering;
        let mut next_at = None;
        let mut buf = [0u8; 512];
        let mut rx = Vec::new();
        let mut taken = 0;
        while !self.stop.load(Ordering::Relaxed) {
            let present = self.endpoint.presence()? == Presence::Connected;
            let now = Instant::now();
            match (present, next_at) {
                (true, None) => next_at = Some(now + self.interval),
                (false, Some(_)) => {
                    next_at = None;
                    rx.clear();
                    match &mut self.device {
                        SapDevice::Five(d) => d.disconnect(),
                        SapDevice::Six(d) => d.disconnect(),
                    }
                }
                _ => {}
            }
            let n = self.endpoint.read(&mut buf, Duration::from_millis(5))?;
            rx.extend_from_slice(&buf[..n]);
            let now = Instant::now();
            for m in take_messages(&mut rx) {
                match &mut self.device {
                    SapDevice::Five(d) => d.handle_write(&m),
                    SapDevice::Six(d) => d.handle_write(now, &m),
                }
            }
            if let Some(at) = next_at
                && now >= at
            {
                let shot = match &mut self.device {
                    SapDevice::Five(d) => d.take_shot(),
                    SapDevice::Six(d) => d.take_shot(now),
                };
                taken += usize::from(shot);
                next_at = Some(now + self.interval);
            }
            loop {
                let m = match &mut self.device {
                    SapDevice::Five(d) => {
                        while d.poll_event().is_some() {}
                        d.poll_transmit()
                    }
                    SapDevice::Six(d) => {
                        d.handle_timeout(now);
                        while d.poll_event().is_some() {}
                        d.poll_transmit()
                    }
                };
                let Some(m) = m else { break };
                self.endpoint.write_all(&frame_message(&m))?;
            }
        }
        let unacked = match &self.device {
            SapDevice::Five(_) => 0,
            SapDevice::Six(d) => taken.saturating_sub(d.acknowledged().len()),
        };
        Ok((taken, unacked))
    }
}
