//! `hedgehog stations`: station coordinates as CSV, over the one network
//! of every trip. In a cave with fixed points (`hedgehog station --fix`,
//! or an imported file's) the coordinates are the fixes' (see
//! `hedgehog::survey::coords::adjust_fixed`): each fix is said on stderr,
//! with how far each fix after its piece's first misses where the legs
//! alone put it. A station of a piece not tied to the cave is listed with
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
    let snap = hedgehog::cave::snapshot(&mut store, None)?;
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
    let fixes = &snap.coordinates.fixes;
    for f in fixes {
        eprintln!(
            "fixed: {} at east {} north {} up {} m",
            f.station, f.position[0], f.position[1], f.position[2]
        );
    }
    for m in &snap.coordinates.misfits {
        eprintln!(
            "fix of {} is {:.3} m from where the legs from {} put it (east {:+.3} north {:+.3} up {:+.3} m); both held, the difference spread over the legs between them",
            m.station,
            m.length_m(),
            m.first,
            m.misfit[0],
            m.misfit[1],
            m.misfit[2]
        );
    }
    let to_what = if fixes.is_empty() {
        format!("the origin {}", snap.origin)
    } else {
        let names: Vec<&str> = fixes.iter().map(|f| f.station.as_str()).collect();
        format!("a fixed station ({})", names.join(", "))
    };
    for (_, q) in pieces.untied() {
        eprintln!(
            "untied from {root}: not connected to {to_what} by any leg or shared station, so where it lies in the cave is unknown; listed from {root} at 0, 0, 0: {}",
            q.stations.join(", "),
            root = q.root,
        );
    }
    Ok(ExitCode::SUCCESS)
}
