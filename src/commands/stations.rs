//! `hedgehog stations`: station coordinates as CSV, over the one network
//! of every trip. A station of a piece not tied to the cave is listed with
//! its piece's own coordinates (its first station at 0, 0, 0) and marked
//! `untied from FIRST` in the `piece` column; the cave's are `cave`.

use std::io::{self, Write};
use std::process::ExitCode;

use super::open_log_read_only;
use crate::cli::StationsArgs;

/// Prints `trip,station,east_m,north_m,up_m,piece` lines; loops and the
/// untied pieces go to stderr too.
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
    writeln!(out, "trip,station,east_m,north_m,up_m,piece")?;
    let pieces = &snap.coordinates.pieces;
    let mut listed = std::collections::BTreeSet::new();
    for t in &trips {
        for (_, name) in store.station_names(t.id)? {
            let Some(p) = snap.coordinates.positions.get(&name) else {
                continue;
            };
            if listed.insert(name.clone()) {
                let piece = match pieces.piece_of(&name) {
                    Some(q) if !q.tied => format!("untied from {}", q.root),
                    _ => "cave".to_string(),
                };
                writeln!(
                    out,
                    "{},{},{:.4},{:.4},{:.4},{piece}",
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
    for (_, q) in pieces.untied() {
        eprintln!(
            "untied from {root}: not connected to the origin {} by any leg or shared station, so where it lies in the cave is unknown; listed from {root} at 0, 0, 0: {}",
            snap.origin,
            q.stations.join(", "),
            root = q.root,
        );
    }
    Ok(ExitCode::SUCCESS)
}
