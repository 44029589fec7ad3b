//! Leg detection: which shots are legs between stations and which are
//! splays, decided shot by shot as they arrive.
//!
//! A leg is a run of consecutive shots (three by default, or two or four)
//! that agree within a distance and an angle tolerance (0.05 m and 1.7°, the
//! DistoX2's own triple-shot tolerance); its reading is their average, with
//! the azimuth averaged on the circle so 359.9° and 0.1° make 0°. A run that
//! reverses the previous leg is its backsight and makes no new station.
//! Shots in a scan run are never part of a leg: scanning a flat wall makes
//! consecutive shots that agree. Everything else is a splay of the station
//! the surveyor stands at.
//!
//! # Scans nobody opened
//!
//! A scan run opened by the caver or the host is known (`Reading::scan`).
//! When no one opened one, the detector recognises a sweep from the stream
//! itself, and a run of agreeing shots inside a sweep (the device resting on
//! one spot of the wall) is weighed before it becomes a leg. Six signs speak
//! for a leg, each measured against the stream's own recent past so that
//! nothing depends on how fast the stream is played:
//!
//! - the direction jumps into the run (further than the sweep's recent steps
//!   make likely: more than `max(40°, 3 × their median)`),
//! - the direction jumps out of it, to the next shot,
//! - a pause before the run (at least 3 × the median of the last 8
//!   intervals between shots, and 1.5 × the longest of the last 32; a long one,
//!   6 × the median and 3 × the longest, counts twice),
//! - a pause after it (the team walks to the new station; counted the
//!   same way),
//! - the run's own shots come at the pace of button presses (each interval
//!   at least 1.6 × the median and the longest), not at the
//!   scan's cadence,
//! - the next 8 shots were taken from where the leg leads (their ends come
//!   clearly closer to the walls the shots before the run reached when put
//!   at the new station: under `SplayPolicy::AtTo` the run's own vector,
//!   under `AtFrom` the last leg's), counted twice.
//!
//! A stream whose median interval is under 15 ms (a replay faster than the
//! link carries it: every shot waits for the ack of the one before, and
//! arrives at the logger's pace) gives no signs of time, and the directions
//! and the walls decide; measured against the longest recent interval as
//! well, the stalls of a loaded machine give none either.
//!
//! Inside a sweep (the median of the last 8 steps between consecutive
//! directions at most 20°), three signs make a leg. The decision is
//! made at the run's last shot from the signs known then, and revised when
//! the next shot and the eighth after it have come: a leg becomes a
//! [`Decision::Unleg`], a rest becomes a [`Decision::Leg`]. A run that
//! looked like the sweep in every way and is followed by a pause waits for
//! the shots after the pause: when they are a run at the pace of button
//! presses, the sweep rested before the caver aimed and shot a leg, and
//! the first run is no leg. Legs are forgotten from the sweep's memory, so
//! that legs shot one after another do not look like a sweep. The caver can
//! say the recognised scan is none ([`LegDetector::not_a_scan`]). Outside a sweep
//! (a survey shot by hand) the run is a leg at once, as it always was,
//! unless the next four shots carry on a sweep from it, and the run came at
//! their pace: then it was the start of a scan, and the leg is undone.
//!
//!
//! Hand splays shot one by one around a passage often step like a sweep by
//! their directions; they come at the pace of the legs' presses (each
//! interval at least 0.75 × the median interval between the presses of
//! the last 8 legs), where a scan fires much faster, so at that pace the
//! stream is no sweep and no scan starts. A run that repeats the leg made
//! just before it (the same reading within the leg tolerances, no shot
//! between) is that leg shot again: the later run is the leg, the earlier
//! one splays of its from-station. When the caver named the station the
//! next leg reaches ([`LegDetector::set_next_station`]), the next leg that
//! makes a new station takes that name, and the first run of agreeing
//! shots that begins after the name was given is that leg, inside a sweep
//! too.
//!
//! The detector is sans-I/O: readings go in, decisions come out; the caller
//! stores them (as reversible edits) and can overrule any of them.

use std::collections::VecDeque;

/// Which station the splays after a leg belong to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SplayPolicy {
    /// The surveyor shoots the leg to the next station first, then the
    /// splays of the station they stand at: after a leg A→B, splays belong
    /// to A and the next leg starts at B. (The simulator's synthetic caves.)
    #[default]
    AtFrom,
    /// The surveyor shoots the hedgehog first, then the leg onward: after a
    /// leg A→B, splays belong to B.
    AtTo,
}

/// Tolerances and conventions.
#[derive(Debug, Clone, PartialEq)]
pub struct LegRules {
    /// Shots that make a leg (2 to 4).
    pub shots: usize,
    /// Largest spread of the distances in a leg, in metres.
    pub distance_m: f64,
    /// Largest spread of the azimuths and of the inclinations, in degrees.
    pub angle_deg: f64,
    /// Backsight tolerance on the reversed angles, in degrees.
    pub backsight_angle_deg: f64,
    /// Which station splays belong to.
    pub splays: SplayPolicy,
}

impl Default for LegRules {
    fn default() -> Self {
        LegRules {
            shots: 3,
            distance_m: 0.05,
            angle_deg: 1.7,
            backsight_angle_deg: 5.6,
            splays: SplayPolicy::AtFrom,
        }
    }
}

/// A shot as the detector sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// The caller's id for the shot.
    pub id: i64,
    /// Distance.
    pub distance_m: f64,
    /// Azimuth as read.
    pub azimuth_deg: f64,
    /// Inclination.
    pub inclination_deg: f64,
    /// Taken in a scan run: never part of a leg.
    pub scan: bool,
    /// When it arrived, in seconds on any steady clock (`None`: unknown).
    /// Only differences between shots are used, each measured against the
    /// stream's recent median, so a replay at any speed reads the same.
    pub at_s: Option<f64>,
}

/// An averaged leg reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegReading {
    /// Mean distance.
    pub distance_m: f64,
    /// Circular mean azimuth, 0 ≤ a < 360.
    pub azimuth_deg: f64,
    /// Mean inclination.
    pub inclination_deg: f64,
}

/// What the detector decided.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// The shot is (for now) a splay of this station.
    Splay {
        /// The shot.
        shot: i64,
        /// The station.
        station: String,
    },
    /// These shots are a leg. Earlier `Splay` decisions for them are void.
    Leg {
        /// The shots.
        shots: Vec<i64>,
        /// From station.
        from: String,
        /// To station.
        to: String,
        /// A backsight of the previous leg (no new station).
        backsight: bool,
        /// The averaged reading, as measured (not reversed for backsights).
        reading: LegReading,
        /// The station the surveyor now stands at.
        current: String,
    },
    /// A leg decided earlier was a resting sweep of a scan after all (what
    /// followed showed it): its shots are splays of `station` again, and the
    /// surveyor stands at `current`. Undoes that `Leg` decision.
    Unleg {
        /// The shots of the leg.
        shots: Vec<i64>,
        /// Where they are splays now.
        station: String,
        /// The station the surveyor stands at.
        current: String,
    },
}

/// Names new stations: `prefix` followed by a number counting up.
#[derive(Debug, Clone, PartialEq)]
pub struct Naming {
    /// Prefix, e.g. "" or "A".
    pub prefix: String,
    /// The next number.
    pub next: u64,
}

impl Naming {
    fn fresh(&mut self) -> String {
        let n = format!("{}{}", self.prefix, self.next);
        // Saturates: a count that reached u64::MAX names no more stations
        // with numbers it has already used.
        self.next = self.next.saturating_add(1);
        n
    }
}

/// A sweep: the median of this many recent steps...
const SWEEP_STEPS: usize = 8;
/// ... is at most this (degrees).
const SWEEP_MEDIAN_DEG: f64 = 20.0;
/// Steps of a sweep carried on after a run, outside a sweep: at most this.
const CARRY_ON_DEG: f64 = 30.0;
/// Shots after a run outside a sweep that tell whether a sweep carries on.
const CARRY_ON_SHOTS: usize = 4;
/// Intervals whose median is the stream's cadence.
const CADENCE_INTERVALS: usize = 8;
/// The shortest cadence whose intervals tell anything: the link carries one
/// packet per ack, each committed before it is acked, a few milliseconds
/// each, so a stream faster than this (a replay at hundreds of times the
/// surveyor's speed) arrives at the logger's pace, not the surveyor's.
const RESOLVED_CADENCE_S: f64 = 0.015;
/// Intervals whose longest a pause must stand out from.
const LONGEST_INTERVALS: usize = 32;
/// A pause: at least this many times the cadence.
const PAUSE_RATIO: f64 = 3.0;
/// A long pause (the team walked): at least this many times the cadence,
/// and it counts as two signs.
const LONG_PAUSE_RATIO: f64 = 6.0;
/// Button presses: each interval at least this many times the cadence.
const PRESS_RATIO: f64 = 1.6;
/// Shots after a run that tell where they were taken from.
const WHERE_SHOTS: usize = 8;
/// Splay ends before a run kept to compare with.
const ENDS_KEPT: usize = 400;
/// Signs a leg inside a sweep needs.
const SIGNS_FOR_A_LEG: u32 = 3;
/// Legs whose presses give the stream's press pace.
const PACE_LEGS: usize = 8;
/// Shots coming at least this share of the press pace apart are pressed
/// by hand, not fired by a scan.
const HAND_PACE_RATIO: f64 = 0.75;

/// A shot as the recogniser remembers it.
#[derive(Debug, Clone, Copy)]
struct Seen {
    id: i64,
    dir: [f64; 3],
    at_s: Option<f64>,
    /// Shots were forgotten just before it (a leg): no step or interval
    /// to the one before.
    gap_before: bool,
}

fn direction(r: &Reading) -> [f64; 3] {
    let (a, i) = (r.azimuth_deg.to_radians(), r.inclination_deg.to_radians());
    [i.cos() * a.sin(), i.cos() * a.cos(), i.sin()]
}

/// The angle between two unit directions, in degrees.
fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    d.clamp(-1.0, 1.0).acos().to_degrees()
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// What the stream looked like just before a run of agreeing shots.
#[derive(Debug, Clone, Copy)]
struct Context {
    /// The shots before were a sweep.
    sweep: bool,
    /// A step further than this is a jump.
    jump_deg: f64,
    /// The recent median interval, seconds.
    cadence_s: Option<f64>,
    /// The longest recent interval, seconds: a pause must stand out from
    /// it too, so that a stream whose timing is noise (a replay faster than
    /// the link carries it) gives no signs of time.
    longest_s: Option<f64>,
}

impl Context {
    /// The shortest pause, long pause and press interval that count.
    fn pause_s(&self) -> Option<f64> {
        Some((PAUSE_RATIO * self.cadence_s?).max(1.5 * self.longest_s?))
    }
    fn long_pause_s(&self) -> Option<f64> {
        Some((LONG_PAUSE_RATIO * self.cadence_s?).max(3.0 * self.longest_s?))
    }
    fn press_s(&self) -> Option<f64> {
        Some((PRESS_RATIO * self.cadence_s?).max(self.longest_s?))
    }
}

/// The detector's station state, kept to revise a decision.
#[derive(Debug, Clone)]
struct Standing {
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
struct FreshLeg {
    run: Vec<Reading>,
    before: Standing,
    /// Shots pushed since its last one.
    after: usize,
}

/// A run of agreeing shots whose fate waits on the shots after it.
#[derive(Debug, Clone)]
struct Pending {
    run: Vec<Reading>,
    context: Context,
    /// Signs known at the run's last shot.
    signs: u32,
    /// Whether it is a leg now.
    leg: bool,
    /// The station state before it.
    before: Standing,
    /// Shots after it so far.
    after: Vec<Reading>,
    /// Signs once the next shot came.
    base: u32,
    /// Waiting for the shots after a pause to tell (see `follow_up`).
    waits_for_presses: bool,
    /// Where the shots before it ended, from where they were taken.
    ends: Vec<[f64; 3]>,
    /// Where the surveyor stands after the leg, if it is one, from where
    /// the shots before it were taken.
    shift: Option<[f64; 3]>,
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
    window: VecDeque<Reading>,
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

/// Circular mean of angles in degrees, in [0, 360).
pub fn mean_azimuth_deg(angles: &[f64]) -> f64 {
    let (s, c) = angles.iter().fold((0.0, 0.0), |(s, c), a| {
        let r = a.to_radians();
        (s + r.sin(), c + r.cos())
    });
    let m = s.atan2(c).to_degrees().rem_euclid(360.0);
    if m >= 360.0 { 0.0 } else { m }
}

/// The smallest difference between two azimuths, in degrees (0..=180).
pub fn azimuth_diff_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

fn agree(rules: &LegRules, shots: &[Reading]) -> bool {
    for (i, a) in shots.iter().enumerate() {
        for b in &shots[i + 1..] {
            if (a.distance_m - b.distance_m).abs() > rules.distance_m
                || azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg) > rules.angle_deg
                || (a.inclination_deg - b.inclination_deg).abs() > rules.angle_deg
            {
                return false;
            }
        }
    }
    true
}

fn average(shots: &[Reading]) -> LegReading {
    let n = shots.len() as f64;
    let az: Vec<f64> = shots.iter().map(|s| s.azimuth_deg).collect();
    LegReading {
        distance_m: shots.iter().map(|s| s.distance_m).sum::<f64>() / n,
        azimuth_deg: mean_azimuth_deg(&az),
        inclination_deg: shots.iter().map(|s| s.inclination_deg).sum::<f64>() / n,
    }
}

/// Whether `b` repeats `a`: the same leg shot again, forward.
fn repeats(rules: &LegRules, a: &LegReading, b: &LegReading) -> bool {
    (a.distance_m - b.distance_m).abs() <= rules.distance_m
        && azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg) <= rules.angle_deg
        && (a.inclination_deg - b.inclination_deg).abs() <= rules.angle_deg
}

/// Whether `b` reverses `a` (a backsight of the same leg).
pub fn is_backsight(rules: &LegRules, a: &LegReading, b: &LegReading) -> bool {
    (a.distance_m - b.distance_m).abs() <= rules.distance_m * (a.distance_m + b.distance_m)
        && (a.inclination_deg + b.inclination_deg).abs() <= rules.backsight_angle_deg
        && (azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg) - 180.0).abs()
            <= rules.backsight_angle_deg
}

fn leg_vector(l: &LegReading) -> [f64; 3] {
    end_point(&Reading {
        id: 0,
        distance_m: l.distance_m,
        azimuth_deg: l.azimuth_deg,
        inclination_deg: l.inclination_deg,
        scan: false,
        at_s: None,
    })
}

fn end_point(r: &Reading) -> [f64; 3] {
    let d = direction(r);
    [
        d[0] * r.distance_m,
        d[1] * r.distance_m,
        d[2] * r.distance_m,
    ]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Whether the shots after a run were taken from where the surveyor would
/// stand after it as a leg (`shift` from the station of the shots before),
/// by how close their ends come to the walls the shots before reached: two
/// signs for "moved" when they come clearly closer from there, none
/// otherwise or when it is not known. A resting sweep goes on over the walls it was sweeping;
/// after a leg the walls are seen from the new station.
fn where_taken(before: &[[f64; 3]], after: &[[f64; 3]], shift: Option<[f64; 3]>) -> i64 {
    let Some(shift) = shift else { return 0 };
    if before.len() < 10 || after.len() < 4 {
        return 0;
    }
    let near = |p: [f64; 3]| before.iter().map(|b| dist(p, *b)).fold(f64::MAX, f64::min);
    let mut same: Vec<f64> = after.iter().map(|a| near(*a)).collect();
    let mut moved: Vec<f64> = after
        .iter()
        .map(|a| near([a[0] + shift[0], a[1] + shift[1], a[2] + shift[2]]))
        .collect();
    let (Some(same), Some(moved)) = (median(&mut same), median(&mut moved)) else {
        return 0;
    };
    // Only ever for a leg: with the splays given to the wrong station
    // (`--splays-at`), "where they were taken" would speak against legs.
    if moved < 0.6 * same { 2 } else { 0 }
}

fn interval(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(b? - a?)
}

/// The signs a gap between shots gives: a pause one, a long pause two.
fn pause_signs(gap: Option<f64>, c: &Context) -> u32 {
    match (gap, c.pause_s(), c.long_pause_s()) {
        (Some(g), _, Some(l)) if g >= l => 2,
        (Some(g), Some(p), _) if g >= p => 1,
        _ => 0,
    }
}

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
    pub fn prime(&mut self, shots: impl IntoIterator<Item = Reading>) {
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

    /// The median interval between the presses of recent legs, seconds,
    /// once two legs have shown it.
    fn press_pace_s(&self) -> Option<f64> {
        if self.press_intervals.len() < 2 {
            return None;
        }
        let mut v: Vec<f64> = self
            .press_intervals
            .iter()
            .flat_map(|(_, iv)| iv.iter().copied())
            .collect();
        median(&mut v).filter(|c| *c >= RESOLVED_CADENCE_S)
    }

    /// Whether shots `cadence_s` apart come at the pace of hand presses
    /// (no scan fires that slowly next to the legs of this stream).
    fn at_hand_pace(&self, cadence_s: Option<f64>) -> bool {
        match (cadence_s, self.press_pace_s()) {
            (Some(c), Some(p)) => c >= HAND_PACE_RATIO * p,
            _ => false,
        }
    }

    fn note_presses(&mut self, run: &[Reading]) {
        let ids: Vec<i64> = run.iter().map(|r| r.id).collect();
        self.press_intervals.retain(|(i, _)| *i != ids);
        let iv: Vec<f64> = run
            .windows(2)
            .filter_map(|w| interval(w[0].at_s, w[1].at_s))
            .collect();
        if iv.len() + 1 == run.len() {
            self.press_intervals.push_back((ids, iv));
        }
        while self.press_intervals.len() > PACE_LEGS {
            self.press_intervals.pop_front();
        }
    }

    fn forget_presses(&mut self, run: &[i64]) {
        self.press_intervals.retain(|(i, _)| i.as_slice() != run);
        if self
            .fresh_leg
            .as_ref()
            .is_some_and(|f| f.run.iter().map(|r| r.id).eq(run.iter().copied()))
        {
            self.fresh_leg = None;
        }
    }

    /// The steps between consecutive directions of the last `n + 1`
    /// remembered shots before `skip_last` of them.
    fn steps(&self, skip_last: usize, n: usize) -> Vec<f64> {
        let end = self.recent.len().saturating_sub(skip_last);
        let start = end.saturating_sub(n + 1);
        let v: Vec<&Seen> = self.recent.range(start..end).collect();
        v.windows(2)
            .filter(|w| !w[1].gap_before)
            .map(|w| angle_deg(w[0].dir, w[1].dir))
            .collect()
    }

    fn intervals(&self, skip_last: usize, n: usize) -> Vec<f64> {
        let end = self.recent.len().saturating_sub(skip_last);
        let start = end.saturating_sub(n + 1);
        let v: Vec<&Seen> = self.recent.range(start..end).collect();
        v.windows(2)
            .filter(|w| !w[1].gap_before)
            .filter_map(|w| interval(w[0].at_s, w[1].at_s))
            .collect()
    }

    /// The stream before the last `skip_last` remembered shots.
    fn context(&self, skip_last: usize) -> Context {
        let mut steps = self.steps(skip_last, SWEEP_STEPS);
        let m = if steps.len() >= SWEEP_STEPS - 2 {
            median(&mut steps)
        } else {
            None
        };
        let mut iv = self.intervals(skip_last, CADENCE_INTERVALS);
        let longest = self
            .intervals(skip_last, LONGEST_INTERVALS)
            .into_iter()
            .reduce(f64::max);
        let cadence = median(&mut iv).filter(|c| *c >= RESOLVED_CADENCE_S);
        Context {
            // Splays pressed one by one around a passage can step like a
            // sweep; they come at the pace of the legs' presses, a scan
            // much faster.
            sweep: m.is_some_and(|m| m <= SWEEP_MEDIAN_DEG) && !self.at_hand_pace(cadence),
            jump_deg: m.map_or(40.0, |m| (3.0 * m).max(40.0)),
            cadence_s: cadence,
            longest_s: longest,
        }
    }

    fn make_leg(&mut self, run: &[Reading]) -> Decision {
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
    fn follow_up(&mut self, r: &Reading) -> Vec<Decision> {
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
                let pause = pause_signs(interval(prev.at_s, r.at_s), &p.context);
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
                        .all(|w| interval(w[0].at_s, w[1].at_s).is_some_and(|g| g >= c))
                });
                if agree(&self.rules, next) && pressed {
                    p.base = 0;
                }
                let leg = p.base >= SIGNS_FOR_A_LEG;
                out = self.revise(&mut p, leg);
            }
            if k == WHERE_SHOTS {
                // Where the shots after it were taken from.
                let after: Vec<[f64; 3]> = p.after.iter().map(end_point).collect();
                let geo = where_taken(&p.ends, &after, p.shift);
                let signs = p.base as i64 + geo;
                let leg = signs >= SIGNS_FOR_A_LEG as i64;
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
        let step = angle_deg(direction(&prev), direction(r));
        let paused = pause_signs(interval(prev.at_s, r.at_s), &p.context) > 0;
        let should_be_leg = if step > CARRY_ON_DEG || paused {
            // Outside a sweep: no sweep carries on from it, a leg it stays.
            Some(true)
        } else if k >= CARRY_ON_SHOTS {
            // A sweep carries on from it: the start of a scan, if the run
            // came at the pace of what follows (not slower, as presses
            // come, nor in a burst, as shots queued in the device do).
            let mut iv: Vec<f64> = std::iter::once(last)
                .chain(p.after.iter().copied())
                .collect::<Vec<_>>()
                .windows(2)
                .filter_map(|w| interval(w[0].at_s, w[1].at_s))
                .collect();
            // (When the times say nothing, the directions decide.)
            // Shots that follow at the pace of the legs' presses are
            // pressed by hand, and no scan starts there.
            let at_pace = match median(&mut iv) {
                Some(c) if c >= RESOLVED_CADENCE_S => {
                    !self.at_hand_pace(Some(c))
                        && p.run.windows(2).all(|w| {
                            interval(w[0].at_s, w[1].at_s)
                                .is_some_and(|g| (0.5 * c..=1.5 * c).contains(&g))
                        })
                }
                _ => true,
            };
            // ... and the sweep steps off the run as it steps on: the first
            // step no wider than twice its next ones (a leg is followed by
            // a sweep that starts elsewhere; when the times say nothing,
            // as for shots queued before the logger connected, this tells).
            let mut steps: Vec<f64> = p
                .after
                .windows(2)
                .map(|w| angle_deg(direction(&w[0]), direction(&w[1])))
                .collect();
            let first = angle_deg(direction(&last), direction(&p.after[0]));
            let carries_on = median(&mut steps).is_some_and(|m| first <= (2.0 * m).max(5.0));
            Some(!(at_pace && carries_on))
        } else {
            None
        };
        let Some(leg) = should_be_leg else {
            self.pending = Some(p);
            return Vec::new();
        };
        self.revise(&mut p, leg)
    }

    fn remember(&mut self, r: &Reading) {
        self.recent.push_back(Seen {
            id: r.id,
            dir: direction(r),
            at_s: r.at_s,
            gap_before: std::mem::take(&mut self.gap_next),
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
    pub fn push(&mut self, r: Reading) -> Vec<Decision> {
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
        let run: Vec<Reading> = self.window.iter().copied().collect();
        if !agree(&self.rules, &run) {
            return out;
        }
        self.window.clear();
        // The stream before the run, and the signs known now.
        let n = run.len();
        let mut context = self.context(n);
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
            signs += pause_signs(interval(b.at_s, run[0].at_s), &context);
        }
        if let Some(c) = context.press_s() {
            let presses: Vec<f64> = run
                .windows(2)
                .filter_map(|w| interval(w[0].at_s, w[1].at_s))
                .collect();
            signs += u32::from(presses.len() == n - 1 && presses.iter().all(|g| *g >= c));
        }
        // The caver named the station the next leg reaches, before the
        // run began: this is the leg.
        if self.next_name.is_some() && self.named_at + n as u64 <= self.pushed {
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
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn station_counter_at_u64_max_does_not_overflow() {
        let mut n = Naming {
            prefix: "A".into(),
            next: u64::MAX,
        };
        assert_eq!(n.fresh(), format!("A{}", u64::MAX));
        n.fresh();
        assert_eq!(n.next, u64::MAX);
    }

    fn r(id: i64, d: f64, az: f64, inc: f64) -> Reading {
        Reading {
            id,
            distance_m: d,
            azimuth_deg: az,
            inclination_deg: inc,
            scan: false,
            at_s: None,
        }
    }

    fn legs(ds: &[Decision]) -> Vec<&Decision> {
        ds.iter()
            .filter(|d| matches!(d, Decision::Leg { .. }))
            .collect()
    }

    fn naming() -> Naming {
        Naming {
            prefix: String::new(),
            next: 1,
        }
    }

    #[test]
    fn three_agreeing_shots_make_a_leg_across_the_north_wrap() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        d.push(r(1, 4.00, 359.5, 1.0));
        d.push(r(2, 4.02, 0.3, 1.2));
        let out = d.push(r(3, 4.01, 0.1, 0.9));
        let Decision::Leg {
            shots,
            from,
            to,
            reading,
            ..
        } = legs(&out)[0]
        else {
            panic!()
        };
        assert_eq!(shots, &vec![1, 2, 3]);
        assert_eq!((from.as_str(), to.as_str()), ("0", "1"));
        assert!(
            azimuth_diff_deg(reading.azimuth_deg, 359.966) < 0.01,
            "{}",
            reading.azimuth_deg
        );
        assert!((reading.distance_m - 4.01).abs() < 1e-9);
    }

    #[test]
    fn disagreeing_shots_stay_splays() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        assert!(legs(&d.push(r(1, 4.00, 10.0, 1.0))).is_empty());
        assert!(legs(&d.push(r(2, 4.00, 12.0, 1.0))).is_empty());
        assert!(legs(&d.push(r(3, 4.00, 10.5, 1.0))).is_empty(), "2° apart");
        assert!(
            legs(&d.push(r(4, 4.10, 10.5, 1.0))).is_empty(),
            "0.1 m apart"
        );
    }

    #[test]
    fn scan_shots_never_make_legs() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        for i in 0..10 {
            let mut s = r(i, 2.0, 45.0, 0.0);
            s.scan = true;
            assert!(legs(&d.push(s)).is_empty());
        }
    }

    #[test]
    fn backsight_makes_no_new_station() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        for i in 0..3 {
            d.push(r(i, 5.0, 90.0, 10.0));
        }
        let mut out = Vec::new();
        for i in 3..6 {
            out = d.push(r(i, 5.01, 270.4, -10.2));
        }
        let Decision::Leg {
            from,
            to,
            backsight,
            ..
        } = legs(&out)[0]
        else {
            panic!()
        };
        assert!(backsight);
        assert_eq!((from.as_str(), to.as_str()), ("1", "0"));
        // The next leg still starts at station 1.
        let mut out = Vec::new();
        for i in 6..9 {
            out = d.push(r(i, 3.0, 0.0, 0.0));
        }
        let Decision::Leg { from, to, .. } = legs(&out)[0] else {
            panic!()
        };
        assert_eq!((from.as_str(), to.as_str()), ("1", "2"));
    }

    #[test]
    fn splay_policy_decides_where_splays_go() {
        for (policy, want) in [(SplayPolicy::AtFrom, "0"), (SplayPolicy::AtTo, "1")] {
            let rules = LegRules {
                splays: policy,
                ..Default::default()
            };
            let mut d = LegDetector::new(rules, "0", naming());
            for i in 0..3 {
                d.push(r(i, 5.0, 90.0, 10.0));
            }
            let out = d.push(r(9, 1.0, 200.0, 30.0));
            assert_eq!(
                out[0],
                Decision::Splay {
                    shot: 9,
                    station: want.into()
                }
            );
        }
    }

    #[test]
    fn a_leg_begun_before_a_restart_is_still_found() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        d.prime([r(1, 4.0, 10.0, 1.0), r(2, 4.0, 10.1, 1.0)]);
        let out = d.push(r(3, 4.01, 10.0, 1.1));
        let Decision::Leg { shots, .. } = legs(&out)[0] else {
            panic!("{out:?}")
        };
        assert_eq!(shots, &vec![1, 2, 3]);
    }

    #[test]
    fn two_and_four_shot_legs() {
        for n in [2usize, 4] {
            let rules = LegRules {
                shots: n,
                ..Default::default()
            };
            let mut d = LegDetector::new(rules, "0", naming());
            let mut found = 0;
            for i in 0..n as i64 {
                found += legs(&d.push(r(i, 5.0, 90.0, 10.0))).len();
            }
            assert_eq!(found, 1, "{n}-shot legs");
        }
    }

    fn timed(id: i64, d: f64, az: f64, inc: f64, at: f64) -> Reading {
        Reading {
            at_s: Some(at),
            ..r(id, d, az, inc)
        }
    }

    /// A sweep at 1.5 s a shot, 3° a step over a wall 2 to 3 m away, with a
    /// rest of three shots at shot 20 (20 to 22 agree); then (if `leg`) a leg shot with button presses and a walk.
    fn sweep_with_rest(leg: bool) -> Vec<Reading> {
        let mut v = Vec::new();
        let mut t = 0.0;
        let mut az = 10.0;
        for i in 0..40 {
            t += 1.5;
            if !(21..=22).contains(&i) {
                az += 3.0;
            }
            v.push(timed(i, 2.0 + (i / 4) as f64 * 0.1, az, 5.0, t));
        }
        if leg {
            t += 9.0;
            for k in 0..3 {
                t += if k == 0 { 0.0 } else { 4.0 };
                v.push(timed(40 + k, 6.0, 250.0, -10.0, t));
            }
            t += 60.0;
            for i in 43..60 {
                t += 1.5;
                v.push(timed(i, 3.0, 100.0 + i as f64 * 3.0, 20.0, t));
            }
        }
        v
    }

    fn legs_after_all(d: &mut LegDetector, shots: Vec<Reading>) -> Vec<Vec<i64>> {
        let mut made: Vec<Vec<i64>> = Vec::new();
        for s in shots {
            for dec in d.push(s) {
                match dec {
                    Decision::Leg { shots, .. } => made.push(shots),
                    Decision::Unleg { shots, .. } => made.retain(|m| *m != shots),
                    Decision::Splay { .. } => {}
                }
            }
        }
        made
    }

    #[test]
    fn a_rest_in_a_sweep_makes_no_leg_and_a_leg_between_scans_does() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        assert!(legs_after_all(&mut d, sweep_with_rest(false)).is_empty());
        assert_eq!(d.recognised_scan(), Some(0), "the sweep is recognised");
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        assert_eq!(
            legs_after_all(&mut d, sweep_with_rest(true)),
            vec![vec![40, 41, 42]]
        );
        // Without the scan recognition (no sweep before it), the rest is
        // a leg: the test above can fail.
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        let rest: Vec<Reading> = sweep_with_rest(false)[20..23]
            .iter()
            .map(|s| Reading { at_s: None, ..*s })
            .collect();
        assert_eq!(legs_after_all(&mut d, rest), vec![vec![20, 21, 22]]);
    }

    #[test]
    fn the_surveyor_says_the_last_rest_was_a_leg_after_all() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        assert!(legs_after_all(&mut d, sweep_with_rest(false)).is_empty());
        let out = d.not_a_scan();
        let Decision::Leg {
            shots, from, to, ..
        } = &out[0]
        else {
            panic!("{out:?}")
        };
        assert_eq!(
            (shots.clone(), from.as_str(), to.as_str()),
            (vec![20, 21, 22], "0", "1")
        );
        // The 17 shots since are placed again, where the surveyor stands.
        assert_eq!(out.len(), 1 + 17);
        // Until the sweep ends, agreeing shots are legs again.
        let mut more = Vec::new();
        for i in 40..43 {
            more.push(timed(i, 2.5, 130.0, 5.0, 61.5 + (i - 40) as f64 * 1.5));
        }
        assert_eq!(legs_after_all(&mut d, more), vec![vec![40, 41, 42]]);
    }

    #[test]
    fn a_leg_that_turns_out_to_start_a_sweep_is_undone() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        let mut all = Vec::new();
        for i in 0..8 {
            let az = if i < 3 {
                40.0 + i as f64 * 0.3
            } else {
                40.6 + (i - 2) as f64 * 4.0
            };
            all.extend(d.push(timed(i, 2.0, az, 0.0, i as f64 * 1.5)));
        }
        let made = all
            .iter()
            .filter(|d| matches!(d, Decision::Leg { .. }))
            .count();
        let unmade: Vec<&Decision> = all
            .iter()
            .filter(|d| matches!(d, Decision::Unleg { .. }))
            .collect();
        assert_eq!(made, 1, "decided a leg at its third shot");
        assert_eq!(
            unmade,
            vec![&Decision::Unleg {
                shots: vec![0, 1, 2],
                station: "0".into(),
                current: "0".into()
            }],
            "undone when a sweep carried on from it at the same pace"
        );
        assert_eq!(d.current_station(), "0");
    }

    /// Applies decisions to a map of where each shot is, and the legs.
    fn apply(ds: &[Decision], legs: &mut std::collections::BTreeMap<Vec<i64>, (String, String)>) {
        for d in ds {
            match d {
                Decision::Leg {
                    shots, from, to, ..
                } => {
                    legs.insert(shots.clone(), (from.clone(), to.clone()));
                }
                Decision::Unleg { shots, .. } => {
                    assert!(legs.remove(shots).is_some(), "undid {shots:?}, never a leg");
                }
                Decision::Splay { .. } => {}
            }
        }
    }

    #[test]
    fn the_next_station_named_by_the_caver_is_the_one_the_leg_reaches() {
        let mut d = LegDetector::new(LegRules::default(), "1.8", naming());
        d.set_next_station(Some("1.9"));
        assert_eq!(d.next_station(), Some("1.9"));
        let mut legs = std::collections::BTreeMap::new();
        for (id, az) in [(1, 10.0), (2, 10.2), (3, 10.1)] {
            apply(&d.push(r(id, 4.0, az, 1.0)), &mut legs);
        }
        assert_eq!(legs[&vec![1, 2, 3]], ("1.8".to_string(), "1.9".to_string()));
        assert_eq!(d.next_station(), None, "used once");
        // A backsight of it reaches no new station and leaves a new name
        // waiting for the next leg.
        d.set_next_station(Some("2.1"));
        for (id, az) in [(4, 190.0), (5, 190.1), (6, 190.2)] {
            apply(&d.push(r(id, 4.0, az, -1.0)), &mut legs);
        }
        assert_eq!(legs[&vec![4, 5, 6]], ("1.9".to_string(), "1.8".to_string()));
        assert_eq!(d.next_station(), Some("2.1"));
        for (id, az) in [(7, 90.0), (8, 90.2), (9, 90.1)] {
            apply(&d.push(r(id, 6.0, az, 1.0)), &mut legs);
        }
        assert_eq!(legs[&vec![7, 8, 9]].1, "2.1");
        // With no name given, the next is numbered.
        for (id, az) in [(10, 45.0), (11, 45.2), (12, 45.1)] {
            apply(&d.push(r(id, 2.0, az, 1.0)), &mut legs);
        }
        assert_eq!(legs[&vec![10, 11, 12]].1, "1");
    }

    #[test]
    fn a_leg_shot_again_at_once_is_one_leg() {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        let mut legs = std::collections::BTreeMap::new();
        let shots = [
            (1, 1.98, 282.6, -18.2),
            (2, 1.94, 283.0, -18.1),
            (3, 1.97, 283.0, -18.2),
            (4, 2.00, 283.0, -17.5),
            (5, 2.00, 283.1, -17.6),
            (6, 2.00, 282.8, -17.8),
        ];
        for (id, dist, az, inc) in shots {
            apply(&d.push(r(id, dist, az, inc)), &mut legs);
        }
        assert_eq!(legs.len(), 1, "{legs:?}");
        assert_eq!(legs[&vec![4, 5, 6]], ("0".to_string(), "1".to_string()));
        // The next leg goes on from its far end, numbered on.
        for (id, az) in [(7, 10.0), (8, 10.1), (9, 10.2)] {
            apply(&d.push(r(id, 5.0, az, 0.0)), &mut legs);
        }
        assert_eq!(legs[&vec![7, 8, 9]], ("1".to_string(), "2".to_string()));
        // A shot between two agreeing runs makes them two legs.
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        let mut legs = std::collections::BTreeMap::new();
        for (id, dist, az, inc) in shots[..3].iter().copied() {
            apply(&d.push(r(id, dist, az, inc)), &mut legs);
        }
        apply(&d.push(r(10, 7.0, 100.0, 30.0)), &mut legs);
        for (id, dist, az, inc) in shots[3..].iter().copied() {
            apply(&d.push(r(id, dist, az, inc)), &mut legs);
        }
        assert_eq!(legs.len(), 2, "{legs:?}");
    }

    /// Two legs pressed 4 s apart, each followed by splays `splay_gap_s`
    /// apart that step around the passage 6° at a time (like a sweep by
    /// their directions), then a run `run_gap_s` apart with no pause and
    /// no jump into it, and more splays: the legs made.
    fn legs_after_stepping_splays(
        splay_gap_s: f64,
        run_gap_s: f64,
    ) -> std::collections::BTreeMap<Vec<i64>, (String, String)> {
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        let mut legs = std::collections::BTreeMap::new();
        let (mut t, mut id) = (0.0, 0);
        let mut shoot = |dist: f64, az: f64, inc: f64, gap: f64| {
            t += gap;
            id += 1;
            let out = d.push(Reading {
                at_s: Some(t),
                ..r(id, dist, az, inc)
            });
            apply(&out, &mut legs);
        };
        for (az, walk) in [(0.0, 0.0), (120.0, 40.0)] {
            for k in 0..3 {
                let gap = if k == 0 { walk } else { 4.0 };
                shoot(5.0, az + 0.1 * k as f64, 0.0, gap);
            }
            for k in 0..12 {
                shoot(2.0 + 0.1 * k as f64, 200.0 + 6.0 * k as f64, 10.0, splay_gap_s);
            }
        }
        for k in 0..3 {
            shoot(3.2, 272.0 + 0.1 * k as f64, 12.0, run_gap_s);
        }
        for k in 0..8 {
            shoot(2.0, 280.0 + 6.0 * k as f64, 10.0, splay_gap_s);
        }
        legs
    }

    #[test]
    fn splays_pressed_at_the_pace_of_the_legs_are_no_sweep() {
        // Hand splays 5 s apart, the run 4.5 s apart: a leg, as in any
        // survey shot by hand.
        let legs = legs_after_stepping_splays(5.0, 4.5);
        assert_eq!(legs.len(), 3, "{legs:?}");
        // The same directions at a scan's cadence (1.2 s, four times
        // faster than the presses): the run is the sweep resting.
        let legs = legs_after_stepping_splays(1.2, 1.2);
        assert_eq!(legs.len(), 2, "{legs:?}");
    }

    #[test]
    fn a_run_after_the_caver_named_the_next_station_is_the_leg_even_in_a_sweep() {
        // A sweep at scan cadence that rests on one spot: no leg. The
        // caver names the next station; the next rest is the leg to it.
        let mut d = LegDetector::new(LegRules::default(), "A", naming());
        let mut legs = std::collections::BTreeMap::new();
        let mut id = 0;
        let mut sweep = |d: &mut LegDetector, legs: &mut _, from_az: f64| {
            for k in 0..12 {
                id += 1;
                let out = d.push(Reading {
                    at_s: Some(id as f64 * 1.3),
                    ..r(id, 3.0 + 0.05 * k as f64, from_az + 5.0 * k as f64, 10.0)
                });
                apply(&out, legs);
            }
            for _ in 0..3 {
                id += 1;
                let out = d.push(Reading {
                    at_s: Some(id as f64 * 1.3),
                    ..r(id, 3.6, from_az + 60.0, 10.0)
                });
                apply(&out, legs);
            }
        };
        sweep(&mut d, &mut legs, 0.0);
        sweep(&mut d, &mut legs, 70.0);
        assert!(legs.is_empty(), "rests of a sweep: {legs:?}");
        d.set_next_station(Some("B"));
        sweep(&mut d, &mut legs, 140.0);
        assert_eq!(legs.len(), 1, "{legs:?}");
        assert_eq!(
            legs.values().next().unwrap(),
            &("A".to_string(), "B".to_string())
        );
    }
}
