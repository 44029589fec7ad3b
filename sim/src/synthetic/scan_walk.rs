//! A synthetic cave surveyed as a scan team surveys it, walked: the first
//! station scanned, then each leg as three presses and the scan of the
//! station it reaches. A scan is a sweep, as the scan mode fires while the
//! caver moves the device over the walls: consecutive directions a few
//! degrees apart (slower and faster stretches), now and then a jump to
//! another part of the wall, and *rests*, where the device is held on one
//! spot for 3 to 6 shots, which agree like a leg's triple shot. The slow
//! stretches make more such runs of their own.
//!
//! Readings carry the device's repeatability only (a few millimetres and
//! tenths of a degree, no calibration error), so the truth is exact: every
//! shot's station is the one it was cast from, and the legs are the true
//! vectors between stations. Timing is the surveyor's
//! ([`crate::surveyor::timing`]); this plans readings only.

use glam::DVec3;

use super::rng::Rng;
use super::shot_plan::{jitter, random_direction, reading};
use super::{MAX_RANGE_M, SyntheticCave};
use crate::scenario::ScenarioShot;

/// How each station is scanned.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanWalk {
    /// Seed of the sweeps and the presses.
    pub seed: u64,
    /// Splays per station, in walking order (the list starts over when
    /// the cave has more stations).
    pub splays: Vec<usize>,
    /// Mean shots between rests.
    pub rest_every: f64,
    /// The first station's scan also rests at this shot of the stream
    /// (0-based: 3 rests on shots 4 to 6), before the stream has a past.
    pub early_rest: Option<usize>,
}

impl Default for ScanWalk {
    /// Scans of 2,000, 500, 1,200 and 800 splays (and on), a rest every 80
    /// shots on average, and one at shots 4 to 6.
    fn default() -> Self {
        ScanWalk {
            seed: 1,
            splays: vec![2000, 500, 1200, 800],
            rest_every: 80.0,
            early_rest: Some(3),
        }
    }
}

/// The shots of a walked scan survey and what they are.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkedScans {
    /// Every shot in the order taken (legs with `to` set).
    pub shots: Vec<ScenarioShot>,
    /// The rests: the index of each one's first shot and its length.
    pub rests: Vec<(usize, usize)>,
}

/// Repeatability of a reading held on one spot.
const HOLD_DEG: f64 = 0.15;
const HOLD_M: f64 = 0.002;
/// A leg's presses: within this of the true reading.
const PRESS_DEG: f64 = 0.3;
const PRESS_M: f64 = 0.005;
/// Sweep steps: the median speed, and how far it wanders (in log).
const STEP_MEDIAN_DEG: f64 = 4.0;
const STEP_SPREAD: f64 = 0.7;
/// A jump to another part of the wall, per shot.
const JUMP_RATE: f64 = 1.0 / 150.0;

impl SyntheticCave {
    /// The cave's stations scanned and its legs walked (see the module
    /// docs). Legs are shot in the order of [`SyntheticCave::legs`], each
    /// from its first station, and each station is scanned when a leg
    /// first reaches it; so a cave with a side passage returns to an
    /// earlier station without saying so (a caver would say *Stand at*).
    /// Splays after a leg A→B are B's (`SplayPolicy::AtTo`).
    pub fn scan_walk(&self, plan: &ScanWalk) -> WalkedScans {
        let mut rng = Rng::new(plan.seed, 7_000);
        let mut out = WalkedScans {
            shots: Vec::new(),
            rests: Vec::new(),
        };
        let Some(first) = self.stations.first() else {
            return out;
        };
        let size = |k: usize| {
            plan.splays
                .get(k % plan.splays.len().max(1))
                .copied()
                .unwrap_or(0)
        };
        let n = size(0);
        self.sweep(&mut rng, first, n, plan, plan.early_rest, &mut out);
        let mut scanned = vec![first.name.clone()];
        for (from, to) in &self.legs {
            let (Some(a), Some(b)) = (self.station(from), self.station(to)) else {
                continue;
            };
            let v = DVec3::from(b.position) - DVec3::from(a.position);
            let dist = v.length();
            let Some(dir) = v.try_normalize() else {
                continue;
            };
            for _ in 0..3 {
                let (az, inc) = reading(
                    dir,
                    rng.range(-PRESS_DEG, PRESS_DEG),
                    rng.range(-PRESS_DEG, PRESS_DEG),
                );
                out.shots.push(ScenarioShot {
                    to: Some(to.clone()),
                    ..ScenarioShot::splay(from, dist + rng.range(-PRESS_M, PRESS_M), az, inc)
                });
            }
            if !scanned.contains(to) {
                let n = size(scanned.len());
                scanned.push(to.clone());
                self.sweep(&mut rng, b, n, plan, None, &mut out);
            }
        }
        out
    }

    /// `n` splays of `station` along a sweep, with rests.
    fn sweep(
        &self,
        rng: &mut Rng,
        station: &super::TrueStation,
        n: usize,
        plan: &ScanWalk,
        early_rest: Option<usize>,
        out: &mut WalkedScans,
    ) {
        let origin = DVec3::from(station.position);
        let hit = |dir: DVec3| {
            self.ray_hit(origin.to_array(), dir.to_array())
                .filter(|d| *d < MAX_RANGE_M - 0.5)
        };
        let mut dir = random_direction(rng, -0.9, 0.9);
        let mut heading = dir.any_orthonormal_vector();
        let mut log_step = STEP_MEDIAN_DEG.ln();
        let mut held = 0usize;
        let mut k = 0usize;
        while k < n {
            let at = out.shots.len();
            // A rest: the device held on one spot, from the next step on.
            let forced = early_rest == Some(at);
            let mut first_of_rest = false;
            if held == 0 && (forced || rng.f64() * plan.rest_every.max(1.0) < 1.0) {
                let len = (3 + (rng.f64() * 4.0) as usize).min(n - k);
                if len >= 3 {
                    out.rests.push((at, len));
                    held = len;
                    first_of_rest = true;
                }
            }
            // Held on the spot: the same direction as the shot before.
            let holding = held > 0 && !first_of_rest;
            held = held.saturating_sub(1);
            if !holding {
                if rng.f64() < JUMP_RATE && !first_of_rest {
                    // Off to another part of the wall.
                    let angle = rng.range(40.0f64, 120.0).to_radians();
                    let side = jitter(rng, heading, std::f64::consts::PI);
                    let axis = dir.cross(side).try_normalize().unwrap_or(heading);
                    dir = glam::DQuat::from_axis_angle(axis, angle) * dir;
                } else {
                    // Sweep on: the speed wanders slowly, the heading turns.
                    log_step = 0.85 * log_step
                        + 0.15 * STEP_MEDIAN_DEG.ln()
                        + STEP_SPREAD * 0.5 * rng.gauss();
                    let step = log_step.exp().clamp(0.6, 25.0).to_radians();
                    let turn = rng.range(-0.35, 0.35);
                    heading = glam::DQuat::from_axis_angle(dir, turn) * heading;
                    let axis = dir.cross(heading).try_normalize().unwrap_or(heading);
                    dir = glam::DQuat::from_axis_angle(axis, step) * dir;
                    // Keep off the poles, as a caver's wrist does.
                    if dir.z.abs() > 0.97 {
                        heading = -heading;
                    }
                }
                dir = dir.normalize();
                heading = (heading - dir * heading.dot(dir))
                    .try_normalize()
                    .unwrap_or_else(|| dir.any_orthonormal_vector());
            }
            let Some(d) = hit(dir) else {
                // No wall in range there: the sweep starts elsewhere (a
                // rest about to start there starts there instead).
                if first_of_rest {
                    out.rests.pop();
                    held = 0;
                }
                dir = random_direction(rng, -0.9, 0.9);
                continue;
            };
            let (az, inc) = reading(dir, HOLD_DEG * rng.gauss(), HOLD_DEG * rng.gauss());
            let dist = (d + HOLD_M * rng.gauss()).clamp(0.01, MAX_RANGE_M - 0.01);
            let mut shot = ScenarioShot::splay(&station.name, dist, az, inc);
            shot.roll_deg = rng.range(0.0, 360.0);
            out.shots.push(shot);
            k += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::CaveSpec;
    use super::*;

    fn agree(w: &[ScenarioShot]) -> bool {
        w.iter().all(|a| {
            w.iter().all(|b| {
                let daz = (a.azimuth_deg - b.azimuth_deg).rem_euclid(360.0);
                (a.distance_m - b.distance_m).abs() <= 0.05
                    && daz.min(360.0 - daz) <= 1.7
                    && (a.inclination_deg - b.inclination_deg).abs() <= 1.7
            })
        })
    }

    #[test]
    fn a_walked_scan_survey_sweeps_rests_and_presses_its_legs() {
        let cave = CaveSpec {
            seed: 4,
            stations: 4,
            side_stations: 0,
            splays_per_station: 0,
            ..Default::default()
        }
        .generate()
        .unwrap();
        let plan = ScanWalk::default();
        let walk = cave.scan_walk(&plan);
        let again = cave.scan_walk(&plan);
        assert_eq!(walk, again, "deterministic for a plan");
        // Four scans of 2,000, 500, 1,200 and 800 splays, three legs of
        // three presses.
        let legs: Vec<&ScenarioShot> = walk.shots.iter().filter(|s| s.is_leg()).collect();
        assert_eq!(legs.len(), 9);
        let mut per_station = std::collections::BTreeMap::new();
        for s in walk.shots.iter().filter(|s| !s.is_leg()) {
            *per_station.entry(s.from.clone()).or_insert(0usize) += 1;
        }
        assert_eq!(per_station.len(), 4);
        let sizes: Vec<usize> = (0..4).map(|i| per_station[&format!("A{i}")]).collect();
        assert_eq!(sizes, [2000, 500, 1200, 800]);
        // In walking order: A0's scan, the leg to A1, A1's scan, ...
        let order: Vec<String> = walk
            .shots
            .windows(2)
            .filter(|w| w[0].from != w[1].from || w[0].is_leg() != w[1].is_leg())
            .map(|w| w[1].from.clone() + if w[1].is_leg() { ">" } else { "" })
            .collect();
        assert_eq!(order, ["A0>", "A1", "A1>", "A2", "A2>", "A3"]);
        // Each press is within 5 mm and 0.3° of the true leg.
        for s in &legs {
            let a = cave.station(&s.from).unwrap().position;
            let b = cave.station(s.to.as_ref().unwrap()).unwrap().position;
            let len = (0..3).map(|k| (b[k] - a[k]).powi(2)).sum::<f64>().sqrt();
            assert!((s.distance_m - len).abs() <= 0.005 + 1e-9);
        }
        // Every splay ends on the wall of the cave, cast from its station.
        for s in walk.shots.iter().filter(|s| !s.is_leg()) {
            let end = cave.shot_endpoint(s).unwrap();
            assert!(cave.wall_distance(end).abs() < 0.1, "{s:?}");
        }
        // The rests agree like a triple shot, the first at shots 4 to 6.
        assert_eq!(walk.rests[0].0, 3);
        assert!(walk.rests.len() >= 30, "{} rests", walk.rests.len());
        for &(at, len) in &walk.rests {
            assert!((3..=6).contains(&len));
            assert!(agree(&walk.shots[at..at + 3]), "rest at {at}");
        }
        // A sweep: most steps are a few degrees.
        let dir = |s: &ScenarioShot| {
            DVec3::from(super::super::shot_direction(
                s.azimuth_deg,
                s.inclination_deg,
            ))
        };
        let mut steps: Vec<f64> = walk
            .shots
            .windows(2)
            .filter(|w| !w[0].is_leg() && !w[1].is_leg())
            .map(|w| dir(&w[0]).angle_between(dir(&w[1])).to_degrees())
            .collect();
        steps.sort_by(f64::total_cmp);
        let median = steps[steps.len() / 2];
        assert!((2.0..8.0).contains(&median), "median step {median}");
    }
}
