//! `hedgehog scan`: opens or closes a scan run in a trip, or marks shots
//! already taken as one (a reversible edit).

use std::process::ExitCode;

use super::{open_log, pick_trip};
use crate::cli::{ScanAction, ScanArgs};

/// Runs `hedgehog scan`.
pub fn run(args: ScanArgs) -> anyhow::Result<ExitCode> {
    let ScanArgs {
        action,
        from,
        to,
        db,
        trip,
        drive,
    } = args;
    let mut store = open_log(&db)?;
    let t = pick_trip(&store, &db, trip.as_deref())?;
    if action == ScanAction::Mark {
        let from =
            from.ok_or_else(|| anyhow::anyhow!("scan mark: say where the scan began: --from ID"))?;
        let (run, edit) = store.mark_scan(
            t.id,
            hedgehog::store::ShotRowId(from),
            to.map(hedgehog::store::ShotRowId),
        )?;
        println!(
            "shots from {from}{} are scan run {run} (edit {}; undo restores any legs)",
            to.map_or(" on".to_string(), |t| format!(" to {t}")),
            edit.0
        );
    } else if action == ScanAction::Start {
        let ms = match drive {
            Some(secs) if secs.is_finite() && (0.3..=60.0).contains(&secs) => {
                Some((secs * 1000.0) as u32)
            }
            Some(secs) => {
                anyhow::bail!("--drive {secs}: give an interval from 0.3 to 60 seconds")
            }
            None => None,
        };
        let id = store.start_scan(t.id, ms)?;
        println!("scan run {id} open in trip {:?}", t.details.name);
    } else {
        match store.stop_scan(t.id)? {
            Some(id) => println!("scan run {id} closed"),
            None => println!("no scan run was open in trip {:?}", t.details.name),
        }
    }
    Ok(ExitCode::SUCCESS)
}
