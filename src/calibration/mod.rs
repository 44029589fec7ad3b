//! Calibrating a DistoX from the logger: the conversation with the device
//! (`device`: calibration mode, the G/M readings, reading and writing the
//! coefficient block at 0x8010) and the calibration sessions the station
//! log holds (`sessions`). The computation itself is the
//! `distox-calibration` crate's; `hedgehog calibrate` (in the binary)
//! joins them.
//!
//! It does not log survey shots (the daemon does), and it writes to the
//! store only the calibration packets it is handed, through
//! `Store::store_calibration`.

pub mod device;
pub mod sessions;

pub use device::{CalibrationLink, CalibrationLinkError, DeviceReading, TakenPacket};
pub use sessions::{CalibrationSession, sessions};
