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

/// Whether `b` reverses `a` (a backsight of the same leg).
pub fn is_backsight(rules: &LegRules, a: &LegReading, b: &LegReading) -> bool {
    (a.distance_m - b.distance_m).abs() <= rules.distance_m * (a.distance_m + b.distance_m)
        && (a.inclination_deg + b.inclination_deg).abs() <= rules.backsight_angle_deg
        && (azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg) - 180.0).abs()
            <= rules.backsight_angle_deg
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
        }
    }

    /// Where splays go now.
    pub fn current_station(&self) -> &str {
        &self.standing
    }

    /// The surveyor says where they stand (and where the next leg starts).
    pub fn set_current_station(&mut self, station: &str) {
        self.standing = station.to_string();
        self.next_from = station.to_string();
        self.window.clear();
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

    /// A new shot.
    pub fn push(&mut self, r: Reading) -> Vec<Decision> {
        let mut out = vec![Decision::Splay {
            shot: r.id,
            station: self.standing.clone(),
        }];
        if r.scan {
            self.window.clear();
            return out;
        }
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
        let reading = average(&run);
        let shots: Vec<i64> = run.iter().map(|s| s.id).collect();
        if let Some((from, to, prev)) = &self.last_leg
            && is_backsight(&self.rules, prev, &reading)
        {
            // Shot back along the last leg, from its far end: the surveyor
            // stands there now, and the next leg starts there.
            let (from, to) = (to.clone(), from.clone());
            self.standing = from.clone();
            self.next_from = from.clone();
            out.push(Decision::Leg {
                shots,
                from,
                to,
                backsight: true,
                reading,
                current: self.standing.clone(),
            });
            return out;
        }
        let from = self.next_from.clone();
        let to = self.naming.fresh();
        match self.rules.splays {
            SplayPolicy::AtFrom => self.standing = from.clone(),
            SplayPolicy::AtTo => self.standing = to.clone(),
        }
        self.next_from = to.clone();
        self.last_leg = Some((from.clone(), to.clone(), reading));
        out.push(Decision::Leg {
            shots,
            from,
            to,
            backsight: false,
            reading,
            current: self.standing.clone(),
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
}
