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
//! A scan run opened by the caver or the host is known (`DetectorShot::scan`).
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
//! the next shot, the fourth and the eighth after it have come (the fourth:
//! see below): a leg becomes a
//! [`Decision::Unleg`], a rest becomes a [`Decision::Leg`]. A run that
//! looked like the sweep in every way and is followed by a pause waits for
//! the shots after the pause: when they are a run at the pace of button
//! presses, the sweep rested before the caver aimed and shot a leg, and
//! the first run is no leg. Legs are forgotten from the sweep's memory, so
//! that legs shot one after another do not look like a sweep. The caver can
//! say the recognised scan is none ([`LegDetector::not_a_scan`]).
//!
//! Outside a sweep (a survey shot by hand), and wherever the stream has
//! too little past to tell a sweep by (fewer than 6 steps between its
//! shots: its first 7 shots), the run is a leg at once, as it always was,
//! so that a leg shot by hand is found at its last press. It stays
//! revisable until the fourth shot after it, and only that shot decides
//! (neither a wide step nor a pause right after it does): it is never a
//! leg only because nothing before it showed a sweep.
//!
//! # The sweep goes on through it: a rest
//!
//! Four shots after a run, inside a sweep or not, the detector asks
//! whether the sweep goes on through it at its pace; if so the run is a
//! rest and its shots are splays (a leg made of it is undone), whatever
//! the other signs said, and the eighth shot does not make it a leg again.
//! This is what tells the rests that the signs above take for legs: a
//! rest at the start of a station's scan right after the team walked (a
//! pause and a jump before it), or one at the stream's first shots, where
//! a pause or a wide step is measured against two intervals of past. It
//! holds when all of these do:
//!
//! - *At the sweep's pace* (when the times tell anything): the cadence is
//!   the median of the last 8 intervals before the run (as many as the
//!   stream has) and the 3 between the 4 shots after it, not counting the
//!   intervals into, inside and out of the run; that cadence is not the pace of the legs'
//!   presses (hand splays); the median of the run's own intervals and the
//!   one out of it is at most twice the cadence (a leg's presses come
//!   slower than the scan that follows it), their mean at least half of
//!   it (shots queued in the device come in a burst), and the interval out
//!   of it is shorter than 6 times the cadence (after a leg, the team
//!   walks). Medians and means, so that a loaded machine that delays one
//!   shot and delivers the next in a burst hides no rest.
//! - *Sweeping on*: the steps between the 4 shots after the run are a
//!   sweep's (none wider than 30°, their median at most 20° inside a
//!   recognised sweep), and the
//!   first step off the run is at most three times the sweep's step (the
//!   median of the last 8 steps before the run, as far as the stream has
//!   them, and the 3 after it), or 10°, and never more than 40° (30° when
//!   the times say nothing).
//!
//! When the times say nothing (a median interval under 15 ms), outside a
//! sweep the directions alone decide; inside one the signs decide, as
//! above. A run that begins after the caver named the next station is
//! that leg, and one in a sweep the caver said is no scan is a leg,
//! whatever the shots after it show.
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
//!
//! # Restarts
//!
//! The detector is deterministic: the same readings (with their `at_s`)
//! and the same calls between them (`set_current_station`,
//! `set_next_station`, `not_a_scan`) give the same decisions. The daemon
//! keeps each shot's reading, `at_s` and `held` as given, and each call with the
//! shot it came after, and a restarted logger replays them through a new
//! detector from the station and naming the trip started with: it stands
//! where the killed one stood, with the same runs still open to revision,
//! and decides the shots it was not told of as that one would have.
//! "The same" has one seam: the logger's down time is no pause the
//! surveyor made, so the daemon's clock for `at_s` leaves it out (the first
//! shot after a restart comes one cadence after the last shot before it);
//! a pause that really fell there is not weighed. Two runs that received
//! the same shots at different moments (a loaded machine delays some) can
//! differ wherever the times decide; a replay faster than the times
//! resolve (15 ms a shot) is decided by the readings alone, and a shot the
//! device held until the logger's ack (`DetectorShot::held`) gives no sign
//! of time.

mod detector;
mod signs;
#[cfg(test)]
mod tests;

pub use detector::LegDetector;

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
pub struct DetectorShot {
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
    /// The device held it until the logger acked the shot before (it came
    /// within the held floor of that ack: `daemon/pace.rs`): its interval
    /// from the shot before is the logger's pace, not the surveyor's, and
    /// says nothing: it is never a pause or a press, no part of the
    /// stream's cadence (taken from the free intervals; none when most are
    /// held, and then the readings decide), and not weighed where a rest's
    /// pace is judged.
    pub held: bool,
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

/// Whether `b` reverses `a` (a backsight of the same leg).
pub fn is_backsight(rules: &LegRules, a: &LegReading, b: &LegReading) -> bool {
    (a.distance_m - b.distance_m).abs() <= rules.distance_m * (a.distance_m + b.distance_m)
        && (a.inclination_deg + b.inclination_deg).abs() <= rules.backsight_angle_deg
        && (azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg) - 180.0).abs()
            <= rules.backsight_angle_deg
}
