//! The body of each `hedgehog` subcommand, one module per command in the
//! manner of cargo (`commands::check` runs `hedgehog check`), and the few
//! steps several commands share: finding the trip, opening the log,
//! reading the device options. The command line's shape is `crate::cli`'s.

pub mod calibrate;
pub mod calibrate_trip;
pub mod check;
pub mod decode;
pub mod device_choice;
pub mod devices;
pub mod export;
pub mod import;
pub mod live;
pub mod log;
pub mod memory;
pub mod reconstruct;
pub mod scan;
pub mod sim;
pub mod station;
pub mod stations;

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use hedgehog::store::{Store, Trip};

use crate::cli::Commands;

/// Runs the subcommand; its exit code, or the error to report.
pub fn run(command: Commands) -> anyhow::Result<ExitCode> {
    match command {
        Commands::Decode(args) => decode::run(args),
        Commands::Sim(args) => sim::run(args),
        Commands::Log(args) => log::run(args),
        Commands::Live(args) => live::run(args),
        Commands::Stations(args) => stations::run(args),
        Commands::Devices(args) => devices::run(args),
        Commands::Check(args) => check::run(args),
        Commands::Station(args) => station::run(args),
        Commands::Scan(args) => scan::run(args),
        Commands::Export(args) => export::run(args),
        Commands::Import(args) => import::run(args),
        Commands::Reconstruct(args) => reconstruct::run(args),
        Commands::Calibrate(args) => calibrate::run(args),
        Commands::Memory(args) => memory::run(args),
    }
}

/// The trip named on the command line, or the newest.
fn pick_trip(store: &Store, db: &Path, name: Option<&str>) -> anyhow::Result<Trip> {
    match name {
        Some(name) => store
            .trip_by_name(name)?
            .ok_or_else(|| anyhow::anyhow!("{}: no trip named {name:?}", db.display())),
        None => store
            .trips()?
            .pop()
            .ok_or_else(|| anyhow::anyhow!("{}: no trips yet", db.display())),
    }
}

/// Opens the station log for writing, saying on stderr what a migration
/// of an older file did.
fn open_log(db: &Path) -> anyhow::Result<Store> {
    let store =
        Store::open(db).with_context(|| format!("opening the station log {}", db.display()))?;
    for n in store.migration_notes() {
        eprintln!(
            "hedgehog: {}: upgraded to schema version {}: {}",
            db.display(),
            n.version,
            n.text
        );
    }
    Ok(store)
}

/// Opens the station log for reading only (it must exist and be current).
fn open_log_read_only(db: &Path) -> anyhow::Result<Store> {
    Store::open_read_only(db).with_context(|| format!("opening the station log {}", db.display()))
}

/// The trip a logging session writes to when none is named: today's.
fn todays_trip() -> String {
    format!("trip {}", &hedgehog::store::now_utc()[..10])
}

/// The devices named by `--device`, `--tcp`, `--ble` (the simulator is added by the session).
fn addresses(
    device: &[String],
    tcp: &[String],
    ble: &[String],
) -> anyhow::Result<Vec<hedgehog::transport::Address>> {
    use hedgehog::transport::Address;
    let mut addresses: Vec<Address> = device.iter().cloned().map(Address::Serial).collect();
    addresses.extend(tcp.iter().cloned().map(Address::Tcp));
    for name in ble {
        match distox_protocol::ble::model_from_name(name) {
            Some(_) => addresses.push(Address::Ble(name.clone())),
            None => anyhow::bail!(
                "--ble {name}: the name matches no DistoX-BLE, SAP5, SAP6/DiscoX or BRIC pattern (run `hedgehog devices` to see what is around)"
            ),
        }
    }
    Ok(addresses)
}

/// Before logging: opens the log once (an older one is upgraded here, and
/// what that did is said), and starts the trip at `start` when asked.
fn prepare_log(db: &std::path::Path, trip: &str, start: Option<&str>) -> anyhow::Result<()> {
    if !db.exists() && start.is_none() {
        return Ok(());
    }
    let mut store = open_log(db)?;
    if let Some(start) = start {
        let known = store.find_station(start)?.is_some();
        let t = store.trip_for_logging(trip)?;
        let st = store.station_or_new(t, start)?;
        store.edit(&hedgehog::store::edit::Edit::SetCurrentStation {
            trip: t,
            station: Some(st),
        })?;
        eprintln!(
            "trip {trip:?} starts at {}station {start}",
            if known { "the cave's " } else { "new " }
        );
    }
    Ok(())
}
