//! A computed calibration through the coefficient block and back: exact
//! to the block's resolution, and the decoded coefficients judge the
//! readings as the computed ones do.

use distox_calibration::{Variant, compute, csv, report, solve};
use distox_protocol::coefficients::{CoefficientBlock, FULL_LEN, LINEAR_LEN};

fn set1() -> Vec<distox_calibration::Reading> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../testdata/calibration/set1.csv"
    );
    csv::read(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn computed_coefficients_round_trip_through_the_block() {
    let readings = set1();
    for (variant, len) in [
        (Variant::Linear, LINEAR_LEN),
        (Variant::NonLinear, FULL_LEN),
    ] {
        let c = compute(&readings, variant).unwrap().solution.coefficients;
        let block = CoefficientBlock::encode(&c);
        assert_eq!(block.as_bytes().len(), len);
        // Offsets are 1/24000 a step, matrix entries 1/16384, n 1/2796:
        // rounding leaves at most half a step (no sensor here needs
        // scaling down: every entry is below 2).
        let back = block.coefficients();
        for (found, sent) in [(&back.g, &c.g), (&back.m, &c.m)] {
            for r in 0..3 {
                assert!((found.b[r] - sent.b[r]).abs() <= 0.5 / 24000.0 + 1e-12);
                for k in 0..3 {
                    assert!((found.a[r][k] - sent.a[r][k]).abs() <= 0.5 / 16384.0 + 1e-12);
                }
            }
        }
        match (back.nonlinear, c.nonlinear) {
            (Some(f), Some(s)) => {
                for k in 0..3 {
                    assert!((f[k] - s[k]).abs() <= 0.5 / 2796.0 + 1e-12, "{f:?} {s:?}");
                }
            }
            (None, None) => {}
            other => panic!("non-linear part lost or made up: {other:?}"),
        }
        // Bytes → coefficients → bytes is exact.
        assert_eq!(CoefficientBlock::encode(&back).as_bytes(), block.as_bytes());
        // The last pad byte of the full block.
        if len == FULL_LEN {
            assert_eq!(block.as_bytes()[51], 0xFF);
        }
        // The decoded coefficients point every shot within 0.02° of where
        // the computed ones do (the non-linear step, 1/2796, moves G by up
        // to 1e-4: about 0.011° on these readings).
        for r in &readings {
            let (g0, m0) = solve::apply(&c, r);
            let (g1, m1) = solve::apply(&back, r);
            let a = report::direction(&g0, &m0);
            let b = report::direction(&g1, &m1);
            assert!(
                a.angle(&b).to_degrees() < 0.02,
                "{variant:?}: {}°",
                a.angle(&b).to_degrees()
            );
        }
    }
}
