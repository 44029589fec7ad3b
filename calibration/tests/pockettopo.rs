//! The computation against PocketTopo's own figures on real readings, and
//! against known coefficients on synthetic ones.
//!
//! Expected figures come from the readings' source
//! (`testdata/SOURCES.md`): PocketTopo's delta and round count for set 1
//! (linear 0.603272 in 43, non-linear 0.5775869 in 75) and set 2 (linear
//! 0.6157666 in 53, non-linear 0.6132727 in 64), as SexyTopo's test
//! `CalibrationCalculatorTest` records them. Delta must match to 1e-5
//! (ten times tighter than the 1e-4; we differ by at most
//! 2.6e-6). The linear round count must match exactly. PocketTopo computes
//! in f32 and we in f64; the non-linear variant creeps towards its end, so
//! when a round's largest change first falls under 1e-6 depends on the
//! arithmetic (SexyTopo's own f32 port takes 60 rounds on set 2 against
//! PocketTopo's 64): its round count is allowed ±10.

use distox_calibration::{Reading, Variant, compute, csv, solve};
use nalgebra::{Matrix3, Rotation3, Vector3};

fn set(name: &str) -> Vec<Reading> {
    let path = format!(
        "{}/../testdata/calibration/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    csv::read(&text).unwrap()
}

fn check(name: &str, variant: Variant, delta: f64, rounds: usize, round_slack: usize) {
    let readings = set(name);
    assert_eq!(readings.len(), 56);
    let c = compute(&readings, variant).unwrap();
    let s = &c.solution;
    assert!(
        (s.delta - delta).abs() < 1e-5,
        "{name} {variant:?}: delta {} against PocketTopo's {delta}",
        s.delta
    );
    assert!(s.converged);
    assert!(
        s.iterations.abs_diff(rounds) <= round_slack,
        "{name} {variant:?}: {} rounds against PocketTopo's {rounds}",
        s.iterations
    );
    assert_eq!(
        s.coefficients.nonlinear.is_some(),
        variant == Variant::NonLinear
    );
}

#[test]
fn set1_linear_matches_pockettopo() {
    check("set1.csv", Variant::Linear, 0.603272, 43, 0);
}

#[test]
fn set1_nonlinear_matches_pockettopo() {
    check("set1.csv", Variant::NonLinear, 0.5775869, 75, 10);
}

#[test]
fn set2_linear_matches_pockettopo() {
    check("set2.csv", Variant::Linear, 0.6157666, 53, 0);
}

#[test]
fn set2_nonlinear_matches_pockettopo() {
    check("set2.csv", Variant::NonLinear, 0.6132727, 64, 10);
}

/// SexyTopo's test vectors for the two helpers (from its
/// `CalibrationCalculatorTest`, computed by the PocketTopo translation in
/// f32): ours agree to 1e-6.
#[test]
fn helpers_match_the_reference_vectors() {
    let close = |a: Vector3<f64>, b: [f64; 3]| {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-6, "{a:?} against {b:?}");
        }
    };
    let gr = Vector3::new(2.32360125, 0.0007143398, 0.124852136);
    let mr = Vector3::new(2.84201765, 0.8729558, 0.9116659);
    let (g, m) = solve::ideal_pair(&gr, &mr, 0.399245948);
    close(g, [0.9988797, -0.00771637028, 0.04668929]);
    close(m, [0.9106779, 0.286284238, 0.297837347]);

    let gxp = Vector3::new(0.9988797, -0.00771637028, 0.04668929);
    let mxp = Vector3::new(0.9106779, 0.286284238, 0.297837347);
    let gr = Vector3::new(0.5807441, -0.00199999986, 0.04895164);
    let mr = Vector3::new(0.713514864, 0.229811013, 0.239675581);
    let (g, m) = solve::turn_onto(&gxp, &mxp, &gr, &mr);
    close(g, [0.9988797, -0.00767776743, 0.0466956533]);
    close(m, [0.9106779, 0.286530375, 0.297600567]);
}

/// Readings made from known coefficients: each true unit G and M (the
/// device aimed in 14 directions, four rolls each, in a field dipping 60°)
/// is turned into what the sensors would read, `reading = a⁻¹ (true − b)`,
/// scaled by 24000 and rounded. The computation must find `a` and `b`
/// again, to within what the rounding to integers leaves.
#[test]
fn recovers_known_coefficients_from_synthetic_readings() {
    // aG symmetric in yz, as the algorithm keeps it (the roll of the
    // sensor frame is otherwise free).
    let a_g = Matrix3::new(
        1.02, 0.015, -0.01, //
        0.008, 0.97, 0.012, //
        -0.02, 0.012, 1.01,
    );
    let b_g = Vector3::new(0.03, -0.02, 0.01);
    let a_m = Matrix3::new(
        0.95, -0.03, 0.02, //
        0.025, 1.04, -0.015, //
        0.01, 0.02, 0.99,
    );
    let b_m = Vector3::new(-0.05, 0.04, 0.06);

    let (gravity, field) = world();
    let readings = synthetic(&AIMS, &a_g, &b_g, &a_m, &b_m, 0);
    let c = compute(&readings, Variant::Linear).unwrap();
    let s = &c.solution;
    assert!(s.converged);
    assert!(s.delta < 0.01, "delta {}", s.delta);
    let found = &s.coefficients;
    for r in 0..3 {
        assert!((found.g.b[r] - b_g[r]).abs() < 2e-4, "bG {:?}", found.g.b);
        assert!((found.m.b[r] - b_m[r]).abs() < 2e-4, "bM {:?}", found.m.b);
        for k in 0..3 {
            assert!(
                (found.g.a[r][k] - a_g[(r, k)]).abs() < 2e-4,
                "aG {:?}",
                found.g.a
            );
            assert!(
                (found.m.a[r][k] - a_m[(r, k)]).abs() < 2e-4,
                "aM {:?}",
                found.m.a
            );
        }
    }
    // The angle between G and M is the one between gravity and the field.
    let angle = gravity.angle(&field).to_degrees();
    assert!(
        (c.gm_angle_degrees - angle).abs() < 0.01,
        "{} against {angle}",
        c.gm_angle_degrees
    );
    assert!(c.worst_shot().unwrap().degrees < 0.05);
    assert!(c.groups.iter().all(|g| g.degrees < 0.05));
    assert_eq!(
        c.verdict,
        distox_calibration::Verdict::Good,
        "{}",
        c.summary()
    );
}

/// The world the synthetic device is calibrated in (north, east, down):
/// gravity, and a field dipping 60°.
fn world() -> (Vector3<f64>, Vector3<f64>) {
    let dip = 60f64.to_radians();
    (
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(dip.cos(), 0.0, dip.sin()),
    )
}

/// The standard 14 aims (azimuth, inclination), degrees.
const AIMS: [(f64, f64); 14] = [
    (0.0, 0.0),
    (180.0, 0.0),
    (90.0, 0.0),
    (270.0, 0.0),
    (0.0, 89.0),
    (0.0, -89.0),
    (45.0, 40.0),
    (135.0, -40.0),
    (225.0, 40.0),
    (315.0, -40.0),
    (45.0, -40.0),
    (135.0, 40.0),
    (225.0, -40.0),
    (315.0, 40.0),
];

/// What sensors with these coefficients read for each aim at four rolls:
/// `reading = a⁻¹ (true − b)`, scaled by 24000, plus a seeded noise of up
/// to `noise` raw units on each value, rounded.
fn synthetic(
    aims: &[(f64, f64)],
    a_g: &Matrix3<f64>,
    b_g: &Vector3<f64>,
    a_m: &Matrix3<f64>,
    b_m: &Vector3<f64>,
    noise: i32,
) -> Vec<Reading> {
    let (gravity, field) = world();
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut jitter = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        if noise == 0 {
            0.0
        } else {
            ((seed >> 33) as i64 % (2 * noise as i64 + 1) - noise as i64) as f64
        }
    };
    let mut readings = Vec::new();
    for &(azimuth, inclination) in aims {
        for roll in [0.0, 90.0, 180.0, 270.0f64] {
            // Device → world: azimuth about down, inclination up, roll about
            // the laser.
            let device = Rotation3::from_axis_angle(&Vector3::z_axis(), azimuth.to_radians())
                * Rotation3::from_axis_angle(&Vector3::y_axis(), inclination.to_radians())
                * Rotation3::from_axis_angle(&Vector3::x_axis(), (roll + 10.0).to_radians());
            let g_true = device.inverse() * gravity;
            let m_true = device.inverse() * field;
            let mut raw = |a: &Matrix3<f64>, b: &Vector3<f64>, t: Vector3<f64>| {
                let r = a.try_inverse().unwrap() * (t - b) * 24000.0;
                [
                    (r.x + jitter()).round() as i16,
                    (r.y + jitter()).round() as i16,
                    (r.z + jitter()).round() as i16,
                ]
            };
            readings.push(Reading {
                g: raw(a_g, b_g, g_true),
                m: raw(a_m, b_m, m_true),
            });
        }
    }
    readings
}

/// A noisy session (sensor noise of ±600 raw units, 2.5 %) is poor, and
/// says so in words a caver acts on.
#[test]
fn a_noisy_session_is_poor() {
    let i = Matrix3::identity();
    let zero = Vector3::zeros();
    let readings = synthetic(&AIMS, &i, &zero, &i, &zero, 600);
    let c = compute(&readings, Variant::Linear).unwrap();
    assert!(c.solution.delta > 1.0, "delta {}", c.solution.delta);
    assert_eq!(c.verdict, distox_calibration::Verdict::Poor);
    assert!(
        c.summary().contains("recalibrate before surveying"),
        "{}",
        c.summary()
    );
}

/// Shots all aimed one way leave most of the sphere of directions empty:
/// poor whatever the delta.
#[test]
fn a_session_aimed_one_way_is_poor_for_its_coverage() {
    let i = Matrix3::identity();
    let zero = Vector3::zeros();
    let aims = [(0.0, 0.0), (10.0, 5.0), (350.0, -5.0), (5.0, 10.0)];
    let readings = synthetic(&aims, &i, &zero, &i, &zero, 0);
    let c = compute(&readings, Variant::Linear).unwrap();
    assert!(c.g_coverage < 50.0, "G coverage {}", c.g_coverage);
    assert_eq!(c.verdict, distox_calibration::Verdict::Poor);
    assert!(
        c.reasons
            .iter()
            .any(|r| r.contains("shoot in more directions")),
        "{:?}",
        c.reasons
    );
    // The standard 14 aims cover far more (G less than M: a roll turns G
    // about the laser only, so the poles of G's sphere are reached by the
    // two steep aims alone).
    let full = compute(&synthetic(&AIMS, &i, &zero, &i, &zero, 0), Variant::Linear).unwrap();
    assert!(
        full.g_coverage > 70.0 && full.m_coverage > 90.0 && full.g_coverage > 1.5 * c.g_coverage,
        "{} {} against {}",
        full.g_coverage,
        full.m_coverage,
        c.g_coverage
    );
    assert_ne!(
        full.verdict,
        distox_calibration::Verdict::Poor,
        "{}",
        full.summary()
    );
}
