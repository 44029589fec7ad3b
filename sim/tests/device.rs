//! The device model answers the host's link as a real device does: memory
//! map, status word, calibration and silent modes, laser, trigger, power off.

use std::time::{Duration, Instant};

use distox_protocol::coefficients::{CoefficientBlock, Coefficients, SensorCoefficients};
use distox_protocol::command::Command;
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_protocol::ops::{Operation, OperationOutput};
use distox_protocol::{DeviceModel, Firmware};
use distox_sim::device::{CalibrationReading, Device, DeviceConfig, DeviceEvent};
use distox_sim::scenario::ScenarioShot;

struct Pair {
    now: Instant,
    link: Link,
    dev: Device,
    events: Vec<Event>,
}

impl Pair {
    fn new(model: DeviceModel, firmware: Option<Firmware>) -> Self {
        let mut config = DeviceConfig::new(model.as_str().parse().unwrap());
        if let Some(f) = firmware {
            config.firmware = f.to_string().parse().unwrap();
        }
        let now = Instant::now();
        let mut dev = Device::new(config);
        dev.connect(now);
        Pair {
            now,
            link: Link::new(model, LinkConfig::default()),
            dev,
            events: Vec::new(),
        }
    }

    /// Moves bytes until both sides are quiet; confirms every token.
    fn settle(&mut self) {
        let ble = self.link.model() == DeviceModel::XBle;
        for _ in 0..1000 {
            let mut moved = false;
            while let Some(b) = self.dev.poll_transmit() {
                moved = true;
                if ble {
                    self.link.handle_notification(self.now, &b);
                } else {
                    self.link.handle_bytes(self.now, &b);
                }
            }
            while let Some(e) = self.link.poll_event() {
                match e {
                    Event::Shot { token, .. }
                    | Event::Vector { token, .. }
                    | Event::Calibration { token, .. }
                    | Event::UnknownData { token, .. } => {
                        self.link.confirm(token).unwrap();
                    }
                    other => self.events.push(other),
                }
            }
            while let Some(t) = self.link.poll_transmit() {
                moved = true;
                if ble {
                    self.dev.handle_write(self.now, &t.bytes);
                } else {
                    self.dev.handle_bytes(self.now, &t.bytes);
                }
            }
            if !moved {
                return;
            }
            self.now += Duration::from_millis(5);
        }
        panic!("never settled");
    }

    fn op(&mut self, op: Operation) -> OperationOutput {
        self.events.clear();
        self.link.start_operation(self.now, op).unwrap();
        self.settle();
        self.events
            .iter()
            .find_map(|e| match e {
                Event::OperationDone { output, .. } => Some(output.clone()),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no result: {:?}", self.events))
    }

    fn cmd(&mut self, c: Command) {
        self.link.send_command(self.now, c).unwrap();
        self.settle();
    }
}

#[test]
fn versions_serial_and_status_read_from_the_memory_map() {
    let mut p = Pair::new(DeviceModel::X310, Some(Firmware::new(2, 3)));
    assert_eq!(
        p.op(Operation::FirmwareVersion),
        OperationOutput::Firmware(Firmware::new(2, 3))
    );
    assert!(
        matches!(p.op(Operation::HardwareVersion), OperationOutput::Hardware(h) if h.to_string() == "2.3")
    );
    assert_eq!(
        p.op(Operation::SerialNumber),
        OperationOutput::SerialNumber(2017)
    );
    let OperationOutput::Status { status, .. } = p.op(Operation::Status) else {
        panic!()
    };
    assert!(!status.calibration_mode() && !status.silent_mode());
    p.cmd(Command::CalibrationOn);
    p.cmd(Command::SilentOn);
    let OperationOutput::Status { status, .. } = p.op(Operation::Status) else {
        panic!()
    };
    assert!(status.calibration_mode() && status.silent_mode());
}

#[test]
fn coefficients_written_read_back_and_read_only_memory_refuses() {
    for model in [DeviceModel::X310, DeviceModel::XBle, DeviceModel::A3] {
        let mut p = Pair::new(model, None);
        let mut g = SensorCoefficients::IDENTITY;
        g.b = [0.01, -0.02, 0.03];
        g.a[1][2] = 0.05;
        let c = Coefficients {
            g,
            m: SensorCoefficients::IDENTITY,
            nonlinear: (model != DeviceModel::A3).then_some([0.01, 0.0, -0.01]),
        };
        let block = CoefficientBlock::encode(&c);
        assert_eq!(
            p.op(Operation::WriteCoefficients(block.clone())),
            OperationOutput::CoefficientsWritten,
            "{model}"
        );
        assert_eq!(
            p.op(Operation::ReadCoefficients),
            OperationOutput::Coefficients(block),
            "{model}"
        );
    }
    // The firmware version is read only: the write's reply shows it unchanged.
    let mut p = Pair::new(DeviceModel::X310, None);
    p.events.clear();
    p.link
        .send_command(
            p.now,
            Command::WriteMemory {
                address: 0xE000,
                data: [9, 9, 0, 0],
            },
        )
        .unwrap();
    p.settle();
    assert!(
        p.events
            .iter()
            .any(|e| matches!(e, Event::RequestFailed { .. })),
        "{:?}",
        p.events
    );
}

#[test]
fn trigger_takes_the_next_shot_and_laser_switches() {
    let mut p = Pair::new(DeviceModel::X310, None);
    p.dev.load_shots([
        ScenarioShot::splay("1", 2.5, 10.0, 5.0),
        ScenarioShot::splay("1", 3.5, 20.0, 6.0),
    ]);
    p.cmd(Command::LaserOn);
    assert!(p.dev.laser_on());
    p.cmd(Command::TriggerMeasurement);
    assert_eq!(p.dev.remaining(), 1);
    assert_eq!(p.link.stats().data_packets, 2, "measurement and vector");
    assert_eq!(p.dev.unsent(), 0);
    p.cmd(Command::LaserOff);
    assert!(!p.dev.laser_on());
}

#[test]
fn old_firmware_ignores_the_2_3_commands() {
    let mut p = Pair::new(DeviceModel::X310, Some(Firmware::new(2, 2)));
    p.dev.load_shots([ScenarioShot::splay("1", 2.5, 10.0, 5.0)]);
    // The host link refuses when it knows the firmware; the device ignores
    // the byte when it gets it anyway.
    p.dev.handle_bytes(p.now, &[0x35]);
    assert_eq!(p.dev.remaining(), 1);
}

#[test]
fn silent_mode_stores_shots_as_sent() {
    let mut p = Pair::new(DeviceModel::A3, None);
    p.dev.load_shots([ScenarioShot::splay("1", 2.5, 10.0, 5.0)]);
    p.cmd(Command::SilentOn);
    let now = p.now;
    p.dev.take_shot(now);
    p.settle();
    assert_eq!(p.link.stats().data_packets, 0);
    let taken: Vec<_> = std::iter::from_fn(|| p.dev.poll_event())
        .filter(|e| matches!(e, DeviceEvent::ShotTaken { .. }))
        .collect();
    assert_eq!(
        taken,
        vec![DeviceEvent::ShotTaken {
            index: 0,
            queued: false
        }]
    );
}

#[test]
fn calibration_mode_sends_g_then_m_with_the_shot_counter() {
    let mut p = Pair::new(DeviceModel::X310, None);
    p.dev.load_calibration([
        CalibrationReading {
            g: [1, 2, 3],
            m: [4, 5, 6],
        },
        CalibrationReading {
            g: [7, 8, 9],
            m: [10, 11, 12],
        },
    ]);
    p.cmd(Command::CalibrationOn);
    let mut seen = Vec::new();
    for _ in 0..2 {
        let now = p.now;
        p.dev.take_shot(now);
        // Collect calibration events by hand.
        loop {
            let mut moved = false;
            while let Some(b) = p.dev.poll_transmit() {
                moved = true;
                p.link.handle_bytes(p.now, &b);
            }
            while let Some(e) = p.link.poll_event() {
                if let Event::Calibration { token, reading, .. } = e {
                    seen.push((reading.sensor, reading.xyz, reading.index));
                    p.link.confirm(token).unwrap();
                }
            }
            while let Some(t) = p.link.poll_transmit() {
                moved = true;
                p.dev.handle_bytes(p.now, &t.bytes);
            }
            if !moved {
                break;
            }
        }
    }
    use distox_protocol::packet::Sensor::{G, M};
    assert_eq!(
        seen,
        vec![
            (G, [1, 2, 3], 1),
            (M, [4, 5, 6], 1),
            (G, [7, 8, 9], 2),
            (M, [10, 11, 12], 2)
        ]
    );
}

#[test]
fn power_off_drops_the_link_and_keeps_the_queue() {
    let mut p = Pair::new(DeviceModel::X310, None);
    p.dev.load_shots([ScenarioShot::splay("1", 2.5, 10.0, 5.0)]);
    let now = p.now;
    p.dev.take_shot(now);
    // The measurement goes out but is never acked; then the host switches it off.
    while p.dev.poll_transmit().is_some() {}
    p.dev.handle_bytes(now, &[0x34]);
    assert!(!p.dev.is_powered() && !p.dev.is_connected());
    assert_eq!(p.dev.unsent(), 2);
    p.dev.power_on();
    p.dev.connect(now + Duration::from_secs(1));
    assert!(
        p.dev.poll_transmit().is_some(),
        "the unacknowledged packet is resent on the new link"
    );
}

#[test]
fn unacknowledged_packet_is_resent_every_five_seconds() {
    let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::A3));
    let t = Instant::now();
    dev.connect(t);
    dev.load_shots([ScenarioShot::splay("1", 2.5, 10.0, 5.0)]);
    dev.take_shot(t);
    let first = dev.poll_transmit().unwrap();
    dev.handle_timeout(t + Duration::from_millis(4999));
    assert_eq!(dev.poll_transmit(), None);
    assert_eq!(dev.poll_timeout(), Some(t + Duration::from_secs(5)));
    dev.handle_timeout(t + Duration::from_secs(5));
    assert_eq!(dev.poll_transmit(), Some(first.clone()));
    // A wrong-sequence ack does not release it.
    dev.handle_bytes(t + Duration::from_secs(6), &[0xD5]);
    assert_eq!(dev.unsent(), 1);
    dev.handle_bytes(t + Duration::from_secs(6), &[0x55]);
    assert_eq!(dev.unsent(), 0);
}

/// The A3's memory as [AI] maps it: no hardware version (0xE001–0xFFFF is
/// reserved), RAM only up to 0xC0FF, and no power-off, trigger or laser.
#[test]
fn the_a3_keeps_the_memory_and_commands_of_its_document() {
    let t = Instant::now();
    let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::A3));
    dev.connect(t);
    dev.load_shots([ScenarioShot::splay("1", 2.5, 10.0, 5.0)]);
    // Read 0xE004: reserved on the A3, so nothing is kept there.
    dev.handle_bytes(t, &[0x38, 0x04, 0xE0]);
    assert_eq!(
        dev.poll_transmit(),
        Some(vec![0x38, 0x04, 0xE0, 0x00, 0x00, 0x00, 0x00, 0x00])
    );
    // A write into RAM within 0xC000–0xC0FF takes; beyond it does not.
    dev.handle_bytes(t, &[0x39, 0x10, 0xC0, 1, 2, 3, 4]);
    assert_eq!(
        dev.poll_transmit(),
        Some(vec![0x38, 0x10, 0xC0, 1, 2, 3, 4, 0x00])
    );
    dev.handle_bytes(t, &[0x39, 0x00, 0xD0, 1, 2, 3, 4]);
    assert_eq!(
        dev.poll_transmit(),
        Some(vec![0x38, 0x00, 0xD0, 0x00, 0x00, 0x00, 0x00, 0x00])
    );
    // 0x34–0x37 are X310 commands [ID2]: the A3 takes no shot and stays on.
    dev.handle_bytes(t, &[0x35, 0x36, 0x34]);
    assert_eq!(dev.poll_transmit(), None);
    assert!(dev.is_powered() && !dev.laser_on());
    assert_eq!(dev.remaining(), 1);
}
