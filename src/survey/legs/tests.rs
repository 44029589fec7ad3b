//! Leg detection, shot by shot: legs, backsights, scans, revisions.
//! Shots the device held until the logger's ack are in `tests/held.rs`.

use super::*;

mod held;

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

fn r(id: i64, d: f64, az: f64, inc: f64) -> DetectorShot {
    DetectorShot {
        id,
        distance_m: d,
        azimuth_deg: az,
        inclination_deg: inc,
        scan: false,
        at_s: None,
        held: false,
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

fn timed(id: i64, d: f64, az: f64, inc: f64, at: f64) -> DetectorShot {
    DetectorShot {
        at_s: Some(at),
        ..r(id, d, az, inc)
    }
}

/// A sweep at 1.5 s a shot, 3° a step over a wall 2 to 3 m away, with a
/// rest of three shots at shot 20 (20 to 22 agree); then (if `leg`) a leg shot with button presses and a walk.
fn sweep_with_rest(leg: bool) -> Vec<DetectorShot> {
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

fn legs_after_all(d: &mut LegDetector, shots: Vec<DetectorShot>) -> Vec<Vec<i64>> {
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
    let rest: Vec<DetectorShot> = sweep_with_rest(false)[20..23]
        .iter()
        .map(|s| DetectorShot { at_s: None, ..*s })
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
        let out = d.push(DetectorShot {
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
            shoot(
                2.0 + 0.1 * k as f64,
                200.0 + 6.0 * k as f64,
                10.0,
                splay_gap_s,
            );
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
            let out = d.push(DetectorShot {
                at_s: Some(id as f64 * 1.3),
                ..r(id, 3.0 + 0.05 * k as f64, from_az + 5.0 * k as f64, 10.0)
            });
            apply(&out, legs);
        }
        for _ in 0..3 {
            id += 1;
            let out = d.push(DetectorShot {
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

/// Final legs and where every shot is, after every revision.
fn outcome(
    d: &mut LegDetector,
    shots: &[DetectorShot],
) -> (Vec<Vec<i64>>, std::collections::BTreeMap<i64, String>) {
    let mut made: Vec<Vec<i64>> = Vec::new();
    let mut at = std::collections::BTreeMap::new();
    for s in shots {
        for dec in d.push(*s) {
            match dec {
                Decision::Leg { shots, from, .. } => {
                    for s in &shots {
                        at.insert(*s, from.clone());
                    }
                    made.push(shots);
                }
                Decision::Unleg { shots, station, .. } => {
                    for s in &shots {
                        at.insert(*s, station.clone());
                    }
                    made.retain(|m| *m != shots);
                }
                Decision::Splay { shot, station } => {
                    at.insert(shot, station);
                }
            }
        }
    }
    (made, at)
}

/// A sweep from the stream's first shot at 1.5 s a shot and `step_deg` a
/// step, resting at shots 4 to 6 (ids 3 to 5 agree), then sweeping on for
/// `after` shots; the shot after the rest comes `late_s` late, and the
/// sweep leaves the rest with a step of `flick_deg`.
fn rest_at_the_start(
    step_deg: f64,
    after: usize,
    late_s: f64,
    flick_deg: f64,
) -> Vec<DetectorShot> {
    let mut v = Vec::new();
    let (mut t, mut az, mut d) = (0.0, 100.0, 3.0);
    for i in 0..6 + after as i64 {
        let resting = (4..=5).contains(&i);
        t += match i {
            0 => 0.0,
            6 => 1.5 + late_s,
            _ => 1.5,
        };
        if !resting {
            az += if i == 6 { flick_deg } else { step_deg };
            d += 0.2;
        }
        // The device's own noise on a spot: a few millimetres and tenths.
        let jitter = 0.1 * (i % 2) as f64;
        v.push(timed(i, d + jitter / 20.0, az + jitter, 5.0 - jitter, t));
    }
    v
}

#[test]
fn a_rest_at_shots_4_to_6_of_a_stream_that_sweeps_on_ends_as_splays() {
    // The stream has no past at the rest: it is a leg at once, and stays
    // revisable until the shots after it show the sweep going on through
    // it at its pace. Neither a late shot right after it (a pause, against
    // three intervals of past) nor a step off it wider than 30° (in a fast
    // sweep) make it a leg.
    for (step_deg, late_s, flick_deg) in [
        (4.0, 0.0, 4.0),
        (4.0, 3.5, 4.0),
        (13.0, 0.0, 32.0),
        (13.0, 3.5, 32.0),
    ] {
        let case = format!("{step_deg}° steps, {late_s} s late, {flick_deg}° off it");
        let mut d = LegDetector::new(LegRules::default(), "0", naming());
        let shots = rest_at_the_start(step_deg, 20, late_s, flick_deg);
        let mut early = Vec::new();
        for s in &shots[..6] {
            early.extend(d.push(*s));
        }
        let Decision::Leg { shots: run, .. } = legs(&early)[0] else {
            panic!("{case}: a leg at once, for now: {early:?}")
        };
        assert_eq!(run, &vec![3, 4, 5]);
        let later = d.push(shots[6]);
        assert!(
            !later.iter().any(|d| matches!(d, Decision::Unleg { .. })),
            "{case}: not undone before the sweep shows: {later:?}"
        );
        let (_, at) = outcome(&mut d, &shots[7..]);
        assert_eq!(d.current_station(), "0", "{case}");
        assert!(at.values().all(|s| s == "0"), "{case}: {at:?}");
        // The rest and the shot after it placed again, the rest as they come.
        let again: Vec<i64> = at.keys().copied().collect();
        assert_eq!(again, (3..shots.len() as i64).collect::<Vec<_>>(), "{case}");
        let mut all = LegDetector::new(LegRules::default(), "0", naming());
        let (made, at_all) = outcome(&mut all, &shots);
        assert!(made.is_empty(), "{case}: {made:?}");
        assert!(at_all.values().all(|s| s == "0"), "{case}: {at_all:?}");
        assert_eq!(at_all.len(), shots.len());
    }
}

#[test]
fn a_hand_leg_as_the_first_shots_of_a_trip_stays_a_leg() {
    // Three presses 4 s apart, then hand splays 5 s apart around the
    // passage (left, right, up, down: wide steps), no past before them.
    let mut shots = Vec::new();
    let mut t = 0.0;
    for k in 0..3 {
        t += if k == 0 { 0.0 } else { 4.0 };
        shots.push(timed(k, 6.2, 40.0 + 0.2 * k as f64, -3.0, t));
    }
    for (k, (az, inc)) in [
        (130.0, 0.0),
        (310.0, 5.0),
        (40.0, 80.0),
        (220.0, -70.0),
        (100.0, 10.0),
        (280.0, -10.0),
    ]
    .into_iter()
    .enumerate()
    {
        t += 5.0;
        shots.push(timed(3 + k as i64, 1.5 + 0.3 * k as f64, az, inc, t));
    }
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    let mut first = Vec::new();
    for s in &shots[..3] {
        first.extend(d.push(*s));
    }
    assert_eq!(legs(&first).len(), 1, "found at once");
    let (made, at) = outcome(&mut d, &shots[3..]);
    assert!(made.is_empty(), "not undone: {made:?}");
    assert_eq!(
        d.current_station(),
        "0",
        "splays after a leg are its from-station's"
    );
    assert!(at.values().all(|s| s == "0"));
    // The next leg starts at its far end.
    let mut next = Vec::new();
    for k in 0..3 {
        t += if k == 0 { 10.0 } else { 4.0 };
        next.extend(d.push(timed(20 + k, 4.0, 200.0, 2.0, t)));
    }
    let Decision::Leg { from, to, .. } = legs(&next)[0] else {
        panic!("{next:?}")
    };
    assert_eq!((from.as_str(), to.as_str()), ("1", "2"));
}

#[test]
fn a_rest_that_starts_a_stations_scan_after_the_walk_is_no_leg() {
    // A station's scan at 1.4 s a shot, a leg to the next pressed (aimed
    // 9 s, presses 4 s apart), a walk of 60 s, and the next station's
    // scan starting with a rest somewhere else (a pause before it and a
    // jump into it: two signs of a leg, and the presses' sign missing),
    // then sweeping on at its pace. Splays after a leg are the station it
    // reaches (`AtTo`).
    let rules = LegRules {
        splays: SplayPolicy::AtTo,
        ..Default::default()
    };
    let mut shots = Vec::new();
    let (mut t, mut id) = (0.0, 0);
    let mut push = |shots: &mut Vec<DetectorShot>, gap: f64, d: f64, az: f64, inc: f64| {
        t += gap;
        shots.push(timed(id, d, az, inc, t));
        id += 1;
    };
    for k in 0..30 {
        push(
            &mut shots,
            1.4,
            2.0 + 0.05 * k as f64,
            10.0 + 5.0 * k as f64,
            0.0,
        );
    }
    for k in 0..3 {
        push(
            &mut shots,
            if k == 0 { 9.0 } else { 4.0 },
            5.0,
            300.0 + 0.1 * k as f64,
            -5.0,
        );
    }
    for k in 0..3 {
        push(
            &mut shots,
            if k == 0 { 60.0 } else { 1.4 },
            4.0,
            80.0 + 0.1 * k as f64,
            30.0,
        );
    }
    for k in 0..20 {
        push(
            &mut shots,
            1.4,
            4.1 + 0.05 * k as f64,
            84.0 + 4.0 * k as f64,
            30.0 - k as f64,
        );
    }
    let mut d = LegDetector::new(rules, "0", naming());
    let (made, at) = outcome(&mut d, &shots);
    assert_eq!(made, vec![vec![30, 31, 32]]);
    assert_eq!(d.current_station(), "1");
    assert!((0..30).all(|i| at[&i] == "0"));
    assert!((33..56).all(|i| at[&i] == "1"), "{at:?}");
}

/// A sweep at 1.5 s a shot and 3° a step with no rest, then three
/// agreeing shots at its cadence, and the sweep going on from them.
fn sweep_then_rest() -> (Vec<DetectorShot>, Vec<DetectorShot>) {
    let mut sweep = Vec::new();
    let mut t = 0.0;
    for i in 0..40 {
        t += 1.5;
        sweep.push(timed(
            i,
            2.0 + (i / 4) as f64 * 0.1,
            10.0 + 3.0 * i as f64,
            5.0,
            t,
        ));
    }
    let mut rest = Vec::new();
    for i in 40..43 {
        t += 1.5;
        rest.push(timed(i, 3.0, 130.0, 5.0, t));
    }
    for (k, i) in (43..52).enumerate() {
        t += 1.5;
        rest.push(timed(
            i,
            3.0 + 0.05 * k as f64,
            133.0 + 3.0 * k as f64,
            5.0,
            t,
        ));
    }
    (sweep, rest)
}

#[test]
fn in_a_sweep_the_caver_said_is_no_scan_a_run_stays_a_leg_though_the_sweep_goes_on() {
    let (sweep, rest) = sweep_then_rest();
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    assert!(legs_after_all(&mut d, sweep.clone()).is_empty());
    assert_eq!(d.recognised_scan(), Some(0));
    assert!(d.not_a_scan().is_empty(), "no rest to make a leg of yet");
    // The caver said this is no scan: the run is a leg as in a survey
    // shot by hand, though the sweep goes on from it at its cadence.
    assert_eq!(legs_after_all(&mut d, rest.clone()), vec![vec![40, 41, 42]]);
    assert_eq!(d.current_station(), "0");
    // Without the caver's word, the same shots end as splays.
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    assert!(legs_after_all(&mut d, sweep.into_iter().chain(rest).collect()).is_empty());
}
