//! The surveyor's hands: when each shot of a scenario is taken, and in what
//! order a survey table is played.
//!
//! This is the caver's practice, not the logger's rules (see
//! `firmware-notes/scan-capture.md`, and Gáti, Rehány, Holl, Fekete and
//! Sűrű, "The Poor Man's Laser Scanner: A Simple Method of 3D Cave
//! Surveying"):
//!
//! - **Scan splays** come at scan cadence: the modified firmware's scan mode
//!   samples as fast as the rangefinder allows, one shot every 1–2 s, longer
//!   on far (and so darker) walls, with jitter. The caver sweeps the device
//!   slowly over the walls, so consecutive directions are close: a table's
//!   splays are kept in its order where that order is the order they were
//!   taken (TopoDroid and PMLS tables list shots by id, which is the order
//!   the device sent them), and put along a sweep (a nearest-neighbour path
//!   over their directions) where it is not (a synthetic cave's splays).
//! - **Legs** are the button pressed two to four times with human pauses
//!   (press, wait for the beep, check the target, press again: 3–6 s), after
//!   a pause to aim at the next station (6–12 s).
//! - **Walking** to the next station after its leg takes 30–90 s.
//! - A few **hand splays** (fewer than [`SCAN_MIN_SPLAYS`] at a station) are
//!   shot one press each, 4–8 s apart.
//!
//! [`before_trip`] is the check a careful caver makes at the entrance before
//! surveying (Perne, "DistoX calibration tools and the need for
//! calibration checking", Acta Carsologica: a shot measured several times
//! at different rolls, and the back shot of one shot).
//!
//! [`walk_order`] replays a survey table that is not chronological (PMLS's
//! ferenc: the centreline first, then each station's splays) in the order a
//! team walks it: from the first station, each leg, then the splays of the
//! station it reaches, depth first, each leg shot once from the station the
//! team stands at. The timing is seeded and does not depend on the speed a
//! run is played at: [`Pacing::At`](crate::run::Pacing::At) divides it.

use std::collections::{BTreeSet, HashMap};
use std::time::Duration;

use crate::duplex::Rng;
use crate::scenario::ScenarioShot;

/// A station with at least this many splays is scanned; fewer are shot by
/// hand.
pub const SCAN_MIN_SPLAYS: usize = 20;

/// How a leg is shot: presses per leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Presses(pub usize);

impl Default for Presses {
    fn default() -> Self {
        Presses(3)
    }
}

fn uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.unit()
}

/// The time the scan mode takes for a shot at this distance: 1.1 s on a
/// near wall, up to 2 s on a far one, ±0.15 s jitter, within 1–2 s.
fn scan_interval(rng: &mut Rng, distance_m: f64) -> f64 {
    let base = 1.1 + 0.8 * (distance_m / 15.0).clamp(0.0, 1.0);
    (base + uniform(rng, -0.15, 0.15)).clamp(1.0, 2.0)
}

/// How a shot is taken, which sets the time before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pace {
    /// Fired by the scan mode, one every 1–2 s.
    Scan,
    /// A splay aimed and pressed by hand.
    Hand,
    /// One of a leg's repeated presses.
    Press,
}

/// When each shot is taken, from the start: the surveyor's timing for
/// shots in the order given (legs as consecutive shots with `to` set).
pub fn timing(shots: &[ScenarioShot], seed: u64) -> Vec<Duration> {
    let mut rng = Rng::new(seed ^ 0x5c0f_fee5);
    // Consecutive splays of one station: a scan when there are many.
    let mut kinds = vec![Pace::Hand; shots.len()];
    let mut i = 0;
    while i < shots.len() {
        if shots[i].is_leg() {
            kinds[i] = Pace::Press;
            i += 1;
            continue;
        }
        let mut j = i;
        while j < shots.len() && !shots[j].is_leg() && shots[j].from == shots[i].from {
            j += 1;
        }
        let k = if j - i >= SCAN_MIN_SPLAYS {
            Pace::Scan
        } else {
            Pace::Hand
        };
        kinds[i..j].iter_mut().for_each(|x| *x = k);
        i = j;
    }
    let mut t = 0.0f64;
    let mut out = Vec::with_capacity(shots.len());
    for (k, s) in shots.iter().enumerate() {
        if k > 0 {
            let prev = &shots[k - 1];
            let same_leg = prev.is_leg() && s.is_leg() && prev.from == s.from && prev.to == s.to;
            let moved = if prev.is_leg() && !s.is_leg() {
                // After a leg the team walks to where the next shots are
                // taken, unless it shoots more from where it stands.
                s.from != prev.from
            } else {
                !s.is_leg() && s.from != prev.from
            };
            t += if same_leg {
                uniform(&mut rng, 3.0, 6.0)
            } else if s.is_leg() && s.from != prev.from {
                // Walked from the last station's splays to shoot on.
                uniform(&mut rng, 30.0, 90.0)
            } else if s.is_leg() {
                uniform(&mut rng, 6.0, 12.0)
            } else if moved {
                uniform(&mut rng, 30.0, 90.0)
            } else if kinds[k] == Pace::Scan && kinds[k - 1] == Pace::Scan {
                scan_interval(&mut rng, s.distance_m)
            } else {
                uniform(&mut rng, 4.0, 8.0)
            };
        }
        out.push(Duration::from_secs_f64(t));
    }
    out
}

fn direction(s: &ScenarioShot) -> [f64; 3] {
    let (a, i) = (s.azimuth_deg.to_radians(), s.inclination_deg.to_radians());
    [i.cos() * a.sin(), i.cos() * a.cos(), i.sin()]
}

/// Puts splays along a sweep: a nearest-neighbour path over their
/// directions, from the first.
pub fn sweep_order(splays: Vec<ScenarioShot>) -> Vec<ScenarioShot> {
    if splays.len() < 3 {
        return splays;
    }
    let dirs: Vec<[f64; 3]> = splays.iter().map(direction).collect();
    let mut left: Vec<usize> = (1..splays.len()).collect();
    let mut path = vec![0usize];
    let mut at = 0usize;
    while !left.is_empty() {
        let here = dirs[at];
        let (k, _) = left
            .iter()
            .enumerate()
            .map(|(k, &j)| {
                let d = dirs[j];
                (k, here[0] * d[0] + here[1] * d[1] + here[2] * d[2])
            })
            .fold((0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
        at = left.swap_remove(k);
        path.push(at);
    }
    let mut slots: Vec<Option<ScenarioShot>> = splays.into_iter().map(Some).collect();
    path.into_iter().filter_map(|i| slots[i].take()).collect()
}

/// A synthetic cave's shots as scan sessions: each station's splays (when
/// there are at least [`SCAN_MIN_SPLAYS`]) along a sweep, its legs as they
/// are. The order of legs and stations is kept.
pub fn scan_sessions(shots: &[ScenarioShot]) -> Vec<ScenarioShot> {
    let mut out = Vec::with_capacity(shots.len());
    let mut i = 0;
    while i < shots.len() {
        if shots[i].is_leg() {
            out.push(shots[i].clone());
            i += 1;
            continue;
        }
        let mut j = i;
        while j < shots.len() && !shots[j].is_leg() && shots[j].from == shots[i].from {
            j += 1;
        }
        let group = shots[i..j].to_vec();
        if group.len() >= SCAN_MIN_SPLAYS {
            out.extend(sweep_order(group));
        } else {
            out.extend(group);
        }
        i = j;
    }
    out
}

/// The splays alone, in table order, as one scan station named `station`
/// (legs dropped): what a scan of many walls from one place would send.
pub fn splays_alone(shots: &[ScenarioShot], station: &str) -> Vec<ScenarioShot> {
    shots
        .iter()
        .filter(|s| !s.is_leg())
        .map(|s| ScenarioShot {
            from: station.to_string(),
            ..s.clone()
        })
        .collect()
}

/// The check before the trip, as the caver shoots it: a mark shot four
/// times, the device rolled a quarter turn between shots, then a leg to a
/// second mark shot forward, and from there back. A calibrated device reads
/// the four alike and the back shot as the forward one reversed.
pub fn before_trip() -> Vec<ScenarioShot> {
    let mark = |roll: f64| ScenarioShot {
        roll_deg: roll,
        ..ScenarioShot::splay("check", 6.2, 40.0, 10.0)
    };
    let leg = |from: &str, to: &str, az: f64, inc: f64, roll: f64| ScenarioShot {
        to: Some(to.into()),
        roll_deg: roll,
        ..ScenarioShot::splay(from, 8.5, az, inc)
    };
    vec![
        mark(0.0),
        mark(90.0),
        mark(180.0),
        mark(270.0),
        leg("check", "mark", 125.0, -6.0, 20.0),
        leg("mark", "check", 305.0, 6.0, 200.0),
    ]
}

/// A table whose legs are one row each (TopoDroid and PocketTopo exports
/// average a leg's shots into one line) with each leg row shot as
/// `presses` presses of its reading, with the device's noise (within 5 mm
/// and 0.3°). Splays and their order stay as they are.
pub fn legs_as_presses(shots: &[ScenarioShot], presses: Presses, seed: u64) -> Vec<ScenarioShot> {
    let mut rng = Rng::new(seed ^ 0x009e_55e5);
    let mut out = Vec::with_capacity(shots.len());
    for s in shots {
        if !s.is_leg() {
            out.push(s.clone());
            continue;
        }
        for _ in 0..presses.0.clamp(2, 4) {
            out.push(ScenarioShot {
                distance_m: s.distance_m + uniform(&mut rng, -0.005, 0.005),
                azimuth_deg: (s.azimuth_deg + uniform(&mut rng, -0.3, 0.3)).rem_euclid(360.0),
                inclination_deg: (s.inclination_deg + uniform(&mut rng, -0.3, 0.3))
                    .clamp(-90.0, 90.0),
                ..s.clone()
            });
        }
    }
    out
}

/// A leg of a table, as the walk shoots it.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkedLeg {
    /// The station the team stands at.
    pub from: String,
    /// The station it reaches.
    pub to: String,
    /// Whether `to` was already visited (a loop closes).
    pub closes_loop: bool,
}

/// A survey table played in the order a team walks it, starting at
/// `start`: the start's splays, then depth first each leg not yet shot from
/// the station the team stands at, and after it the splays of the station
/// it reaches (if they were not shot yet). Each leg is shot once, forward
/// from where the team stands (a leg the table holds the other way round is
/// reversed), as `presses` shots of the table's mean reading with the
/// device's noise (within 5 mm and 0.3°). Splays keep the table's order at
/// each station. Returns the shots and the legs in the order shot.
pub fn walk_order(
    shots: &[ScenarioShot],
    start: &str,
    presses: Presses,
    seed: u64,
) -> (Vec<ScenarioShot>, Vec<WalkedLeg>) {
    let mut rng = Rng::new(seed ^ 0x0a1c_0de5);
    // Legs by station pair, in the table's order; splays by station.
    let mut pairs: Vec<(String, String, Vec<&ScenarioShot>)> = Vec::new();
    let mut splays: HashMap<&str, Vec<&ScenarioShot>> = HashMap::new();
    for s in shots {
        match &s.to {
            Some(to) if to != &s.from => {
                if let Some(p) = pairs
                    .iter_mut()
                    .find(|p| (p.0 == s.from && &p.1 == to) || (p.1 == s.from && &p.0 == to))
                {
                    p.2.push(s);
                } else {
                    pairs.push((s.from.clone(), to.clone(), vec![s]));
                }
            }
            Some(_) => {}
            None => splays.entry(s.from.as_str()).or_default().push(s),
        }
    }
    let mut out = Vec::new();
    let mut legs = Vec::new();
    let mut visited: BTreeSet<String> = BTreeSet::new();
    let mut shot = vec![false; pairs.len()];
    let mut emit_splays = |station: &str, out: &mut Vec<ScenarioShot>| {
        if let Some(v) = splays.remove(station) {
            out.extend(v.into_iter().cloned());
        }
    };
    // Depth first, with an explicit stack of stations the team stands at.
    visited.insert(start.to_string());
    emit_splays(start, &mut out);
    let mut stack = vec![start.to_string()];
    while let Some(here) = stack.last().cloned() {
        let next =
            (0..pairs.len()).find(|&k| !shot[k] && (pairs[k].0 == here || pairs[k].1 == here));
        let Some(k) = next else {
            stack.pop();
            continue;
        };
        shot[k] = true;
        let (a, b, table) = &pairs[k];
        let forward = *a == here;
        let to = if forward { b.clone() } else { a.clone() };
        // The table's mean reading, turned to point from `here`.
        let n = table.len() as f64;
        let (mut d, mut inc, mut sx, mut sy) = (0.0, 0.0, 0.0, 0.0);
        for s in table {
            let (az, i) = if s.from == here {
                (s.azimuth_deg, s.inclination_deg)
            } else {
                (s.azimuth_deg + 180.0, -s.inclination_deg)
            };
            d += s.distance_m / n;
            inc += i / n;
            sx += az.to_radians().sin();
            sy += az.to_radians().cos();
        }
        let az = sx.atan2(sy).to_degrees().rem_euclid(360.0);
        for _ in 0..presses.0.clamp(2, 4) {
            out.push(ScenarioShot {
                from: here.clone(),
                to: Some(to.clone()),
                distance_m: d + uniform(&mut rng, -0.005, 0.005),
                azimuth_deg: (az + uniform(&mut rng, -0.3, 0.3)).rem_euclid(360.0),
                inclination_deg: (inc + uniform(&mut rng, -0.3, 0.3)).clamp(-90.0, 90.0),
                roll_deg: 0.0,
                backsight: false,
            });
        }
        let closes_loop = visited.contains(&to);
        legs.push(WalkedLeg {
            from: here.clone(),
            to: to.clone(),
            closes_loop,
        });
        if !closes_loop {
            visited.insert(to.clone());
            emit_splays(&to, &mut out);
            stack.push(to);
        }
    }
    // Splays of stations no leg reaches, at the end (none in a connected
    // survey).
    let mut rest: Vec<_> = splays.into_iter().collect();
    rest.sort_by(|a, b| a.0.cmp(b.0));
    for (_, v) in rest {
        out.extend(v.into_iter().cloned());
    }
    (out, legs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(from: &str, to: &str, d: f64, az: f64, inc: f64) -> ScenarioShot {
        ScenarioShot {
            to: Some(to.into()),
            ..ScenarioShot::splay(from, d, az, inc)
        }
    }

    #[test]
    fn scans_come_at_scan_cadence_and_legs_at_button_presses() {
        let mut shots: Vec<ScenarioShot> = (0..30)
            .map(|i| ScenarioShot::splay("0", 2.0 + i as f64 * 0.3, i as f64 * 5.0, 0.0))
            .collect();
        shots.extend((0..3).map(|_| leg("0", "1", 5.0, 90.0, 0.0)));
        shots.extend((0..25).map(|i| ScenarioShot::splay("1", 3.0, i as f64 * 5.0, 10.0)));
        let t = timing(&shots, 1);
        let gaps: Vec<f64> = t.windows(2).map(|w| (w[1] - w[0]).as_secs_f64()).collect();
        assert!(
            gaps[..29].iter().all(|g| (1.0..=2.0).contains(g)),
            "{gaps:?}"
        );
        assert!((6.0..=12.0).contains(&gaps[29]), "aiming: {}", gaps[29]);
        assert!(
            gaps[30..32].iter().all(|g| (3.0..=6.0).contains(g)),
            "presses"
        );
        assert!((30.0..=90.0).contains(&gaps[32]), "walking: {}", gaps[32]);
        assert!(gaps[33..].iter().all(|g| (1.0..=2.0).contains(g)));
        // Far walls take longer.
        let near: f64 = gaps[..5].iter().sum();
        let far: f64 = gaps[24..29].iter().sum();
        assert!(far > near, "far {far} near {near}");
    }

    #[test]
    fn the_walk_shoots_each_leg_once_then_the_splays_of_the_station_it_reaches() {
        let shots = vec![
            leg("1", "0", 5.0, 270.0, -10.0),
            leg("1", "2", 4.0, 0.0, 0.0),
            leg("2", "0", 6.0, 200.0, 0.0),
            ScenarioShot::splay("0", 1.0, 0.0, 0.0),
            ScenarioShot::splay("2", 1.0, 10.0, 0.0),
            ScenarioShot::splay("1", 1.0, 20.0, 0.0),
        ];
        let (out, legs) = walk_order(&shots, "0", Presses(3), 1);
        let order: Vec<String> = out
            .iter()
            .map(|s| match &s.to {
                Some(t) => format!("{}>{t}", s.from),
                None => s.from.clone(),
            })
            .collect();
        assert_eq!(
            order,
            [
                "0", "0>1", "0>1", "0>1", "1", "1>2", "1>2", "1>2", "2", "2>0", "2>0", "2>0"
            ]
        );
        // 1→0 at 270°, -10° shot from 0 points back.
        assert!(
            (out[1].azimuth_deg - 90.0).abs() < 0.5 && (out[1].inclination_deg - 10.0).abs() < 0.5
        );
        assert_eq!(legs.iter().filter(|l| l.closes_loop).count(), 1);
    }

    #[test]
    fn a_sweep_steps_between_close_directions() {
        let splays: Vec<ScenarioShot> = (0..60)
            .map(|i| {
                ScenarioShot::splay(
                    "0",
                    2.0,
                    (i * 97 % 360) as f64,
                    ((i * 37 % 120) as f64) - 60.0,
                )
            })
            .collect();
        let swept = sweep_order(splays.clone());
        assert_eq!(swept.len(), 60);
        let step = |v: &[ScenarioShot]| -> f64 {
            v.windows(2)
                .map(|w| {
                    let (a, b) = (direction(&w[0]), direction(&w[1]));
                    (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
                        .clamp(-1.0, 1.0)
                        .acos()
                })
                .sum::<f64>()
        };
        assert!(step(&swept) < step(&splays) / 3.0);
    }
}

/// What the surveyor tells the logger at the station, as a caver does
/// with the logger's station bar (*Stand at…*, naming the next station):
/// said before shot `before_shot` of the played order is taken.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StationAction {
    /// The index of the shot it comes before.
    pub before_shot: usize,
    /// What is said.
    pub say: StationSay,
}

/// The words of a [`StationAction`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StationSay {
    /// "I stand at this station": the splays and the next leg start here.
    StandAt(String),
    /// "The leg I shoot next reaches this new station": its name.
    NextStation(String),
}

impl std::fmt::Display for StationAction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.say {
            StationSay::StandAt(s) => {
                write!(f, "stand at {s} (before shot {})", self.before_shot + 1)
            }
            StationSay::NextStation(s) => {
                write!(f, "next station {s} (before shot {})", self.before_shot + 1)
            }
        }
    }
}

/// Whose splays the shots after a leg are, in the surveyor's practice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplaysAfterLeg {
    /// Leg first, then the hedgehog of the station shot from (a synthetic
    /// cave's order).
    OfFrom,
    /// Hedgehog after the leg, at the station it reached (a walked survey).
    OfTo,
}

/// What a surveyor who uses a logger's station bar says while shooting
/// `shots` in this order. The logger takes a leg as starting where the
/// last leg led (a shot back along the last leg: where it was shot from)
/// and splays as the hedgehog the practice gives; where the shots say
/// otherwise (the start of a side passage, the first station of the day,
/// a dead end walked back from), the surveyor says *Stand at*. Each new
/// station is named before the leg to it, as in the survey book, so the
/// logger's names are the book's.
pub fn station_actions(shots: &[ScenarioShot], practice: SplaysAfterLeg) -> Vec<StationAction> {
    let mut out = Vec::new();
    let mut seen: BTreeSet<String> = BTreeSet::new();
    // Where the logger puts splays, and where it starts the next leg.
    let mut splays_at: Option<String> = None;
    let mut legs_from: Option<String> = None;
    let mut last_leg: Option<(String, String)> = None;
    let mut i = 0;
    while i < shots.len() {
        let s = &shots[i];
        let stand = |out: &mut Vec<StationAction>, at: &str| {
            out.push(StationAction {
                before_shot: i,
                say: StationSay::StandAt(at.to_string()),
            })
        };
        match &s.to {
            None => {
                if splays_at.as_deref() != Some(&s.from) {
                    stand(&mut out, &s.from);
                    splays_at = Some(s.from.clone());
                    legs_from = Some(s.from.clone());
                    last_leg = None;
                }
                seen.insert(s.from.clone());
                i += 1;
            }
            Some(to) => {
                // The presses of one leg: consecutive shots of one pair.
                let mut j = i;
                while j < shots.len() && shots[j].from == s.from && shots[j].to.as_ref() == Some(to)
                {
                    j += 1;
                }
                let back = last_leg
                    .as_ref()
                    .is_some_and(|(f, t)| *f == *to && *t == s.from);
                if !back && legs_from.as_deref() != Some(&s.from) {
                    stand(&mut out, &s.from);
                }
                seen.insert(s.from.clone());
                if !back && seen.insert(to.clone()) {
                    out.push(StationAction {
                        before_shot: i,
                        say: StationSay::NextStation(to.clone()),
                    });
                }
                if back {
                    splays_at = Some(s.from.clone());
                    legs_from = Some(s.from.clone());
                } else {
                    splays_at = Some(match practice {
                        SplaysAfterLeg::OfFrom => s.from.clone(),
                        SplaysAfterLeg::OfTo => to.clone(),
                    });
                    legs_from = Some(to.clone());
                }
                last_leg = Some((s.from.clone(), to.clone()));
                i = j;
            }
        }
    }
    out
}
