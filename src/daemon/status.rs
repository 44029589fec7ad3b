//! What the daemon says (one [`Status`] line each) and what the surveyor
//! asks of a connected device ([`DeviceCommand`]).

use std::time::Duration;

/// What the daemon tells the surveyor, one line each.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Connected to the device.
    Connected {
        /// Where.
        address: String,
    },
    /// The device said who it is.
    Device {
        /// The firmware version as read from the device, e.g. "2.5".
        firmware: String,
        /// Status word, when read.
        status: Option<String>,
    },
    /// A shot is stored and acknowledged.
    Shot {
        /// How many this run.
        count: u64,
        /// Distance.
        distance_m: f64,
        /// Azimuth.
        azimuth_deg: f64,
        /// Inclination.
        inclination_deg: f64,
        /// The device flagged the reading (e.g. an inclination beyond ±90°).
        suspect: bool,
    },
    /// The link dropped or could not be opened; retrying.
    Reconnecting {
        /// Why.
        reason: String,
        /// When the next try is.
        retry_in: Duration,
    },
    /// Leg detection made a leg.
    Leg {
        /// From station.
        from: String,
        /// To station.
        to: String,
        /// A backsight of the previous leg.
        backsight: bool,
    },
    /// A scan run opened (`Some`) or closed (`None`).
    Scan {
        /// The run.
        run: Option<i64>,
        /// The host triggers the shots.
        driven: bool,
    },
    /// Shots arrive in a steady stream: perhaps a scan the surveyor has not
    /// marked.
    ScanProposed {
        /// The first shot of the stream.
        first_shot: i64,
    },
    /// Leg detection recognised a scan no one opened (`Some`: from that
    /// shot on, a sweep; its resting spots make no legs), or the stream left
    /// it (`None`).
    ScanRecognised {
        /// The first shot of the sweep.
        first_shot: Option<i64>,
    },
    /// A leg made earlier was a resting sweep after all: its shots are
    /// splays again.
    Unleg {
        /// Its shots.
        shots: Vec<i64>,
        /// Whose splays they are.
        station: String,
    },
    /// Bytes dropped by the link (logged; nothing stored is lost).
    Discarded {
        /// Why.
        reason: String,
    },
    /// The current station was set from outside (live view, CLI).
    CurrentStation(String),
    /// The caver named the station the next leg reaches (`None`: it is
    /// numbered).
    NextStation(Option<String>),
    /// The device's serial number, read at connect.
    Serial(u16),
    /// Something failed that the surveyor should know.
    Warning(String),
    /// The station log is busy (another program holds it): the shot was
    /// not stored and not acknowledged; the device keeps it and sends it
    /// again, and the daemon tries again.
    StoreBusy(String),
    /// A calibration packet (the device is in calibration mode) is stored
    /// and acknowledged: its sensor and raw values.
    Calibration {
        /// `'G'` or `'M'`.
        sensor: char,
        /// The raw x, y, z.
        xyz: [i16; 3],
    },
    /// The device's data store was read back ([`DeviceCommand::RecoverShots`]).
    Recovered {
        /// Shots it holds.
        in_memory: usize,
        /// Of them, shots the log had.
        known: usize,
        /// Of them, shots added to the trip as recovered (placed at no
        /// station).
        added: usize,
    },
    /// The device's data store was compared with the log
    /// ([`DeviceCommand::CheckMemory`]).
    MemoryChecked {
        /// Shots it holds.
        in_memory: usize,
        /// Of them, shots it counts as sent that the log lacks (taken in
        /// silent mode, by another app, while no logger listened).
        missing: usize,
    },
    /// This device is no longer logging, for good (the station log failed
    /// in a way that retrying does not mend): the device keeps its last
    /// unacknowledged shots.
    Stopped(String),
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Connected { address } => write!(f, "connected to {address}"),
            Status::Serial(n) => write!(f, "device serial number {n}"),
            Status::Device { firmware, status } => {
                write!(f, "device firmware {firmware}")?;
                if let Some(s) = status {
                    write!(f, ", {s}")?;
                }
                Ok(())
            }
            Status::Shot {
                count,
                distance_m,
                azimuth_deg,
                inclination_deg,
                suspect,
            } => write!(
                f,
                "shot {count:>5}  {distance_m:>8.3} m  {azimuth_deg:>7.2}°  {inclination_deg:>+7.2}°{}",
                if *suspect { "  SUSPECT" } else { "" }
            ),
            Status::Reconnecting { reason, retry_in } => {
                write!(
                    f,
                    "{reason}; reconnecting in {:.1} s",
                    retry_in.as_secs_f64()
                )
            }
            Status::Leg {
                from,
                to,
                backsight,
            } => {
                write!(
                    f,
                    "leg {from} → {to}{}",
                    if *backsight { " (backsight)" } else { "" }
                )
            }
            Status::Scan {
                run: Some(r),
                driven,
            } => {
                write!(
                    f,
                    "scan run {r} open{}: every shot is a splay",
                    if *driven { ", host-driven" } else { "" }
                )
            }
            Status::Scan { run: None, .. } => write!(f, "scan run closed"),
            Status::ScanProposed { first_shot } => write!(
                f,
                "shots arrive every 1-2.5 s since shot {first_shot}: if this is a scan, confirm it with `hedgehog scan mark --from {first_shot}` (no legs are made of it)"
            ),
            Status::ScanRecognised {
                first_shot: Some(s),
            } => write!(
                f,
                "scan recognised from shot {s}: a sweep, whose resting spots make no legs"
            ),
            Status::ScanRecognised { first_shot: None } => write!(f, "recognised scan ended"),
            Status::Unleg { shots, station } => write!(
                f,
                "not a leg after all: shots {} are splays of {station} (a resting sweep)",
                shots
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Status::Discarded { reason } => write!(f, "discarded bytes: {reason}"),
            Status::CurrentStation(c) => write!(f, "current station set to {c}"),
            Status::NextStation(Some(n)) => write!(f, "next station will be {n}"),
            Status::NextStation(None) => write!(f, "next station: numbered"),
            Status::Warning(w) => write!(f, "warning: {w}"),
            Status::StoreBusy(why) => write!(
                f,
                "station log busy ({why}): shot not stored yet; the device keeps it and sends it again"
            ),
            Status::Calibration { sensor, xyz } => write!(
                f,
                "calibration reading {sensor} {} {} {}",
                xyz[0], xyz[1], xyz[2]
            ),
            Status::Recovered {
                in_memory,
                known,
                added,
            } => write!(
                f,
                "device memory: {in_memory} shots, {known} already in the log, {added} recovered into the trip (placed at no station)"
            ),
            Status::MemoryChecked {
                in_memory,
                missing: 0,
            } => write!(
                f,
                "device memory checked: the log has every one of the {in_memory} shots it keeps"
            ),
            Status::MemoryChecked { in_memory, missing } => write!(
                f,
                "device memory holds {missing} shots this log lacks (of {in_memory}: taken in silent mode, by another app or with no logger listening); Recover shots from the device adds them"
            ),
            Status::Stopped(why) => {
                write!(f, "not logging: {why}; the device keeps its last shots")
            }
        }
    }
}

/// What the surveyor asks of a connected device (the live view's device
/// panel). The link refuses what the model or firmware cannot do (X310
/// before 2.3, A3), and the daemon says so as a [`Status::Warning`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceCommand {
    /// Switch the laser on.
    LaserOn,
    /// Switch the laser off.
    LaserOff,
    /// Take a measurement now.
    TakeShot,
    /// The scan leg detection recognised is none: its last resting run is
    /// a leg after all (for leg detection, not the device).
    NotAScan,
    /// Switch calibration mode on: the device then sends G/M readings,
    /// which the daemon stores as calibration readings.
    CalibrationOn,
    /// Switch calibration mode off.
    CalibrationOff,
    /// Read the device's data store back and add the shots the log lacks
    /// to the trip (`crate::recovery`), while logging goes on.
    RecoverShots,
    /// Read the device's data store back and say whether it keeps shots the
    /// log lacks, adding nothing (the live view asks at every connection).
    CheckMemory,
}

impl std::fmt::Display for DeviceCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DeviceCommand::LaserOn => "laser on",
            DeviceCommand::LaserOff => "laser off",
            DeviceCommand::TakeShot => "take a shot",
            DeviceCommand::NotAScan => "not a scan",
            DeviceCommand::CalibrationOn => "calibration mode on",
            DeviceCommand::CalibrationOff => "calibration mode off",
            DeviceCommand::RecoverShots => "recover shots from the device's memory",
            DeviceCommand::CheckMemory => "compare the device's memory with the log",
        })
    }
}
