//! A logging session: the store thread, one daemon thread per device and,
//! when asked, a simulated device on a pseudo-terminal, all started and
//! stopped together. `hedgehog log` and `hedgehog live` both run one, so a
//! shot takes the same way into the log from either.
//!
//! It prints nothing: every device's [`Status`] goes to the caller's
//! callback, named by the device's address.
//!
//! Its store thread is the process's one write path: the daemons' shots
//! and their placement stages, the simulated surveyor's words
//! (`sim_device`, told to the placement stages as they commit) and, in
//! `hedgehog live`, the window's edits ([`LogSession::writer`]).
//!
//! A simulated device (`--sim`) is the commands': [`crate::sim_device`]
//! builds and runs it, and the session only adds its pty to the devices
//! and stops it before the store thread. The daemon itself knows only
//! transports, so a simulated device reaches it on a pty, like a real one.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;

use distox_protocol::DeviceModel;

use crate::daemon::{
    DaemonError, DeviceCommand, DeviceSpec, RunSummary, Status, run_device_with_commands,
};
use crate::store::StoreError;
use crate::store::writer::{StoreThread, StoreWriter};
use crate::survey::legs::LegRules;
use crate::transport::Address;

pub use crate::sim_device::SimDevice;

/// What to log, and where.
#[derive(Debug, Clone)]
pub struct SessionOptions {
    /// Devices to connect to.
    pub addresses: Vec<Address>,
    /// A simulated device to add.
    pub sim: Option<SimDevice>,
    /// The station log.
    pub db: PathBuf,
    /// The trip shots go into.
    pub trip: String,
    /// Model of serial and TCP devices (BLE devices say theirs by name).
    pub model: DeviceModel,
    /// Leg detection.
    pub legs: LegRules,
    /// Prefix of automatic station names.
    pub station_prefix: String,
}

/// Why a session could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SessionError {
    /// The simulated device could not be set up.
    #[error("starting the simulated device ({scenario}): {source}")]
    Sim {
        /// The scenario asked for.
        scenario: String,
        /// Why.
        source: crate::sim_device::SimError,
    },
    /// No device named.
    #[error("say which device to log: --device PATH, --tcp ADDR, --ble NAME or --sim")]
    NoDevice,
    /// The station log could not be opened.
    #[error("opening the station log {path}: {source}")]
    Store {
        /// The file.
        path: PathBuf,
        /// Why.
        source: StoreError,
    },
}

/// A device as the session runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionDevice {
    /// Its address as the status lines name it.
    pub name: String,
    /// Its model.
    pub model: DeviceModel,
}

/// A device that stopped with an error: its name, the shots it stored
/// before, and why.
type DeviceFailure = (String, u64, DaemonError);

/// A running session.
pub struct LogSession {
    writer: StoreWriter,
    stop: Arc<AtomicBool>,
    devices: Vec<(SessionDevice, mpsc::Sender<DeviceCommand>)>,
    handles: Vec<JoinHandle<Result<RunSummary, DeviceFailure>>>,
    store_thread: Option<StoreThread>,
    sim: Option<crate::sim_device::RunningSim>,
    sim_path: Option<String>,
}

/// How a session ended.
#[derive(Debug, Default)]
pub struct SessionOutcome {
    /// Shots stored by all devices.
    pub shots: u64,
    /// Devices that stopped with an error.
    pub failures: Vec<(String, DaemonError)>,
    /// A device thread panicked.
    pub panicked: bool,
}

impl LogSession {
    /// Starts the store thread, the simulator (if any) and one daemon thread
    /// per device. `status` gets every device's status lines with its name.
    pub fn start(
        opts: &SessionOptions,
        status: impl Fn(&str, Status) + Send + Sync + 'static,
    ) -> Result<LogSession, SessionError> {
        let mut addresses = opts.addresses.clone();
        let mut sim = None;
        let mut listening = None;
        let mut sim_path = None;
        if let Some(s) = &opts.sim {
            let device = s.listen(opts.model).map_err(|source| SessionError::Sim {
                scenario: s.scenario.clone(),
                source,
            })?;
            addresses.push(Address::Serial(device.path().to_string()));
            sim_path = Some(device.path().to_string());
            listening = Some(device);
        }
        if addresses.is_empty() {
            return Err(SessionError::NoDevice);
        }
        let (writer, store_thread) =
            StoreWriter::spawn(&opts.db).map_err(|source| SessionError::Store {
                path: opts.db.clone(),
                source,
            })?;
        if let Some(device) = listening {
            // The simulated surveyor says where they stand and names the
            // stations, through the edits the live view's station bar
            // makes; what comes before the first shot is said before any
            // device starts.
            let running =
                device
                    .start(&writer, &opts.trip)
                    .map_err(|source| SessionError::Store {
                        path: opts.db.clone(),
                        source,
                    })?;
            sim = Some(running);
        }
        let stop = Arc::new(AtomicBool::new(false));
        let status = Arc::new(status);
        let mut devices = Vec::new();
        let mut handles = Vec::new();
        for address in addresses {
            let model = match &address {
                Address::Ble(name) => {
                    distox_protocol::ble::model_from_name(name).unwrap_or(opts.model)
                }
                _ => opts.model,
            };
            let spec = DeviceSpec {
                address: address.clone(),
                model,
                trip: opts.trip.clone(),
                legs: opts.legs.clone(),
                station_prefix: opts.station_prefix.clone(),
            };
            let (tx, rx) = mpsc::channel();
            let name = address.describe();
            devices.push((
                SessionDevice {
                    name: name.clone(),
                    model,
                },
                tx,
            ));
            let writer = writer.clone();
            let stop = stop.clone();
            let status = status.clone();
            handles.push(std::thread::spawn(move || {
                // Shots stored before a failure still count in the summary.
                let mut shots = 0;
                let r = run_device_with_commands(&spec, writer, stop, Some(rx), |s| {
                    if let Status::Shot { count, .. } = &s {
                        shots = *count;
                    }
                    status(&name, s)
                });
                r.map_err(|e| {
                    // Said at once, where the surveyor looks (the live
                    // view's banner, `hedgehog log`'s output), not only
                    // when the session ends.
                    status(&name, Status::Stopped(e.to_string()));
                    (name.clone(), shots, e)
                })
            }));
        }
        Ok(LogSession {
            writer,
            stop,
            devices,
            handles,
            store_thread: Some(store_thread),
            sim,
            sim_path,
        })
    }

    /// The flag that stops every device (each finishes the packet in hand).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// The session's store thread: the one write path of the process (the
    /// live view's edits go through it, so the placement stages hear the
    /// station bar's changes as they commit).
    pub fn writer(&self) -> StoreWriter {
        self.writer.clone()
    }

    /// Where the simulated device listens, when there is one.
    pub fn sim_path(&self) -> Option<&str> {
        self.sim_path.as_deref()
    }

    /// The devices, in the order they were started.
    pub fn devices(&self) -> impl Iterator<Item = &SessionDevice> {
        self.devices.iter().map(|(d, _)| d)
    }

    /// A sender of commands to device `name`.
    pub fn commands(&self, name: &str) -> Option<mpsc::Sender<DeviceCommand>> {
        self.devices
            .iter()
            .find(|(d, _)| d.name == name)
            .map(|(_, tx)| tx.clone())
    }

    /// Whether every device has stopped (each on its own: a device that
    /// fails says so with [`Status::Stopped`] and the others go on).
    pub fn all_stopped(&self) -> bool {
        self.handles.iter().all(|h| h.is_finished())
    }

    /// Waits for every device to stop (set [`stop_flag`](Self::stop_flag)
    /// first, or wait until each has failed on its own), then closes the
    /// store and the simulator.
    pub fn join(mut self) -> SessionOutcome {
        let mut out = SessionOutcome::default();
        for h in std::mem::take(&mut self.handles) {
            match h.join() {
                Ok(Ok(summary)) => out.shots += summary.shots,
                Ok(Err((name, shots, e))) => {
                    out.shots += shots;
                    out.failures.push((name, e));
                }
                Err(_) => out.panicked = true,
            }
        }
        self.finish();
        out
    }

    fn finish(&mut self) {
        self.devices.clear();
        // The simulator first: its surveyor speaks through the store
        // thread, which is closed next (after every job sent before).
        if let Some(sim) = self.sim.take() {
            sim.stop();
        }
        if let Some(t) = self.store_thread.take() {
            t.join();
        }
    }
}

impl Drop for LogSession {
    /// Stops and joins everything still running.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for h in std::mem::take(&mut self.handles) {
            let _ = h.join();
        }
        self.finish();
    }
}
