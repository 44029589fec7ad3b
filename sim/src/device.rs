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
//! silent mode, power off). Every byte it reads or writes comes from the
//! document tables in [`crate::wire::distox`], not from the logger's
//! codecs. It does not know about sockets or ptys ([`crate::transport`])
//! nor where its shots come from ([`crate::scenario`]).

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use crate::model::{Firmware, Model};

use crate::scenario::ScenarioShot;
use crate::wire::distox::{
    self as wire, Board, CALIBRATION_G, CALIBRATION_M, Classic, HostCommand, SEQ, address,
};

/// How the device is built.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceConfig {
    /// A3, X310 or DistoX-BLE.
    pub model: Model,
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
    pub fn new(model: Model) -> Self {
        let firmware = match model {
            Model::A3 => Firmware::new(1, 4),
            Model::XBle => Firmware::with_patch(2, 7, 0),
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
    /// A command was read (carried out only if the board obeys it: see
    /// [`wire::classic_obeys`]).
    Command(HostCommand),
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
    /// The shots (1-based, in the order taken) taken beside steel.
    near_steel: std::collections::BTreeSet<usize>,
    /// The data store every packet taken is written to.
    flash: crate::flash::Flash,
    /// The shots (1-based, in the order taken) the surveyor took with
    /// silent mode on.
    silent_shots: std::collections::BTreeSet<usize>,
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
        let flash = crate::flash::Flash::new(board(config.model));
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
            near_steel: Default::default(),
            flash,
            silent_shots: Default::default(),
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

    fn board(&self) -> Board {
        board(self.config.model)
    }

    /// The memory the host can read: firmware, hardware (X310 family),
    /// serial number, the identity coefficients and the status.
    fn init_memory(&mut self) {
        let (board, version) = (self.board(), self.config.firmware);
        self.write_bytes(address::FIRMWARE, &version.to_memory());
        if board != Board::A3 {
            self.write_bytes(address::HARDWARE, &[self.config.hardware, 0, 0, 0]);
        }
        let [s0, s1] = self.config.serial.to_le_bytes();
        self.write_bytes(address::SERIAL_NUMBER, &[s0, s1, 0, 0]);
        self.write_bytes(
            address::COEFFICIENTS,
            &wire::identity_coefficients(board, version),
        );
        self.store_status();
    }

    fn write_bytes(&mut self, at: u16, bytes: &[u8]) {
        for (i, b) in bytes.iter().enumerate() {
            self.memory.insert(at.wrapping_add(i as u16), *b);
        }
    }

    fn read_bytes(&self, at: u16, n: usize) -> Vec<u8> {
        (0..n)
            .map(|i| {
                let a = at.wrapping_add(i as u16);
                self.flash
                    .byte(a)
                    .unwrap_or_else(|| *self.memory.get(&a).unwrap_or(&0))
            })
            .collect()
    }

    /// The data store as it is now.
    pub fn flash(&self) -> &crate::flash::Flash {
        &self.flash
    }

    /// Queues the memory reply for the four bytes at `address`, as they
    /// are now (a write is answered with what it left there).
    fn reply_memory(&mut self, address: u16) {
        let d = self.read_bytes(address, 4);
        self.replies
            .push_back(wire::memory_reply(address, [d[0], d[1], d[2], d[3]]).to_vec());
    }

    fn store_status(&mut self) {
        let board = self.board();
        let at = wire::status_address(board, self.config.firmware);
        let bytes = wire::status_bytes(board, self.calibration_mode, self.silent);
        self.write_bytes(at, &bytes);
    }

    /// The configuration.
    pub fn config(&self) -> &DeviceConfig {
        &self.config
    }

    /// Adds shots for the device to take, in order.
    pub fn load_shots(&mut self, shots: impl IntoIterator<Item = ScenarioShot>) {
        self.shots.extend(shots);
    }

    /// Takes these shots (1-based, counted in the order the device takes
    /// them) beside a piece of steel ([`crate::steel`]): their azimuth, |M|
    /// and dip read as the disturbed field gives them.
    pub fn near_steel(&mut self, shots: impl IntoIterator<Item = usize>) {
        self.near_steel.extend(shots);
    }

    /// Takes these shots (1-based, in the order taken) with silent mode on,
    /// as a surveyor who switched it on at the device: each is stored in
    /// the data store as sent and never transmitted \[AI\].
    pub fn silent_shots(&mut self, shots: impl IntoIterator<Item = usize>) {
        self.silent_shots.extend(shots);
    }

    /// The coefficient block in memory (48 bytes, or 52 where the board
    /// takes non-linear terms).
    pub fn coefficient_block(&self) -> Vec<u8> {
        let len = wire::identity_coefficients(self.board(), self.config.firmware).len();
        self.read_bytes(address::COEFFICIENTS, len)
    }

    /// The packets of shot `s` as this board measures it
    /// ([`crate::sensors`]): the sensors' vectors in the field the device
    /// senses (beside steel when `near_steel`, [`crate::steel`]) with the
    /// coefficient block in memory applied. With the identity block and no
    /// steel the reading is the shot as aimed, encoded directly.
    fn measure(&self, s: &ScenarioShot, near_steel: bool) -> ([u8; 8], Option<[u8; 8]>) {
        let block = self.coefficient_block();
        let identity = wire::identity_coefficients(self.board(), self.config.firmware);
        let coefficients = match crate::sensors::Coefficients::decode(&block) {
            Some(c) if near_steel || block != identity => c,
            _ => return encode_shot(self.config.model, s),
        };
        let (g, m) = crate::sensors::sensed(
            s.azimuth_deg,
            s.inclination_deg,
            s.roll_deg,
            crate::steel::field(near_steel),
        );
        let r = crate::sensors::compute(&coefficients, g, m);
        let read = ScenarioShot {
            azimuth_deg: r.azimuth_deg,
            inclination_deg: r.inclination_deg,
            roll_deg: r.roll_deg,
            ..s.clone()
        };
        let units = |base: u16, k: f64| (f64::from(base) * k).round().clamp(0.0, 65535.0) as u16;
        encode_reading(
            self.config.model,
            &read,
            units(ABS_G, r.g),
            units(crate::steel::ABS_M, r.m),
            r.dip_deg,
        )
    }

    /// Loads [`crate::sensors::BAD`], a calibration that does not belong to
    /// these sensors, as if it had been written to the board.
    pub fn miscalibrate(&mut self) {
        let nonlinear = wire::identity_coefficients(self.board(), self.config.firmware).len() > 48;
        self.load_coefficients(&crate::sensors::BAD.encode(nonlinear));
    }

    /// Loads a coefficient block into memory, as a calibration written to
    /// the board would be.
    pub fn load_coefficients(&mut self, block: &[u8]) {
        self.write_bytes(address::COEFFICIENTS, block);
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
            // Byte 7: 0 on the A3 [AI], the reading's number on the X310 [ID2].
            let number = if self.board() == Board::A3 {
                0
            } else {
                self.calibration_index
            };
            vec![
                wire::calibration(CALIBRATION_G, r.g, number).to_vec(),
                wire::calibration(CALIBRATION_M, r.m, number).to_vec(),
            ]
        } else {
            let Some(s) = self.shots.pop_front() else {
                return false;
            };
            let (m, v) = self.measure(&s, self.near_steel.contains(&(self.taken + 1)));
            match v {
                Some(v) => vec![m.to_vec(), v.to_vec()],
                None => vec![m.to_vec()],
            }
        };
        let index = self.taken;
        self.taken += 1;
        let queued = !self.silent && !self.silent_shots.contains(&self.taken);
        // Into the data store first, as the board stores before it sends; a
        // recorded DistoX-BLE frame is its two packets.
        if raw_item && self.board() == Board::XBle {
            let pairs: Vec<Vec<u8>> = packets
                .iter()
                .filter(|f| f.len() == 17)
                .flat_map(|f| [f[1..9].to_vec(), f[9..17].to_vec()])
                .collect();
            self.flash.store(&pairs, queued);
        } else {
            self.flash.store(&packets, queued);
        }
        if queued {
            if raw_item {
                self.queue.extend(packets);
            } else if self.board() == Board::XBle {
                // One 17-byte notification: identifier, then the X2's two
                // packets [XB].
                let id = if self.calibration_mode {
                    wire::XBLE_CALIBRATION
                } else {
                    wire::XBLE_SHOT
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
            match wire::decode_classic(&self.rx) {
                Classic::Incomplete => break,
                Classic::Command(c, used) => {
                    let code = self.rx[0];
                    self.rx.drain(..used);
                    if let HostCommand::Ack { seq } = c {
                        self.acked(seq);
                        continue;
                    }
                    self.events.push_back(DeviceEvent::Command(c.clone()));
                    if wire::classic_obeys(self.board(), self.config.firmware, code) {
                        self.command(now, c);
                    }
                }
                Classic::Garbage(b) => {
                    self.rx.remove(0);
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
    /// [`crate::wire::gatt`]) changes nothing here. Anything else
    /// is ignored and reported as garbage.
    pub fn handle_write(&mut self, now: Instant, write: &[u8]) {
        if !self.powered || !self.connected {
            return;
        }
        if write.first() == Some(&crate::wire::gatt::CONTROL) {
            return;
        }
        let Some(command) = wire::xble_unframe(write).and_then(wire::decode_xble) else {
            for b in write {
                self.events.push_back(DeviceEvent::Garbage(*b));
            }
            return;
        };
        match command {
            HostCommand::Ack { seq } => self.acked(seq),
            HostCommand::ReadBlock { address, len } => {
                let data = self.read_bytes(address, len as usize);
                self.replies
                    .push_back(wire::xble_memory_reply(address, &data));
                self.events
                    .push_back(DeviceEvent::Command(HostCommand::ReadBlock {
                        address,
                        len,
                    }));
            }
            HostCommand::WriteBlock { address, data } => {
                if wire::writable(Board::XBle, address, data.len()) {
                    self.write_bytes(address, &data);
                }
                let back = self.read_bytes(address, data.len());
                self.replies
                    .push_back(wire::xble_memory_reply(address, &back));
                self.events
                    .push_back(DeviceEvent::Command(HostCommand::WriteBlock {
                        address,
                        data,
                    }));
            }
            c => {
                self.events.push_back(DeviceEvent::Command(c.clone()));
                self.command(now, c);
            }
        }
        self.pump(now);
    }

    /// The host acknowledged the packet with sequence bit `seq`.
    fn acked(&mut self, seq: bool) {
        let ack = self.ack_for(seq);
        if self.in_flight.as_ref().is_some_and(|(o, _)| o.ack == ack)
            && let Some((o, _)) = self.in_flight.take()
        {
            // [ID2]: the bit is complemented per packet. A DistoX-BLE frame
            // holds two packets, so it flips twice (D23).
            if self.board() != Board::XBle {
                self.seq = !self.seq;
            }
            self.flash.sent();
            self.acknowledged.push(o.bytes.clone());
            self.events.push_back(DeviceEvent::Acknowledged(o.bytes));
        }
    }

    /// The ack for the packet with sequence bit `seq`: `(b0 & 0x80) | 0x55`
    /// \[AI\], framed on a DistoX-BLE \[XB\].
    fn ack_for(&self, seq: bool) -> Vec<u8> {
        let b = if seq { 0xD5 } else { 0x55 };
        if self.board() == Board::XBle {
            wire::xble_frame(&[b])
        } else {
            vec![b]
        }
    }

    /// Carries out a command the board obeys.
    fn command(&mut self, now: Instant, c: HostCommand) {
        match c {
            HostCommand::CalibrationOn => self.calibration_mode = true,
            HostCommand::CalibrationOff => self.calibration_mode = false,
            HostCommand::SilentOn => {
                self.silent = true;
                // Pending data is marked as already sent.
                self.queue.clear();
                self.in_flight = None;
                self.flash.all_sent();
            }
            HostCommand::SilentOff => self.silent = false,
            HostCommand::PowerOff => return self.power_off(),
            HostCommand::LaserOn => self.laser = true,
            HostCommand::LaserOff => self.laser = false,
            HostCommand::Trigger => {
                self.take_shot(now);
            }
            HostCommand::Read { address } => self.reply_memory(address),
            HostCommand::Write { address, data } => {
                if wire::writable(self.board(), address, 4) {
                    self.write_bytes(address, &data);
                }
                self.reply_memory(address);
            }
            HostCommand::Ack { .. }
            | HostCommand::ReadBlock { .. }
            | HostCommand::WriteBlock { .. } => {}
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
                let bit = |on: bool| if on { SEQ } else { 0 };
                if self.board() == Board::XBle {
                    // Packet 1 carries the frame's bit, packet 2 its
                    // complement, as every real frame in CaveSurvey's tests
                    // does (firmware-notes D23).
                    p[1] = (p[1] & !SEQ) | bit(self.seq);
                    p[9] = (p[9] & !SEQ) | bit(!self.seq);
                } else {
                    p[0] = (p[0] & !SEQ) | bit(self.seq);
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

/// The board a model names.
fn board(model: Model) -> Board {
    match model {
        Model::A3 => Board::A3,
        Model::XBle => Board::XBle,
        _ => Board::X310,
    }
}

/// |G| of every simulated shot (unitless \[ID2\]); |M| and the dip are
/// [`crate::steel`]'s Earth's field.
const ABS_G: u16 = 16384;

/// The packets a device of `model` sends for a shot: the measurement and,
/// for the X310 family, the vector \[ID2\]. Sequence bits are left clear.
pub fn encode_shot(model: Model, s: &ScenarioShot) -> ([u8; 8], Option<[u8; 8]>) {
    encode_reading(model, s, ABS_G, crate::steel::ABS_M, crate::steel::DIP_DEG)
}

fn encode_reading(
    model: Model,
    s: &ScenarioShot,
    abs_g: u16,
    abs_m: u16,
    dip_deg: f64,
) -> ([u8; 8], Option<[u8; 8]>) {
    let b = board(model);
    let mm = (s.distance_m * 1000.0).round().max(0.0) as u64;
    let distance = wire::distance_raw(b, mm);
    let azimuth = wire::angle_raw(s.azimuth_deg);
    let inclination = wire::signed_angle_raw(s.inclination_deg);
    if b == Board::A3 {
        let roll = wire::a3_roll_raw(s.roll_deg);
        return (
            wire::measurement(distance, azimuth, inclination, roll),
            None,
        );
    }
    // The X310's 16-bit roll: high byte in the measurement, low byte in
    // the vector [ID2].
    let [roll_low, roll_high] = wire::angle_raw(s.roll_deg).to_le_bytes();
    let m = wire::measurement(distance, azimuth, inclination, roll_high);
    let dip = wire::signed_angle_raw(dip_deg);
    (
        m,
        Some(wire::vector(s.backsight, abs_g, abs_m, dip, roll_low)),
    )
}
