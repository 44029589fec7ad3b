//! The simulated device that `hedgehog log --sim` and `hedgehog live --sim`
//! start in this process, and what its surveyor says at the station. It is
//! the commands': the library's one module that uses the simulator
//! (`distox_sim`); the logging session calls it only when a command asks
//! for `--sim`, and `hedgehog sim --say-into` uses [`say`]. Nothing else of
//! the library (store, daemon, survey, geometry, import, export) knows the
//! simulator.
//!
//! The device listens on a pseudo-terminal, so it reaches the daemon
//! through the same transport as a real one. Its surveyor's words —
//! *Stand at…* and the name of the station the next leg reaches
//! (`distox_sim::surveyor::station_actions`) — are applied as the edits the
//! live view's station bar makes for them (`live::commands`:
//! `SetCurrentStation` on the cave's station of that name, created if new;
//! `SetNextStation`), what comes before the first shot before any device
//! starts and the rest once the device is idle, before the next shot; so a
//! bundled demo's side passage starts where the survey says it does. It
//! decides nothing about legs: in a logging session these edits go through
//! the session's store thread, which tells the daemon's placement stage of
//! them as they commit (`store::writer`); written by another process
//! (`hedgehog sim --say-into`) the stage reads them when the log's
//! `data_version` moves.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use distox_protocol::DeviceModel;
use distox_sim::setup::{Listen, Scenario, Sim, SimOptions, build};
use distox_sim::surveyor::StationSay;

use crate::store::edit::Edit;
use crate::store::writer::StoreWriter;
use crate::store::{Store, StoreError, TripId};

pub use distox_sim::setup::{Order, SetupError as SimError};

/// The simulator's name for the logger's model: the simulator shares only
/// bytes with the logger, not its types.
pub fn sim_model(model: DeviceModel) -> Result<distox_sim::Model, SimError> {
    Ok(model.as_str().parse::<distox_sim::Model>()?)
}

/// A simulated device to start in this process.
#[derive(Debug, Clone, PartialEq)]
pub struct SimDevice {
    /// A bundled recording's name, a `.dxlog` file, a survey `.csv`, or
    /// `synthetic-good` / `synthetic-bad`.
    pub scenario: String,
    /// Speed-up factor.
    pub speed: f64,
    /// The order a survey file is played in.
    pub order: Order,
}

impl SimDevice {
    /// `--sim SCENARIO` at `speed`, in the order that scenario plays in
    /// unless told otherwise.
    pub fn new(scenario: &str, speed: f64, order: Option<Order>) -> SimDevice {
        SimDevice {
            scenario: scenario.to_string(),
            speed,
            order: order.unwrap_or_else(|| Scenario::from_name(scenario, 1).default_order()),
        }
    }

    /// Builds the device, listening on a new pseudo-terminal, as a `model`,
    /// one shot every 1.5 s at speed 1; it plays nothing until
    /// [`ListeningSim::start`].
    pub fn listen(&self, model: DeviceModel) -> Result<ListeningSim, SimError> {
        let sim = build(&SimOptions {
            model: sim_model(model)?,
            firmware: None,
            scenario: Scenario::from_name(&self.scenario, 1).in_order(self.order),
            interval: Duration::from_millis(1500),
            speed: self.speed,
            faults: None,
            listen: Listen::Pty,
        })?;
        Ok(ListeningSim {
            path: sim.describe(),
            sim,
        })
    }
}

/// A simulated device listening, not yet playing.
pub struct ListeningSim {
    sim: Sim,
    path: String,
}

impl ListeningSim {
    /// Where it listens (the pty's path).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Applies what the surveyor says before the first shot to trip `trip`
    /// through `writer`, then plays on a thread of its own, the surveyor's
    /// later words going through `writer` too (a word the log refuses is
    /// said on standard error, and the device plays on).
    pub fn start(mut self, writer: &StoreWriter, trip: &str) -> Result<RunningSim, StoreError> {
        let first: Vec<_> = self
            .sim
            .station_actions()
            .iter()
            .filter(|a| a.before_shot == 0)
            .cloned()
            .collect();
        for a in first {
            let trip = trip.to_string();
            if let Ok(Err(e)) = writer.call_telling(move |s| told(s, &trip, &a.say)) {
                return Err(e);
            }
        }
        let hearer = writer.clone();
        let trip = trip.to_string();
        self.sim.hear_stations(Box::new(move |a| {
            let (trip, words) = (trip.clone(), a.say.clone());
            match hearer.call_telling(move |s| told(s, &trip, &words)) {
                Ok(Ok(())) => {}
                Ok(Err(e)) => eprintln!("hedgehog: the simulated surveyor's {a}: {e}"),
                Err(_) => {}
            }
        }));
        let stop = self.sim.stop_flag();
        let mut sim = self.sim;
        let thread = std::thread::spawn(move || sim.run());
        Ok(RunningSim { stop, thread })
    }
}

impl ListeningSim {
    /// Plays on a thread of its own with no surveyor's words to apply
    /// (`hedgehog calibrate --sim`: a calibration session says nothing at
    /// a station).
    pub fn start_alone(self) -> RunningSim {
        let stop = self.sim.stop_flag();
        let mut sim = self.sim;
        let thread = std::thread::spawn(move || sim.run());
        RunningSim { stop, thread }
    }
}

/// A simulated device playing on its thread.
pub struct RunningSim {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<std::io::Result<(usize, usize)>>,
}

impl RunningSim {
    /// Stops it and waits for its thread (its surveyor's handle on the
    /// store thread goes with it).
    pub fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.thread.join();
    }
}

/// [`say`], for the store thread to tell the placement stages of the trip
/// it changed.
fn told(s: &mut Store, trip: &str, said: &StationSay) -> (Result<(), StoreError>, Option<TripId>) {
    match say(s, trip, said) {
        Ok(t) => (Ok(()), Some(t)),
        Err(e) => (Err(e), None),
    }
}

/// Applies what the surveyor said to trip `trip` (created if new, as a
/// logger creates it), as the station bar's edit; returns the trip.
pub fn say(s: &mut Store, trip: &str, say: &StationSay) -> Result<TripId, StoreError> {
    let t = s.trip_for_logging(trip)?;
    match say {
        StationSay::StandAt(name) => {
            let st = s.station_or_new(t, name)?;
            s.edit(&Edit::SetCurrentStation {
                trip: t,
                station: Some(st),
            })?;
        }
        StationSay::NextStation(name) => {
            s.edit(&Edit::SetNextStation {
                trip: t,
                name: Some(name.clone()),
            })?;
        }
    }
    Ok(t)
}
