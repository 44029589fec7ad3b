//! `hedgehog station`: sets a trip's current station, names the station
//! its next leg reaches (saying whether each name continues a station of
//! the cave or starts a new one), joins two station names into one, or
//! fixes a station at known coordinates (`--fix`, `--unfix`); all
//! reversible edits.
//!
//! A name that is not a station of the cave is an error that says the
//! nearest names by spelling (`survey::find`): for `--join` and `--into`
//! always; for `--current` unless `--new` says to make it (or the cave has
//! no station yet); for `--next`, whose new name is its use, only when it
//! differs from a station's name in case alone.

use std::path::Path;
use std::process::ExitCode;

use hedgehog::store::edit::Edit;
use hedgehog::store::{StationId, Store, Trip};
use hedgehog::survey::find::{Finder, Place};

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
        fix,
        unfix,
        new,
    } = args;
    let mut store = open_log(&db)?;
    if let Some(fix) = fix {
        return set_fix(&mut store, &db, &fix);
    }
    if let Some(name) = unfix {
        return remove_fix(&mut store, &db, &name);
    }
    if let (Some(join), Some(into)) = (join, into) {
        let (station, into_id) = (
            known_station(&store, &db, &join, false)?,
            known_station(&store, &db, &into, false)?,
        );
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
        if let Some(n) = &name
            && !new
            && store.find_station(n)?.is_none()
        {
            let names = store.cave_station_names()?;
            if names
                .iter()
                .any(|(_, s)| s.to_lowercase() == n.to_lowercase())
            {
                anyhow::bail!("{}", unknown(&db, n, &names, true));
            }
        }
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
    if !new && store.find_station(&current)?.is_none() {
        let names = store.cave_station_names()?;
        if !names.is_empty() {
            anyhow::bail!("{}", unknown(&db, &current, &names, true));
        }
    }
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

/// How many names an unknown name's error offers.
const OFFERED: usize = 3;

/// The words for a name no station of the cave has: the nearest names by
/// spelling, and (`may_be_new`) how to make it a new station.
fn unknown(db: &Path, name: &str, names: &[(StationId, String)], may_be_new: bool) -> String {
    let finder = Finder::new(
        names
            .iter()
            .map(|(_, n)| Place {
                name: n.clone(),
                position: None,
                piece: 0,
                in_trip: false,
            })
            .collect(),
        None,
    );
    let nearest: Vec<String> = finder
        .nearest_names(name, OFFERED)
        .into_iter()
        .map(|n| format!("`{n}`"))
        .collect();
    let mut s = format!("{}: no station `{name}` in the cave", db.display());
    if !nearest.is_empty() {
        s.push_str(&format!("; nearest names: {}", nearest.join(", ")));
    }
    if may_be_new {
        s.push_str(&format!(" (--new makes `{name}` a new station)"));
    }
    s
}

/// A station of the cave by its exact name, or the error naming the
/// nearest names.
fn known_station(
    store: &Store,
    db: &Path,
    name: &str,
    may_be_new: bool,
) -> anyhow::Result<StationId> {
    match store.find_station(name)? {
        Some(id) => Ok(id),
        None => {
            let names = store.cave_station_names()?;
            anyhow::bail!("{}", unknown(db, name, &names, may_be_new))
        }
    }
}

/// A station of the cave by name, or an error naming the log.
fn cave_station(store: &Store, db: &Path, name: &str) -> anyhow::Result<StationId> {
    store.find_station(name)?.ok_or_else(|| {
        anyhow::anyhow!(
            "{}: no station named {name:?} in the cave (hedgehog stations --db {} lists them)",
            db.display(),
            db.display()
        )
    })
}

/// `--fix NAME EAST NORTH UP`.
fn set_fix(store: &mut Store, db: &Path, fix: &[String]) -> anyhow::Result<ExitCode> {
    let [name, e, n, u] = fix else {
        anyhow::bail!("--fix takes NAME EAST NORTH UP, got {} value(s)", fix.len());
    };
    let number = |what: &str, v: &str| -> anyhow::Result<f64> {
        match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => anyhow::bail!("--fix {name}: {what} {v:?} is not a number of metres"),
        }
    };
    let p = [number("east", e)?, number("north", n)?, number("up", u)?];
    let station = cave_station(store, db, name)?;
    let was = store.fix_of(station)?;
    let edit = store.edit(&Edit::SetFix {
        station,
        position: Some(p),
    })?;
    let replaced = match was {
        Some(w) => format!(
            ", replacing its fix at {} {} {} (from {})",
            w.position[0], w.position[1], w.position[2], w.source
        ),
        None => String::new(),
    };
    println!(
        "station {name} fixed at east {} north {} up {} m{replaced} (edit {}; undo or --unfix {name} removes it); hedgehog stations places its piece of the survey by it",
        p[0], p[1], p[2], edit.0
    );
    Ok(ExitCode::SUCCESS)
}

/// `--unfix NAME`.
fn remove_fix(store: &mut Store, db: &Path, name: &str) -> anyhow::Result<ExitCode> {
    let station = cave_station(store, db, name)?;
    let Some(was) = store.fix_of(station)? else {
        anyhow::bail!(
            "{}: station {name:?} has no fix; nothing changed",
            db.display()
        );
    };
    let edit = store.edit(&Edit::SetFix {
        station,
        position: None,
    })?;
    println!(
        "station {name} no longer fixed (it was at east {} north {} up {} m, from {}) (edit {}; undo puts the fix back)",
        was.position[0], was.position[1], was.position[2], was.source, edit.0
    );
    Ok(ExitCode::SUCCESS)
}
