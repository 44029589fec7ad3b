//! A check calibration: fixed coefficients judged on a session, nothing
//! fitted.

use distox_calibration::{Coefficients, SensorCoefficients, Variant, Verdict, check, compute, csv};
use distox_protocol::coefficients::CoefficientBlock;

fn set1() -> Vec<distox_calibration::Reading> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../testdata/calibration/set1.csv"
    );
    csv::read(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_fitted_coefficients_check_at_pockettopos_delta() {
    let readings = set1();
    let fitted = compute(&readings, Variant::Linear).unwrap();
    let c = check(&readings, &fitted.solution.coefficients).unwrap();
    // PocketTopo's figure for these readings (testdata/SOURCES.md).
    assert!(
        (c.solution.delta - 0.603272).abs() < 1e-4,
        "{}",
        c.solution.delta
    );
    assert!(c.solution.converged);
    assert_eq!(c.verdict, Verdict::Usable);
    // As the device would hold them: through the block and back.
    let stored = CoefficientBlock::encode(&fitted.solution.coefficients).coefficients();
    let c = check(&readings, &stored).unwrap();
    assert!(
        (c.solution.delta - 0.603272).abs() < 1e-3,
        "{}",
        c.solution.delta
    );
}

#[test]
fn an_uncalibrated_device_checks_poor() {
    let identity = Coefficients {
        g: SensorCoefficients::IDENTITY,
        m: SensorCoefficients::IDENTITY,
        nonlinear: None,
    };
    let c = check(&set1(), &identity).unwrap();
    assert_eq!(c.verdict, Verdict::Poor, "{}", c.summary());
    assert!(c.solution.delta > 10.0, "{}", c.solution.delta);
    assert!(c.summary().contains("recalibrate before surveying"));
}

#[test]
fn a_check_needs_a_whole_session() {
    let identity = Coefficients {
        g: SensorCoefficients::IDENTITY,
        m: SensorCoefficients::IDENTITY,
        nonlinear: None,
    };
    assert!(check(&set1()[..6], &identity).is_err());
}

/// One reading's M disturbed (steel beside the device at shot 20, the
/// last of the group 17–20): the group's spread names it, and the
/// calibration is poor for it although its delta is below 1.
#[test]
fn a_disturbed_shot_is_named_by_its_group() {
    let mut readings = set1();
    readings[19].m[0] += 3000;
    readings[19].m[1] -= 2000;
    let c = compute(&readings, Variant::Linear).unwrap();
    assert!(c.solution.delta < 1.0, "{}", c.solution.delta);
    assert_eq!(c.verdict, Verdict::Poor);
    assert_eq!(c.groups[4].worst, 19);
    assert!(c.groups[4].degrees > 10.0, "{}", c.groups[4].degrees);
    assert_eq!(c.flaws.len(), 1, "{:?}", c.flaws);
    assert!(c.flaws[0].contains("shot 20 most"), "{}", c.flaws[0]);
    // Its fit error alone would not show it: PocketTopo does not group
    // shot 20, so its ideal pair follows it.
    assert!(c.shots[19].fit_degrees < 2.0, "{}", c.shots[19].fit_degrees);
    // Clean, no flaws.
    assert!(compute(&set1(), Variant::Linear).unwrap().flaws.is_empty());
}
