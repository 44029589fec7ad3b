//! One device's run across its connections: opening it from what the
//! station log holds, and leg detection fed shot by shot, its decisions
//! said and handed to the store thread.
//!
//! It does not talk to the device (`link_loop`, `bric`) nor write the
//! station log itself (`storing` and the store thread do).

use std::time::{Duration, Instant};

use distox_protocol::link::{Link, LinkConfig};

use super::storing::store_decision;
use super::{DaemonError, DeviceCommand, DeviceSpec, RunSummary, Status};
use crate::store::writer::StoreWriter;
use crate::store::{DeviceId, JournalEntry, SessionId, StoreError, TripId};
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
    /// The last shots' arrival times, to see a steady stream.
    pub(super) arrivals: std::collections::VecDeque<(Instant, crate::store::ShotRowId)>,
    /// Arrival times are seconds since this.
    pub(super) clock: Instant,
    /// The scan leg detection recognises the stream to be in.
    pub(super) recognised: Option<i64>,
    /// A steady stream was said to look like a scan (said once).
    pub(super) proposed_scan: bool,
    /// The trip's open scan run and its drive interval (ms), as last read.
    pub(super) scan: Option<(i64, Option<u32>)>,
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

impl<'a> DeviceRun<'a> {
    /// Opens a run: the device's row, the trip, the link's duplicate
    /// memory and leg detection as the station log left them (the current
    /// station, the next free station number in the whole cave, the shots
    /// after the last leg).
    pub(super) fn open(
        spec: &'a DeviceSpec,
        writer: StoreWriter,
        commands: Option<std::sync::mpsc::Receiver<DeviceCommand>>,
    ) -> Result<(DeviceRun<'a>, Link), DaemonError> {
        let model = spec.model;
        let address = spec.address.describe();
        let trip_name = spec.trip.clone();
        let prefix = spec.station_prefix.clone();
        let (device, trip, dedupe, current, next_number, window) =
            writer.call(move |s| -> Result<_, StoreError> {
                let d = s.device_or_new(model, &address)?;
                let t = s.trip_for_logging(&trip_name)?;
                // New stations get names free in the whole cave: day 2's
                // logger must not call its first new station day 1's `1`.
                let cave = s.cave_station_names()?;
                let mut next = cave
                    .iter()
                    .filter_map(|(_, n)| {
                        n.strip_prefix(prefix.as_str())
                            .and_then(|n| n.parse::<u64>().ok())
                    })
                    // A station named with a number near u64::MAX is not part
                    // of the count (counting on from it would overflow).
                    .filter(|n| *n < NAMING_LIMIT)
                    .max()
                    .map_or(1, |m| m + 1);
                let current = match s.current_station(t)? {
                    Some(c) => s.station_name(c)?,
                    // The first trip of a cave starts at its 0.
                    None if !cave.iter().any(|(_, n)| *n == format!("{prefix}0")) => {
                        format!("{prefix}0")
                    }
                    // A later trip that was not told where it starts: at a new
                    // station, not silently at the cave's 0.
                    None => {
                        let n = format!("{prefix}{next}");
                        next = next.saturating_add(1);
                        n
                    }
                };
                let window = s.open_window(t, d, 4)?;
                Ok((d, t, s.dedupe_state(d)?, current, next, window))
            })??;
        let mut detector = LegDetector::new(
            spec.legs.clone(),
            &current,
            Naming {
                prefix: spec.station_prefix.clone(),
                next: next_number,
            },
        );
        detector.prime(window.iter().map(|r| Reading {
            id: r.id.0,
            distance_m: r.distance_m,
            azimuth_deg: r.azimuth_deg,
            inclination_deg: r.inclination_deg,
            scan: r.scan_run.is_some(),
            at_s: None,
        }));
        let mut link = Link::new(model, LinkConfig::for_model(model));
        if let Some(d) = dedupe {
            link.restore_dedupe(d);
        }
        let run = DeviceRun {
            spec,
            writer,
            device,
            trip,
            session: None,
            session_start: Instant::now(),
            journal: Vec::new(),
            last_flush: Instant::now(),
            summary: RunSummary::default(),
            detector,
            arrivals: std::collections::VecDeque::new(),
            clock: Instant::now(),
            recognised: None,
            proposed_scan: false,
            scan: None,
            scan_checked: Instant::now() - Duration::from_secs(10),
            next_seen: None,
            driver: None,
            commands,
        };
        Ok((run, link))
    }

    /// Feeds a stored shot to leg detection and stores the decisions (after
    /// the ack: they are edits, not the shot).
    pub(super) fn detect_legs(
        &mut self,
        row: crate::store::ShotRowId,
        scan: bool,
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
            at_s: Some(now.duration_since(self.clock).as_secs_f64()),
        });
        self.follow_next_station();
        let recognised = self.detector.recognised_scan();
        if recognised != self.recognised {
            self.recognised = recognised;
            status(Status::ScanRecognised {
                first_shot: recognised,
            });
        }
        self.store_decisions(decisions, status);
    }

    /// The surveyor says the recognised scan is none (the live view's
    /// "not a scan: the last rest is a leg"): leg detection revises, and
    /// the revisions are stored.
    pub(super) fn not_a_scan(&mut self, status: &mut impl FnMut(Status)) {
        let decisions = self.detector.not_a_scan();
        self.follow_next_station();
        if decisions.is_empty() {
            status(Status::Warning(
                "not a scan: no resting run to make a leg of; agreeing shots make legs again until this sweep ends".into(),
            ));
        }
        self.store_decisions(decisions, status);
    }

    /// Reads what the surveyor set in the station log (the current and the
    /// next station, from the live view or `hedgehog station`; the scan
    /// run, from `hedgehog scan`) and has leg detection follow; returns the
    /// scan run's state for the caller to drive. Both device loops call it.
    pub(super) fn follow_trip(
        &mut self,
        status: &mut impl FnMut(Status),
    ) -> Result<Option<(i64, Option<u32>)>, super::ConnectionEnd> {
        self.scan_checked = Instant::now();
        let trip = self.trip;
        let (state, current, next) = self.writer.call(move |s| -> Result<_, StoreError> {
            let current = match s.current_station(trip)? {
                Some(c) => Some(s.station_name(c)?),
                None => None,
            };
            Ok((s.scan_state(trip)?, current, s.next_station(trip)?))
        })??;
        // The caver named the next station (or took the name back). The
        // writer runs jobs in order: the daemon's own use of a name is in
        // `next` already.
        if next != self.next_seen {
            self.detector.set_next_station(next.as_deref());
            self.next_seen = next.clone();
            status(Status::NextStation(next));
        }
        // The surveyor (live view, `hedgehog station --current`) moved the
        // current station: leg detection follows. The writer runs jobs in
        // order, so the daemon's own leg edits are already in `current`.
        let new_run = state.is_some() && state.map(|s| s.0) != self.scan.map(|s| s.0);
        if let Some(c) = current
            && (c != self.detector.current_station() || new_run)
        {
            self.detector.set_current_station(&c);
            status(Status::CurrentStation(c));
        }
        Ok(state)
    }

    /// A leg took the next station's name, or a revision gave it back:
    /// the station log follows (unless the caver named another meanwhile).
    fn follow_next_station(&mut self) {
        let now = self.detector.next_station().map(str::to_string);
        if now == self.next_seen {
            return;
        }
        let was = std::mem::replace(&mut self.next_seen, now.clone());
        let trip = self.trip;
        let _ = self.writer.send(move |s| {
            if let Err(e) = s.follow_next_station(trip, was.as_deref(), now.as_deref()) {
                eprintln!("hedgehog: storing the next station's name failed: {e}");
            }
        });
    }

    /// Says and stores leg detection's decisions (after the ack: they are
    /// edits, not the shot).
    fn store_decisions(&mut self, decisions: Vec<Decision>, status: &mut impl FnMut(Status)) {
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
        let trip = self.trip;
        let _ = self.writer.send(move |s| {
            for d in decisions {
                // A busy log is waited out (the shots are stored already;
                // this is where they go): up to two minutes, then said.
                let give_up = Instant::now() + Duration::from_secs(120);
                let r = loop {
                    let r = store_decision(s, trip, d.clone());
                    match &r {
                        Err(e) if e.is_transient() && Instant::now() < give_up => {
                            std::thread::sleep(Duration::from_millis(200));
                        }
                        _ => break r,
                    }
                };
                if let Err(e) = r {
                    eprintln!("hedgehog: storing a leg decision failed: {e}");
                }
            }
        });
    }
}
