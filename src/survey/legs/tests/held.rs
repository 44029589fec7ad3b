//! Leg detection with shots the device held until the logger's ack
//! (`DetectorShot::held`): the logger's pace, stalls and bursts, some
//! from the stored times of loaded runs.

use super::*;

/// Guards the loaded logger's pace (`DetectorShot::held`): the sweep
/// with a rest of `sweep_with_rest`, replayed faster than the logger can
/// take it, arrives at the logger's pace — 20 ms a shot, a 200 ms stall
/// before the rest and the rest's shots 40 ms apart, as a loaded machine
/// stores them. Taken as the surveyor's times, the stall is a long pause
/// and the rest's intervals presses: a leg. Marked as held by the device
/// (each came within the held floor of the logger's ack), no interval is
/// a pause or a press, and the readings decide: no leg, as at the
/// surveyor's own pace.
#[test]
fn a_stream_the_logger_paces_gives_no_signs_of_time() {
    // A sweep at 3° a step that rests for six shots (20 to 25 agree).
    let at_logger_pace = |held: bool| -> Vec<DetectorShot> {
        let (mut t, mut az) = (0.0, 10.0);
        (0..40)
            .map(|i| {
                if !(21..=25).contains(&i) {
                    az += 3.0;
                }
                t += match i {
                    20 => 0.2,
                    21..=25 => 0.05,
                    _ => 0.02,
                };
                DetectorShot {
                    held: held && i > 0,
                    ..timed(i, 2.0 + (i / 4) as f64 * 0.1, az, 5.0, t)
                }
            })
            .collect()
    };
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    assert_eq!(
        legs_after_all(&mut d, at_logger_pace(false)),
        vec![vec![20, 21, 22]],
        "the logger's pace read as the surveyor's makes the rest a leg: the test below can fail"
    );
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    assert!(legs_after_all(&mut d, at_logger_pace(true)).is_empty());
}

/// Guards the held mark's other side (`Seen::held`, the cadence from free
/// intervals only): the leg of `sweep_with_rest` after a sweep in which
/// the logger stalled for 3 s, so that the device held six shots and sent
/// them in a burst 5 ms apart once the logger caught up. Taken as the
/// surveyor's times, the burst pulls the stream's cadence down to
/// milliseconds, below what times resolve, and the leg's pause and
/// presses count for nothing. Marked as held, the burst is left out of
/// the cadence, which stays the sweep's 1.5 s: the leg is found.
#[test]
fn a_burst_of_held_shots_leaves_the_cadence_the_legs_pauses_are_measured_by() {
    let stalled = |marked: bool| -> Vec<DetectorShot> {
        let mut v = sweep_with_rest(true);
        // Shot 31 came 3 s late, 32 to 36 right behind it; the times
        // after go on from there.
        let mut shift = 0.0;
        for s in &mut v {
            if s.id == 31 {
                shift = 3.0;
            }
            if (32..=36).contains(&s.id) {
                shift -= 1.5 - 0.005;
            }
            s.at_s = s.at_s.map(|t| t + shift);
            s.held = marked && (31..=36).contains(&s.id);
        }
        v
    };
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    assert_eq!(
        legs_after_all(&mut d, stalled(true)),
        vec![vec![40, 41, 42]]
    );
    // Unmarked, the burst decides the cadence: the test above can fail.
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    assert_eq!(
        legs_after_all(&mut d, stalled(false)),
        Vec::<Vec<i64>>::new()
    );
}

/// Shots as a loaded logger stored them: (interval from the shot before
/// in ms, held, distance, azimuth, inclination), ids from 1.
fn as_stored(rows: &[(f64, bool, f64, f64, f64)]) -> Vec<DetectorShot> {
    let mut t = 0.0;
    rows.iter()
        .enumerate()
        .map(|(i, &(ms, held, d, az, inc))| {
            t += ms / 1000.0;
            DetectorShot {
                held,
                ..timed(i as i64 + 1, d, az, inc, t)
            }
        })
        .collect()
}

/// Guards the first rest of a stream that came as a burst (legs_e2e's
/// walked scans at 50x, the first 14 shots as a loaded logger stored them:
/// shots 4 to 6 agree, the sweep goes on through them, and the device held
/// most of them until the logger's ack). The burst's milliseconds are the
/// logger's, no sign against a rest: no leg. Unmarked, the same times make
/// the rest a leg, as the loaded run did: the test can fail.
#[test]
fn a_rest_that_came_in_a_burst_at_the_start_of_the_stream_is_no_leg() {
    let rows = [
        (0.0, false, 2.85, 9.3, -25.4),
        (9.4, true, 2.92, 11.9, -31.6),
        (1.1, true, 2.98, 15.1, -37.0),
        (6.0, true, 3.07, 21.3, -40.7),
        (0.8, true, 3.07, 21.3, -41.1),
        (0.8, true, 3.06, 21.2, -41.0),
        (7.4, true, 3.15, 25.9, -45.4),
        (32.8, false, 3.21, 29.5, -47.9),
        (16.3, true, 3.24, 31.6, -50.3),
        (38.9, false, 3.27, 34.0, -52.3),
        (16.9, true, 3.3, 37.1, -55.8),
        (29.7, false, 3.33, 43.0, -60.1),
        (28.0, false, 3.39, 50.4, -62.2),
        (26.6, false, 3.41, 55.1, -64.3),
    ];
    let rules = LegRules {
        splays: SplayPolicy::AtTo,
        ..LegRules::default()
    };
    let mut d = LegDetector::new(rules.clone(), "0", naming());
    assert_eq!(
        legs_after_all(&mut d, as_stored(&rows)),
        Vec::<Vec<i64>>::new()
    );
    let unmarked: Vec<_> = rows.iter().map(|r| (r.0, false, r.2, r.3, r.4)).collect();
    let mut d = LegDetector::new(rules, "0", naming());
    assert_eq!(
        legs_after_all(&mut d, as_stored(&unmarked)),
        vec![vec![4, 5, 6]]
    );
}

/// Guards the cadence a held shot still bounds (`cadence_interval`):
/// legs_e2e's scan sessions at 50x as a loaded logger stored them, the
/// trip's first leg (shots 1 to 3, free) and the scan after it, whose
/// first step goes on the leg's way. Only one interval after the leg ends
/// at a free shot; taken alone as the cadence (56.6 ms), the presses look
/// like the scan's pace and the leg a rest. With the two held shots after
/// free ones (at most 37 ms apart from them), the scan's cadence shows and
/// the presses are slower than it: the leg stays.
#[test]
fn the_first_leg_before_a_scan_that_goes_its_way_stays_a_leg_under_load() {
    let rows = [
        (0.0, false, 4.39, 13.2, -9.1),
        (110.5, false, 4.39, 13.3, -9.2),
        (93.1, false, 4.39, 13.0, -9.3),
        (111.3, false, 12.22, 13.7, -8.9),
        (35.7, true, 15.97, 8.5, -7.4),
        (56.6, false, 9.64, 5.9, -18.5),
        (37.1, true, 6.86, 22.1, -29.0),
        (27.3, true, 8.58, 33.6, -2.6),
        (28.1, true, 7.68, 54.6, -15.4),
        (11.4, true, 6.01, 78.3, -28.3),
        (34.9, true, 5.12, 63.0, -47.6),
        (23.3, true, 4.3, 89.6, -60.4),
        (2.2, true, 3.98, 153.0, -55.7),
        (43.1, false, 5.33, 165.9, -34.9),
    ];
    let mut d = LegDetector::new(LegRules::default(), "0", naming());
    assert_eq!(
        legs_after_all(&mut d, as_stored(&rows)),
        vec![vec![1, 2, 3]]
    );
}
