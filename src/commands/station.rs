//! `hedgehog station`: sets a trip's current station (saying whether the
//! name continues a station of the cave or starts a new one), or joins two
//! station names into one; both reversible edits.

use std::process::ExitCode;

use super::{open_log, pick_trip};
use crate::cli::StationArgs;

/// Runs `hedgehog station`.
pub fn run(args: StationArgs) -> anyhow::Result<ExitCode> {
    let StationArgs {
        db,
        trip,
        current,
        join,
        into,
    } = args;
    let mut store = open_log(&db)?;
    if let (Some(join), Some(into)) = (join, into) {
        let find = |name: &str| -> anyhow::Result<hedgehog::store::StationId> {
            store.find_station(name)?.ok_or_else(|| {
                anyhow::anyhow!("{}: no station named {name:?} in the cave", db.display())
            })
        };
        let (station, into_id) = (find(&join)?, find(&into)?);
        let edit = store.edit(&hedgehog::store::edit::Edit::JoinStations {
            station,
            into: into_id,
        })?;
        println!(
            "station {join} joined into {into} (edit {}; undo separates them)",
            edit.0
        );
        return Ok(ExitCode::SUCCESS);
    }
    let current = current.unwrap_or_default();
    let t = pick_trip(&store, &db, trip.as_deref())?;
    // Say whether it continues a station of the cave or starts a
    // new one, so a typo does not go unseen.
    let existing = store.find_station(&current)?;
    let known = store.cave_station_names()?.len();
    let what = match existing {
        Some(id) => {
            let trips = store.trips()?;
            let names: Vec<String> = store
                .station_trips(id)?
                .into_iter()
                .filter(|tid| *tid != t.id)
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
    };
    let st = store.station(t.id, &current)?;
    let edit = store.edit(&hedgehog::store::edit::Edit::SetCurrentStation {
        trip: t.id,
        station: Some(st),
    })?;
    println!(
        "current station of trip {:?} is now {current}: {what} (edit {})",
        t.details.name, edit.0
    );
    Ok(ExitCode::SUCCESS)
}
