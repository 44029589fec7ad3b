//! Where a device's placement starts: the first logging of a trip on a
//! device (`first_start`: the station and the numbering leg detection
//! starts from, stored with the trip's current station), and a restarted
//! logger standing where the killed one stood (`replay`: the trip's shots
//! as leg detection was given them, with what the caver told it between
//! them, from `store::legs`), and leg detection's clock across restarts
//! (`LegClock`).
//!
//! It reads and writes the station log only through the `Store` it is
//! given (on the store thread) and decides nothing itself: the detector
//! (`survey::legs`) is deterministic, so replaying its inputs is enough.

use crate::store::{DeviceId, LegEvent, LegInput, LegStart, ShotRowId, StoreError, TripId};
use crate::survey::legs::{Decision, DetectorShot, LegDetector};

/// Station numbers the logger counts on from: anything at or above is a
/// name, not a count (no survey reaches it, and `+ 1` cannot overflow).
const NAMING_LIMIT: u64 = 1_000_000_000_000_000_000;

/// What the station log holds for a run to start from.
pub(super) struct Opening {
    pub(super) device: DeviceId,
    pub(super) trip: TripId,
    pub(super) dedupe: Option<distox_protocol::link::DedupeState>,
    pub(super) start: LegStart,
    /// Shots logged before leg detection's inputs were kept, after the
    /// last leg (to prime the detector with, as before).
    pub(super) legacy_window: Vec<crate::store::ShotRow>,
    pub(super) inputs: Vec<LegInput>,
    pub(super) events: Vec<(ShotRowId, LegEvent)>,
    pub(super) scan_run: Option<i64>,
}

/// The first logging of a trip on a device: where leg detection starts
/// (the trip's current station; else the cave's `0` for a cave's first
/// trip; else a new station, never silently the cave's `0`), the station
/// numbers it counts on from (free in the whole cave: day 2's logger must
/// not call its first new station day 1's `1`), stored with the trip's
/// current station so that every shot is stored with a place.
pub(super) fn first_start(
    s: &mut crate::store::Store,
    trip: TripId,
    device: DeviceId,
    prefix: &str,
) -> Result<LegStart, StoreError> {
    let cave = s.cave_station_names()?;
    let mut next = cave
        .iter()
        .filter_map(|(_, n)| n.strip_prefix(prefix).and_then(|n| n.parse::<u64>().ok()))
        // A station named with a number near u64::MAX is not part of the
        // count (counting on from it would overflow).
        .filter(|n| *n < NAMING_LIMIT)
        .max()
        .map_or(1, |m| m + 1);
    let current = match s.current_station(trip)? {
        Some(c) => s.station_name(c)?,
        None if !cave.iter().any(|(_, n)| *n == format!("{prefix}0")) => format!("{prefix}0"),
        None => {
            let n = format!("{prefix}{next}");
            next = next.saturating_add(1);
            n
        }
    };
    // Shots of this trip from this device logged before leg detection's
    // inputs were kept are not replayed: their decisions are stored.
    let last = s.last_device_shot(trip, device)?;
    let start = LegStart {
        start_station: current.clone(),
        naming_prefix: prefix.to_string(),
        naming_next: next,
        replay_from: ShotRowId(last.0 + 1),
        decided_through: last,
        start_edit: 0,
    };
    s.atomically(|s| {
        if s.current_station(trip)?.is_none() {
            let st = s.station_or_new(trip, &current)?;
            s.edit(&crate::store::edit::Edit::SetCurrentStation {
                trip,
                station: Some(st),
            })?;
        }
        let start = LegStart {
            start_edit: s.last_current_station_edit(trip)?,
            ..start
        };
        s.begin_leg_detection(trip, device, &start)?;
        Ok(start)
    })
}

/// Leg detection's clock: seconds of Unix time, less the time the logger
/// was down. A restarted logger's first shot is put one cadence (the
/// median of the last 8 intervals replayed) after the last shot the trip
/// had, and the shots after it keep their own intervals: the logger's
/// down time is no pause the surveyor made, and the stream's pace runs on
/// across the restart. With no earlier time (a new trip, shots logged
/// before their times were kept) it is Unix time.
#[derive(Debug, Clone, Copy)]
pub(super) struct LegClock {
    /// Subtracted from Unix time; `None` until the first shot of this run.
    offset: Option<f64>,
    /// Where the first shot of this run goes: the last time and the
    /// cadence before it.
    resume: Option<(f64, f64)>,
}

impl LegClock {
    /// The clock of a run starting after these inputs.
    pub(super) fn resuming(inputs: &[LegInput]) -> LegClock {
        let times: Vec<f64> = inputs.iter().rev().map_while(|i| i.at_s).take(9).collect();
        let mut iv: Vec<f64> = times.windows(2).map(|w| w[0] - w[1]).collect();
        iv.sort_by(f64::total_cmp);
        let cadence = iv.get(iv.len() / 2).copied();
        LegClock {
            offset: None,
            resume: times.first().copied().zip(cadence),
        }
    }

    /// The time of a shot arriving now.
    pub(super) fn at(&mut self) -> f64 {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default()
            .as_secs_f64();
        let offset = *self.offset.get_or_insert(match self.resume {
            Some((last, cadence)) => now - (last + cadence),
            // Nothing to run on from (a new trip): Unix time.
            None => 0.0,
        });
        now - offset
    }
}

/// What a replay of leg detection leaves to store.
pub(super) struct Replayed {
    /// The decisions of each shot after the last ones stored, in order.
    pub(super) tail: Vec<(ShotRowId, Vec<Decision>)>,
    /// The next station's name leg detection had before those shots.
    pub(super) next_before_tail: Option<String>,
    /// The newest `current_station` edit it followed.
    pub(super) current_edit: i64,
}

/// Replays leg detection over the shots it was given and what the caver
/// told it between them (each event after the shot it names, before the
/// next): the decisions of shots up to `decided_through`, and those of the
/// caver's events, are in the log already and dropped; those after are
/// returned.
pub(super) fn replay(
    detector: &mut LegDetector,
    inputs: &[LegInput],
    events: Vec<(ShotRowId, LegEvent)>,
    decided_through: ShotRowId,
) -> Replayed {
    let mut events = events.into_iter().peekable();
    let mut current_edit = 0;
    let mut apply = |detector: &mut LegDetector, e: LegEvent| match e {
        LegEvent::Current { station, edit } => {
            current_edit = current_edit.max(edit);
            detector.set_current_station(&station)
        }
        LegEvent::Next(n) => detector.set_next_station(n.as_deref()),
        LegEvent::NotAScan => {
            // Its decisions were stored with it.
            let _ = detector.not_a_scan();
        }
    };
    let mut tail = Vec::new();
    let mut next_before_tail = None;
    for i in inputs {
        while let Some((_, e)) = events.next_if(|(at, _)| *at < i.shot) {
            apply(detector, e);
        }
        if i.shot > decided_through && tail.is_empty() {
            next_before_tail = Some(detector.next_station().map(str::to_string));
        }
        let d = detector.push(DetectorShot {
            id: i.shot.0,
            distance_m: i.distance_m,
            azimuth_deg: i.azimuth_deg,
            inclination_deg: i.inclination_deg,
            scan: i.scan,
            at_s: i.at_s,
            held: i.held,
        });
        if i.shot > decided_through {
            tail.push((i.shot, d));
        }
    }
    for (_, e) in events {
        apply(detector, e);
    }
    Replayed {
        current_edit,
        tail,
        next_before_tail: next_before_tail
            .unwrap_or_else(|| detector.next_station().map(str::to_string)),
    }
}

/// Reads what a run starts from (creating the device's row, the trip,
/// and where its leg detection starts when this is its first logging).
pub(super) fn read_opening(
    s: &mut crate::store::Store,
    spec: &super::DeviceSpec,
) -> Result<Opening, StoreError> {
    let d = s.device_or_new(spec.model, &spec.address.describe())?;
    let t = s.trip_for_logging(&spec.trip)?;
    let start = match s.leg_start(t, d)? {
        Some(st) => st,
        None => first_start(s, t, d, &spec.station_prefix)?,
    };
    let legacy_window = if start.replay_from.0 > 1 {
        s.open_window(t, d, 4)?
            .into_iter()
            .filter(|r| r.id.0 < start.replay_from.0)
            .collect()
    } else {
        Vec::new()
    };
    Ok(Opening {
        device: d,
        trip: t,
        dedupe: s.dedupe_state(d)?,
        inputs: s.leg_inputs(t, d, start.replay_from)?,
        events: s.leg_events(t, d)?,
        scan_run: s.scan_state(t)?.map(|r| r.0),
        start,
        legacy_window,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(id: i64, at_s: Option<f64>) -> LegInput {
        LegInput {
            shot: ShotRowId(id),
            distance_m: 1.0,
            azimuth_deg: 0.0,
            inclination_deg: 0.0,
            scan: false,
            at_s,
            held: false,
        }
    }

    #[test]
    fn a_restarted_clock_puts_the_first_shot_one_cadence_after_the_last() {
        // Intervals 1.5, 1, 1: the cadence is 1 s; the last shot at 3.5 s.
        let inputs = [
            input(1, Some(100.0)),
            input(2, Some(101.0)),
            input(3, Some(102.0)),
            input(4, Some(103.5)),
        ];
        let mut clock = LegClock::resuming(&inputs);
        let first = clock.at();
        assert!((first - 104.5).abs() < 1e-6, "{first}");
        // Later shots keep their real intervals from there.
        let second = clock.at();
        assert!((0.0..1.0).contains(&(second - first)), "{first} {second}");
    }

    #[test]
    fn a_new_trips_clock_is_unix_time() {
        let mut clock = LegClock::resuming(&[]);
        let unix = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64();
        assert!((clock.at() - unix).abs() < 5.0);
        // Shots logged before their times were kept give nothing to run on.
        let mut clock = LegClock::resuming(&[input(1, None), input(2, None)]);
        assert!((clock.at() - unix).abs() < 5.0);
    }
}
