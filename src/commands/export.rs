//! `hedgehog export`: the trips picked by `--trip`, `--day` or `--all`
//! (default: the newest) written in one format by `hedgehog::export`;
//! `--legs` says how the PMLS export writes the legs.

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
        legs,
    } = args;
    use hedgehog::export::{ExportOptions, Format, Selection, export_with};
    if legs.is_some() && format != Format::Pmls {
        anyhow::bail!(
            "--legs is for --format pmls: the {format} export always writes the legs as measured and lets the tool adjust them"
        );
    }
    let selection = match (trip, day, all) {
        (Some(t), _, _) => Selection::Trip(t),
        (_, Some(d), _) => Selection::Day(d),
        (_, _, true) => Selection::All,
        _ => {
            let store = open_log_read_only(&db)?;
            Selection::Trip(pick_trip(&store, &db, None)?.details.name)
        }
    };
    let options = ExportOptions {
        pmls_legs: legs.unwrap_or_default(),
    };
    let s = export_with(&db, &selection, format, &out, force, &options)?;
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
    for n in &s.notes {
        println!("{format}: {n}");
    }
    for u in &s.untied {
        println!("{u}");
    }
    Ok(ExitCode::SUCCESS)
}
