//! The incremental leg detector: the state it keeps between shots (the
//! window of agreeing shots, the sweep it recognises, a run whose fate waits
//! on the shots after it, the station it stands at) and its decisions. The
//! signs it weighs are in [`super::signs`]; what it reads from the stream
//! of recent shots (the pace of presses, the stream's context before a
//! run) is in `detector/stream.rs`.

use std::collections::VecDeque;

use super::signs::*;
use super::{Decision, DetectorShot, LegReading, LegRules, Naming, SplayPolicy, is_backsight};

mod stream;

/// The detector's station state, kept to revise a decision.
#[derive(Debug, Clone)]
pub(super) struct Standing {
    standing: String,
    next_from: String,
    last_leg: Option<(String, String, LegReading)>,
    naming_next: u64,
    /// The name the caver gave the next new station, not yet used.
    next_name: Option<String>,
    /// Shots after this one were taken where the surveyor stands.
    since_id: i64,
}

/// A leg just made from a run: a run right after it that repeats its
/// reading is the same leg shot again.
#[derive(Debug, Clone)]
pub(super) struct FreshLeg {
    run: Vec<DetectorShot>,
    before: Standing,
    /// Shots pushed since its last one.
    after: usize,
}

/// A run of agreeing shots whose fate waits on the shots after it.
#[derive(Debug, Clone)]
pub(super) struct Pending {
    run: Vec<DetectorShot>,
    context: Context,
    /// Signs known at the run's last shot.
    signs: u32,
    /// Whether it is a leg now.
    leg: bool,
    /// The station state before it.
    before: Standing,
    /// Shots after it so far.
    after: Vec<DetectorShot>,
    /// Signs once the next shot came.
    base: u32,
    /// Waiting for the shots after a pause to tell (see `follow_up`).
    waits_for_presses: bool,
    /// Where the shots before it ended, from where they were taken.
    ends: Vec<[f64; 3]>,
    /// Where the surveyor stands after the leg, if it is one, from where
    /// the shots before it were taken.
    shift: Option<[f64; 3]>,
    /// The sweep was shown to carry on through it at its pace (see
    /// `sweeps_through`): splays, whatever else the stream says.
    swept: bool,
    /// The caver named the station the next leg reaches before it began
    /// (it is that leg), or said the sweep it is in is no scan (its runs
    /// are legs, as in a survey shot by hand): whatever the shots after it
    /// show, no sweep goes on through it.
    told: bool,
    /// The intervals and the steps between the shots before it (the
    /// stream's recent cadence and sweep, as far as it has a past).
    before_iv: Vec<f64>,
    before_steps: Vec<f64>,
}

/// The incremental detector.
#[derive(Debug, Clone)]
pub struct LegDetector {
    rules: LegRules,
    naming: Naming,
    /// Where splays go.
    standing: String,
    /// Where the next leg starts.
    next_from: String,
    window: VecDeque<DetectorShot>,
    last_leg: Option<(String, String, LegReading)>,
    /// Recent shots (not those of known scan runs), newest last.
    recent: VecDeque<Seen>,
    pending: Option<Pending>,
    /// The first shot of the sweep the stream is in now, if it is in one.
    sweep_from: Option<i64>,
    /// The next shot remembered follows forgotten ones.
    gap_next: bool,
    /// Ends of recent shots (not of known scan runs), by shot id.
    ends: VecDeque<(i64, [f64; 3])>,
    /// Shots after this one were taken where the surveyor stands.
    since_id: i64,
    /// The last run decided a resting sweep, with the shots since.
    last_rest: Option<Pending>,
    /// The surveyor said the sweep the stream is in is no scan.
    not_a_scan: bool,
    /// The name the caver gave the next new station.
    next_name: Option<String>,
    /// Shots pushed so far, and how many there were when the caver named
    /// the next station.
    pushed: u64,
    named_at: u64,
    /// The intervals between the shots of recent legs (by their shots),
    /// newest last: the pace the button is pressed at.
    press_intervals: VecDeque<(Vec<i64>, Vec<f64>)>,
    /// The last leg made, while a repeat of it can still come.
    fresh_leg: Option<FreshLeg>,
}

/// Shots after the last rest kept for the surveyor's "a leg after all".
const REST_KEPT_AFTER: usize = 2000;

impl LegDetector {
    /// A detector standing at `start` (e.g. "0"), naming new stations with
    /// `naming`.
    pub fn new(rules: LegRules, start: &str, naming: Naming) -> Self {
        LegDetector {
            rules,
            naming,
            standing: start.to_string(),
            next_from: start.to_string(),
            window: VecDeque::new(),
            last_leg: None,
            recent: VecDeque::new(),
            pending: None,
            sweep_from: None,
            gap_next: false,
            ends: VecDeque::new(),
            since_id: i64::MIN,
            last_rest: None,
            not_a_scan: false,
            next_name: None,
            pushed: 0,
            named_at: 0,
            press_intervals: VecDeque::new(),
            fresh_leg: None,
        }
    }

    /// The caver named the station the next leg reaches (`None`: the next
    /// new station is numbered). Used by the next leg that makes a new
    /// station; a backsight uses none. The caver who named the next
    /// station is about to shoot the leg to it: the first run of agreeing
    /// shots that starts after the name was given is that leg, even inside
    /// a sweep (so name it when the scan of the station is done).
    pub fn set_next_station(&mut self, name: Option<&str>) {
        self.next_name = name.map(str::to_string);
        self.named_at = self.pushed;
    }

    /// The name the next new station gets, if the caver gave one.
    pub fn next_station(&self) -> Option<&str> {
        self.next_name.as_deref()
    }

    /// Where splays go now.
    pub fn current_station(&self) -> &str {
        &self.standing
    }

    /// Whether a run of agreeing shots is still open to revision (its fate
    /// waits on the shots after it).
    pub fn revisable(&self) -> bool {
        self.pending.is_some()
    }

    /// The first shot of the scan the detector recognises the stream to be
    /// in now (a sweep no one opened as a scan run), if it is in one.
    pub fn recognised_scan(&self) -> Option<i64> {
        self.sweep_from
    }

    /// The surveyor says the scan the detector recognises is none: its last
    /// resting run is a leg after all (the shots since are placed again),
    /// and until the stream leaves this sweep, runs of agreeing shots are
    /// legs as in a survey shot by hand.
    pub fn not_a_scan(&mut self) -> Vec<Decision> {
        self.not_a_scan = self.sweep_from.is_some();
        let rest = match self.pending.take() {
            Some(p) if !p.leg => Some(p),
            other => {
                self.pending = other;
                self.last_rest.take()
            }
        };
        let Some(mut p) = rest else {
            return Vec::new();
        };
        self.pending = None;
        self.last_rest = None;
        self.revise_placing(&mut p, true, 0)
    }

    /// The surveyor says where they stand (and where the next leg starts).
    /// A decision still waiting on the shots to come stands as it is.
    pub fn set_current_station(&mut self, station: &str) {
        self.standing = station.to_string();
        self.next_from = station.to_string();
        self.window.clear();
        self.pending = None;
        self.last_rest = None;
    }

    /// Refills the window with shots already placed (after a restart), so a
    /// leg begun before the restart is still found. Makes no decisions.
    pub fn prime(&mut self, shots: impl IntoIterator<Item = DetectorShot>) {
        for r in shots {
            if r.scan {
                self.window.clear();
                continue;
            }
            self.window.push_back(r);
            while self.window.len() >= self.rules.shots {
                self.window.pop_front();
            }
        }
    }

    fn save(&self) -> Standing {
        Standing {
            standing: self.standing.clone(),
            next_from: self.next_from.clone(),
            last_leg: self.last_leg.clone(),
            naming_next: self.naming.next,
            next_name: self.next_name.clone(),
            since_id: self.since_id,
        }
    }

    fn restore(&mut self, s: &Standing) {
        self.standing = s.standing.clone();
        self.next_from = s.next_from.clone();
        self.last_leg = s.last_leg.clone();
        self.naming.next = s.naming_next;
        self.next_name = s.next_name.clone();
        self.since_id = s.since_id;
    }

    fn make_leg(&mut self, run: &[DetectorShot]) -> Decision {
        // A leg's shots are no part of a sweep: forget them, so that legs
        // shot one after another do not look like a resting sweep.
        let before = self.recent.len();
        self.recent.retain(|s| !run.iter().any(|r| r.id == s.id));
        self.ends.retain(|(id, _)| !run.iter().any(|r| r.id == *id));
        self.since_id = run.iter().map(|r| r.id).max().unwrap_or(self.since_id);
        if self
            .last_rest
            .as_ref()
            .is_some_and(|p| p.run.iter().all(|s| run.iter().all(|r| r.id != s.id)))
        {
            self.last_rest = None;
        }
        if let Some(i) = run.iter().map(|r| r.id).max() {
            // The first shot remembered after the leg, if any, else the next.
            match self.recent.iter_mut().find(|s| s.id > i) {
                Some(s) => s.gap_before = true,
                None => self.gap_next = before != self.recent.len(),
            }
        }
        let reading = average(run);
        let shots: Vec<i64> = run.iter().map(|s| s.id).collect();
        self.note_presses(run);
        if let Some((from, to, prev)) = &self.last_leg
            && is_backsight(&self.rules, prev, &reading)
        {
            // Shot back along the last leg, from its far end: the surveyor
            // stands there now, and the next leg starts there.
            let (from, to) = (to.clone(), from.clone());
            self.standing = from.clone();
            self.next_from = from.clone();
            return Decision::Leg {
                shots,
                from,
                to,
                backsight: true,
                reading,
                current: self.standing.clone(),
            };
        }
        let from = self.next_from.clone();
        let to = match self.next_name.take() {
            Some(name) => name,
            None => self.naming.fresh(),
        };
        match self.rules.splays {
            SplayPolicy::AtFrom => self.standing = from.clone(),
            SplayPolicy::AtTo => self.standing = to.clone(),
        }
        self.next_from = to.clone();
        self.last_leg = Some((from.clone(), to.clone(), reading));
        Decision::Leg {
            shots,
            from,
            to,
            backsight: false,
            reading,
            current: self.standing.clone(),
        }
    }

    /// Makes the pending run a leg or not, and places the shots taken
    /// since it where the surveyor stands then (all but the newest, which
    /// `push` places).
    fn revise(&mut self, p: &mut Pending, leg: bool) -> Vec<Decision> {
        self.revise_placing(p, leg, 1)
    }

    /// [`revise`](Self::revise), leaving the last `unplaced` shots after
    /// the run for the caller to place.
    fn revise_placing(&mut self, p: &mut Pending, leg: bool, unplaced: usize) -> Vec<Decision> {
        let mut out = Vec::new();
        if leg == p.leg {
            return out;
        }
        p.leg = leg;
        self.restore(&p.before);
        if leg {
            out.push(self.make_leg(&p.run));
        } else {
            let ids: Vec<i64> = p.run.iter().map(|s| s.id).collect();
            self.forget_presses(&ids);
            out.push(Decision::Unleg {
                shots: p.run.iter().map(|s| s.id).collect(),
                station: self.standing.clone(),
                current: self.standing.clone(),
            });
        }
        for s in &p.after[..p.after.len().saturating_sub(unplaced)] {
            out.push(Decision::Splay {
                shot: s.id,
                station: self.standing.clone(),
            });
        }
        out
    }

    /// Weighs the pending run against the shot that just came (`r`, not
    /// yet remembered); returns the revisions.
    fn follow_up(&mut self, r: &DetectorShot) -> Vec<Decision> {
        let Some(mut p) = self.pending.take() else {
            return Vec::new();
        };
        // A pending run always has its shots; an empty one decides nothing.
        let Some(&last) = p.run.last() else {
            return Vec::new();
        };
        let prev = p.after.last().copied().unwrap_or(last);
        p.after.push(*r);
        let k = p.after.len();
        let n = p.run.len();
        if p.context.sweep {
            let mut out = Vec::new();
            if k == 1 {
                // The next shot tells the jump and the pause after the run.
                let step = angle_deg(direction(&prev), direction(r));
                let pause = pause_signs(free_interval(prev.at_s, r), &p.context);
                let signs = p.signs + u32::from(step > p.context.jump_deg) + pause;
                p.waits_for_presses = signs >= SIGNS_FOR_A_LEG && p.signs == 0;
                p.base = signs;
                if !p.waits_for_presses {
                    out = self.revise(&mut p, signs >= SIGNS_FOR_A_LEG);
                }
            }
            if p.waits_for_presses && k == 1 + n {
                // The run looked like the sweep in every way: if the shots
                // after the pause are a run at the pace of button presses,
                // the sweep rested, then the caver aimed and shot a leg.
                p.waits_for_presses = false;
                let next = &p.after[..n];
                let pressed = p.context.press_s().is_some_and(|c| {
                    next.windows(2)
                        .all(|w| free_interval(w[0].at_s, &w[1]).is_some_and(|g| g >= c))
                });
                if agree(&self.rules, next) && pressed {
                    p.base = 0;
                }
                let leg = p.base >= SIGNS_FOR_A_LEG;
                out = self.revise(&mut p, leg);
            }
            if k == CARRY_ON_SHOTS && !p.told && self.sweeps_through(&p, true) {
                // The sweep goes on through it at its pace: a rest, though
                // it came after a pause or a jump (the start of a scan
                // after the team walked, or a stream with no past yet).
                p.swept = true;
                let mut rev = self.revise(&mut p, false);
                out.append(&mut rev);
            }
            if k == WHERE_SHOTS {
                // Where the shots after it were taken from.
                let after: Vec<[f64; 3]> = p.after.iter().map(end_point).collect();
                let geo = where_taken(&p.ends, &after, p.shift);
                let signs = p.base as i64 + geo;
                let leg = !p.swept && signs >= SIGNS_FOR_A_LEG as i64;
                let mut rev = self.revise(&mut p, leg);
                out.append(&mut rev);
                if !leg {
                    // Kept, for the surveyor to say it was a leg after all.
                    self.last_rest = Some(p);
                }
                return out;
            }
            self.pending = Some(p);
            return out;
        }
        // Outside a sweep, or before the stream has a past to tell one by:
        // a leg at once, until the shots after it show whether a sweep
        // carries on through it at its pace (nothing they show earlier
        // decides: a wide step or a pause right after a rest is no proof
        // of a leg, least of all measured against a stream with no past).
        if k < CARRY_ON_SHOTS {
            self.pending = Some(p);
            return Vec::new();
        }
        let leg = p.told || !self.sweeps_through(&p, false);
        self.revise(&mut p, leg)
    }

    /// Whether the shots after a pending run (its first
    /// [`CARRY_ON_SHOTS`]) sweep on through it at its pace: the run is a
    /// sweep that rested (or started) there, no leg. The rules are the
    /// module docs' ("The sweep goes on through it: a rest"):
    ///
    /// - *At its pace* (when the cadence is resolved): the cadence is the
    ///   median interval between the shots before the run and between
    ///   those after it; not the pace of the legs' presses; the median of
    ///   the run's own intervals and the one out of it at most
    ///   [`REST_PACE_RATIO`] times it, their mean at least half of it, and
    ///   the interval out of it under [`LONG_PAUSE_RATIO`] times it; only
    ///   free intervals are weighed as the run's own, and none inside a
    ///   burst of held shots as the cadence (`DetectorShot::held`). When the times say nothing, the directions alone
    ///   decide.
    /// - *Sweeping on*: no step between the shots after it wider than
    ///   [`CARRY_ON_DEG`] (inside a recognised sweep, their median at most
    ///   [`SWEEP_MEDIAN_DEG`]), and the first step off the run at most
    ///   three times the median step before and after it, or 10°, and
    ///   never more than [`JUMP_MIN_DEG`] ([`CARRY_ON_DEG`] untimed).
    ///
    /// `in_sweep`: the run was inside a recognised sweep; there only a
    /// timed stream is tested (untimed, the signs decide, as they did).
    fn sweeps_through(&self, p: &Pending, in_sweep: bool) -> bool {
        let (Some(&last), Some(first_after)) = (p.run.last(), p.after.first()) else {
            return false;
        };
        let after = &p.after[..p.after.len().min(CARRY_ON_SHOTS)];
        // The cadence: the median interval between the shots before the
        // run and between those after it (not the run's own, nor those
        // into and out of it). A median, so that a loaded machine, which
        // delays one shot and delivers the next in a burst, moves it not.
        // Not the intervals inside a burst of shots the device held (the
        // logger's pace, `cadence_interval`), unless all after it are
        // (`cadence_intervals`: then the pace the stream had).
        let mut kept: Vec<f64> = after
            .windows(2)
            .filter_map(|w| cadence_interval(&w[0], &w[1]))
            .collect();
        if kept.is_empty() {
            kept = after
                .windows(2)
                .filter_map(|w| interval(w[0].at_s, w[1].at_s))
                .collect();
        }
        let mut iv: Vec<f64> = kept
            .into_iter()
            .chain(p.before_iv.iter().copied())
            .collect();
        let cadence = median(&mut iv).filter(|c| *c >= RESOLVED_CADENCE_S);
        if in_sweep && cadence.is_none() {
            return false;
        }
        let at_pace = match cadence {
            // Shots that follow at the pace of the legs' presses are
            // pressed by hand, and no scan starts there.
            Some(c) => {
                // The run's own intervals and the one out of it: their
                // median no slower than twice the cadence (presses come
                // slower, and the walk after a leg slower still),
                // their mean no faster than half of it (shots queued in
                // the device come in a burst) ...
                let pairs: Vec<(DetectorShot, DetectorShot)> = p
                    .run
                    .windows(2)
                    .map(|w| (w[0], w[1]))
                    .chain(std::iter::once((last, *first_after)))
                    .collect();
                let timed = pairs
                    .iter()
                    .filter(|(a, b)| interval(a.at_s, b.at_s).is_some())
                    .count();
                // A shot the device held came at the logger's pace: its
                // interval says nothing of the surveyor's (a burst after a
                // stall is no sign against a rest, the stall no walk), and
                // only the free ones are weighed; when none is, the times
                // say nothing of the run and the directions decide.
                let mut own: Vec<f64> = pairs
                    .iter()
                    .filter_map(|(a, b)| free_interval(a.at_s, b))
                    .collect();
                let mean = own.iter().sum::<f64>() / own.len().max(1) as f64;
                // ... and no long pause out of it (the team walked on).
                let out = free_interval(last.at_s, first_after);
                !self.at_hand_pace(Some(c))
                    && timed == p.run.len()
                    && (own.is_empty() || mean >= 0.5 * c)
                    && out.is_none_or(|g| g < LONG_PAUSE_RATIO * c)
                    && median(&mut own).is_none_or(|m| m <= REST_PACE_RATIO * c)
            }
            None => true,
        };
        let mut steps: Vec<f64> = after
            .windows(2)
            .map(|w| angle_deg(direction(&w[0]), direction(&w[1])))
            .collect();
        let first = angle_deg(direction(&last), direction(first_after));
        let widest = if in_sweep {
            SWEEP_MEDIAN_DEG
        } else {
            CARRY_ON_DEG
        };
        let cap = if cadence.is_some() {
            JUMP_MIN_DEG
        } else {
            CARRY_ON_DEG
        };
        // The sweep's step, from both sides of the run.
        let mut both: Vec<f64> = steps.iter().chain(&p.before_steps).copied().collect();
        let wide = median(&mut both)
            .map_or(0.0, |m| 3.0 * m)
            .max(10.0)
            .min(cap);
        let carries_on = !steps.is_empty()
            && steps.iter().all(|s| *s <= CARRY_ON_DEG)
            && median(&mut steps).is_some_and(|m| m <= widest)
            && first <= wide;
        at_pace && carries_on
    }

    fn remember(&mut self, r: &DetectorShot) {
        self.recent.push_back(Seen {
            id: r.id,
            dir: direction(r),
            at_s: r.at_s,
            gap_before: std::mem::take(&mut self.gap_next),
            held: r.held,
        });
        self.ends.push_back((r.id, end_point(r)));
        while self.ends.len() > ENDS_KEPT {
            self.ends.pop_front();
        }
        while self.recent.len() > LONGEST_INTERVALS + 8 {
            self.recent.pop_front();
        }
        // Shown as a scan from when the stream becomes a sweep until its
        // steps are plainly not one (twice the sweep's median), so that one
        // wide step does not end it.
        let mut steps = self.steps(0, SWEEP_STEPS);
        let m = if steps.len() >= SWEEP_STEPS - 2 {
            median(&mut steps)
        } else {
            None
        };
        match (self.sweep_from, m) {
            (None, Some(m)) if m <= SWEEP_MEDIAN_DEG => {
                let back = self.recent.len().saturating_sub(SWEEP_STEPS + 1);
                self.sweep_from = self.recent.get(back).map(|s| s.id);
            }
            (Some(_), Some(m)) if m > 2.0 * SWEEP_MEDIAN_DEG => {
                self.sweep_from = None;
                self.not_a_scan = false;
            }
            (Some(_), None) => {
                self.sweep_from = None;
                self.not_a_scan = false;
            }
            _ => {}
        }
    }

    /// A new shot.
    pub fn push(&mut self, r: DetectorShot) -> Vec<Decision> {
        self.pushed += 1;
        if let Some(f) = &mut self.fresh_leg {
            f.after += 1;
        }
        // Revisions first (they move the station), then the new shot's
        // own placement, listed first.
        let revisions = self.follow_up(&r);
        if let Some(p) = &mut self.last_rest
            && p.after.last().is_none_or(|s| s.id != r.id)
        {
            p.after.push(r);
            if p.after.len() > REST_KEPT_AFTER {
                self.last_rest = None;
            }
        }
        let mut out = vec![Decision::Splay {
            shot: r.id,
            station: self.standing.clone(),
        }];
        out.extend(revisions);
        if r.scan {
            self.window.clear();
            return out;
        }
        self.remember(&r);
        self.window.push_back(r);
        while self.window.len() > self.rules.shots {
            self.window.pop_front();
        }
        if self.window.len() < self.rules.shots {
            return out;
        }
        let run: Vec<DetectorShot> = self.window.iter().copied().collect();
        if !agree(&self.rules, &run) {
            return out;
        }
        self.window.clear();
        // The stream before the run, and the signs known now.
        let n = run.len();
        let mut context = self.context(n);
        let before_iv = self.cadence_intervals(n);
        let before_steps = self.steps(n, SWEEP_STEPS);
        if self.not_a_scan {
            context.sweep = false;
        }
        let before_run = self
            .recent
            .len()
            .checked_sub(n + 1)
            .and_then(|i| self.recent.get(i))
            .copied();
        let mut signs = 0;
        if let Some(b) = before_run {
            signs += u32::from(angle_deg(b.dir, direction(&run[0])) > context.jump_deg);
            signs += pause_signs(free_interval(b.at_s, &run[0]), &context);
        }
        if let Some(c) = context.press_s() {
            let presses: Vec<f64> = run
                .windows(2)
                .filter_map(|w| free_interval(w[0].at_s, &w[1]))
                .collect();
            signs += u32::from(presses.len() == n - 1 && presses.iter().all(|g| *g >= c));
        }
        // The caver named the station the next leg reaches, before the
        // run began: this is the leg.
        let named = self.next_name.is_some() && self.named_at + n as u64 <= self.pushed;
        if named {
            signs = signs.max(SIGNS_FOR_A_LEG);
        }
        let leg = !context.sweep || signs >= SIGNS_FOR_A_LEG;
        let mut before = self.save();
        if leg {
            // The leg just made, shot again at once (the caver did not
            // trust the first three, or the device missed a press): the
            // same leg, the first run its from-station's splays.
            // (Right after it, no shot between: two legs of one reading,
            // within 5 cm and 1.7°, one after the other with no splay
            // between them are as good as never surveyed.)
            let repeat = self
                .fresh_leg
                .take()
                .filter(|f| f.after == n && repeats(&self.rules, &average(&f.run), &average(&run)));
            if let Some(f) = repeat {
                self.restore(&f.before);
                let ids: Vec<i64> = f.run.iter().map(|r| r.id).collect();
                self.forget_presses(&ids);
                if self
                    .pending
                    .as_ref()
                    .is_some_and(|p| p.run.iter().map(|r| r.id).eq(ids.iter().copied()))
                {
                    self.pending = None;
                }
                out.push(Decision::Unleg {
                    shots: ids,
                    station: self.standing.clone(),
                    current: self.standing.clone(),
                });
                before = f.before;
            }
            let d = self.make_leg(&run);
            if let Decision::Leg {
                backsight: false, ..
            } = &d
            {
                self.fresh_leg = Some(FreshLeg {
                    run: run.clone(),
                    before: before.clone(),
                    after: 0,
                });
            }
            out.push(d);
        }
        // The walls the shots before it reached, from where they were
        // taken, and where the surveyor stands after it as a leg.
        let since = before.since_id;
        let ends: Vec<[f64; 3]> = self
            .ends
            .iter()
            .filter(|(id, _)| *id > since && !run.iter().any(|r| r.id == *id))
            .map(|(_, e)| *e)
            .collect();
        let reading = average(&run);
        let backsight = before
            .last_leg
            .as_ref()
            .is_some_and(|(_, _, prev)| is_backsight(&self.rules, prev, &reading));
        let shift = match (backsight, self.rules.splays, &before.last_leg) {
            (true, _, _) => None,
            (false, SplayPolicy::AtTo, _) => Some(leg_vector(&reading)),
            // Splays after a leg are its from-station's: those before it
            // were taken where the last leg started.
            (false, SplayPolicy::AtFrom, Some((_, _, prev))) => Some(leg_vector(prev)),
            (false, SplayPolicy::AtFrom, None) => None,
        };
        self.pending = Some(Pending {
            run,
            context,
            signs,
            leg,
            before,
            after: Vec::new(),
            base: signs,
            waits_for_presses: false,
            ends,
            shift,
            swept: false,
            told: named || self.not_a_scan,
            before_iv,
            before_steps,
        });
        out
    }
}
