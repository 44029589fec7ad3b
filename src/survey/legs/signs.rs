//! The signs leg detection weighs: directions and steps, the stream's
//! cadence and pauses, whether shots agree as a leg, and where the shots
//! after a run were taken from. Pure functions of readings; no state.

use super::{DetectorShot, LegReading, LegRules, azimuth_diff_deg, mean_azimuth_deg};

/// A sweep: the median of this many recent steps...
pub(super) const SWEEP_STEPS: usize = 8;
/// ... is at most this (degrees).
pub(super) const SWEEP_MEDIAN_DEG: f64 = 20.0;
/// Steps of a sweep carried on after a run, outside a sweep: at most this.
pub(super) const CARRY_ON_DEG: f64 = 30.0;
/// A jump: a step at least this wide (and wider than three of the
/// sweep's recent steps).
pub(super) const JUMP_MIN_DEG: f64 = 40.0;
/// A rest's shots come at the sweep's cadence: the median of its intervals
/// at most this many times it (a leg's presses come slower).
pub(super) const REST_PACE_RATIO: f64 = 2.0;
/// Shots after a run that tell whether a sweep carries on through it.
pub(super) const CARRY_ON_SHOTS: usize = 4;
/// Intervals whose median is the stream's cadence.
pub(super) const CADENCE_INTERVALS: usize = 8;
/// The shortest cadence whose intervals tell anything: the link carries one
/// packet per ack, each committed before it is acked, a few milliseconds
/// each, so a stream faster than this (a replay at hundreds of times the
/// surveyor's speed) arrives at the logger's pace, not the surveyor's.
pub(super) const RESOLVED_CADENCE_S: f64 = 0.015;
/// Intervals whose longest a pause must stand out from.
pub(super) const LONGEST_INTERVALS: usize = 32;
/// A pause: at least this many times the cadence.
pub(super) const PAUSE_RATIO: f64 = 3.0;
/// A long pause (the team walked): at least this many times the cadence,
/// and it counts as two signs.
pub(super) const LONG_PAUSE_RATIO: f64 = 6.0;
/// Button presses: each interval at least this many times the cadence.
pub(super) const PRESS_RATIO: f64 = 1.6;
/// Shots after a run that tell where they were taken from.
pub(super) const WHERE_SHOTS: usize = 8;
/// Splay ends before a run kept to compare with.
pub(super) const ENDS_KEPT: usize = 400;
/// Signs a leg inside a sweep needs.
pub(super) const SIGNS_FOR_A_LEG: u32 = 3;
/// Legs whose presses give the stream's press pace.
pub(super) const PACE_LEGS: usize = 8;
/// Shots coming at least this share of the press pace apart are pressed
/// by hand, not fired by a scan.
pub(super) const HAND_PACE_RATIO: f64 = 0.75;

/// A shot as the recogniser remembers it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Seen {
    pub(super) id: i64,
    pub(super) dir: [f64; 3],
    pub(super) at_s: Option<f64>,
    /// Shots were forgotten just before it (a leg): no step or interval
    /// to the one before.
    pub(super) gap_before: bool,
    /// The device held it until the logger's ack (`DetectorShot::held`):
    /// its interval is no pause or press, nor the longest interval, and
    /// one between two held shots no part of the cadence.
    pub(super) held: bool,
}

/// A shot's unit direction, east, north, up
/// ([`distox_protocol::shot::unit_direction`], as the device read it: no
/// declination, which turns every shot alike).
pub(super) fn direction(r: &DetectorShot) -> [f64; 3] {
    distox_protocol::shot::unit_direction(r.azimuth_deg, r.inclination_deg)
}

/// The angle between two unit directions, in degrees.
pub(super) fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    d.clamp(-1.0, 1.0).acos().to_degrees()
}

pub(super) fn median(v: &mut [f64]) -> Option<f64> {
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
pub(super) struct Context {
    /// The shots before were a sweep.
    pub(super) sweep: bool,
    /// A step further than this is a jump.
    pub(super) jump_deg: f64,
    /// The recent median interval, seconds.
    pub(super) cadence_s: Option<f64>,
    /// The longest recent interval, seconds: a pause must stand out from
    /// it too, so that a stream whose timing is noise (a replay faster than
    /// the link carries it) gives no signs of time.
    pub(super) longest_s: Option<f64>,
}

impl Context {
    /// The shortest pause, long pause and press interval that count.
    pub(super) fn pause_s(&self) -> Option<f64> {
        Some((PAUSE_RATIO * self.cadence_s?).max(1.5 * self.longest_s?))
    }
    pub(super) fn long_pause_s(&self) -> Option<f64> {
        Some((LONG_PAUSE_RATIO * self.cadence_s?).max(3.0 * self.longest_s?))
    }
    pub(super) fn press_s(&self) -> Option<f64> {
        Some((PRESS_RATIO * self.cadence_s?).max(self.longest_s?))
    }
}

pub(super) fn agree(rules: &LegRules, shots: &[DetectorShot]) -> bool {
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

pub(super) fn average(shots: &[DetectorShot]) -> LegReading {
    let n = shots.len() as f64;
    let az: Vec<f64> = shots.iter().map(|s| s.azimuth_deg).collect();
    LegReading {
        distance_m: shots.iter().map(|s| s.distance_m).sum::<f64>() / n,
        azimuth_deg: mean_azimuth_deg(&az),
        inclination_deg: shots.iter().map(|s| s.inclination_deg).sum::<f64>() / n,
    }
}

/// Whether `b` repeats `a`: the same leg shot again, forward.
pub(super) fn repeats(rules: &LegRules, a: &LegReading, b: &LegReading) -> bool {
    (a.distance_m - b.distance_m).abs() <= rules.distance_m
        && azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg) <= rules.angle_deg
        && (a.inclination_deg - b.inclination_deg).abs() <= rules.angle_deg
}

pub(super) fn leg_vector(l: &LegReading) -> [f64; 3] {
    end_point(&DetectorShot {
        id: 0,
        distance_m: l.distance_m,
        azimuth_deg: l.azimuth_deg,
        inclination_deg: l.inclination_deg,
        scan: false,
        at_s: None,
        held: false,
    })
}

pub(super) fn end_point(r: &DetectorShot) -> [f64; 3] {
    let d = direction(r);
    [
        d[0] * r.distance_m,
        d[1] * r.distance_m,
        d[2] * r.distance_m,
    ]
}

pub(super) fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Whether the shots after a run were taken from where the surveyor would
/// stand after it as a leg (`shift` from the station of the shots before),
/// by how close their ends come to the walls the shots before reached: two
/// signs for "moved" when they come clearly closer from there, none
/// otherwise or when it is not known. A resting sweep goes on over the walls it was sweeping;
/// after a leg the walls are seen from the new station.
pub(super) fn where_taken(before: &[[f64; 3]], after: &[[f64; 3]], shift: Option<[f64; 3]>) -> i64 {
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

pub(super) fn interval(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(b? - a?)
}

/// The interval from a shot at `a` to `b`, as a sign of time: none when
/// the device held `b` until the logger's ack (`DetectorShot::held`), for
/// then it is the logger's pace, no pause or press of the surveyor's.
pub(super) fn free_interval(a: Option<f64>, b: &DetectorShot) -> Option<f64> {
    if b.held { None } else { interval(a, b.at_s) }
}

/// The interval from `a` to `b` as a measure of the stream's cadence:
/// none inside a burst (both held by the device until the logger's ack:
/// both came at the logger's pace). One end held still bounds it: a held
/// `b` was ready no later than it came (the interval is at most this), a
/// held `a` came no earlier than it was ready (at least this).
pub(super) fn cadence_interval(a: &DetectorShot, b: &DetectorShot) -> Option<f64> {
    if a.held && b.held {
        None
    } else {
        interval(a.at_s, b.at_s)
    }
}

/// The signs a gap between shots gives: a pause one, a long pause two.
pub(super) fn pause_signs(gap: Option<f64>, c: &Context) -> u32 {
    match (gap, c.pause_s(), c.long_pause_s()) {
        (Some(g), _, Some(l)) if g >= l => 2,
        (Some(g), Some(p), _) if g >= p => 1,
        _ => 0,
    }
}
