//! The placement stage: where each committed shot goes. It owns one
//! device's leg detection on its trip and the trip's state as the surveyor
//! set it (the current and the next station, the open scan run), takes
//! every shot the device loop committed, decides splays and legs
//! (`survey::legs`), and stores the decisions as edits with what makes
//! them repeatable after a restart (`store::legs`).
//!
//! It hears the surveyor as messages: the changes made in this process
//! (the live view's station bar and scan buttons, a simulated surveyor's
//! words) are told to it by the store thread right after they commit
//! ([`StoreWriter::call_telling`]); changes made by other processes
//! (`hedgehog station`, `hedgehog scan`) it learns of from the write
//! connection's `data_version`, which moves only for other connections'
//! commits, and reads the trip's rows once when it moved. It looks when a
//! shot comes and when it wakes (every [`WAKE`] while no shot comes, so a
//! scan run opened elsewhere is driven without a shot).
//!
//! **When a caver's word counts.** The stage's work runs on the store
//! thread, in the store thread's one order, and the device loop hands it a
//! shot the moment the shot's commit returns, before the shot's ack
//! leaves. A station change that reaches the store thread before that —
//! in particular one sent before shot N+1 is committed — applies to shot
//! N+1; one said once the device has N+1's ack applies to N+2 (a caver
//! speaks after the device beeped). A shot's decisions are written before
//! any change sent after its ack, so a leg never overwrites a *Stand at*
//! said after it.
//!
//! **Why a shot's placement is a transaction of its own.** The shot's
//! commit (its row at the trip's current station, the journal, the link's
//! duplicate memory, leg detection's input) is all the ack waits for: one
//! sync, whatever leg detection costs. Its decisions come in the next
//! transaction, with the mark of the last shot decided, because they are
//! not the shot's alone: a run of agreeing shots is decided with the shots
//! after it, and a decision may revise earlier shots. A splay decided
//! where it was stored (most are) does not write its row again
//! (`Store::place_shot`); a killed logger replays the decisions it had not
//! stored (`replay`).
//!
//! It never talks to the device: what the device loop must do (drive a
//! scan run) and what the surveyor should hear go back to it as
//! [`StageOut`]s.

use std::collections::VecDeque;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::Status;
use super::replay::{Opening, replay};
use crate::store::edit::Edit;
use crate::store::writer::{StoreWriter, WriterGone};
use crate::store::{DeviceId, LegEvent, ShotRowId, Store, StoreError, TripId, TripState};
use crate::survey::legs::{Decision, DetectorShot, LegDetector, LegRules, Naming};

/// How often the stage looks for other processes' changes while no shot
/// comes.
pub(super) const WAKE: Duration = Duration::from_millis(250);

/// What the stage tells the device loop.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum StageOut {
    /// Something the surveyor should hear.
    Status(Status),
    /// The trip's scan run opened (its id and drive interval) or closed.
    Scan(Option<(i64, Option<u32>)>),
}

/// A shot the device loop committed, as leg detection takes it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Committed {
    /// Its row.
    pub(super) row: ShotRowId,
    /// It fell in a scan run.
    pub(super) scan: bool,
    /// Its time on leg detection's clock, as stored with it.
    pub(super) at_s: Option<f64>,
    /// The device held it until the logger's last ack, as stored with it.
    pub(super) held: bool,
    /// Distance as read.
    pub(super) distance_m: f64,
    /// Azimuth as read.
    pub(super) azimuth_deg: f64,
    /// Inclination as read.
    pub(super) inclination_deg: f64,
    /// When its commit returned (to see a steady stream).
    pub(super) arrived: Instant,
}

/// The stage's state: leg detection and the trip as last heard.
struct Stage {
    trip: TripId,
    device: DeviceId,
    detector: LegDetector,
    /// The last shot given to leg detection (row id 0: none): what the
    /// caver tells it is recorded after this shot.
    last_pushed: ShotRowId,
    /// The last shots' arrival times, to see a steady stream.
    arrivals: VecDeque<(Instant, ShotRowId)>,
    /// The scan leg detection recognises the stream to be in.
    recognised: Option<i64>,
    /// A steady stream was said to look like a scan (said once).
    proposed_scan: bool,
    /// The trip's scan run as last told to the device loop (`None` at
    /// start, so an open run is driven).
    scan: Option<(i64, Option<u32>)>,
    /// The scan run leg detection last stood at the start of (read from
    /// the log at start, so a restart does not take an open run for a new
    /// one).
    scan_for_legs: Option<i64>,
    /// The newest edit that set the trip's current station that leg
    /// detection has followed.
    current_edit_seen: i64,
    /// The next station's name as the station log had it when last heard
    /// or written.
    next_seen: Option<String>,
    /// The write connection's `data_version` when other processes'
    /// changes were last read (`None`: never).
    outside: Option<i64>,
    /// To the device loop.
    out: Sender<StageOut>,
}

/// The device loop's end of its placement stage. Dropping it stops the
/// stage's wake (the stage ends with the last job queued for it).
pub(super) struct Placement {
    writer: StoreWriter,
    stage: Arc<Mutex<Stage>>,
    _wake: Sender<()>,
}

/// Runs `f` on the stage (on the store thread). A stage whose lock was
/// poisoned (a panic in an earlier job) does nothing more.
fn with_stage(stage: &Mutex<Stage>, f: impl FnOnce(&mut Stage)) {
    if let Ok(mut st) = stage.lock() {
        f(&mut st);
    }
}

impl Placement {
    /// Opens the stage on the store thread from what the log holds: leg
    /// detection replayed to stand where the last run on this trip left it
    /// (the decisions of a shot stored but not decided, the one a killed
    /// logger held, are stored now, as that run would have), then the
    /// trip's state read and followed, and the stage listening for this
    /// process's changes. Returns the stage, the opening (for the device
    /// loop's duplicate memory and clock), and what the stage says to the
    /// device loop.
    pub(super) fn open(
        writer: &StoreWriter,
        spec: &super::DeviceSpec,
    ) -> Result<(Placement, Opening, Receiver<StageOut>), super::DaemonError> {
        let spec = spec.clone();
        let w = writer.clone();
        let (out, said) = mpsc::channel();
        let (stage, opening) = writer.call(move |s| -> Result<_, StoreError> {
            let o = super::replay::read_opening(s, &spec)?;
            let (mut st, tail) = Stage::replayed(&o, &spec.legs, out);
            for (shot, decisions) in tail {
                st.store_decisions(s, decisions, Some(shot), None, false);
            }
            st.look(s);
            let stage = Arc::new(Mutex::new(st));
            let heard = Arc::downgrade(&stage);
            w.listen(Box::new(move |s, state| match heard.upgrade() {
                Some(stage) => {
                    with_stage(&stage, |st| st.follow(s, state));
                    true
                }
                None => false,
            }));
            Ok((stage, o))
        })??;
        let (wake, woken) = mpsc::channel::<()>();
        let (w, weak) = (writer.clone(), Arc::downgrade(&stage));
        // The stage's wake: a look on the store thread every WAKE, until
        // the device loop drops its end.
        std::thread::Builder::new()
            .name("placement-wake".into())
            .spawn(move || {
                while let Err(RecvTimeoutError::Timeout) = woken.recv_timeout(WAKE) {
                    let Some(stage) = weak.upgrade() else { return };
                    if w.send(move |s| with_stage(&stage, |st| st.look(s)))
                        .is_err()
                    {
                        return;
                    }
                }
            })
            .map_err(|e| {
                super::DaemonError::Store(StoreError::Sql(rusqlite::Error::ToSqlConversionFailure(
                    Box::new(e),
                )))
            })?;
        Ok((
            Placement {
                writer: writer.clone(),
                stage,
                _wake: wake,
            },
            opening,
            said,
        ))
    }

    /// Hands the stage a committed shot (placed on the store thread after
    /// every job queued before it).
    pub(super) fn committed(&self, shot: Committed) -> Result<(), WriterGone> {
        let stage = self.stage.clone();
        self.writer
            .send(move |s| with_stage(&stage, |st| st.place(s, shot)))
    }

    /// The surveyor says the recognised scan is none (the live view's
    /// "not a scan: the last rest is a leg").
    pub(super) fn not_a_scan(&self) -> Result<(), WriterGone> {
        let stage = self.stage.clone();
        self.writer
            .send(move |s| with_stage(&stage, |st| st.not_a_scan(s)))
    }

    /// Waits until every shot handed to the stage is placed.
    pub(super) fn settled(&self) -> Result<(), WriterGone> {
        self.writer.call(|_| ())
    }
}

/// What the replay leaves to store: each undecided shot's decisions.
type Tail = Vec<(ShotRowId, Vec<Decision>)>;

impl Stage {
    /// Leg detection replayed over what the log holds (see
    /// `super::replay`), with the decisions of the shots after the last
    /// ones stored.
    fn replayed(o: &Opening, rules: &LegRules, out: Sender<StageOut>) -> (Stage, Tail) {
        let mut detector = LegDetector::new(
            rules.clone(),
            &o.start.start_station,
            Naming {
                prefix: o.start.naming_prefix.clone(),
                next: o.start.naming_next,
            },
        );
        detector.prime(o.legacy_window.iter().map(|r| DetectorShot {
            id: r.id.0,
            distance_m: r.distance_m,
            azimuth_deg: r.azimuth_deg,
            inclination_deg: r.inclination_deg,
            scan: r.scan_run.is_some(),
            at_s: None,
            held: false,
        }));
        let r = replay(
            &mut detector,
            &o.inputs,
            o.events.clone(),
            o.start.decided_through,
        );
        let st = Stage {
            trip: o.trip,
            device: o.device,
            detector,
            last_pushed: o.inputs.last().map_or(ShotRowId(0), |i| i.shot),
            arrivals: VecDeque::new(),
            recognised: None,
            proposed_scan: false,
            scan: None,
            scan_for_legs: o.scan_run,
            current_edit_seen: r.current_edit.max(o.start.start_edit),
            // The next station's name as the log has it after the last
            // stored decisions; the tail's bring it to where the detector
            // stands.
            next_seen: r.next_before_tail.clone(),
            outside: None,
            out,
        };
        (st, r.tail)
    }

    fn say(&self, s: Status) {
        let _ = self.out.send(StageOut::Status(s));
    }

    /// Reads the trip's state when another process committed since the
    /// last look (the write connection's `data_version` moved), and
    /// follows it. A busy log is said, and looked at again next time.
    fn look(&mut self, s: &mut Store) {
        let version = match s.data_version() {
            Ok(v) => v,
            Err(e) => {
                self.say(Status::StoreBusy(e.to_string()));
                return;
            }
        };
        if self.outside == Some(version) {
            return;
        }
        match s.trip_state(self.trip) {
            Ok(state) => {
                self.outside = Some(version);
                self.follow(s, &state);
            }
            Err(e) => self.say(Status::StoreBusy(e.to_string())),
        }
    }

    /// Has leg detection follow what the surveyor set of the trip (the
    /// current and the next station, from the live view, a simulated
    /// surveyor or `hedgehog station`; the scan run, from the live view or
    /// `hedgehog scan`), and tells the device loop of a scan run opened or
    /// closed.
    fn follow(&mut self, s: &mut Store, state: &TripState) {
        if state.trip != self.trip {
            return;
        }
        // The caver named the next station (or took the name back). The
        // stage's own use of a name is in `next` already: its decisions
        // are written on this thread, before anything later.
        if state.next != self.next_seen {
            self.detector.set_next_station(state.next.as_deref());
            self.next_seen = state.next.clone();
            self.record_event(s, LegEvent::Next(state.next.clone()));
            self.say(Status::NextStation(state.next.clone()));
        }
        // The surveyor moved the current station, or a new scan run opened
        // (it is taken where the surveyor stands): leg detection follows.
        // A caver who says *Stand at* the station leg detection stands at
        // is heard too: the next leg starts there (not where the last leg
        // led).
        let run = state.scan.map(|r| r.0);
        let new_run = run.is_some() && run != self.scan_for_legs;
        self.scan_for_legs = run;
        let said = state.current_edit > self.current_edit_seen;
        self.current_edit_seen = self.current_edit_seen.max(state.current_edit);
        if let Some(c) = &state.current
            && (*c != self.detector.current_station() || new_run || said)
        {
            self.detector.set_current_station(c);
            self.record_event(
                s,
                LegEvent::Current {
                    station: c.clone(),
                    edit: state.current_edit,
                },
            );
            self.say(Status::CurrentStation(c.clone()));
        }
        if state.scan != self.scan {
            self.scan = state.scan;
            let _ = self.out.send(StageOut::Scan(state.scan));
        }
    }

    /// Records what the caver told leg detection (after the last shot it
    /// was given).
    fn record_event(&mut self, s: &mut Store, event: LegEvent) {
        if let Err(e) = s.record_leg_event(self.trip, self.device, self.last_pushed, &event) {
            eprintln!("hedgehog: recording what leg detection was told failed: {e}");
        }
    }

    /// Places a committed shot: what other processes changed is read
    /// first (what this process changed was told already), then leg
    /// detection decides and the decisions are stored with the mark that
    /// this shot's decisions are stored, in one transaction.
    fn place(&mut self, s: &mut Store, shot: Committed) {
        self.look(s);
        // A steady stream of shots with no pauses looks like a scan: say so
        // once, and let the surveyor confirm it.
        self.arrivals.push_back((shot.arrived, shot.row));
        while self.arrivals.len() > 6 {
            self.arrivals.pop_front();
        }
        let steady = self.arrivals.len() == 6
            && self
                .arrivals
                .iter()
                .zip(self.arrivals.iter().skip(1))
                .all(|(a, b)| (1.0..=2.5).contains(&(b.0 - a.0).as_secs_f64()));
        if steady && !shot.scan && !self.proposed_scan {
            self.proposed_scan = true;
            self.say(Status::ScanProposed {
                first_shot: self.arrivals[0].1.0,
            });
        } else if !steady {
            self.proposed_scan = false;
        }
        let decisions = self.detector.push(DetectorShot {
            id: shot.row.0,
            distance_m: shot.distance_m,
            azimuth_deg: shot.azimuth_deg,
            inclination_deg: shot.inclination_deg,
            scan: shot.scan,
            at_s: shot.at_s,
            held: shot.held,
        });
        self.last_pushed = shot.row;
        let recognised = self.detector.recognised_scan();
        if recognised != self.recognised {
            self.recognised = recognised;
            self.say(Status::ScanRecognised {
                first_shot: recognised,
            });
        }
        if self.detector.revisable() {
            super::failpoint::reached("while-revisable");
        }
        self.store_decisions(s, decisions, Some(shot.row), None, true);
    }

    /// The recognised scan is none: leg detection revises, and the
    /// revisions are stored with the caver's word.
    fn not_a_scan(&mut self, s: &mut Store) {
        let decisions = self.detector.not_a_scan();
        if decisions.is_empty() {
            self.say(Status::Warning(
                "not a scan: no resting run to make a leg of; agreeing shots make legs again until this sweep ends".into(),
            ));
        }
        self.store_decisions(s, decisions, None, Some(LegEvent::NotAScan), true);
    }

    /// Says (when `say`) and stores leg detection's decisions, in one
    /// transaction with what makes them repeatable after a restart: the
    /// mark that the decisions of every shot up to `through` are stored,
    /// the caver's `event` that caused them, and the next station's name as
    /// leg detection now has it (a leg took it, or a revision gave it back;
    /// kept unless the caver named another meanwhile).
    fn store_decisions(
        &mut self,
        s: &mut Store,
        decisions: Vec<Decision>,
        through: Option<ShotRowId>,
        event: Option<LegEvent>,
        say: bool,
    ) {
        for d in decisions.iter().filter(|_| say) {
            if let Decision::Leg {
                from,
                to,
                backsight,
                ..
            } = d
            {
                self.say(Status::Leg {
                    from: from.clone(),
                    to: to.clone(),
                    backsight: *backsight,
                });
            }
            if let Decision::Unleg { shots, station, .. } = d {
                self.say(Status::Unleg {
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
        if through.is_some() {
            super::failpoint::reached("before-decisions");
        }
        // A busy log is waited out (the shots are stored already; this is
        // where they go): up to two minutes, then said.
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
    }
}

/// Stores one leg-detection decision: a splay's station, or a leg (a
/// reversible edit).
fn store_decision(s: &mut Store, trip: TripId, d: Decision) -> Result<(), StoreError> {
    match d {
        Decision::Splay { shot, station } => {
            let st = s.station_or_new(trip, &station)?;
            s.place_shot(ShotRowId(shot), st)?;
        }
        Decision::Leg {
            shots,
            from,
            to,
            current,
            ..
        } => {
            let (from, to, current) = (
                s.station_or_new(trip, &from)?,
                s.station_or_new(trip, &to)?,
                s.station_or_new(trip, &current)?,
            );
            s.edit(&Edit::MakeLeg {
                trip,
                shots: shots.into_iter().map(ShotRowId).collect(),
                from,
                to,
                current,
            })?;
        }
        Decision::Unleg {
            shots,
            station,
            current,
        } => {
            let (station, current) = (
                s.station_or_new(trip, &station)?,
                s.station_or_new(trip, &current)?,
            );
            s.edit(&Edit::UnmakeLeg {
                trip,
                shots: shots.into_iter().map(ShotRowId).collect(),
                station,
                current,
            })?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::{NewShot, now_utc};
    use distox_protocol::packet::Measurement;
    use distox_protocol::shot::Reading as Raw;
    use distox_protocol::{DeviceModel, Shot};

    fn spec() -> super::super::DeviceSpec {
        super::super::DeviceSpec {
            address: crate::transport::Address::Serial("/dev/pts/placement-test".into()),
            model: DeviceModel::X310,
            trip: "day 1".into(),
            legs: LegRules::default(),
            station_prefix: String::new(),
        }
    }

    /// Stores shot `k` (each in its own direction: a splay) and hands it
    /// to the stage, as the device loop does.
    fn shoot(w: &StoreWriter, p: &Placement, o: &Opening, k: u32) -> ShotRowId {
        let m = Measurement {
            seq: k % 2 == 1,
            distance_raw: 1000 + 37 * k,
            azimuth_raw: (k * 0x0900) as u16,
            inclination_raw: (0x0100 * (k % 5)) as i16,
            roll_raw: 0,
        };
        let shot = Shot {
            model: DeviceModel::X310,
            raw: m.encode().to_vec(),
            reading: Raw::Distox {
                measurement: m,
                vector: None,
            },
        };
        let (trip, device, stored) = (o.trip, o.device, shot.clone());
        let row = w
            .call(move |s| {
                s.store_shot(&NewShot {
                    trip,
                    device: Some(device),
                    link_shot: None,
                    received_at: &now_utc(),
                    shot: &stored,
                    suspect: false,
                    scan_run: None,
                    dedupe: None,
                    journal: &[],
                    leg_at_s: None,
                    leg_held: false,
                })
            })
            .unwrap()
            .unwrap();
        p.committed(Committed {
            row,
            scan: false,
            at_s: None,
            held: false,
            distance_m: shot.distance_m(),
            azimuth_deg: shot.azimuth_deg(),
            inclination_deg: shot.inclination_deg(),
            arrived: Instant::now(),
        })
        .unwrap();
        row
    }

    fn stand_at(s: &mut Store, trip: TripId, name: &str) {
        let st = s.station_or_new(trip, name).unwrap();
        s.edit(&Edit::SetCurrentStation {
            trip,
            station: Some(st),
        })
        .unwrap();
    }

    fn station_of(w: &StoreWriter, row: ShotRowId) -> String {
        w.call(move |s| {
            let r = s.all_shots().unwrap().into_iter().find(|r| r.id == row);
            s.station_name(r.unwrap().from_station.unwrap()).unwrap()
        })
        .unwrap()
    }

    #[test]
    fn a_word_counts_for_the_shots_the_stage_places_after_it_from_this_process_or_another() {
        let dir = std::env::temp_dir().join(format!("hedgehog-placement-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let db = dir.join("log.sqlite");
        let (w, thread) = StoreWriter::spawn(&db).unwrap();
        let (p, o, said) = Placement::open(&w, &spec()).unwrap();
        let trip = o.trip;
        // A new trip starts at the cave's 0.
        let first = shoot(&w, &p, &o, 1);
        // Said in this process before the next shot is committed: it
        // places that shot.
        w.call_telling(move |s| {
            stand_at(s, trip, "K");
            ((), Some(trip))
        })
        .unwrap();
        let second = shoot(&w, &p, &o, 2);
        // Said once the shot was handed on (the device has its ack): the
        // shot stays where it was said before, the next goes by the word.
        let third = shoot(&w, &p, &o, 3);
        w.call_telling(move |s| {
            stand_at(s, trip, "M");
            ((), Some(trip))
        })
        .unwrap();
        let fourth = shoot(&w, &p, &o, 4);
        // Another connection (`hedgehog station` in another process): read
        // when the write connection's data_version moved.
        let mut other = Store::open(&db).unwrap();
        stand_at(&mut other, trip, "Q");
        let fifth = shoot(&w, &p, &o, 5);
        p.settled().unwrap();
        let got: Vec<String> = [first, second, third, fourth, fifth]
            .into_iter()
            .map(|r| station_of(&w, r))
            .collect();
        assert_eq!(got, ["0", "K", "K", "M", "Q"]);
        // A scan run opened elsewhere with no shot coming: the stage wakes,
        // sees it and tells the device loop to drive it.
        let run = other.start_scan(trip, Some(700)).unwrap();
        let end = Instant::now() + Duration::from_secs(5);
        let mut told = None;
        while told.is_none() && Instant::now() < end {
            if let Ok(StageOut::Scan(s)) = said.recv_timeout(Duration::from_millis(50)) {
                told = s;
            }
        }
        assert_eq!(told, Some((run, Some(700))));
        // What the stage followed is in the log for a restart's replay
        // (the scan run, new, is taken where the surveyor stands: Q again).
        let events = w
            .call(move |s| s.leg_events(trip, o.device).unwrap())
            .unwrap();
        let stations: Vec<_> = events
            .iter()
            .filter_map(|(after, e)| match e {
                LegEvent::Current { station, .. } => Some((after.0, station.clone())),
                _ => None,
            })
            .collect();
        assert_eq!(
            stations,
            [
                (first.0, "K".to_string()),
                (third.0, "M".to_string()),
                (fourth.0, "Q".to_string()),
                (fifth.0, "Q".to_string())
            ]
        );
        drop(p);
        thread.join();
    }
}
