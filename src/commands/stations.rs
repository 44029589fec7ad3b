//! `hedgehog stations`: station coordinates as CSV, over the one network
//! of every trip.

use std::io::{self, Write};
use std::process::ExitCode;

use super::open_log_read_only;
use crate::cli::StationsArgs;

/// Prints `trip,station,east_m,north_m,up_m` lines; loops and pieces not
/// joined to the origin go to stderr.
pub fn run(args: StationsArgs) -> anyhow::Result<ExitCode> {
    let StationsArgs { db, trip } = args;
    let (db, trip) = (db.as_path(), trip.as_deref());
    let mut store = open_log_read_only(db)?;
    let trips = match trip {
        Some(name) => vec![
            store
                .trip_by_name(name)?
                .ok_or_else(|| anyhow::anyhow!("{}: no trip named {name:?}", db.display()))?,
        ],
        None => store.trips()?,
    };
    // One network over every trip: a station is placed once, listed under
    // the first trip (of those asked for) that uses it.
    let snap = hedgehog::survey::snapshot::Snapshot::load_cave(&mut store)?;
    let mut out = io::stdout().lock();
    writeln!(out, "trip,station,east_m,north_m,up_m")?;
    let mut listed = std::collections::BTreeSet::new();
    for t in &trips {
        for (_, name) in store.station_names(t.id)? {
            let Some(p) = snap.coordinates.positions.get(&name) else {
                continue;
            };
            if listed.insert(name.clone()) {
                writeln!(
                    out,
                    "{},{},{:.4},{:.4},{:.4}",
                    t.details.name, name, p[0], p[1], p[2]
                )?;
            }
        }
    }
    if snap.coordinates.loops > 0 {
        eprintln!(
            "{} loop(s), worst leg misclosure {:.3} m",
            snap.coordinates.loops,
            snap.coordinates.worst_misclosure_m()
        );
    }
    if !snap.coordinates.disconnected.is_empty() {
        eprintln!(
            "not connected to the origin {} (placed as if their first station were there): {}",
            snap.origin,
            snap.coordinates.disconnected.join(", ")
        );
    }
    Ok(ExitCode::SUCCESS)
}
