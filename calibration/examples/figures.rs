//! Prints delta, rounds and the judgement for a readings file:
//! `cargo run -p distox-calibration --example figures -- FILE.csv`.
fn main() {
    let path = std::env::args().nth(1).expect("a readings file");
    let text = std::fs::read_to_string(&path).expect("readable");
    let readings = distox_calibration::csv::read(&text).expect("readings");
    for v in [
        distox_calibration::Variant::Linear,
        distox_calibration::Variant::NonLinear,
    ] {
        let c = distox_calibration::compute(&readings, v).expect("computes");
        println!(
            "{v:?}: delta {:.7} in {} rounds; {}",
            c.solution.delta,
            c.solution.iterations,
            c.summary()
        );
        println!(
            "  coverage G {:.1}% M {:.1}%, angle {:.3}, worst shot {:?}",
            c.g_coverage,
            c.m_coverage,
            c.gm_angle_degrees,
            c.worst_shot()
        );
        let spreads: Vec<f64> = c
            .groups
            .iter()
            .map(|g| (g.degrees * 100.0).round() / 100.0)
            .collect();
        println!("  groups {spreads:?}");
        println!("  coefficients {:?}", c.solution.coefficients);
    }
}
