//! A calibration session on the simulated X310, byte by byte as the
//! documents draw it (`firmware-notes/simulator.md`: classic commands,
//! calibration packets, memory reply, status word, coefficients at
//! 0x8010): nothing is sent before `31`; then G then M, each acknowledged;
//! a coefficient word written with `39` is answered with what it left
//! there; `30` switches the mode off and the status bit follows.

use std::time::Instant;

use distox_sim::device::{CalibrationReading, Device, DeviceConfig};
use distox_sim::setup::{CALIBRATION_SESSION, Scenario};

fn status(dev: &mut Device, t: Instant) -> Vec<u8> {
    // X310 firmware 2.4 and later keep the status word at 0xC044.
    dev.handle_bytes(t, &[0x38, 0x44, 0xC0]);
    dev.poll_transmit().unwrap()
}

#[test]
fn x310_calibration_session_on_the_wire() {
    let t = Instant::now();
    let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    dev.connect(t);
    dev.load_calibration([CalibrationReading {
        g: [12545, 155, 1529],
        m: [17916, 5305, 5435],
    }]);
    // Calibration mode off: a press sends nothing of the calibration.
    assert_eq!(dev.remaining(), 0);
    assert!(!dev.take_shot(t));
    assert_eq!(dev.poll_transmit(), None);
    // Status word: bit 9 Bluetooth, bit 5 calibration (clear).
    assert_eq!(status(&mut dev, t), [0x38, 0x44, 0xC0, 0x00, 0x02, 0, 0, 0]);

    dev.handle_bytes(t, &[0x31]);
    assert_eq!(status(&mut dev, t), [0x38, 0x44, 0xC0, 0x20, 0x02, 0, 0, 0]);
    assert_eq!(dev.remaining(), 1);
    assert!(dev.take_shot(t));
    // G: type 02, x y z little-endian int16 (12545 = 0x3101, 155 = 0x009B,
    // 1529 = 0x05F9), reading number 1; sequence bit clear first.
    assert_eq!(
        dev.poll_transmit().unwrap(),
        [0x02, 0x01, 0x31, 0x9B, 0x00, 0xF9, 0x05, 0x01]
    );
    assert_eq!(dev.poll_transmit(), None, "M waits for G's ack");
    dev.handle_bytes(t, &[0x55]);
    // M: type 03 with the sequence bit now set (17916 = 0x45FC,
    // 5305 = 0x14B9, 5435 = 0x153B).
    assert_eq!(
        dev.poll_transmit().unwrap(),
        [0x83, 0xFC, 0x45, 0xB9, 0x14, 0x3B, 0x15, 0x01]
    );
    dev.handle_bytes(t, &[0xD5]);
    assert_eq!(dev.poll_transmit(), None);

    // Write the first coefficient word, read it back.
    dev.handle_bytes(t, &[0x39, 0x10, 0x80, 0x57, 0x09, 0x09, 0x6E]);
    assert_eq!(
        dev.poll_transmit().unwrap(),
        [0x38, 0x10, 0x80, 0x57, 0x09, 0x09, 0x6E, 0x00]
    );
    dev.handle_bytes(t, &[0x38, 0x10, 0x80]);
    assert_eq!(
        dev.poll_transmit().unwrap(),
        [0x38, 0x10, 0x80, 0x57, 0x09, 0x09, 0x6E, 0x00]
    );

    dev.handle_bytes(t, &[0x30]);
    assert_eq!(status(&mut dev, t), [0x38, 0x44, 0xC0, 0x00, 0x02, 0, 0, 0]);
}

#[test]
fn the_calibration_session_scenario_holds_56_readings() {
    let Scenario::Calibration(readings) = Scenario::from_name(CALIBRATION_SESSION, 1) else {
        panic!("not a calibration scenario");
    };
    assert_eq!(readings.len(), 56);
    // The first and last rows of testdata/calibration/set1.csv.
    assert_eq!(readings[0].g, [12545, 155, 1529]);
    assert_eq!(readings[55].m, [7841, 4231, -15895]);
}
