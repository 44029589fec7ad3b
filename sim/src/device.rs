//! The device model: a DistoX A3, DistoX2/X310 or DistoX-BLE as the host
//! sees it over the wire.
//!
//! Sans-I/O like the host's link: host bytes and the current time go in,
//! device bytes come out. It keeps a queue of unsent packets the way the
//! real device keeps its memory (a packet stays queued until its ack
//! arrives), flips the sequence bit per packet, resends an unacknowledged
//! packet every 5 s, sends an X310 shot as a measurement and a vector packet
//! acknowledged separately, answers memory reads and writes from an emulated
//! memory map, and obeys the commands (laser, trigger, calibration mode,
//! silent mode, power off). It does not know about sockets or ptys
//! ([`crate::transport`]) nor where its shots come from ([`crate::scenario`]).

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use distox_protocol::Firmware;
use distox_protocol::ble::xble;
use distox_protocol::coefficients::{CoefficientBlock, Coefficients, SensorCoefficients};
use distox_protocol::command::{Command, HostFrame};
use distox_protocol::firmware::address;
use distox_protocol::model::{self, DeviceModel};
use distox_protocol::packet::{Calibration, Measurement, MemoryReply, Sensor, Vector};

use crate::scenario::ScenarioShot;

/// How the device is built.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceConfig {
    /// A3, X310 or DistoX-BLE.
    pub model: DeviceModel,
    /// Firmware reported at 0xE000.
    pub firmware: Firmware,
    /// Hardware version as major·10 + minor.
    pub hardware: u8,
    /// Serial number at 0x8008.
    pub serial: u16,
    /// How often an unacknowledged packet is sent again (5 s on real devices).
    pub resend_interval: Duration,
}

impl DeviceConfig {
    /// Defaults for a model: the newest firmware of its family.
    pub fn new(model: DeviceModel) -> Self {
        let firmware = match model {
            DeviceModel::A3 => Firmware::new(1, 4),
            DeviceModel::XBle => Firmware {
                major: 2,
                minor: 7,
                patch: 0,
            },
            _ => Firmware::new(2, 5),
        };
        DeviceConfig {
            model,
            firmware,
            hardware: 23,
            serial: 2017,
            resend_interval: Duration::from_secs(5),
        }
    }
}

/// A calibration reading: raw G and M.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CalibrationReading {
    /// Accelerometer x, y, z.
    pub g: [i16; 3],
    /// Magnetometer x, y, z.
    pub m: [i16; 3],
}

/// Something the device did that a test or the CLI may want to know.
#[derive(Debug, Clone, PartialEq)]
pub enum DeviceEvent {
    /// The host acknowledged a packet (its 8 or 17 bytes as sent).
    Acknowledged(Vec<u8>),
    /// A shot was taken and queued (or stored silently).
    ShotTaken {
        /// Index of the shot in the order taken.
        index: usize,
        /// Queued for sending (false in silent mode).
        queued: bool,
    },
    /// The device switched itself off (power-off command).
    PoweredOff,
    /// A command was carried out.
    Command(Command),
    /// Host bytes that are no command and no ack.
    Garbage(u8),
}

#[derive(Debug, Clone)]
struct Outgoing {
    /// One packet (classic) or notification (BLE), with its sequence bit set.
    bytes: Vec<u8>,
    /// The ack that releases it.
    ack: Vec<u8>,
}

/// The simulated device.
#[derive(Debug)]
pub struct Device {
    config: DeviceConfig,
    memory: BTreeMap<u16, u8>,
    queue: VecDeque<Vec<u8>>,
    in_flight: Option<(Outgoing, Instant)>,
    seq: bool,
    shots: VecDeque<ScenarioShot>,
    raw: VecDeque<Vec<Vec<u8>>>,
    calibration: VecDeque<CalibrationReading>,
    calibration_index: u8,
    taken: usize,
    calibration_mode: bool,
    silent: bool,
    laser: bool,
    powered: bool,
    connected: bool,
    rx: Vec<u8>,
    out: VecDeque<Vec<u8>>,
    replies: VecDeque<Vec<u8>>,
    events: VecDeque<DeviceEvent>,
    sent_packets: u64,
    acknowledged: Vec<Vec<u8>>,
}

impl Device {
    /// A device, switched on, not yet connected.
    pub fn new(config: DeviceConfig) -> Self {
        let mut d = Device {
            config,
            memory: BTreeMap::new(),
            queue: VecDeque::new(),
            in_flight: None,
            seq: false,
            shots: VecDeque::new(),
            raw: VecDeque::new(),
            calibration: VecDeque::new(),
            calibration_index: 0,
            taken: 0,
            calibration_mode: false,
            silent: false,
            laser: false,
            powered: true,
            connected: false,
            rx: Vec::new(),
            out: VecDeque::new(),
            replies: VecDeque::new(),
            events: VecDeque::new(),
            sent_packets: 0,
            acknowledged: Vec::new(),
        };
        d.init_memory();
        d
    }

    fn init_memory(&mut self) {
        let c = self.config.clone();
        let fw = c.firmware.to_memory();
        let serial = c.serial.to_le_bytes();
        let hw = c.hardware;
        self.write_bytes(address::FIRMWARE, &fw);
        self.write_bytes(address::HARDWARE, &[hw, 0, 0, 0]);
        self.write_bytes(address::SERIAL_NUMBER, &[serial[0], serial[1], 0, 0]);
        let identity = Coefficients {
            g: SensorCoefficients::IDENTITY,
            m: SensorCoefficients::IDENTITY,
            nonlinear: (c.model != DeviceModel::A3 && c.firmware >= Firmware::new(2, 3))
                .then_some([0.0; 3]),
        };
        let block = CoefficientBlock::encode(&identity);
        self.write_bytes(address::COEFFICIENTS, block.as_bytes());
        self.store_status();
    }

    fn write_bytes(&mut self, at: u16, bytes: &[u8]) {
        for (i, b) in bytes.iter().enumerate() {
            self.memory.insert(at.wrapping_add(i as u16), *b);
        }
    }

    fn read_bytes(&self, at: u16, n: usize) -> Vec<u8> {
        (0..n)
            .map(|i| *self.memory.get(&at.wrapping_add(i as u16)).unwrap_or(&0))
            .collect()
    }

    /// Queues the memory reply for the four bytes at `address`, as they
    /// are now (a write is answered with what it left there).
    fn reply_memory(&mut self, address: u16) {
        let d = self.read_bytes(address, 4);
        self.replies.push_back(
            MemoryReply {
                address,
                data: [d[0], d[1], d[2], d[3]],
            }
            .encode()
            .to_vec(),
        );
    }

    fn status_address(&self) -> u16 {
        self.config
            .firmware
            .status_address(self.config.model)
            .unwrap_or(address::X310_STATUS_2_4)
    }

    fn store_status(&mut self) {
        let at = self.status_address();
        if self.config.model == DeviceModel::A3 {
            let mode = 0b0110 | (self.calibration_mode as u8) << 3 | (self.silent as u8) << 4;
            self.write_bytes(at, &[mode]);
        } else {
            let word: u16 =
                1 << 9 | (self.calibration_mode as u16) << 5 | (self.silent as u16) << 13;
            self.write_bytes(at, &word.to_le_bytes());
        }
    }

    /// Whether an address may be written by the host.
    fn writable(&self, at: u16) -> bool {
        let end = at.wrapping_add(3);
        let config_store = (0x8000..=0x80FF).contains(&at) && (0x8000..=0x80FF).contains(&end);
        let ram = (0xC000..=0xDFFF).contains(&at) && (0xC000..=0xDFFF).contains(&end);
        config_store && at >= address::COEFFICIENTS || ram
    }

    /// The configuration.
    pub fn config(&self) -> &DeviceConfig {
        &self.config
    }

    /// Adds shots for the device to take, in order.
    pub fn load_shots(&mut self, shots: impl IntoIterator<Item = ScenarioShot>) {
        self.shots.extend(shots);
    }

    /// Adds recorded packets to send as they are (sequence bits are the
    /// device's own): each item is what one "shot" puts in the queue, e.g.
    /// a measurement and its vector, or one DistoX-BLE notification. Raw
    /// items are taken before scenario shots.
    pub fn load_raw(&mut self, items: impl IntoIterator<Item = Vec<Vec<u8>>>) {
        self.raw.extend(items);
    }

    /// Adds calibration readings (taken in calibration mode).
    pub fn load_calibration(&mut self, readings: impl IntoIterator<Item = CalibrationReading>) {
        self.calibration.extend(readings);
    }

    /// Shots (or readings, in calibration mode) still to be taken.
    pub fn remaining(&self) -> usize {
        self.raw.len()
            + if self.calibration_mode {
                self.calibration.len()
            } else {
                self.shots.len()
            }
    }

    /// Packets waiting to be acknowledged (queued or in flight).
    pub fn unsent(&self) -> usize {
        self.queue.len() + self.in_flight.is_some() as usize
    }

    /// Every packet the host acknowledged, in order, as sent.
    pub fn acknowledged(&self) -> &[Vec<u8>] {
        &self.acknowledged
    }

    /// Packets sent so far, resends included.
    pub fn packets_sent(&self) -> u64 {
        self.sent_packets
    }

    /// Whether the device is on.
    pub fn is_powered(&self) -> bool {
        self.powered
    }

    /// Whether the laser is on.
    pub fn laser_on(&self) -> bool {
        self.laser
    }

    /// Whether silent mode is on.
    pub fn silent(&self) -> bool {
        self.silent
    }

    /// Whether calibration mode is on.
    pub fn calibration_mode(&self) -> bool {
        self.calibration_mode
    }

    /// Takes the next shot of the scenario (the surveyor pressed the key,
    /// or the host triggered one). Returns false when none is left.
    pub fn take_shot(&mut self, now: Instant) -> bool {
        if !self.powered {
            return false;
        }
        let mut raw_item = false;
        let packets: Vec<Vec<u8>> = if let Some(item) = self.raw.pop_front() {
            raw_item = true;
            item
        } else if self.calibration_mode {
            let Some(r) = self.calibration.pop_front() else {
                return false;
            };
            self.calibration_index = self.calibration_index.wrapping_add(1).max(1);
            let index = if self.config.model == DeviceModel::A3 {
                0
            } else {
                self.calibration_index
            };
            let g = Calibration {
                seq: false,
                sensor: Sensor::G,
                xyz: r.g,
                index,
            };
            let m = Calibration {
                sensor: Sensor::M,
                xyz: r.m,
                ..g
            };
            vec![g.encode().to_vec(), m.encode().to_vec()]
        } else {
            let Some(s) = self.shots.pop_front() else {
                return false;
            };
            let (m, v) = encode_shot(self.config.model, &s);
            match v {
                Some(v) => vec![m.to_vec(), v.to_vec()],
                None => vec![m.to_vec()],
            }
        };
        let index = self.taken;
        self.taken += 1;
        let queued = !self.silent;
        if queued {
            if raw_item {
                self.queue.extend(packets);
            } else if self.config.model == DeviceModel::XBle {
                let id = if self.calibration_mode {
                    xble::CALIBRATION
                } else {
                    xble::SHOT
                };
                self.queue.push_back([vec![id], packets.concat()].concat());
            } else {
                self.queue.extend(packets);
            }
        }
        self.events
            .push_back(DeviceEvent::ShotTaken { index, queued });
        self.pump(now);
        true
    }

    /// The host opened the link. Pending data is pushed at once.
    pub fn connect(&mut self, now: Instant) {
        if !self.powered {
            return;
        }
        self.connected = true;
        self.rx.clear();
        if let Some((_, sent)) = &mut self.in_flight {
            // Resend on the new link straight away.
            *sent = now - self.config.resend_interval;
        }
        self.pump(now);
    }

    /// The link dropped: bytes not yet delivered are lost; the queue stays.
    pub fn disconnect(&mut self) {
        self.connected = false;
        self.rx.clear();
        self.out.clear();
        self.replies.clear();
    }

    /// Whether a host is connected.
    pub fn is_connected(&self) -> bool {
        self.connected
    }

    /// Switches the device off (the link drops) and keeps its memory.
    pub fn power_off(&mut self) {
        self.disconnect();
        self.powered = false;
        self.laser = false;
        self.events.push_back(DeviceEvent::PoweredOff);
    }

    /// Switches the device on again. Unsent packets are still queued.
    pub fn power_on(&mut self) {
        self.powered = true;
    }

    /// Bytes from the host (classic link).
    pub fn handle_bytes(&mut self, now: Instant, bytes: &[u8]) {
        if !self.powered || !self.connected {
            return;
        }
        self.rx.extend_from_slice(bytes);
        loop {
            match HostFrame::decode_prefix(&self.rx) {
                Ok(None) => break,
                Ok(Some((frame, used))) => {
                    self.rx.drain(..used);
                    self.handle_frame(now, frame);
                }
                Err(_) => {
                    let b = self.rx.remove(0);
                    self.events.push_back(DeviceEvent::Garbage(b));
                }
            }
        }
        self.pump(now);
    }

    /// One write from the host (DistoX-BLE: a `data:` frame), read as the
    /// DistoX-BLE sheet \[XB\] defines it (the table in
    /// `firmware-notes/distox-ble.md`), not as the logger writes it: the
    /// command is the payload's first byte; `0x38` is the laser trigger
    /// whatever follows it (so a classic `38 lo hi` read fires the laser),
    /// memory is read and written only with `0x3D`/`0x3E` (both answered
    /// `3D lo hi data`, as \[XB\]'s reply tables draw them), and a one-byte
    /// `0x55`/`0xD5` is the ack. A GATT operation message (subscribe, MTU;
    /// [`distox_protocol::ble::gatt`]) changes nothing here. Anything else
    /// is ignored and reported as garbage.
    pub fn handle_write(&mut self, now: Instant, write: &[u8]) {
        if !self.powered || !self.connected {
            return;
        }
        if write.first() == Some(&distox_protocol::ble::gatt::CONTROL) {
            return;
        }
        let Ok(payload) = xble::unframe(write) else {
            for b in write {
                self.events.push_back(DeviceEvent::Garbage(*b));
            }
            return;
        };
        let payload = payload.to_vec();
        let one = Some;
        let command = match payload.as_slice() {
            [b @ (0x55 | 0xD5)] => {
                self.handle_frame(now, HostFrame::Ack { seq: b & 0x80 != 0 });
                None
            }
            [0x38, ..] => one(Command::TriggerMeasurement),
            [0x30] => one(Command::CalibrationOff),
            [0x31] => one(Command::CalibrationOn),
            [0x32] => one(Command::SilentOff),
            [0x33] => one(Command::SilentOn),
            [0x34] => one(Command::PowerOff),
            [0x36] => one(Command::LaserOn),
            [0x37] => one(Command::LaserOff),
            [0x3D, lo, hi, n] if n % 4 == 0 => {
                let address = u16::from_le_bytes([*lo, *hi]);
                self.events
                    .push_back(DeviceEvent::Command(Command::ReadBlock {
                        address,
                        len: *n,
                    }));
                let data = self.read_bytes(address, *n as usize);
                self.replies
                    .push_back([vec![0x3D, *lo, *hi], data].concat());
                None
            }
            [0x3E, lo, hi, n, data @ ..] if data.len() == *n as usize && n % 4 == 0 => {
                let address = u16::from_le_bytes([*lo, *hi]);
                self.events
                    .push_back(DeviceEvent::Command(Command::WriteBlock {
                        address,
                        data: data.to_vec(),
                    }));
                if self.writable(address) {
                    self.write_bytes(address, data);
                }
                let back = self.read_bytes(address, data.len());
                self.replies
                    .push_back([vec![0x3D, *lo, *hi], back].concat());
                None
            }
            other => {
                for b in other {
                    self.events.push_back(DeviceEvent::Garbage(*b));
                }
                None
            }
        };
        if let Some(c) = command {
            self.events.push_back(DeviceEvent::Command(c.clone()));
            self.command(now, c);
        }
        self.pump(now);
    }

    fn handle_frame(&mut self, now: Instant, frame: HostFrame) {
        match frame {
            HostFrame::Ack { seq } => {
                let ack = self.ack_for(seq);
                if self.in_flight.as_ref().is_some_and(|(o, _)| o.ack == ack)
                    && let Some((o, _)) = self.in_flight.take()
                {
                    self.seq = !self.seq;
                    self.acknowledged.push(o.bytes.clone());
                    self.events.push_back(DeviceEvent::Acknowledged(o.bytes));
                }
            }
            HostFrame::Command(c) => {
                self.events.push_back(DeviceEvent::Command(c.clone()));
                self.command(now, c);
            }
        }
    }

    fn ack_for(&self, seq: bool) -> Vec<u8> {
        let b = if seq { 0xD5 } else { 0x55 };
        if self.config.model == DeviceModel::XBle {
            xble::frame(&[b])
        } else {
            vec![b]
        }
    }

    fn command(&mut self, now: Instant, c: Command) {
        let supported = c.supported_by(self.config.model, Some(self.config.firmware));
        if !supported {
            return;
        }
        match c {
            Command::CalibrationOn => self.calibration_mode = true,
            Command::CalibrationOff => self.calibration_mode = false,
            Command::SilentOn => {
                self.silent = true;
                // Pending data is marked as already sent.
                self.queue.clear();
                self.in_flight = None;
            }
            Command::SilentOff => self.silent = false,
            Command::PowerOff => return self.power_off(),
            Command::LaserOn => self.laser = true,
            Command::LaserOff => self.laser = false,
            Command::TriggerMeasurement => {
                self.take_shot(now);
            }
            Command::ReadMemory { address } => {
                self.reply_memory(address);
            }
            Command::WriteMemory { address, data } => {
                if self.writable(address) {
                    self.write_bytes(address, &data);
                }
                self.reply_memory(address);
            }
            _ => {}
        }
        self.store_status();
    }

    /// Lets time pass: resends the unacknowledged packet when due.
    pub fn handle_timeout(&mut self, now: Instant) {
        self.pump(now);
    }

    /// When [`handle_timeout`](Device::handle_timeout) should next run.
    pub fn poll_timeout(&self) -> Option<Instant> {
        if !self.connected {
            return None;
        }
        self.in_flight
            .as_ref()
            .map(|(_, sent)| *sent + self.config.resend_interval)
    }

    fn pump(&mut self, now: Instant) {
        if !self.powered || !self.connected {
            return;
        }
        while let Some(r) = self.replies.pop_front() {
            self.out.push_back(r);
        }
        match &mut self.in_flight {
            Some((o, sent)) => {
                if now >= *sent + self.config.resend_interval {
                    *sent = now;
                    self.sent_packets += 1;
                    self.out.push_back(o.bytes.clone());
                }
            }
            None => {
                if self.silent {
                    return;
                }
                let Some(mut p) = self.queue.pop_front() else {
                    return;
                };
                let i = if self.config.model == DeviceModel::XBle {
                    1
                } else {
                    0
                };
                p[i] = (p[i] & 0x7F) | if self.seq { 0x80 } else { 0 };
                if self.config.model == DeviceModel::XBle {
                    p[9] = (p[9] & 0x7F) | if self.seq { 0x80 } else { 0 };
                }
                let o = Outgoing {
                    ack: self.ack_for(self.seq),
                    bytes: p,
                };
                self.sent_packets += 1;
                self.out.push_back(o.bytes.clone());
                self.in_flight = Some((o, now));
            }
        }
    }

    /// The next bytes (classic) or notification (BLE) to deliver.
    pub fn poll_transmit(&mut self) -> Option<Vec<u8>> {
        self.out.pop_front()
    }

    /// The next thing the device did.
    pub fn poll_event(&mut self) -> Option<DeviceEvent> {
        self.events.pop_front()
    }
}

/// The packets a device of `model` sends for a shot: the measurement and,
/// for the X310 family, the vector. Sequence bits are left clear.
pub fn encode_shot(model: DeviceModel, s: &ScenarioShot) -> ([u8; 8], Option<[u8; 8]>) {
    let mm = (s.distance_m * 1000.0).round().max(0.0) as u64;
    let distance_raw = model::distance_raw_from_mm(model, mm)
        .or_else(|| model::distance_raw_from_mm(model, mm / 10 * 10))
        .unwrap_or(0x1_FFFF);
    let roll16 = model::angle_raw_from_deg(s.roll_deg);
    let roll_raw = if model.sends_vector() {
        (roll16 >> 8) as u8
    } else {
        ((s.roll_deg.rem_euclid(360.0) / 360.0 * 256.0).round() as u32 % 256) as u8
    };
    let m = Measurement {
        seq: false,
        distance_raw,
        azimuth_raw: model::angle_raw_from_deg(s.azimuth_deg),
        inclination_raw: model::signed_angle_raw_from_deg(s.inclination_deg),
        roll_raw,
    };
    let v = model.sends_vector().then(|| {
        Vector {
            seq: false,
            reverse: s.backsight,
            abs_g_raw: 16384,
            abs_m_raw: 14500,
            dip_raw: model::signed_angle_raw_from_deg(-62.0),
            roll_low_raw: roll16 as u8,
        }
        .encode()
    });
    (m.encode(), v)
}
