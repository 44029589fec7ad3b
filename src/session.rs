//! A logging session: the store thread, one daemon thread per device and,
//! when asked, a simulated device on a pseudo-terminal, all started and
//! stopped together. `hedgehog log` and `hedgehog live` both run one, so a
//! shot takes the same way into the log from either.
//!
//! It prints nothing: every device's [`Status`] goes to the caller's
//! callback, named by the device's address.
//!
//! It is the one part of the app, beside the commands, that starts the
//! simulator (`distox_sim::setup`): the daemon itself knows only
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

/// A simulated device to start in this process.
#[derive(Debug, Clone, PartialEq)]
pub struct SimDevice {
    /// A bundled recording's name, a `.dxlog` file, a survey `.csv`, or
    /// `synthetic-good` / `synthetic-bad`.
    pub scenario: String,
    /// Speed-up factor.
    pub speed: f64,
    /// The order a survey file is played in.
    pub order: distox_sim::setup::Order,
}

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
        source: distox_sim::setup::SetupError,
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

/// The simulator's thread and its stop flag.
type SimThread = (Arc<AtomicBool>, JoinHandle<std::io::Result<(usize, usize)>>);

/// A running session.
pub struct LogSession {
    stop: Arc<AtomicBool>,
    devices: Vec<(SessionDevice, mpsc::Sender<DeviceCommand>)>,
    handles: Vec<JoinHandle<Result<RunSummary, DeviceFailure>>>,
    store_thread: Option<StoreThread>,
    sim: Option<SimThread>,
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

/// The simulator's name for the logger's model: the simulator shares only
/// bytes with the logger, not its types.
pub fn sim_model(model: DeviceModel) -> Result<distox_sim::Model, distox_sim::setup::SetupError> {
    Ok(model.as_str().parse::<distox_sim::Model>()?)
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
        let mut sim_runner = None;
        let mut sim_path = None;
        if let Some(s) = &opts.sim {
            use distox_sim::setup::{Listen, Scenario, SimOptions, build};
            let sim_error = |source| SessionError::Sim {
                scenario: s.scenario.clone(),
                source,
            };
            let sim_opts = SimOptions {
                model: sim_model(opts.model).map_err(sim_error)?,
                firmware: None,
                scenario: Scenario::from_name(&s.scenario, 1).in_order(s.order),
                interval: std::time::Duration::from_millis(1500),
                speed: s.speed,
                faults: None,
                listen: Listen::Pty,
            };
            let runner = build(&sim_opts).map_err(sim_error)?;
            let path = runner.describe();
            addresses.push(Address::Serial(path.clone()));
            sim_path = Some(path);
            sim_runner = Some(runner);
        }
        if addresses.is_empty() {
            return Err(SessionError::NoDevice);
        }
        let (writer, store_thread) =
            StoreWriter::spawn(&opts.db).map_err(|source| SessionError::Store {
                path: opts.db.clone(),
                source,
            })?;
        if let Some(mut runner) = sim_runner {
            // The simulated surveyor says where they stand and names the
            // stations, through the edits the live view's station bar
            // makes; what comes before the first shot is said before any
            // device starts.
            let trip = opts.trip.clone();
            let first: Vec<_> = runner
                .station_actions()
                .iter()
                .filter(|a| a.before_shot == 0)
                .cloned()
                .collect();
            for a in &first {
                let (trip, a) = (trip.clone(), a.clone());
                if let Ok(Err(source)) =
                    writer.call(move |s| crate::station_say::apply(s, &trip, &a.say))
                {
                    return Err(SessionError::Store {
                        path: opts.db.clone(),
                        source,
                    });
                }
            }
            let hearer = writer.clone();
            runner.hear_stations(Box::new(move |a| {
                let (trip, say) = (trip.clone(), a.say.clone());
                match hearer.call(move |s| crate::station_say::apply(s, &trip, &say)) {
                    Ok(Ok(())) => {}
                    Ok(Err(e)) => eprintln!("hedgehog: the simulated surveyor's {a}: {e}"),
                    Err(_) => {}
                }
            }));
            let flag = runner.stop_flag();
            let h = std::thread::spawn(move || runner.run());
            sim = Some((flag, h));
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
        // The simulator first: its surveyor holds a handle on the store
        // thread, which ends only when every handle is gone.
        if let Some((flag, h)) = self.sim.take() {
            flag.store(true, Ordering::Relaxed);
            let _ = h.join();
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
