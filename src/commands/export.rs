//! `hedgehog export`: the trips picked by `--trip`, `--day` or `--all`
//! (default: the newest) written in one format by `hedgehog::export`.

use std::process::ExitCode;

use super::{open_log_read_only, pick_trip};
use crate::cli::ExportArgs;

/// Runs `hedgehog export`; says what it wrote and replaced.
pub fn run(args: ExportArgs) -> anyhow::Result<ExitCode> {
    let ExportArgs {
        db,
        trip,
        day,
        all,
        format,
        out,
        force,
    } = args;
    use hedgehog::export::{Selection, export};
    let selection = match (trip, day, all) {
        (Some(t), _, _) => Selection::Trip(t),
        (_, Some(d), _) => Selection::Day(d),
        (_, _, true) => Selection::All,
        _ => {
            let store = open_log_read_only(&db)?;
            Selection::Trip(pick_trip(&store, &db, None)?.details.name)
        }
    };
    let s = export(&db, &selection, format, &out, force)?;
    for f in &s.files {
        println!("wrote {}", f.display());
    }
    for f in &s.replaced {
        println!("replaced {} (--force)", f.display());
    }
    println!(
        "{format}: {} trip(s), {} station(s), {} shot(s) of which {} splay(s)",
        s.trips, s.stations, s.shots, s.splays
    );
    for u in &s.untied {
        println!("{u}");
    }
    Ok(ExitCode::SUCCESS)
}
