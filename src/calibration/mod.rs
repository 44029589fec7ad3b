//! Calibrating a DistoX from the logger: the conversation with the device
//! (`device`: calibration mode, the G/M readings, reading and writing the
//! coefficient block at 0x8010) and the calibration sessions the station
//! log holds (`sessions`), and the live view's guided session (`guide`:
//! the next direction and roll, the coverage so far). The computation itself is the
//! `distox-calibration` crate's; `hedgehog calibrate` (in the binary)
//! joins them.
//!
//! It does not log survey shots (the daemon does; the check before a trip's
//! shots are taken here and stored by the caller as a check session), and it writes to the
//! store only the calibration packets it is handed, through
//! `Store::store_calibration`.

pub mod device;
pub mod guide;
pub mod sessions;

pub use device::{CalibrationLink, CalibrationLinkError, DeviceReading, TakenPacket};
pub use sessions::{CalibrationSession, sessions};
