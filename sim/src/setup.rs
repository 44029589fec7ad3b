//! Builds a ready-to-run simulated device from options like those of
//! `hedgehog sim`: the model and firmware, the scenario (survey file,
//! recording, or none), the pacing, the faults and the endpoint.

use std::path::PathBuf;
use std::time::Duration;

use crate::model::{Firmware, Model};

use crate::device::{Device, DeviceConfig};
use crate::duplex::Faults;
use crate::dxlog::{DxlogError, Recording};
use crate::record::device_items;
use crate::run::{Pacing, Runner};
use crate::survey::{SurveyError, read_scenario, scenario};
use crate::transport::{Endpoint, TcpEndpoint};

/// Where the device listens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Listen {
    /// A new pseudo-terminal (Linux).
    Pty,
    /// A TCP listener on this address.
    Tcp(String),
}

/// What the device plays.
#[derive(Debug, Clone, PartialEq)]
pub enum Scenario {
    /// Nothing: the device is idle and answers commands.
    Idle,
    /// A survey file, in any layout [`survey_files::read_survey`] reads: PMLS (7 fields
    /// or TopoDroid's `shots` layouts), TopoDroid CSV, PocketTopo text, a
    /// Polygon `.cave`. Shots the source marks deleted are played too: the
    /// device took them.
    Survey(PathBuf),
    /// A survey file played as surveyed, in an order other than the
    /// table's ([`Order`]), with the surveyor's timing
    /// ([`crate::surveyor::timing`]).
    Played {
        /// The survey file.
        path: PathBuf,
        /// The order.
        order: Order,
    },
    /// A `.dxlog` recording.
    Recording(PathBuf),
    /// Shots given directly.
    Shots(Vec<crate::scenario::ScenarioShot>),
    /// A synthetic cave, in the order it was generated (each leg, then its
    /// station's splays), one shot every `interval`.
    Synthetic(crate::synthetic::CaveSpec),
    /// A synthetic cave as a surveyor shoots it: a station's splays (when
    /// it has at least [`crate::surveyor::SCAN_MIN_SPLAYS`]) scanned along
    /// a sweep, legs pressed, with the surveyor's timing
    /// ([`crate::surveyor::scan_sessions`], [`crate::surveyor::timing`]).
    /// What `hedgehog sim --synthetic` plays unless told `--order table`.
    SyntheticScanned(crate::synthetic::CaveSpec),
    /// A bundled recording, by name (see [`BUNDLED`]).
    Bundled(&'static str),
    /// A calibration session to be taken live: the device is idle until the
    /// host switches calibration mode on (`31`), then sends these readings,
    /// one every `interval`, as G/M packet pairs (X310: numbered; A3:
    /// number 0; DistoX-BLE: one frame a reading), and stops sending when
    /// the host switches it off (`30`). What `hedgehog calibrate collect`
    /// reads from a simulator. [`CALIBRATION_SESSION`] is the name of 56
    /// real readings.
    Calibration(Vec<crate::device::CalibrationReading>),
}

/// The scenario name of a live calibration session of 56 real readings
/// (`testdata/calibration/set1.csv`, see `testdata/SOURCES.md`).
pub const CALIBRATION_SESSION: &str = "calibration-session";

/// What a steel object beside the device adds to its magnetometer's
/// reading (raw units; about 20 % of the Earth's field as a DistoX reads
/// it, a karabiner or a lamp held close). Hedgehog's own choice \[HH\].
pub const NEAR_STEEL: [i16; 3] = [3000, -2000, 1500];

/// Disturbs the M readings of the chosen calibration shots (1-based) as a
/// steel object beside the device would ([`NEAR_STEEL`]); shots beyond the
/// session are ignored.
pub fn near_steel(readings: &mut [crate::device::CalibrationReading], shots: &[usize]) {
    for &n in shots {
        if let Some(r) = n.checked_sub(1).and_then(|i| readings.get_mut(i)) {
            for (m, d) in r.m.iter_mut().zip(NEAR_STEEL) {
                *m = m.saturating_add(d);
            }
        }
    }
}

/// Reads calibration readings, `gx,gy,gz,mx,my,mz` a line (raw int16), `#`
/// comments and blank lines skipped; `None` at the first line that is not.
pub fn calibration_readings(text: &str) -> Option<Vec<crate::device::CalibrationReading>> {
    let mut out = Vec::new();
    for line in text.lines() {
        let body = line.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let v: Vec<i16> = body
            .split(',')
            .map(|f| f.trim().parse().ok())
            .collect::<Option<_>>()?;
        let [gx, gy, gz, mx, my, mz] = v[..] else {
            return None;
        };
        out.push(crate::device::CalibrationReading {
            g: [gx, gy, gz],
            m: [mx, my, mz],
        });
    }
    Some(out)
}

/// The order a survey file or a synthetic cave is played in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// The table's order, one shot every `interval`.
    Table,
    /// As a team walks it ([`crate::surveyor::walk_order`]): each leg as
    /// three presses, then the splays of the station it reaches, scanned.
    /// A synthetic cave is generated in walking order: its stations'
    /// splays are scanned ([`Scenario::SyntheticScanned`]).
    Walk,
    /// Its splays alone, as one scan station `0`
    /// ([`crate::surveyor::splays_alone`]).
    Splays,
    /// The table's order, as it was surveyed: for an export that averages
    /// each leg into one row and keeps the shots in the order taken
    /// (TopoDroid, PocketTopo), each leg row as three presses
    /// ([`crate::surveyor::legs_as_presses`]), with the surveyor's timing.
    Surveyed,
}

impl std::str::FromStr for Order {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "table" => Ok(Order::Table),
            "walk" => Ok(Order::Walk),
            "splays" => Ok(Order::Splays),
            "surveyed" => Ok(Order::Surveyed),
            other => Err(format!(
                "order {other:?}: choose table, walk, splays or surveyed"
            )),
        }
    }
}

impl Scenario {
    /// The same scenario played in `order` (survey files and synthetic
    /// caves have one; a synthetic cave's splays alone are its walk).
    pub fn in_order(self, order: Order) -> Scenario {
        match (self, order) {
            (Scenario::Survey(path), Order::Walk | Order::Splays | Order::Surveyed) => {
                Scenario::Played { path, order }
            }
            (Scenario::Synthetic(spec), Order::Walk | Order::Splays | Order::Surveyed) => {
                Scenario::SyntheticScanned(spec)
            }
            (Scenario::SyntheticScanned(spec), Order::Table) => Scenario::Synthetic(spec),
            (s, _) => s,
        }
    }

    /// The order it plays in when none is asked for: a synthetic cave as a
    /// surveyor scans it, anything else as it is.
    pub fn default_order(&self) -> Order {
        match self {
            Scenario::Synthetic(_) | Scenario::SyntheticScanned(_) => Order::Walk,
            _ => Order::Table,
        }
    }
}

/// A survey's shots in `order` with when each is taken (at speed 1).
pub fn played_survey(
    path: &std::path::Path,
    order: Order,
) -> Result<(Vec<crate::scenario::ScenarioShot>, Vec<Duration>), SurveyError> {
    let survey = survey_files::read_survey(path)?;
    let table = scenario(&survey);
    let shots = match order {
        Order::Table => table,
        Order::Splays => crate::surveyor::splays_alone(&table, "0"),
        Order::Surveyed => crate::surveyor::legs_as_presses(&table, crate::surveyor::Presses(3), 1),
        Order::Walk => {
            let start = survey
                .trips
                .first()
                .map(|t| t.init_station.clone())
                .filter(|s| !s.is_empty())
                .or_else(|| table.first().map(|s| s.from.clone()))
                .unwrap_or_default();
            crate::surveyor::walk_order(&table, &start, crate::surveyor::Presses(3), 1).0
        }
    };
    let at = crate::surveyor::timing(&shots, 1);
    Ok((shots, at))
}

/// The recordings built into the program: name, model, text.
pub const BUNDLED: &[(&str, &str)] = &[
    ("ferenc", include_str!("../recordings/ferenc-x310.dxlog")),
    (
        "synthetic-scan",
        include_str!("../recordings/synthetic-scan-x310.dxlog"),
    ),
    (
        "calibration",
        include_str!("../recordings/calibration-x310.dxlog"),
    ),
];

impl Scenario {
    /// Reads a scenario name as the command line gives it: a bundled
    /// recording's name, a `.dxlog` file, a survey file (PMLS `main.csv`,
    /// TopoDroid or PocketTopo export, Polygon `.cave`), or
    /// `synthetic-good` / `synthetic-bad`.
    pub fn from_name(name: &str, seed: u64) -> Scenario {
        if let Some((n, _)) = BUNDLED.iter().find(|(n, _)| *n == name) {
            return Scenario::Bundled(n);
        }
        if name == CALIBRATION_SESSION {
            let text = include_str!("../../testdata/calibration/set1.csv");
            return Scenario::Calibration(calibration_readings(text).unwrap_or_default());
        }
        let quality = match name {
            "synthetic-good" => Some(crate::synthetic::Quality::Good),
            "synthetic-bad" => Some(crate::synthetic::Quality::Bad),
            _ => None,
        };
        if let Some(quality) = quality {
            return Scenario::Synthetic(crate::synthetic::CaveSpec {
                seed,
                quality,
                ..Default::default()
            });
        }
        if name.ends_with(".dxlog") {
            Scenario::Recording(PathBuf::from(name))
        } else {
            Scenario::Survey(PathBuf::from(name))
        }
    }
}

/// Options for a simulated device.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// The device family to simulate.
    pub model: Model,
    /// Firmware (default: the newest for the model).
    pub firmware: Option<Firmware>,
    /// What to play.
    pub scenario: Scenario,
    /// Seconds between shots at speed 1 (not for recordings).
    pub interval: Duration,
    /// Speed-up factor.
    pub speed: f64,
    /// Faults, if any.
    pub faults: Option<Faults>,
    /// Where to listen.
    pub listen: Listen,
}

/// Why the device could not be set up.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// The survey file is malformed.
    #[error(transparent)]
    Survey(#[from] SurveyError),
    /// The recording is malformed.
    #[error(transparent)]
    Recording(#[from] DxlogError),
    /// The recording is for another model than asked.
    #[error("{path}: the recording is of a {recorded}, not a {asked}")]
    ModelMismatch {
        /// The file.
        path: String,
        /// Its model.
        recorded: Model,
        /// The model asked for.
        asked: Model,
    },
    /// The name is no model the simulator plays.
    #[error(transparent)]
    UnknownModel(#[from] crate::model::UnknownModel),
    /// The model cannot be simulated.
    #[error(
        "cannot simulate a {0} this way (choose a3, x310 or xble; a bric plays surveys and synthetic caves, not recordings)"
    )]
    Model(Model),
    /// The endpoint could not be opened.
    #[error("cannot open {what}")]
    Endpoint {
        /// The endpoint asked for (a pty, a TCP address).
        what: String,
        /// Why.
        source: std::io::Error,
    },
    /// The synthetic cave's options are out of range.
    #[error("synthetic cave")]
    Synthetic(#[from] crate::synthetic::SpecError),
    /// The speed is out of range.
    #[error("speed must be a number from {min} to {max} (times real time), not {0}", min = MIN_SPEED, max = MAX_SPEED)]
    Speed(f64),
    /// The time between shots is out of range.
    #[error("the interval between shots must be from 0.001 to 3600 seconds, not {0} s")]
    Interval(f64),
}

/// A simulated device ready to run: a DistoX family member or a BRIC.
#[allow(clippy::large_enum_variant)] // one per program, never moved in a loop
pub enum Sim {
    /// A3, X310 or DistoX-BLE.
    Distox(Runner),
    /// BRIC4/BRIC5.
    Bric(crate::bric::BricRunner),
    /// SAP5 or SAP6.
    Sap(crate::sap::SapRunner),
}

impl Sim {
    /// Where a host connects.
    pub fn describe(&self) -> String {
        match self {
            Sim::Distox(r) => r.describe(),
            Sim::Bric(r) => r.describe(),
            Sim::Sap(r) => r.describe(),
        }
    }

    /// What the surveyor says at the station while playing (a DistoX
    /// family member playing a synthetic cave; nothing otherwise).
    pub fn station_actions(&self) -> &[crate::surveyor::StationAction] {
        match self {
            Sim::Distox(r) => r.station_actions(),
            Sim::Bric(_) | Sim::Sap(_) => &[],
        }
    }

    /// Who hears what the surveyor says ([`Runner::hear_stations`]).
    pub fn hear_stations(&mut self, hearer: crate::run::StationHearer) {
        if let Sim::Distox(r) = self {
            r.hear_stations(hearer);
        }
    }

    /// A flag that stops [`run`](Sim::run).
    pub fn stop_flag(&self) -> std::sync::Arc<std::sync::atomic::AtomicBool> {
        match self {
            Sim::Distox(r) => r.stop_flag(),
            Sim::Bric(r) => r.stop_flag(),
            Sim::Sap(r) => r.stop_flag(),
        }
    }

    /// Waits, taking no shot, until a host connects
    /// ([`Runner::wait_for_host`]). A BRIC has no such wait: it starts at
    /// once; a SAP shoots only while a host is there anyway.
    pub fn wait_for_host(&mut self) -> std::io::Result<()> {
        match self {
            Sim::Distox(r) => r.wait_for_host(),
            Sim::Bric(_) | Sim::Sap(_) => Ok(()),
        }
    }

    /// Takes these shots (1-based, in the order taken) beside a piece of
    /// steel ([`crate::steel`]); `false` for a BRIC or a SAP, whose
    /// simulators model no magnetic field.
    pub fn near_steel(&mut self, shots: &[usize]) -> bool {
        match self {
            Sim::Distox(r) => {
                r.near_steel(shots);
                true
            }
            Sim::Bric(_) | Sim::Sap(_) => shots.is_empty(),
        }
    }

    /// Takes these shots (1-based, in the order taken) in silent mode
    /// ([`crate::device::Device::silent_shots`]); `false` for a BRIC or a
    /// SAP.
    pub fn silent_shots(&mut self, shots: &[usize]) -> bool {
        match self {
            Sim::Distox(r) => {
                r.device_mut().silent_shots(shots.iter().copied());
                true
            }
            Sim::Bric(_) | Sim::Sap(_) => shots.is_empty(),
        }
    }

    /// A BRIC whose memory the surveyor clears at the device after shot
    /// `n` ([`crate::bric::BricDevice::clear_after`]); `false` for the
    /// others.
    pub fn clear_memory_after(&mut self, n: usize) -> bool {
        match self {
            Sim::Bric(r) => {
                r.device_mut().clear_after(n);
                true
            }
            Sim::Distox(_) | Sim::Sap(_) => false,
        }
    }

    /// Loads a calibration that does not belong to the board's sensors
    /// ([`crate::sensors::BAD`]); `false` for a BRIC or a SAP (no
    /// coefficient block).
    pub fn miscalibrate(&mut self) -> bool {
        match self {
            Sim::Distox(r) => {
                r.device_mut().miscalibrate();
                true
            }
            Sim::Bric(_) | Sim::Sap(_) => false,
        }
    }

    /// Runs until stopped; returns the shots taken and the packets left
    /// unacknowledged.
    pub fn run(&mut self) -> std::io::Result<(usize, usize)> {
        match self {
            Sim::Distox(r) => r.run(|_| false).map(|s| (s.taken, s.unsent)),
            Sim::Bric(r) => r.run().map(|n| (n, 0)),
            Sim::Sap(r) => r.run(),
        }
    }
}

/// Sets the device up; returns it, not yet running.
pub fn build(opts: &SimOptions) -> Result<Sim, SetupError> {
    check_pace(opts)?;
    if matches!(opts.model, Model::Bric | Model::Sap5 | Model::Sap6) {
        let shots = match &opts.scenario {
            Scenario::Idle => Vec::new(),
            Scenario::Shots(s) => s.clone(),
            Scenario::Survey(path) => read_scenario(path)?,
            Scenario::Played { path, order } => played_survey(path, *order)?.0,
            Scenario::Synthetic(spec) => spec.generate()?.shots,
            Scenario::SyntheticScanned(spec) => {
                crate::surveyor::scan_sessions(&spec.generate()?.shots)
            }
            Scenario::Recording(_) | Scenario::Bundled(_) | Scenario::Calibration(_) => {
                return Err(SetupError::Model(opts.model));
            }
        };
        let endpoint = open_endpoint(&opts.listen)?;
        let interval = opts.interval.div_f64(opts.speed);
        return Ok(match opts.model {
            Model::Bric => Sim::Bric(crate::bric::BricRunner::new(shots, endpoint, interval)),
            m => Sim::Sap(crate::sap::SapRunner::new(
                m == Model::Sap6,
                shots,
                endpoint,
                interval,
            )),
        });
    }
    build_distox(opts).map(Sim::Distox)
}

/// The slowest and fastest replay: beyond them a recording's times would
/// overflow a `Duration` or a run would never end.
pub const MIN_SPEED: f64 = 0.001;
/// See [`MIN_SPEED`].
pub const MAX_SPEED: f64 = 1_000_000.0;

fn check_pace(opts: &SimOptions) -> Result<(), SetupError> {
    if !(MIN_SPEED..=MAX_SPEED).contains(&opts.speed) {
        return Err(SetupError::Speed(opts.speed));
    }
    let secs = opts.interval.as_secs_f64();
    if !(0.001..=3600.0).contains(&secs) {
        return Err(SetupError::Interval(secs));
    }
    Ok(())
}

fn open_endpoint(listen: &Listen) -> Result<Box<dyn Endpoint>, SetupError> {
    Ok(match listen {
        Listen::Tcp(addr) => {
            Box::new(
                TcpEndpoint::bind(addr).map_err(|source| SetupError::Endpoint {
                    what: format!("TCP listener on {addr}"),
                    source,
                })?,
            )
        }
        #[cfg(target_os = "linux")]
        Listen::Pty => Box::new(crate::transport::PtyEndpoint::open().map_err(|source| {
            SetupError::Endpoint {
                what: "a pseudo-terminal".into(),
                source,
            }
        })?),
        #[cfg(not(target_os = "linux"))]
        Listen::Pty => {
            return Err(SetupError::Endpoint {
                what: "a pseudo-terminal".into(),
                source: std::io::Error::new(
                    std::io::ErrorKind::Unsupported,
                    "ptys are simulated on Linux only; use --listen",
                ),
            });
        }
    })
}

fn build_distox(opts: &SimOptions) -> Result<Runner, SetupError> {
    if !matches!(opts.model, Model::A3 | Model::X310 | Model::XBle) {
        return Err(SetupError::Model(opts.model));
    }
    check_pace(opts)?;
    let mut config = DeviceConfig::new(opts.model);
    if let Some(f) = opts.firmware {
        config.firmware = f;
    }
    let mut pacing = Pacing::Every {
        interval: opts.interval,
        speed: opts.speed,
    };
    let mut device;
    let mut actions = Vec::new();
    match &opts.scenario {
        Scenario::Idle => device = Device::new(config),
        Scenario::Calibration(readings) => {
            device = Device::new(config);
            device.load_calibration(readings.iter().copied());
        }
        Scenario::Shots(shots) => {
            device = Device::new(config);
            device.load_shots(shots.iter().cloned());
        }
        Scenario::Synthetic(spec) => {
            let cave = spec.generate()?;
            device = Device::new(config);
            device.load_shots(cave.shots);
        }
        Scenario::SyntheticScanned(spec) => {
            let shots = crate::surveyor::scan_sessions(&spec.generate()?.shots);
            pacing = Pacing::At {
                offsets: crate::surveyor::timing(&shots, spec.seed),
                speed: opts.speed,
            };
            actions =
                crate::surveyor::station_actions(&shots, crate::surveyor::SplaysAfterLeg::OfFrom);
            device = Device::new(config);
            device.load_shots(shots);
        }
        Scenario::Survey(path) => {
            let shots = read_scenario(path)?;
            device = Device::new(config);
            device.load_shots(shots);
        }
        Scenario::Played { path, order } => {
            let (shots, at) = played_survey(path, *order)?;
            pacing = Pacing::At {
                offsets: at,
                speed: opts.speed,
            };
            device = Device::new(config);
            device.load_shots(shots);
        }
        Scenario::Recording(_) | Scenario::Bundled(_) => {
            let (rec, path) = match &opts.scenario {
                Scenario::Recording(path) => (Recording::read(path)?, path.clone()),
                Scenario::Bundled(name) => {
                    let text = BUNDLED
                        .iter()
                        .find(|(n, _)| n == name)
                        .map(|(_, t)| *t)
                        .unwrap_or("");
                    let rec = Recording::parse(text).map_err(|e| DxlogError {
                        path: PathBuf::from(format!("bundled:{name}")),
                        ..e
                    })?;
                    (rec, PathBuf::from(format!("bundled:{name}")))
                }
                _ => unreachable!("matched above"),
            };
            if rec.model != opts.model {
                return Err(SetupError::ModelMismatch {
                    path: path.display().to_string(),
                    recorded: rec.model,
                    asked: opts.model,
                });
            }
            if let Some(f) = rec.firmware
                && opts.firmware.is_none()
            {
                config.firmware = f;
            }
            let items = device_items(&rec);
            pacing = Pacing::At {
                offsets: items.iter().map(|(t, _)| *t).collect(),
                speed: opts.speed,
            };
            device = Device::new(config);
            device.load_raw(items.into_iter().map(|(_, p)| p));
        }
    }
    let endpoint = open_endpoint(&opts.listen)?;
    let mut runner = Runner::new(device, endpoint, pacing, opts.faults.clone());
    runner.set_station_actions(actions);
    Ok(runner)
}
