//! `hedgehog station`: sets a trip's current station, names the station
//! its next leg reaches (saying whether each name continues a station of
//! the cave or starts a new one), or joins two station names into one; all
//! reversible edits.

use std::path::Path;
use std::process::ExitCode;

use hedgehog::store::edit::Edit;
use hedgehog::store::{StationId, Store, Trip};

use super::{open_log, pick_trip};
use crate::cli::StationArgs;

/// Runs `hedgehog station`.
pub fn run(args: StationArgs) -> anyhow::Result<ExitCode> {
    let StationArgs {
        db,
        trip,
        current,
        next,
        join,
        into,
    } = args;
    let mut store = open_log(&db)?;
    if let (Some(join), Some(into)) = (join, into) {
        let find = |name: &str| -> anyhow::Result<StationId> {
            store.find_station(name)?.ok_or_else(|| {
                anyhow::anyhow!("{}: no station named {name:?} in the cave", db.display())
            })
        };
        let (station, into_id) = (find(&join)?, find(&into)?);
        let edit = store.edit(&Edit::JoinStations {
            station,
            into: into_id,
        })?;
        println!(
            "station {join} joined into {into} (edit {}; undo separates them)",
            edit.0
        );
        return Ok(ExitCode::SUCCESS);
    }
    let t = pick_trip(&store, &db, trip.as_deref())?;
    if let Some(next) = next {
        let name = Some(next.trim().to_string()).filter(|n| !n.is_empty());
        let edit = store.edit(&Edit::SetNextStation {
            trip: t.id,
            name: name.clone(),
        })?;
        match name {
            Some(n) => {
                let what = match describe(&mut store, &db, &t, &n)? {
                    w if w.starts_with("a new station") => w,
                    w => format!("{w}: the leg closes a loop there"),
                };
                println!(
                    "next station of trip {:?} will be {n}: {what} (edit {})",
                    t.details.name, edit.0
                );
            }
            None => println!(
                "next station of trip {:?} will be numbered (edit {})",
                t.details.name, edit.0
            ),
        }
    }
    let Some(current) = current else {
        return Ok(ExitCode::SUCCESS);
    };
    let what = describe(&mut store, &db, &t, &current)?;
    let st = store.station_or_new(t.id, &current)?;
    let edit = store.edit(&Edit::SetCurrentStation {
        trip: t.id,
        station: Some(st),
    })?;
    println!(
        "current station of trip {:?} is now {current}: {what} (edit {})",
        t.details.name, edit.0
    );
    Ok(ExitCode::SUCCESS)
}

/// Whether `name` continues a station of the cave (and of which other
/// trips) or starts a new one, so that a typo does not go unseen.
fn describe(store: &mut Store, db: &Path, trip: &Trip, name: &str) -> anyhow::Result<String> {
    let known = store.cave_station_names()?.len();
    Ok(match store.find_station(name)? {
        Some(id) => {
            let trips = store.trips()?;
            let names: Vec<String> = store
                .station_trips(id)?
                .into_iter()
                .filter(|tid| *tid != trip.id)
                .filter_map(|tid| trips.iter().find(|x| x.id == tid))
                .map(|x| format!("{:?}", x.details.name))
                .collect();
            if names.is_empty() {
                "a station of this trip".to_string()
            } else {
                format!("the station surveyed in trip {}", names.join(", "))
            }
        }
        None if known > 0 => format!(
            "a new station; the cave has {known} others (hedgehog stations --db {} lists them)",
            db.display()
        ),
        None => "a new station".to_string(),
    })
}
