//! What a surveyor says at the station — *Stand at…* and the name of the
//! station the next leg reaches — as the edits the live view's station bar
//! makes for them (`live::commands`: `SetCurrentStation` on the cave's
//! station of that name, created if new; `SetNextStation`). The simulated
//! surveyor speaks through this (`session` for `hedgehog log --sim` and
//! `hedgehog live --sim`, `hedgehog sim --stations-into`), so a bundled
//! demo's side passage starts where the survey says it does.
//!
//! It decides nothing about legs: in a logging session these edits go
//! through the session's store thread, which tells the daemon's placement
//! stage of them as they commit (`store::writer`); written by another
//! process (`hedgehog sim --say-into`) the stage reads them when the log's
//! `data_version` moves.

use distox_sim::surveyor::StationSay;

use crate::store::edit::Edit;
use crate::store::{Store, StoreError, TripId};

/// Applies what was said to trip `trip` (created if new, as a logger
/// creates it); returns the trip.
pub fn apply(s: &mut Store, trip: &str, say: &StationSay) -> Result<TripId, StoreError> {
    let t = s.trip_for_logging(trip)?;
    match say {
        StationSay::StandAt(name) => {
            let st = s.station_or_new(t, name)?;
            s.edit(&Edit::SetCurrentStation {
                trip: t,
                station: Some(st),
            })?;
        }
        StationSay::NextStation(name) => {
            s.edit(&Edit::SetNextStation {
                trip: t,
                name: Some(name.clone()),
            })?;
        }
    }
    Ok(t)
}
