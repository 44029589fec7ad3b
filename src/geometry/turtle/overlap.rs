//! Whether two turtles share volume, and how much, by sampling one inside
//! the other through their locators.

use glam::DVec3;

use super::*;

/// Whether turtle `a` has a sample point inside `b`: the same samples as
/// [`overlap_volume`], stopping at the first shared one.
pub fn overlaps(a: &Turtle, la: &Locator, b: &Turtle, lb: &Locator, samples: usize) -> bool {
    overlap_samples(a, la, b, lb, samples, true) > 0.0
}

/// Estimates the volume two turtles share, m³. Only the part of `a` that
/// can meet `b` is sampled: directions from `a`'s station in the cone that
/// holds `b`'s bounding ball (equal solid angles), at equal-volume shells out
/// to `a`'s surface, each point tested against `b`. `samples` directions.
pub fn overlap_volume(a: &Turtle, la: &Locator, b: &Turtle, lb: &Locator, samples: usize) -> f64 {
    overlap_samples(a, la, b, lb, samples, false)
}

pub(super) fn overlap_samples(
    a: &Turtle,
    la: &Locator,
    b: &Turtle,
    lb: &Locator,
    samples: usize,
    first: bool,
) -> f64 {
    const SHELLS: usize = 8;
    let ra = la.reach();
    let rb = lb.reach();
    let axis = b.position - a.position;
    let d = axis.length();
    if d > ra + rb || samples == 0 {
        return 0.0;
    }
    // The cap of directions toward b's ball (the whole sphere when a's
    // station is inside it).
    let cos_cap = if d > rb {
        (1.0 - (rb / d).powi(2)).max(0.0).sqrt()
    } else {
        -1.0
    };
    let z_axis = if d > 0.0 { axis / d } else { DVec3::Z };
    let x_axis = z_axis.any_orthonormal_vector();
    let y_axis = z_axis.cross(x_axis);
    let solid = 2.0 * std::f64::consts::PI * (1.0 - cos_cap) / samples as f64;
    // Where the equal-volume shells lie, as shares of a ray's length (the
    // same for every ray: worked out once, not once a sample).
    let shell: [f64; SHELLS] = std::array::from_fn(|j| ((j as f64 + 0.5) / SHELLS as f64).cbrt());
    let mut shared = 0.0;
    for i in 0..samples {
        let z = 1.0 - (1.0 - cos_cap) * (i as f64 + 0.5) / samples as f64;
        let r_xy = (1.0 - z * z).max(0.0).sqrt();
        let (cos, sin) = turn(i);
        let u = x_axis * (r_xy * cos) + y_axis * (r_xy * sin) + z_axis * z;
        let r = la.radius(u);
        if r <= 0.0 {
            continue;
        }
        let w = r * r * r * solid / 3.0 / SHELLS as f64;
        for &share in &shell {
            let t = r * share;
            if lb.contains_rel(a.position + u * t - b.position) {
                shared += w;
                if first {
                    return shared;
                }
            }
        }
    }
    shared
}

/// How many of the sample directions' turns about the axis [`turn`] keeps
/// worked out (more than the 256 samples the checks take).
const TURNS_KEPT: usize = 1024;

/// The cosine and sine of sample `i`'s turn about the axis (`i` golden
/// angles): the same for every pair of turtles, so the first
/// [`TURNS_KEPT`] are worked out once for all.
fn turn(i: usize) -> (f64, f64) {
    static TURNS: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    let of = |i: usize| {
        // The golden angle, radians.
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let phi = golden * i as f64;
        (phi.cos(), phi.sin())
    };
    let kept = TURNS.get_or_init(|| (0..TURNS_KEPT).map(of).collect());
    kept.get(i).copied().unwrap_or_else(|| of(i))
}
