//! What the window knows about each device of its daemon: connection,
//! firmware, serial number, the recent shots' arrival times and the
//! daemon's recent notes, kept up to date from the daemon's [`Status`]
//! lines. Plain state; the daemon does the talking to the device.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;

use crate::daemon::{DeviceCommand, Status};

/// What the device panel knows about one device.
#[derive(Debug, Clone)]
pub struct DeviceState {
    /// Address.
    pub name: String,
    /// Its family (decides the framing and the commands it takes).
    pub model: DeviceModel,
    /// Connected now.
    pub connected: bool,
    /// Firmware, once read.
    pub firmware: Option<String>,
    /// Serial number, once read.
    pub serial: Option<u16>,
    /// Its status word.
    pub status_word: Option<String>,
    /// Why it is reconnecting.
    pub reconnecting: Option<String>,
    /// Why it stopped logging for good (the banner over the 3D view).
    pub stopped: Option<String>,
    /// Arrival times of the recent shots.
    pub arrivals: VecDeque<Instant>,
    /// Shots this run.
    pub shots: u64,
    /// Laser, as last asked.
    pub laser: Option<bool>,
    /// Recent warnings and notes, newest last.
    pub messages: VecDeque<String>,
    /// The first shot of the scan leg detection recognises the stream to
    /// be in now (no one opened it), while it lasts.
    pub recognised_scan: Option<i64>,
    /// The calibration session asked for in this window, and whether
    /// calibration mode is on (as last asked).
    pub calibration: Option<(crate::calibration::guide::Guide, bool)>,
}

impl DeviceState {
    /// A device not heard from yet.
    pub fn new(name: String, model: DeviceModel) -> DeviceState {
        DeviceState {
            name,
            model,
            connected: false,
            firmware: None,
            serial: None,
            status_word: None,
            reconnecting: None,
            stopped: None,
            arrivals: VecDeque::new(),
            shots: 0,
            laser: None,
            messages: VecDeque::new(),
            recognised_scan: None,
            calibration: None,
        }
    }

    /// The link in a word: connected, stopped (for good), reconnecting
    /// (after a drop) or connecting (not heard from yet).
    pub fn connection_word(&self) -> &'static str {
        if self.connected {
            "connected"
        } else if self.stopped.is_some() {
            "stopped"
        } else if self.reconnecting.is_some() {
            "reconnecting"
        } else {
            "connecting"
        }
    }

    /// Takes in a status line of the daemon that arrived at `now`.
    pub fn take(&mut self, s: Status, now: Instant) {
        match s {
            Status::Connected { .. } => {
                self.connected = true;
                self.reconnecting = None;
            }
            Status::Device { firmware, status } => {
                self.firmware = Some(firmware);
                self.status_word = status;
            }
            Status::Serial(n) => self.serial = Some(n),
            Status::Shot { count, .. } => {
                self.shots = count;
                self.arrivals.push_back(now);
                while self
                    .arrivals
                    .front()
                    .is_some_and(|t| now.duration_since(*t) > Duration::from_secs(60))
                {
                    self.arrivals.pop_front();
                }
            }
            Status::Reconnecting { .. } => {
                self.connected = false;
                self.reconnecting = Some(s.to_string());
            }
            Status::Stopped(_) => {
                self.connected = false;
                self.reconnecting = None;
                self.stopped = Some(s.to_string());
            }
            Status::ScanRecognised { first_shot } => self.recognised_scan = first_shot,
            Status::Calibration { sensor, xyz } => {
                // Readings that come while no session is followed here (the
                // device was put in calibration mode elsewhere) start one.
                let (guide, _) = self
                    .calibration
                    .get_or_insert_with(|| (crate::calibration::guide::Guide::new(), true));
                guide.take(sensor, xyz);
            }
            Status::Leg { .. } | Status::Discarded { .. } => {}
            other => {
                self.messages.push_back(other.to_string());
                while self.messages.len() > 4 {
                    self.messages.pop_front();
                }
            }
        }
    }

    /// What a command sent to the device changes in what the window shows
    /// (the laser as last asked; a recognised scan the caver overrode).
    pub fn sent(&mut self, c: DeviceCommand) {
        match c {
            DeviceCommand::LaserOn => self.laser = Some(true),
            DeviceCommand::LaserOff => self.laser = Some(false),
            DeviceCommand::TakeShot => {}
            DeviceCommand::NotAScan => self.recognised_scan = None,
            DeviceCommand::CalibrationOn => {
                self.calibration = Some((crate::calibration::guide::Guide::new(), true));
            }
            DeviceCommand::RecoverShots | DeviceCommand::CheckMemory => {}
            DeviceCommand::CalibrationOff => {
                if let Some((_, on)) = &mut self.calibration {
                    *on = false;
                }
            }
        }
    }

    /// Shots in the last minute.
    pub fn shots_per_minute(&self, now: Instant) -> usize {
        self.arrivals
            .iter()
            .filter(|t| now.duration_since(**t) <= Duration::from_secs(60))
            .count()
    }
}
