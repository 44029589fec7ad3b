//! A scene of the cave model ([`CaveModel`], which the worker keeps
//! current): the trip in view (or the newest), the whole cave with that
//! trip's stations in front, the turtle meshes and the shot table by
//! station (each station's part kept in the worker's [`PartCache`]), the newest shot and the next
//! station's name, and what the field check of the trip is to look at.
//! Reads only the model; the check itself runs on the worker's check
//! thread.

use std::collections::BTreeSet;
use std::sync::Arc;

use glam::DVec3;

use super::messages::ModelOptions;
use super::parts::PartCache;
use super::pieces::lay_out;
use super::scene::{CheckView, Scene, with_status};
use crate::cave::{CaveModel, FieldChange};
use crate::geometry::checks::Finding;
use crate::ids::TripId;
use crate::store::ShotRowId;
use crate::survey::coords::reading_vector;

/// What the trip's field check is to look at.
pub(super) struct CheckInput {
    /// What changed for the fields of the check's scope since the last
    /// job (the check thread keeps the fields).
    pub changes: Vec<FieldChange>,
    /// The newest shot they hold.
    pub last_shot: ShotRowId,
    /// The stations of the scope (`geometry::scope`).
    pub scope: BTreeSet<String>,
    /// The notes added to the check's findings ([`CaveModel::notes`]: the
    /// scope's `pmls` notes, the trip's `magnetic` notes).
    pub notes: Vec<Finding>,
}

/// What a scene keeps from the worker.
pub(super) struct Context<'a> {
    /// The model's settings (log, read-only, check settings).
    pub opts: &'a ModelOptions,
    /// The trip asked for (none: the newest).
    pub trip: Option<&'a str>,
    /// The new scene's generation.
    pub generation: u64,
    /// The newest finished check (colours the stations until the next).
    pub check: Option<&'a Arc<CheckView>>,
    /// Edits *Undo* can take back.
    pub undoable: usize,
}

/// What the check of the model's trip is to look at (none without a trip
/// in view): the model's field changes since the last call
/// ([`CaveModel::take_field_changes`]).
pub(super) fn check_input(model: &mut CaveModel) -> Option<CheckInput> {
    model.trip()?;
    let last_shot = model.snapshot().last_shot;
    let changes = model.take_field_changes();
    let notes = model.notes()?;
    let c = model.checks()?;
    Some(CheckInput {
        changes,
        last_shot,
        scope: c.scope.clone(),
        notes,
    })
}

/// The scene of the model's trip: every station's part brought up to
/// date (`parts`, which makes again only those of stations that changed),
/// then the scene assembled from them.
pub(super) fn scene(model: &CaveModel, parts: &mut PartCache, cx: &Context<'_>) -> Scene {
    let rows = model.rows();
    let names: Vec<String> = rows.trips.iter().map(|t| t.details.name.clone()).collect();
    let (Some(trip), Some(state)) = (model.trip(), model.trip_rows()) else {
        return Scene {
            generation: cx.generation,
            db: cx.opts.db.clone(),
            trips: names,
            error: Some(match cx.trip {
                Some(n) => format!("no trip named {n:?} in the log yet"),
                None => "no trip in the log yet: waiting for the first shot".into(),
            }),
            read_only: cx.opts.read_only,
            ..Default::default()
        };
    };
    // The whole cave, with the trip in view: its stations are the ones
    // it uses; the others are drawn behind them and checked where
    // their turtles can meet the trip's.
    let snap = model.snapshot();
    let station_names = &rows.stations;
    let current = state.current.and_then(|c| station_names.get(&c).cloned());
    let hh = model.hedgehogs();
    parts.update(model, cx.opts.check.min_splays);
    // As drawn: each untied piece beside the cave (the check keeps the
    // pieces' own coordinates).
    let (offsets, pieces) = lay_out(hh, &parts.piece_boxes(model));
    let (stations, geometry) = parts.assemble(cx.generation, model, &offsets);
    let (shots, unplaced) = parts.shot_table();
    let shot_count = rows.shots.iter().filter(|r| r.trip == trip.id).count();
    let latest_shot = latest(model, trip.id, &offsets, snap.declination_deg);
    let stations = with_status(&stations, cx.check.map(|c| &**c));
    let named_next = state.next.clone();
    let next_station = named_next
        .clone()
        .unwrap_or_else(|| next_name(station_names.values(), current.as_deref()));
    Scene {
        generation: cx.generation,
        db: cx.opts.db.clone(),
        trip: Some(trip.clone()),
        trips: names,
        stations,
        current_station: current,
        next_station,
        named_next,
        scan: state.scan,
        shot_count,
        shots,
        unplaced,
        latest_shot,
        neighbours: hh.legs.clone(),
        pieces,
        geometry: Arc::new(geometry),
        check: cx.check.cloned(),
        undoable: cx.undoable,
        edits: Default::default(),
        error: None,
        read_only: cx.opts.read_only,
        model_rebuilds: model.rebuilds(),
        reconstructed: None,
    }
}

/// The trip's newest shot that is not deleted, from its station (where it
/// is drawn: its piece's `offsets`) to its end; `declination_deg` is its
/// trip's.
fn latest(
    model: &CaveModel,
    trip: TripId,
    offsets: &[DVec3],
    declination_deg: f64,
) -> Option<(ShotRowId, [f64; 3], [f64; 3])> {
    let rows = model.rows();
    let r = rows
        .shots
        .iter()
        .rev()
        .find(|r| r.trip == trip && !r.deleted)?;
    let from = rows.stations.get(&r.from_station?)?;
    let hh = model.hedgehogs();
    let offset = offsets.get(hh.pieces.of(from)).copied();
    let p = (hh.stations.get(from)?.position + offset.unwrap_or(DVec3::ZERO)).to_array();
    let v = reading_vector(
        r.distance_m,
        r.azimuth_deg,
        r.inclination_deg,
        declination_deg,
    );
    Some((r.id, p, [p[0] + v[0], p[1] + v[1], p[2] + v[2]]))
}

/// A name for the next station: the current one's number plus one, or
/// the highest number plus one, kept new.
pub fn next_name<'a>(names: impl Iterator<Item = &'a String>, current: Option<&str>) -> String {
    let names: BTreeSet<&str> = names.map(String::as_str).collect();
    let bump = |s: &str| -> Option<String> {
        let digits = s.len() - s.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        if digits == 0 {
            return None;
        }
        let (stem, num) = s.split_at(s.len() - digits);
        // A number too long for u64, or u64::MAX itself, has no successor
        // here: the caller appends a digit instead.
        let n: u64 = num.parse().ok()?;
        Some(format!("{stem}{}", n.checked_add(1)?))
    };
    let mut candidate = current
        .and_then(bump)
        .or_else(|| {
            names
                .iter()
                .filter_map(|n| n.parse::<u64>().ok())
                .max()
                .and_then(|m| m.checked_add(1))
                .map(|m| m.to_string())
        })
        .unwrap_or_else(|| "1".to_string());
    while names.contains(candidate.as_str()) {
        candidate = bump(&candidate).unwrap_or_else(|| format!("{candidate}1"));
    }
    candidate
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_station_name_follows_the_current_one_and_stays_new() {
        let names: Vec<String> = ["0", "1", "2", "A3", "A4"].map(String::from).to_vec();
        assert_eq!(next_name(names.iter(), Some("2")), "3");
        assert_eq!(next_name(names.iter(), Some("A3")), "A5");
        assert_eq!(next_name(names.iter(), None), "3");
        assert_eq!(next_name(std::iter::empty(), Some("entrance")), "1");
    }

    #[test]
    fn next_station_name_does_not_overflow_on_the_largest_number() {
        let max = u64::MAX.to_string();
        let names = [max.clone()].to_vec();
        let next = next_name(names.iter(), Some(&max));
        assert!(!names.contains(&next), "{next} is new");
        let next = next_name(names.iter(), None);
        assert!(!names.contains(&next), "{next} is new");
        let long = "9".repeat(40);
        assert_ne!(next_name([long.clone()].iter(), Some(&long)), long);
    }
}
