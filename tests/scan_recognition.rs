//! Leg detection on scan streams no one opened as a scan run, in process:
//! the simulator's surveyor (`distox_sim::surveyor`) plays surveys as they
//! are shot, and the detector gets each shot with its time, as the daemon
//! gives it. No leg is made of a scan; every leg shot by hand is found.

use std::collections::BTreeSet;
use std::time::Duration;

mod testdata_support;

use distox_sim::scenario::ScenarioShot;
use distox_sim::surveyor;
use hedgehog::survey::legs::{Decision, DetectorShot, LegDetector, LegRules, Naming, SplayPolicy};
use proptest::prelude::*;
use testdata_support::testdata;

/// What detection ends with: the legs (their shot indices) after every
/// revision, and every decision in order.
struct Outcome {
    legs: BTreeSet<Vec<i64>>,
    decisions: Vec<Decision>,
}

/// `scale`: how many times faster than shot the times arrive; infinite for
/// a stream whose times say nothing (every shot at once).
fn detect(shots: &[ScenarioShot], at: &[Duration], scale: f64, rules: LegRules) -> Outcome {
    let mut d = LegDetector::new(
        rules,
        "0",
        Naming {
            prefix: String::new(),
            next: 1,
        },
    );
    let mut legs = BTreeSet::new();
    let mut decisions = Vec::new();
    for (i, (s, t)) in shots.iter().zip(at).enumerate() {
        for dec in d.push(DetectorShot {
            id: i as i64,
            distance_m: s.distance_m,
            azimuth_deg: s.azimuth_deg,
            inclination_deg: s.inclination_deg,
            scan: false,
            at_s: Some(if scale.is_finite() {
                t.as_secs_f64() / scale
            } else {
                0.0
            }),
            held: false,
        }) {
            match &dec {
                Decision::Leg { shots, .. } => {
                    legs.insert(shots.clone());
                }
                Decision::Unleg { shots, .. } => {
                    assert!(legs.remove(shots), "undid a leg never made: {shots:?}");
                }
                Decision::Splay { .. } => {}
            }
            decisions.push(dec);
        }
    }
    Outcome { legs, decisions }
}

/// Runs of agreeing consecutive shots, as a detector blind to scans sees
/// them: how hard a stream is.
fn agreeing_triples(shots: &[ScenarioShot]) -> usize {
    let r = LegRules::default();
    shots
        .windows(3)
        .filter(|w| {
            w.iter().all(|a| {
                w.iter().all(|b| {
                    (a.distance_m - b.distance_m).abs() <= r.distance_m
                        && hedgehog::survey::legs::azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg)
                            <= r.angle_deg
                        && (a.inclination_deg - b.inclination_deg).abs() <= r.angle_deg
                })
            })
        })
        .count()
}

/// The legs of a played stream as the surveyor shot them: each run of
/// consecutive leg shots of one pair.
fn true_legs(shots: &[ScenarioShot]) -> BTreeSet<Vec<i64>> {
    let mut out = BTreeSet::new();
    let mut i = 0;
    while i < shots.len() {
        if shots[i].is_leg() {
            let mut j = i;
            while j < shots.len() && shots[j].to == shots[i].to && shots[j].from == shots[i].from {
                j += 1;
            }
            out.insert((i as i64..j as i64).collect());
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

#[test]
fn ferenc_splays_alone_make_no_leg_at_any_speed() {
    let main = testdata("pmls-ferenc/main.csv");
    let table = distox_sim::survey::read_scenario(&main).unwrap();
    let shots = surveyor::splays_alone(&table, "0");
    assert_eq!(shots.len(), 9381);
    let at = surveyor::timing(&shots, 1);
    // The stream is hard: a detector blind to scans finds legs in it.
    assert!(
        agreeing_triples(&shots) >= 50,
        "{}",
        agreeing_triples(&shots)
    );
    let slow = detect(&shots, &at, 1.0, LegRules::default());
    let fast = detect(&shots, &at, 500.0, LegRules::default());
    assert!(slow.legs.is_empty(), "legs made of a scan: {:?}", slow.legs);
    assert_eq!(
        slow.decisions, fast.decisions,
        "the same decisions at speed 1 and 500"
    );
    // With no time to go by (a replay faster than the link carries), the
    // directions and the walls alone decide the same.
    let untimed = detect(&shots, &at, f64::INFINITY, LegRules::default());
    assert!(untimed.legs.is_empty(), "untimed: legs {:?}", untimed.legs);
    // Every shot placed once, at the one station, and nothing to undo.
    let placed: Vec<i64> = slow
        .decisions
        .iter()
        .filter_map(|d| match d {
            Decision::Splay { shot, station } => {
                assert_eq!(station, "0");
                Some(*shot)
            }
            _ => None,
        })
        .collect();
    assert_eq!(placed, (0..9381).collect::<Vec<_>>());
}

#[test]
fn ferenc_walked_finds_each_of_its_54_legs_and_no_other() {
    let main = testdata("pmls-ferenc/main.csv");
    let table = distox_sim::survey::read_scenario(&main).unwrap();
    let (shots, walked) = surveyor::walk_order(&table, "0", surveyor::Presses(3), 1);
    assert_eq!(walked.len(), 54);
    assert_eq!(walked.iter().filter(|l| l.closes_loop).count(), 2);
    assert_eq!(shots.len(), 9381 + 54 * 3);
    let at = surveyor::timing(&shots, 1);
    let rules = LegRules {
        splays: SplayPolicy::AtTo,
        ..Default::default()
    };
    let out = detect(&shots, &at, 1.0, rules.clone());
    let want = true_legs(&shots);
    assert_eq!(want.len(), 54);
    let missed: Vec<_> = want.difference(&out.legs).collect();
    let false_legs: Vec<_> = out.legs.difference(&want).collect();
    assert!(
        missed.is_empty() && false_legs.is_empty(),
        "missed {missed:?}, false {false_legs:?}"
    );
    // As fast as the link still carries the surveyor's timing (a scan
    // shot every 25-50 ms), the same legs.
    assert_eq!(detect(&shots, &at, 40.0, rules.clone()).legs, out.legs);
    // With no time to go by (a replay faster than the link carries, as at
    // --speed 500), still no leg is made of a scan. (LEFT: the jumps and
    // where the shots after a leg were taken from find only 16 of the 54
    // legs then.)
    let untimed = detect(&shots, &at, f64::INFINITY, rules);
    let false_legs: Vec<_> = untimed.legs.difference(&want).collect();
    assert!(false_legs.is_empty(), "untimed: false legs {false_legs:?}");
    assert!(!untimed.legs.is_empty());
}

#[test]
fn synthetic_caves_as_scan_sessions_give_their_legs_exactly() {
    for quality in [
        distox_sim::synthetic::Quality::Good,
        distox_sim::synthetic::Quality::Bad,
    ] {
        let cave = distox_sim::synthetic::CaveSpec {
            quality,
            ..Default::default()
        }
        .generate()
        .unwrap();
        let shots = surveyor::scan_sessions(&cave.shots);
        let at = surveyor::timing(&shots, 3);
        let out = detect(&shots, &at, 1.0, LegRules::default());
        assert_eq!(out.legs, true_legs(&shots), "{quality:?}");
    }
}

/// A survey shot by hand and exported (TopoDroid, PocketTopo: a leg is one
/// row, the surveyor pressed three times) replayed with the surveyor's
/// timing: its legs exactly, and no other. Hand splays often step around a
/// passage like a sweep; they come at the pace of the legs' presses, where
/// a scan fires much faster. A leg shot twice at once (plomplom's Plm10 →
/// Plm12: three splays that agree, then the leg) is one leg.
#[test]
fn manual_surveys_replayed_give_their_legs_exactly() {
    let mut played = 0;
    let mut failed = Vec::new();
    for rel in [
        "topodroid-csv/Laci-zsomboly.csv",
        "topodroid-csv/Laci_Fogadalom.csv",
        "topodroid-csv/plomplom.csv",
        "pockettopo/Demo.txt",
    ] {
        let p = testdata(rel);
        let table = distox_sim::survey::read_scenario(&p).unwrap();
        for seed in 1..=6 {
            let shots = surveyor::legs_as_presses(&table, surveyor::Presses(3), seed);
            let at = surveyor::timing(&shots, seed);
            let want = true_legs(&shots);
            assert_eq!(want.len(), table.iter().filter(|s| s.is_leg()).count());
            assert!(!want.is_empty(), "{rel} has legs");
            for scale in [1.0, 40.0] {
                let out = detect(&shots, &at, scale, LegRules::default());
                let missed: Vec<_> = want.difference(&out.legs).collect();
                let false_legs: Vec<_> = out.legs.difference(&want).collect();
                if !(missed.is_empty() && false_legs.is_empty()) {
                    failed.push(format!(
                        "{rel} (seed {seed}, {scale}× speed): {} legs, missed {missed:?}, false {false_legs:?}",
                        want.len()
                    ));
                }
            }
        }
        played += 1;
    }
    assert!(
        failed.is_empty(),
        "legs not given exactly:\n{}",
        failed.join("\n")
    );
    assert_eq!(played, 4, "every survey file was played");
}

/// A random scan stream: sweeps (a random walk over the walls, at scan
/// cadence with jitter), rests (the device held on one spot for 3 to 6
/// shots, at cadence), and leg triples between them, shot with the pauses
/// of a button press.
#[derive(Debug, Clone)]
struct Stream {
    shots: Vec<(f64, f64, f64)>,
    at: Vec<f64>,
    legs: BTreeSet<Vec<i64>>,
}

fn stream(seed: u64, parts: usize) -> Stream {
    let mut rng = distox_sim::duplex::Rng::new(seed);
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.unit();
    let mut s = Stream {
        shots: Vec::new(),
        at: Vec::new(),
        legs: BTreeSet::new(),
    };
    let mut t = 0.0;
    let (mut az, mut inc, mut dist) = (u(0.0, 360.0), u(-60.0, 60.0), u(1.0, 8.0));
    let cadence = u(1.0, 2.0);
    let mut heading = u(0.0, 360.0f64).to_radians();
    for part in 0..parts {
        // A sweep of 12 to 40 shots, with rests.
        let n = 12 + (u(0.0, 28.0) as usize);
        for k in 0..n {
            let rest = k > 8 && u(0.0, 1.0) < 0.08;
            let reps = if rest { 3 + u(0.0, 3.0) as usize } else { 1 };
            if !rest {
                heading += u(-0.5, 0.5);
                let step = u(2.0, 12.0);
                az =
                    (az + step * heading.sin() / inc.to_radians().cos().max(0.2)).rem_euclid(360.0);
                inc = (inc + step * heading.cos()).clamp(-80.0, 80.0);
                if inc.abs() >= 80.0 {
                    heading += std::f64::consts::PI;
                }
                dist = (dist + u(-0.4, 0.4)).clamp(0.5, 20.0);
            }
            for _ in 0..reps {
                t += cadence * u(0.8, 1.2);
                s.at.push(t);
                s.shots.push((
                    dist + u(-0.01, 0.01),
                    (az + u(-0.4, 0.4)).rem_euclid(360.0),
                    inc + u(-0.4, 0.4),
                ));
            }
        }
        if part + 1 < parts {
            // A leg: aim, press three times, walk on.
            let (ld, la, li) = (u(1.0, 15.0), u(0.0, 360.0), u(-40.0, 40.0));
            t += u(6.0, 12.0);
            let first = s.shots.len() as i64;
            for p in 0..3 {
                if p > 0 {
                    t += u(3.0, 6.0);
                }
                s.at.push(t);
                s.shots.push((
                    ld + u(-0.005, 0.005),
                    (la + u(-0.3, 0.3)).rem_euclid(360.0),
                    li + u(-0.3, 0.3),
                ));
            }
            s.legs.insert(vec![first, first + 1, first + 2]);
            t += u(30.0, 90.0);
            az = u(0.0, 360.0);
            inc = u(-60.0, 60.0);
        }
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn no_leg_inside_a_scan_and_every_pressed_leg_found(seed in any::<u64>(), parts in 1usize..5, speed in prop_oneof![Just(1.0), Just(10.0), Just(40.0)]) {
        let s = stream(seed, parts);
        let shots: Vec<ScenarioShot> = s.shots.iter().map(|&(d, a, i)| ScenarioShot::splay("0", d, a, i)).collect();
        let at: Vec<Duration> = s.at.iter().map(|&t| Duration::from_secs_f64(t)).collect();
        let out = detect(&shots, &at, speed, LegRules::default());
        prop_assert_eq!(&out.legs, &s.legs);
    }
}

/// The times a logger sees a stream taken at `at` and played `speed` times
/// faster: each shot up to `jitter_s` late, and one in a hundred held up
/// 20 to 80 ms more (a loaded machine; the shots behind it then come in a
/// burst, 1 ms apart).
fn as_logged(at: &[Duration], speed: f64, jitter_s: f64, seed: u64) -> Vec<Duration> {
    let mut rng = distox_sim::duplex::Rng::new(seed ^ 0x0109_9ed5);
    let mut last = 0.0f64;
    at.iter()
        .map(|t| {
            let mut x = t.as_secs_f64() / speed + jitter_s * rng.unit();
            if jitter_s > 0.0 && rng.unit() < 0.01 {
                x += 0.02 + 0.06 * rng.unit();
            }
            x = x.max(last + 0.001);
            last = x;
            Duration::from_secs_f64(x)
        })
        .collect()
}

/// Where each shot ends after every decision and revision.
fn placed(out: &Outcome, n: usize) -> Vec<Option<String>> {
    let mut at = vec![None; n];
    for d in &out.decisions {
        match d {
            Decision::Splay { shot, station } => at[*shot as usize] = Some(station.clone()),
            Decision::Leg { shots, from, .. } => {
                for s in shots {
                    at[*s as usize] = Some(from.clone());
                }
            }
            Decision::Unleg { shots, station, .. } => {
                for s in shots {
                    at[*s as usize] = Some(station.clone());
                }
            }
        }
    }
    at
}

/// Synthetic caves of 12 scan stations of 500 to 2,000 splays, scanned and
/// walked as a team does (`SyntheticCave::scan_walk`: sweeps that rest on
/// spots of the wall, one rest at shots 4 to 6 of the stream, rests at the
/// start of a station's scan right after the walk, each leg three
/// presses), their times as the logger sees them at 1×, and at 20× and
/// 50× with the jitter and stalls of a loaded machine: every leg found, no
/// other, every shot on the station it was cast from. With no time to go
/// by, still no false leg.
#[test]
fn big_scan_stations_walked_give_their_legs_exactly() {
    let mut failed = Vec::new();
    let mut rests = 0;
    for seed in 1..=24u64 {
        let cave = distox_sim::synthetic::CaveSpec {
            seed,
            stations: 12,
            side_stations: 0,
            splays_per_station: 0,
            noise: distox_sim::synthetic::Noise::NONE,
            ..Default::default()
        }
        .generate()
        .unwrap();
        let walk = cave.scan_walk(&distox_sim::synthetic::ScanWalk {
            seed,
            ..Default::default()
        });
        assert_eq!(walk.rests[0].0, 3, "a rest at shots 4 to 6");
        rests += walk.rests.len();
        let shots = walk.shots;
        let at = surveyor::timing(&shots, seed);
        let want = true_legs(&shots);
        assert_eq!(want.len(), 11);
        let truth: Vec<Option<String>> = shots
            .iter()
            .map(|s| Some(s.from.trim_start_matches('A').to_string()))
            .collect();
        let rules = LegRules {
            splays: SplayPolicy::AtTo,
            ..Default::default()
        };
        for (speed, jitter) in [(1.0, 0.0), (20.0, 0.004), (50.0, 0.004), (50.0, 0.01)] {
            let out = detect(
                &shots,
                &as_logged(&at, speed, jitter, seed),
                1.0,
                rules.clone(),
            );
            let missed: Vec<_> = want.difference(&out.legs).collect();
            let false_legs: Vec<_> = out.legs.difference(&want).collect();
            let misplaced = placed(&out, shots.len())
                .iter()
                .zip(&truth)
                .filter(|(a, b)| a != b)
                .count();
            if !(missed.is_empty() && false_legs.is_empty() && misplaced == 0) {
                failed.push(format!(
                    "seed {seed} at {speed}x (jitter {jitter} s): missed {missed:?}, false {false_legs:?}, {misplaced} shots misplaced"
                ));
            }
        }
        let untimed = detect(&shots, &at, f64::INFINITY, rules);
        let false_legs: Vec<_> = untimed.legs.difference(&want).collect();
        if !false_legs.is_empty() {
            failed.push(format!("seed {seed} untimed: false {false_legs:?}"));
        }
    }
    // The streams are hard: thousands of runs that agree like a leg.
    assert!(rests > 24 * 100, "{rests} rests");
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
