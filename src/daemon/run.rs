//! One device's run across its connections: opening it from what the
//! station log holds (leg detection replayed to stand where the last run
//! stood), and leg detection fed shot by shot, its decisions said and
//! handed to the store thread with what makes them repeatable.
//!
//! It does not talk to the device (`link_loop`, `bric`) nor write the
//! station log itself (`storing` and the store thread do).

use std::time::{Duration, Instant};

use distox_protocol::link::{Link, LinkConfig};

use super::storing::store_decision;
use super::{DaemonError, DeviceCommand, DeviceSpec, RunSummary, Status};
use crate::store::writer::StoreWriter;
use crate::store::{
    DeviceId, JournalEntry, LegEvent, LegInput, LegStart, SessionId, ShotRowId, StoreError, TripId,
};
use crate::survey::legs::{Decision, LegDetector, Naming, Reading};

/// One device's logging run: what persists across its connections.
pub(super) struct DeviceRun<'a> {
    /// What to log.
    pub(super) spec: &'a DeviceSpec,
    /// The store thread.
    pub(super) writer: StoreWriter,
    /// The device's row.
    pub(super) device: DeviceId,
    /// The trip shots go into.
    pub(super) trip: TripId,
    /// The connection's session (the journal's unit); `None` before the
    /// first connection.
    pub(super) session: Option<SessionId>,
    /// When the session began (journal times count from it).
    pub(super) session_start: Instant,
    /// Chunks in and out not yet stored.
    pub(super) journal: Vec<JournalEntry>,
    /// When the journal was last stored.
    pub(super) last_flush: Instant,
    /// What the run did so far.
    pub(super) summary: RunSummary,
    /// Leg detection.
    pub(super) detector: LegDetector,
    /// The last shot given to leg detection (row id 0: none): what the
    /// caver tells it is recorded after this shot.
    pub(super) last_pushed: ShotRowId,
    /// Leg detection's clock: Unix time less the time loggers on this trip
    /// were down (see [`LegClock`]).
    pub(super) clock: LegClock,
    /// The last shots' arrival times, to see a steady stream.
    pub(super) arrivals: std::collections::VecDeque<(Instant, crate::store::ShotRowId)>,
    /// The scan leg detection recognises the stream to be in.
    pub(super) recognised: Option<i64>,
    /// A steady stream was said to look like a scan (said once).
    pub(super) proposed_scan: bool,
    /// The trip's open scan run and its drive interval (ms), as last read
    /// (for the scan driver: `None` at start, so an open run is driven).
    pub(super) scan: Option<(i64, Option<u32>)>,
    /// The scan run leg detection last stood at the start of (read from
    /// the log at start, so a restart does not take an open run for a new
    /// one).
    pub(super) scan_for_legs: Option<i64>,
    /// The newest edit that set the trip's current station that leg
    /// detection has followed.
    pub(super) current_edit_seen: i64,
    /// When the scan run was last read from the log.
    pub(super) scan_checked: Instant,
    /// The next station's name as the station log had it when last read
    /// or written.
    pub(super) next_seen: Option<String>,
    /// Triggers the shots of a driven scan run.
    pub(super) driver: Option<distox_protocol::scan::ScanDriver>,
    /// The surveyor's commands (the live view); `None` from the CLI.
    pub(super) commands: Option<std::sync::mpsc::Receiver<DeviceCommand>>,
}

/// Station numbers the logger counts on from: anything at or above is a
/// name, not a count (no survey reaches it, and `+ 1` cannot overflow).
const NAMING_LIMIT: u64 = 1_000_000_000_000_000_000;

/// What the station log holds for a run to start from.
struct Opening {
    device: DeviceId,
    trip: TripId,
    dedupe: Option<distox_protocol::link::DedupeState>,
    start: LegStart,
    /// Shots logged before leg detection's inputs were kept, after the
    /// last leg (to prime the detector with, as before).
    legacy_window: Vec<crate::store::ShotRow>,
    inputs: Vec<LegInput>,
    events: Vec<(ShotRowId, LegEvent)>,
    scan_run: Option<i64>,
}

/// The first logging of a trip on a device: where leg detection starts
/// (the trip's current station; else the cave's `0` for a cave's first
/// trip; else a new station, never silently the cave's `0`), the station
/// numbers it counts on from (free in the whole cave: day 2's logger must
/// not call its first new station day 1's `1`), stored with the trip's
/// current station so that every shot is stored with a place.
fn first_start(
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

impl<'a> DeviceRun<'a> {
    /// Opens a run: the device's row, the trip, the link's duplicate
    /// memory, and leg detection standing where the last run on this trip
    /// left it. Leg detection is replayed over every shot this device gave
    /// the trip, with what the caver told it between them, from the
    /// station and naming it started with: the detector is deterministic,
    /// so it stands where a run that was never stopped or killed would
    /// (see `survey::legs`, "Restarts"). Decisions of shots after the last
    /// ones stored (the shot in hand when a logger was killed) are stored
    /// now.
    pub(super) fn open(
        spec: &'a DeviceSpec,
        writer: StoreWriter,
        commands: Option<std::sync::mpsc::Receiver<DeviceCommand>>,
    ) -> Result<(DeviceRun<'a>, Link), DaemonError> {
        let model = spec.model;
        let address = spec.address.describe();
        let trip_name = spec.trip.clone();
        let prefix = spec.station_prefix.clone();
        let o = writer.call(move |s| -> Result<Opening, StoreError> {
            let d = s.device_or_new(model, &address)?;
            let t = s.trip_for_logging(&trip_name)?;
            let start = match s.leg_start(t, d)? {
                Some(st) => st,
                None => first_start(s, t, d, &prefix)?,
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
        })??;
        let mut detector = LegDetector::new(
            spec.legs.clone(),
            &o.start.start_station,
            Naming {
                prefix: o.start.naming_prefix.clone(),
                next: o.start.naming_next,
            },
        );
        detector.prime(o.legacy_window.iter().map(|r| Reading {
            id: r.id.0,
            distance_m: r.distance_m,
            azimuth_deg: r.azimuth_deg,
            inclination_deg: r.inclination_deg,
            scan: r.scan_run.is_some(),
            at_s: None,
        }));
        let replay = replay(&mut detector, &o.inputs, o.events, o.start.decided_through);
        let mut link = Link::new(model, LinkConfig::for_model(model));
        if let Some(d) = o.dedupe {
            link.restore_dedupe(d);
        }
        let clock = LegClock::resuming(&o.inputs);
        let mut run = DeviceRun {
            spec,
            writer,
            device: o.device,
            trip: o.trip,
            session: None,
            session_start: Instant::now(),
            journal: Vec::new(),
            last_flush: Instant::now(),
            summary: RunSummary::default(),
            last_pushed: o.inputs.last().map_or(ShotRowId(0), |i| i.shot),
            clock,
            arrivals: std::collections::VecDeque::new(),
            recognised: None,
            proposed_scan: false,
            scan: None,
            scan_for_legs: o.scan_run,
            current_edit_seen: replay.current_edit.max(o.start.start_edit),
            scan_checked: Instant::now() - Duration::from_secs(10),
            // The next station's name as the log has it after the last
            // stored decisions; the tail's bring it to where the detector
            // stands.
            next_seen: replay.next_before_tail.clone(),
            driver: None,
            commands,
            detector,
        };
        // The shot the last run stored but did not decide (it was killed
        // in between): decided now, as that run would have.
        let mut none = |_: Status| {};
        for (shot, decisions) in replay.tail {
            run.store_decisions(decisions, Some(shot), None, &mut none);
        }
        Ok((run, link))
    }

    /// Feeds a stored shot to leg detection and stores the decisions (after
    /// the ack: they are edits, not the shot), with the mark that this
    /// shot's decisions are stored, in one transaction.
    pub(super) fn detect_legs(
        &mut self,
        row: ShotRowId,
        scan: bool,
        at_s: Option<f64>,
        shot: &distox_protocol::Shot,
        status: &mut impl FnMut(Status),
    ) {
        // A steady stream of shots with no pauses looks like a scan: say so
        // once, and let the surveyor confirm it.
        let now = Instant::now();
        self.arrivals.push_back((now, row));
        while self.arrivals.len() > 6 {
            self.arrivals.pop_front();
        }
        let steady = self.arrivals.len() == 6
            && self
                .arrivals
                .iter()
                .zip(self.arrivals.iter().skip(1))
                .all(|(a, b)| (1.0..=2.5).contains(&(b.0 - a.0).as_secs_f64()));
        if steady && !scan && !self.proposed_scan {
            self.proposed_scan = true;
            status(Status::ScanProposed {
                first_shot: self.arrivals[0].1.0,
            });
        } else if !steady {
            self.proposed_scan = false;
        }
        let decisions = self.detector.push(Reading {
            id: row.0,
            distance_m: shot.distance_m(),
            azimuth_deg: shot.azimuth_deg(),
            inclination_deg: shot.inclination_deg(),
            scan,
            at_s,
        });
        self.last_pushed = row;
        let recognised = self.detector.recognised_scan();
        if recognised != self.recognised {
            self.recognised = recognised;
            status(Status::ScanRecognised {
                first_shot: recognised,
            });
        }
        if self.detector.revisable() {
            super::failpoint::reached("while-revisable");
        }
        self.store_decisions(decisions, Some(row), None, status);
    }

    /// The surveyor says the recognised scan is none (the live view's
    /// "not a scan: the last rest is a leg"): leg detection revises, and
    /// the revisions are stored with the caver's word.
    pub(super) fn not_a_scan(&mut self, status: &mut impl FnMut(Status)) {
        let decisions = self.detector.not_a_scan();
        if decisions.is_empty() {
            status(Status::Warning(
                "not a scan: no resting run to make a leg of; agreeing shots make legs again until this sweep ends".into(),
            ));
        }
        self.store_decisions(decisions, None, Some(LegEvent::NotAScan), status);
    }

    /// Records what the caver told leg detection (after the last shot it
    /// was given). The writer runs jobs in order: any decision stored
    /// later is stored after it.
    fn record_event(&mut self, event: LegEvent) {
        let (trip, device, after) = (self.trip, self.device, self.last_pushed);
        let _ = self.writer.send(move |s| {
            if let Err(e) = s.record_leg_event(trip, device, after, &event) {
                eprintln!("hedgehog: recording what leg detection was told failed: {e}");
            }
        });
    }

    /// Reads what the surveyor set in the station log (the current and the
    /// next station, from the live view or `hedgehog station`; the scan
    /// run, from `hedgehog scan`) and has leg detection follow; returns the
    /// scan run's state for the caller to drive. Both device loops call it.
    pub(super) fn follow_trip(
        &mut self,
        status: &mut impl FnMut(Status),
    ) -> Result<Option<(i64, Option<u32>)>, super::ConnectionEnd> {
        let trip = self.trip;
        let (state, current, next, edit) =
            self.writer.call(move |s| -> Result<_, StoreError> {
                let current = match s.current_station(trip)? {
                    Some(c) => Some(s.station_name(c)?),
                    None => None,
                };
                Ok((
                    s.scan_state(trip)?,
                    current,
                    s.next_station(trip)?,
                    s.last_current_station_edit(trip)?,
                ))
            })??;
        // The caver named the next station (or took the name back). The
        // writer runs jobs in order: the daemon's own use of a name is in
        // `next` already.
        if next != self.next_seen {
            self.detector.set_next_station(next.as_deref());
            self.next_seen = next.clone();
            self.record_event(LegEvent::Next(next.clone()));
            status(Status::NextStation(next));
        }
        // The surveyor (live view, `hedgehog station --current`) moved the
        // current station, or a new scan run opened (it is taken where
        // the surveyor stands): leg detection follows. The writer runs
        // jobs in order, so the daemon's own leg edits are already in
        // `current`.
        // A caver who says *Stand at* the station leg detection stands at
        // is heard too: the next leg starts there (not where the last leg
        // led).
        let run = state.map(|s| s.0);
        let new_run = run.is_some() && run != self.scan_for_legs;
        self.scan_for_legs = run;
        let said = edit > self.current_edit_seen;
        self.current_edit_seen = self.current_edit_seen.max(edit);
        if let Some(c) = current
            && (c != self.detector.current_station() || new_run || said)
        {
            self.detector.set_current_station(&c);
            self.record_event(LegEvent::Current {
                station: c.clone(),
                edit,
            });
            status(Status::CurrentStation(c));
        }
        Ok(state)
    }

    /// Says and stores leg detection's decisions (after the ack: they are
    /// edits, not the shot), in one transaction with what makes them
    /// repeatable after a restart: the mark that the decisions of every
    /// shot up to `through` are stored, the caver's `event` that caused
    /// them, and the next station's name as leg detection now has it (a
    /// leg took it, or a revision gave it back; kept unless the caver
    /// named another meanwhile).
    pub(super) fn store_decisions(
        &mut self,
        decisions: Vec<Decision>,
        through: Option<ShotRowId>,
        event: Option<LegEvent>,
        status: &mut impl FnMut(Status),
    ) {
        for d in &decisions {
            if let Decision::Leg {
                from,
                to,
                backsight,
                ..
            } = d
            {
                status(Status::Leg {
                    from: from.clone(),
                    to: to.clone(),
                    backsight: *backsight,
                });
            }
            if let Decision::Unleg { shots, station, .. } = d {
                status(Status::Unleg {
                    shots: shots.clone(),
                    station: station.clone(),
                });
            }
        }
        let now = self.detector.next_station().map(str::to_string);
        let next = (now != self.next_seen).then(|| {
            let was = std::mem::replace(&mut self.next_seen, now.clone());
            (was, now)
        });
        let (trip, device, after) = (self.trip, self.device, self.last_pushed);
        let _ = self.writer.send(move |s| {
            if through.is_some() {
                super::failpoint::reached("before-decisions");
            }
            // A busy log is waited out (the shots are stored already;
            // this is where they go): up to two minutes, then said.
            let give_up = Instant::now() + Duration::from_secs(120);
            let r = loop {
                let r = s.atomically(|s| {
                    if let Some(e) = &event {
                        s.record_leg_event(trip, device, after, e)?;
                    }
                    for d in &decisions {
                        store_decision(s, trip, d.clone())?;
                    }
                    if let Some((was, now)) = &next {
                        s.follow_next_station(trip, was.as_deref(), now.as_deref())?;
                    }
                    if let Some(shot) = through {
                        s.set_decided_through(trip, device, shot)?;
                    }
                    Ok(())
                });
                match &r {
                    Err(e) if e.is_transient() && Instant::now() < give_up => {
                        std::thread::sleep(Duration::from_millis(200));
                    }
                    _ => break r,
                }
            };
            if let Err(e) = r {
                eprintln!("hedgehog: storing leg decisions failed: {e}");
            }
        });
    }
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
    fn resuming(inputs: &[LegInput]) -> LegClock {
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
struct Replayed {
    /// The decisions of each shot after the last ones stored, in order.
    tail: Vec<(ShotRowId, Vec<Decision>)>,
    /// The next station's name leg detection had before those shots.
    next_before_tail: Option<String>,
    /// The newest `current_station` edit it followed.
    current_edit: i64,
}

/// Replays leg detection over the shots it was given and what the caver
/// told it between them (each event after the shot it names, before the
/// next): the decisions of shots up to `decided_through`, and those of the
/// caver's events, are in the log already and dropped; those after are
/// returned.
fn replay(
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
        let d = detector.push(Reading {
            id: i.shot.0,
            distance_m: i.distance_m,
            azimuth_deg: i.azimuth_deg,
            inclination_deg: i.inclination_deg,
            scan: i.scan,
            at_s: i.at_s,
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
