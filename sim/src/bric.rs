//! A simulated BRIC4/BRIC5, modelled from the BRIC4 Bluetooth protocol
//! rev F \[BR\] and `firmware-notes/bric4-bric5.md`, not from the logger.
//!
//! [`BricDevice`] (sans-I/O) keeps every measurement it took, as the BRIC
//! keeps them on its SD card, and a sync tracker: the next measurement to
//! send. It sends only while Primary is subscribed; for each measurement it
//! indicates Primary, then Metadata and Errors if those are subscribed (a
//! record for a characteristic not subscribed yet is skipped, and the
//! transfer still counts as done). Indications are confirmed by the host's
//! BLE stack, so a sent measurement moves the tracker on at once. Writing
//! the Last Time characteristic moves the tracker to the first measurement
//! later than that time. ASCII commands go by substring, as the BRIC's
//! `strstr` does: `shot` (laser on, or a shot), `laser`, `scan`, `clear
//! memory` (the index restarts at 1), `power off`. The 2 s resend after a
//! failed indication is not simulated: over TCP nothing fails.
//!
//! [`BricRunner`] runs a device on an [`Endpoint`]. Over a byte stream each
//! record travels as one length-prefixed message whose first byte names the
//! characteristic: [`TAG_PRIMARY`], [`TAG_METADATA`], [`TAG_ERRORS`], the
//! same tags the app's BLE transport puts on real indications; the host's
//! GATT operations arrive as [`crate::wire::gatt`] messages. Records, tags
//! and the Last Time value are [`crate::wire::bric`]'s, written from \[BR\],
//! not the logger's BRIC codec.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::wire::bric::{self as records, Stamp};
use crate::wire::gatt::{self, HostWrite};

use crate::scenario::ScenarioShot;
use crate::transport::{Endpoint, Presence, frame_message, take_messages};

pub use crate::wire::bric::{Stamp as BricTime, TAG_ERRORS, TAG_METADATA, TAG_PRIMARY};

/// The device clock for the `n`-th measurement taken: one a second from
/// 2026-12-13 00:00:00.
pub fn time_of(n: u32) -> Stamp {
    Stamp {
        year: 2026,
        month: 12,
        day: 13,
        hour: (n / 3600 % 24) as u8,
        minute: (n / 60 % 60) as u8,
        second: (n % 60) as u8,
        centisecond: 0,
    }
}

/// The messages (tag + record) a BRIC sends for a shot with `index`, taken
/// at [`time_of`]`(index)`.
pub fn shot_messages(s: &ScenarioShot, index: u32, scan: bool) -> Vec<Vec<u8>> {
    shot_messages_at(s, index, scan, time_of(index))
}

/// The messages (tag + record) for a shot with `index` taken at `t`.
pub fn shot_messages_at(s: &ScenarioShot, index: u32, scan: bool, t: Stamp) -> Vec<Vec<u8>> {
    let kind = if scan { records::TYPE_SCAN } else { 0 };
    let primary = records::primary(
        t,
        s.distance_m as f32,
        s.azimuth_deg as f32,
        s.inclination_deg as f32,
    );
    // Dip 62°, 9.5 °C, 8 samples averaged; no error (code 0) [BR].
    let metadata = records::metadata(index, 62.0, s.roll_deg as f32, 9.5, 8, kind);
    let errors = records::errors([(0, 0.0, 0.0); 2]);
    vec![
        [&[TAG_PRIMARY][..], &primary].concat(),
        [&[TAG_METADATA][..], &metadata].concat(),
        [&[TAG_ERRORS][..], &errors].concat(),
    ]
}

#[derive(Debug, Clone)]
struct Stored {
    time: Stamp,
    messages: Vec<Vec<u8>>,
}

/// Something the simulated BRIC did.
#[derive(Debug, Clone, PartialEq)]
pub enum BricDeviceEvent {
    /// A measurement was taken and stored.
    ShotTaken {
        /// Its reference index.
        index: u32,
    },
    /// A measurement was sent (and, the BLE stack having confirmed it,
    /// counted as synced).
    Sent {
        /// Its reference index.
        index: u32,
    },
    /// The host wrote Last Time; the tracker moved to this position.
    SyncPointMoved {
        /// How many stored measurements lie before the tracker now.
        position: usize,
    },
    /// A command string was written.
    Command(String),
}

/// The simulated BRIC, sans-I/O.
#[derive(Debug)]
pub struct BricDevice {
    shots: VecDeque<ScenarioShot>,
    stored: Vec<Stored>,
    /// Index of the next stored measurement to send.
    sync: usize,
    next_index: u32,
    clock: u32,
    subscribed: [bool; 3],
    laser: bool,
    scan: bool,
    powered: bool,
    lose: usize,
    drop_link: bool,
    last_time: Option<Stamp>,
    out: VecDeque<Vec<u8>>,
    events: VecDeque<BricDeviceEvent>,
    writes: Vec<Vec<u8>>,
    /// The surveyor clears the memory at the device after this many
    /// shots: the index starts at 1 again.
    clear_after: Option<usize>,
    taken: usize,
}

impl BricDevice {
    /// A BRIC that will take `shots` (index from 1).
    pub fn new(shots: impl IntoIterator<Item = ScenarioShot>) -> Self {
        BricDevice {
            shots: shots.into_iter().collect(),
            stored: Vec::new(),
            sync: 0,
            next_index: 1,
            clock: 1,
            subscribed: [false; 3],
            laser: false,
            scan: false,
            powered: true,
            lose: 0,
            drop_link: false,
            last_time: None,
            out: VecDeque::new(),
            events: VecDeque::new(),
            writes: Vec::new(),
            clear_after: None,
            taken: 0,
        }
    }

    /// After shot `n` the surveyor clears the memory at the device (as the
    /// `clear memory` command does \[BR\]): the next shot is numbered 1.
    pub fn clear_after(&mut self, n: usize) {
        self.clear_after = Some(n);
    }

    /// Takes the next measurement of the scenario and stores it; it is sent
    /// when the host is subscribed. False when none is left.
    pub fn take_shot(&mut self) -> bool {
        if !self.powered {
            return false;
        }
        let Some(s) = self.shots.pop_front() else {
            return false;
        };
        let index = self.next_index;
        let time = time_of(self.clock);
        self.next_index += 1;
        self.clock += 1;
        self.stored.push(Stored {
            time,
            messages: shot_messages_at(&s, index, self.scan, time),
        });
        self.taken += 1;
        if self.clear_after == Some(self.taken) {
            self.next_index = 1;
        }
        self.events.push_back(BricDeviceEvent::ShotTaken { index });
        self.pump();
        true
    }

    /// Shots of the scenario not taken yet.
    pub fn remaining(&self) -> usize {
        self.shots.len()
    }

    /// Stored measurements the tracker has not passed yet.
    pub fn unsynced(&self) -> usize {
        self.stored.len() - self.sync
    }

    /// The next `n` measurements are sent, and confirmed by the BLE stack,
    /// but never reach the host's application; then the link drops (see
    /// [`BricDevice::take_link_drop`]). How a host crash or a drop in the
    /// middle of a delivery looks from the BRIC's side.
    pub fn lose_next(&mut self, n: usize) {
        self.lose = n;
    }

    /// Whether the link should drop now (after [`BricDevice::lose_next`]).
    pub fn take_link_drop(&mut self) -> bool {
        std::mem::take(&mut self.drop_link)
    }

    /// The link dropped: subscriptions are gone, the tracker stays.
    pub fn disconnect(&mut self) {
        self.subscribed = [false; 3];
        self.out.clear();
    }

    /// One host message: a GATT operation or a command string written to
    /// the control characteristic.
    pub fn handle_write(&mut self, msg: &[u8]) {
        self.writes.push(msg.to_vec());
        if !self.powered {
            return;
        }
        match gatt::read_host(msg) {
            HostWrite::Subscribe(characteristic) => {
                let slot = [gatt::BRIC_PRIMARY, gatt::BRIC_METADATA, gatt::BRIC_ERRORS]
                    .iter()
                    .position(|c| *c == characteristic);
                if let Some(i) = slot {
                    self.subscribed[i] = true;
                }
            }
            HostWrite::Write(characteristic, value) if characteristic == gatt::BRIC_LAST_TIME => {
                if let Some(t) = Stamp::from_last_time(value) {
                    self.sync = self
                        .stored
                        .iter()
                        .position(|s| s.time > t)
                        .unwrap_or(self.stored.len());
                    self.events.push_back(BricDeviceEvent::SyncPointMoved {
                        position: self.sync,
                    });
                }
            }
            HostWrite::Command(c) => self.command(&String::from_utf8_lossy(c)),
            HostWrite::Write(..) | HostWrite::Mtu(_) | HostWrite::Malformed => {}
        }
        self.pump();
    }

    fn command(&mut self, text: &str) {
        self.events
            .push_back(BricDeviceEvent::Command(text.to_string()));
        // "While in scan mode, any other command reverts back to normal
        // operation" [BR].
        self.scan = false;
        if text.contains("scan") {
            self.scan = true;
        } else if text.contains("shot") {
            if self.laser {
                self.take_shot();
            } else {
                self.laser = true;
            }
        } else if text.contains("laser") {
            self.laser = !self.laser;
        } else if text.contains("clear memory") {
            self.next_index = 1;
        } else if text.contains("power off") {
            self.powered = false;
            self.laser = false;
        }
    }

    /// Whether the laser is on.
    pub fn laser_on(&self) -> bool {
        self.laser
    }

    /// Whether scan mode is on.
    pub fn scanning(&self) -> bool {
        self.scan
    }

    /// The Last Time value: the time of the last measurement synced.
    pub fn last_time(&self) -> Option<Stamp> {
        self.last_time
    }

    /// Every host message, in order.
    pub fn writes(&self) -> &[Vec<u8>] {
        &self.writes
    }

    fn pump(&mut self) {
        // "Measurements are only sent to the client if the Measurement
        // Primary characteristic is subscribed" [BR].
        while self.powered && self.subscribed[0] && !self.drop_link && self.sync < self.stored.len()
        {
            let s = &self.stored[self.sync];
            let index = records::metadata_index(&s.messages[1][1..]).unwrap_or(0);
            let time = s.time;
            let messages: Vec<Vec<u8>> = s
                .messages
                .iter()
                .enumerate()
                .filter(|(i, _)| self.subscribed[*i])
                .map(|(_, m)| m.clone())
                .collect();
            self.sync += 1;
            self.last_time = Some(time);
            self.events.push_back(BricDeviceEvent::Sent { index });
            if self.lose > 0 {
                self.lose -= 1;
                if self.lose == 0 {
                    self.drop_link = true;
                }
                continue;
            }
            self.out.extend(messages);
        }
    }

    /// The next message (tag + record).
    pub fn poll_transmit(&mut self) -> Option<Vec<u8>> {
        self.out.pop_front()
    }

    /// The next event.
    pub fn poll_event(&mut self) -> Option<BricDeviceEvent> {
        self.events.pop_front()
    }
}

/// A simulated BRIC on an endpoint, taking its shots at an interval.
pub struct BricRunner {
    device: BricDevice,
    total: usize,
    endpoint: Box<dyn Endpoint>,
    interval: Duration,
    stop: Arc<AtomicBool>,
    lose: Option<(usize, usize)>,
    keep_link: bool,
    sync_points: Arc<std::sync::Mutex<Vec<usize>>>,
}

impl BricRunner {
    /// A BRIC that takes `shots`, one every `interval` while a host is
    /// connected.
    pub fn new(shots: Vec<ScenarioShot>, endpoint: Box<dyn Endpoint>, interval: Duration) -> Self {
        BricRunner {
            total: shots.len(),
            device: BricDevice::new(shots),
            endpoint,
            interval,
            stop: Arc::new(AtomicBool::new(false)),
            lose: None,
            keep_link: false,
            sync_points: Arc::default(),
        }
    }

    /// Once `after` shots have been taken, the next `count` are sent into
    /// the void but the link stays up: the host sees a gap in the index.
    pub fn lose_within_connection(&mut self, after: usize, count: usize) {
        self.lose = Some((after, count));
        self.keep_link = true;
    }

    /// Where each Last Time write moved the sync tracker (how many stored
    /// measurements lay before it), in order, as the run goes.
    pub fn sync_points(&self) -> Arc<std::sync::Mutex<Vec<usize>>> {
        self.sync_points.clone()
    }

    /// Once `after` shots have been taken, the next `count` are sent into
    /// the void and the link drops ([`BricDevice::lose_next`]).
    pub fn lose_over_a_drop(&mut self, after: usize, count: usize) {
        self.lose = Some((after, count));
        self.keep_link = false;
    }

    /// A flag that stops [`run`](BricRunner::run).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// Where a host connects.
    pub fn describe(&self) -> String {
        self.endpoint.describe()
    }

    /// The device.
    pub fn device_mut(&mut self) -> &mut BricDevice {
        &mut self.device
    }

    /// The device.
    pub fn device(&self) -> &BricDevice {
        &self.device
    }

    /// Runs until stopped; returns how many shots were taken.
    pub fn run(&mut self) -> std::io::Result<usize> {
        let mut next_at = Instant::now();
        let mut buf = [0u8; 512];
        let mut rx = Vec::new();
        let mut was_present = false;
        while !self.stop.load(Ordering::Relaxed) {
            let present = self.endpoint.presence()? == Presence::Connected;
            if was_present && !present {
                self.device.disconnect();
                rx.clear();
            }
            was_present = present;
            let n = self.endpoint.read(&mut buf, Duration::from_millis(5))?;
            rx.extend_from_slice(&buf[..n]);
            for m in take_messages(&mut rx) {
                self.device.handle_write(&m);
            }
            let taken = self.total - self.device.remaining();
            if present && Instant::now() >= next_at && self.device.remaining() > 0 {
                if let Some((after, count)) = self.lose
                    && taken == after
                {
                    self.device.lose_next(count);
                    self.lose = None;
                }
                self.device.take_shot();
                next_at = Instant::now() + self.interval;
            }
            while let Some(m) = self.device.poll_transmit() {
                self.endpoint.write_all(&frame_message(&m))?;
            }
            while let Some(e) = self.device.poll_event() {
                if let BricDeviceEvent::SyncPointMoved { position } = e
                    && let Ok(mut v) = self.sync_points.lock()
                {
                    v.push(position);
                }
            }
            if self.device.take_link_drop() && !self.keep_link {
                self.endpoint.hang_up();
                self.device.disconnect();
                was_present = false;
                rx.clear();
            }
        }
        Ok(self.total - self.device.remaining())
    }
}
