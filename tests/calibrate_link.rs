//! The calibration conversation against a simulated device that will not
//! enter calibration mode (its `31` never reaches the board): a clear
//! error naming the device, not a hang or a session of nothing.

use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_sim::device::{CalibrationReading, Device, DeviceConfig};
use hedgehog::calibration::{CalibrationLink, CalibrationLinkError};
use hedgehog::transport::{Transport, TransportError};

/// The simulated board on the other end of an in-memory wire, with the
/// host's `31` (calibration on) lost on the way.
struct Deaf {
    dev: Device,
    out: Vec<u8>,
}

impl Transport for Deaf {
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        let now = Instant::now();
        self.dev.handle_timeout(now);
        while let Some(b) = self.dev.poll_transmit() {
            self.out.extend(b);
        }
        if self.out.is_empty() {
            std::thread::sleep(timeout.min(Duration::from_millis(5)));
            return Ok(0);
        }
        let n = self.out.len().min(buf.len());
        buf[..n].copy_from_slice(&self.out[..n]);
        self.out.drain(..n);
        Ok(n)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        let kept: Vec<u8> = if bytes == [0x31] {
            vec![]
        } else {
            bytes.to_vec()
        };
        self.dev.handle_bytes(Instant::now(), &kept);
        Ok(())
    }
}

#[test]
fn a_device_that_never_enters_calibration_mode_is_an_error() {
    let mut dev = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    dev.connect(Instant::now());
    dev.load_calibration([CalibrationReading {
        g: [1, 2, 3],
        m: [4, 5, 6],
    }]);
    let wire = Deaf {
        dev,
        out: Vec::new(),
    };
    let mut link = CalibrationLink::over(Box::new(wire), DeviceModel::X310, "deaf-x310").unwrap();
    // The connect reads worked: it is a talking X310.
    assert!(link.firmware().is_some());
    let started = Instant::now();
    let e = link.set_calibration_mode(true).unwrap_err();
    assert!(
        matches!(
            &e,
            CalibrationLinkError::ModeNotChanged { wanted: true, .. }
        ),
        "{e}"
    );
    let said = e.to_string();
    assert!(said.contains("deaf-x310"), "{said}");
    assert!(said.contains("enter calibration mode"), "{said}");
    assert!(started.elapsed() < Duration::from_secs(10));
    // Switching it off (it is off) needs no command and succeeds.
    assert!(!link.set_calibration_mode(false).unwrap());
}
