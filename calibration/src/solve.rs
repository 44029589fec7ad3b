//! The iteration that finds the coefficients: PocketTopo's linear
//! algorithm and its non-linear variant.
//!
//! Readings are scaled by 1/24000. The model is `g = aG·g' + bG` and
//! `m = aM·m + bM`, where `g'` is the reading itself (linear) or the
//! reading linearised as `g + diag(g² − ½)·n` (non-linear). Starting from
//! identity matrices and offsets that cancel the mean reading, each round:
//!
//! 1. applies the current coefficients to every reading;
//! 2. finds each reading's *ideal* pair — unit G and unit M at the current
//!    angle α between them, as close as may be to the calibrated pair. A
//!    group's members are first turned about the device's x axis (the
//!    laser) onto its first member and summed, the ideal pair is found for
//!    the sum and turned back onto each member, so the group's shots share
//!    one direction. Only the first 16 readings are grouped (four groups),
//!    as PocketTopo does; the others count one by one;
//! 3. takes α anew from all the ideal pairs;
//! 4. solves each sensor's matrix and offset by least squares against the
//!    ideal vectors, keeping aG's yz and zy entries equal (which fixes the
//!    roll of the sensor frame); in the non-linear variant, solves `n`
//!    again too (each entry clamped to ±127/2796, what the block can hold).
//!
//! It stops when no matrix entry moved by more than 1e-6, or after 200
//! rounds. The *delta* is the root mean square over readings of the
//! distance between ideal and calibrated G plus that of M, in percent of
//! unit length, taken from the last round.
//!
//! Arithmetic is f64; PocketTopo's is f32, so the last digits of delta
//! and the round count can differ from its figures.

use crate::{CalibrationError, Coefficients, Reading, SensorCoefficients};
use nalgebra::{Matrix3, Vector3};

/// Input scale: raw int16 → unit-ish vector.
pub const INPUT_SCALE: f64 = 24000.0;
/// Readings that form groups of four in PocketTopo's rule.
pub const GROUPED_READINGS: usize = 16;
/// A round that moves no matrix entry by more than this ends the search.
pub const EPSILON: f64 = 1e-6;
/// The most rounds.
pub const MAX_ROUNDS: usize = 200;
/// The largest non-linear coefficient the block can hold.
pub const NONLINEAR_LIMIT: f64 = 127.0 / 2796.0;

/// Linear or with the non-linear G correction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Variant {
    /// Offset and matrix per sensor (every firmware).
    #[default]
    Linear,
    /// Also the three non-linear G coefficients (firmware 2.3 and later).
    NonLinear,
}

/// What the iteration found.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The coefficients (not yet scaled down for the block's range; the
    /// encoder does that).
    pub coefficients: Coefficients,
    /// PocketTopo's delta, percent of unit length.
    pub delta: f64,
    /// Rounds run.
    pub iterations: usize,
    /// Whether it stopped by the 1e-6 rule (false: it ran out of rounds).
    pub converged: bool,
    /// The angle between G and M found, in radians.
    pub alpha: f64,
    /// Each reading's ideal G and M (unit vectors) from the last round.
    pub ideal: Vec<(Vector3<f64>, Vector3<f64>)>,
}

/// The ideal unit pair for a calibrated pair `(g, m)` at angle `alpha`:
/// in the plane of `g` and `m`, `alpha` apart, placed symmetrically to
/// the calibrated pair (the unit G halfway between `g` and `m` turned back
/// by `alpha`).
pub fn ideal_pair(g: &Vector3<f64>, m: &Vector3<f64>, alpha: f64) -> (Vector3<f64>, Vector3<f64>) {
    let normal = g.cross(m).normalize();
    let (sin, cos) = alpha.sin_cos();
    // m turned back by alpha within the plane, added to g: the direction of
    // G that best fits both.
    let g_ideal = (g + m * cos + m.cross(&normal) * sin).normalize();
    let m_ideal = g_ideal * cos + normal.cross(&g_ideal) * sin;
    (g_ideal, m_ideal)
}

/// Turns the pair `(g, m)` about the x axis by the angle that best brings
/// it onto `(g_to, m_to)` (least squares in the yz plane).
pub fn turn_onto(
    g: &Vector3<f64>,
    m: &Vector3<f64>,
    g_to: &Vector3<f64>,
    m_to: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    // Sum of the yz cross and dot products: sine and cosine of the turn.
    let sin = g_to.z * g.y - g_to.y * g.z + m_to.z * m.y - m_to.y * m.z;
    let cos = g_to.y * g.y + g_to.z * g.z + m_to.y * m.y + m_to.z * m.z;
    let angle = sin.atan2(cos);
    (turn_x(g, angle), turn_x(m, angle))
}

fn turn_x(v: &Vector3<f64>, angle: f64) -> Vector3<f64> {
    let (s, c) = angle.sin_cos();
    Vector3::new(v.x, c * v.y - s * v.z, c * v.z + s * v.y)
}

/// A reading scaled to the algorithm's units.
pub fn scaled(raw: [i16; 3]) -> Vector3<f64> {
    Vector3::new(raw[0] as f64, raw[1] as f64, raw[2] as f64) / INPUT_SCALE
}

/// `diag(g² − ½)`: how the non-linear correction acts on a G reading.
pub fn nonlinear_basis(g: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(&g.map(|x| x * x - 0.5))
}

/// Sums of a sensor's readings that the least squares needs: their mean and
/// the inverse of their scatter matrix.
struct Moments {
    sum: Vector3<f64>,
    mean: Vector3<f64>,
    inverse_scatter: Matrix3<f64>,
}

impl Moments {
    fn of(v: &[Vector3<f64>], sensor: &'static str) -> Result<Moments, CalibrationError> {
        let sum: Vector3<f64> = v.iter().sum();
        let mean = mean(v);
        let second: Matrix3<f64> = v.iter().map(|x| x * x.transpose()).sum();
        let scatter = second - sum * mean.transpose();
        // A scatter this flat is readings in one plane (or rounding noise).
        let scale = scatter.norm();
        let inverse_scatter = scatter
            .try_inverse()
            .filter(|_| scatter.determinant().abs() > 1e-12 * scale.powi(3).max(1e-300))
            .ok_or(CalibrationError::Degenerate { sensor })?;
        Ok(Moments {
            sum,
            mean,
            inverse_scatter,
        })
    }

    /// The matrix that best maps these readings onto `targets` (whose mean
    /// is `target_mean`), the offset left free.
    fn fit(
        &self,
        readings: &[Vector3<f64>],
        targets: &[Vector3<f64>],
        target_mean: &Vector3<f64>,
    ) -> Matrix3<f64> {
        let cross: Matrix3<f64> = targets
            .iter()
            .zip(readings)
            .map(|(t, r)| t * r.transpose())
            .sum();
        (cross - target_mean * self.sum.transpose()) * self.inverse_scatter
    }
}

fn max_change(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).abs().max()
}

/// Fills `ideal` with each calibrated pair's ideal pair at angle `alpha`
/// (the first [`GROUPED_READINGS`] in groups of four, the rest one by
/// one); returns the angle the ideal pairs give anew.
pub fn ideal_pairs(
    calibrated: &[(Vector3<f64>, Vector3<f64>)],
    alpha: f64,
    ideal: &mut [(Vector3<f64>, Vector3<f64>)],
) -> f64 {
    let count = calibrated.len();
    let (mut sin_sum, mut cos_sum) = (0.0, 0.0);
    let grouped = GROUPED_READINGS.min(count) / crate::GROUP_SIZE * crate::GROUP_SIZE;
    for first in (0..grouped).step_by(crate::GROUP_SIZE) {
        let group = first..first + crate::GROUP_SIZE;
        let (g0, m0) = calibrated[first];
        let (mut g_sum, mut m_sum) = (Vector3::zeros(), Vector3::zeros());
        for (gc, mc) in &calibrated[group.clone()] {
            let (gt, mt) = turn_onto(gc, mc, &g0, &m0);
            g_sum += gt;
            m_sum += mt;
        }
        let (g_best, m_best) = ideal_pair(&g_sum, &m_sum, alpha);
        sin_sum += m_sum.cross(&g_best).norm();
        cos_sum += m_sum.dot(&g_best);
        for i in group {
            let (gc, mc) = calibrated[i];
            ideal[i] = turn_onto(&g_best, &m_best, &gc, &mc);
        }
    }
    for i in grouped..count {
        let (gc, mc) = calibrated[i];
        ideal[i] = ideal_pair(&gc, &mc, alpha);
        sin_sum += mc.cross(&ideal[i].0).norm();
        cos_sum += mc.dot(&ideal[i].0);
    }
    f64::atan2(sin_sum, cos_sum)
}

/// PocketTopo's delta for calibrated pairs against their ideal pairs.
pub fn delta(
    calibrated: &[(Vector3<f64>, Vector3<f64>)],
    ideal: &[(Vector3<f64>, Vector3<f64>)],
) -> f64 {
    let sum_sq: f64 = calibrated
        .iter()
        .zip(ideal)
        .map(|((gc, mc), (gi, mi))| (gi - gc).norm_squared() + (mi - mc).norm_squared())
        .sum();
    (sum_sq / calibrated.len().max(1) as f64).sqrt() * 100.0
}

/// How well fixed coefficients (a device's current ones) fit a session:
/// the readings calibrated with them, their ideal pairs found as in the
/// iteration, the angle between G and M re-estimated until it settles
/// (under 1e-9 rad, at most [`MAX_ROUNDS`] passes), and the delta of that.
/// Nothing is fitted: `iterations` counts those passes.
pub fn evaluate(readings: &[Reading], coefficients: &Coefficients) -> Solution {
    let calibrated: Vec<_> = readings.iter().map(|r| apply(coefficients, r)).collect();
    let (s, c) = calibrated.iter().fold((0.0, 0.0), |(s, c), (g, m)| {
        (s + g.cross(m).norm(), c + g.dot(m))
    });
    let mut alpha = f64::atan2(s, c);
    let mut ideal = vec![(Vector3::zeros(), Vector3::zeros()); calibrated.len()];
    let mut passes = 0;
    let converged = loop {
        let next = ideal_pairs(&calibrated, alpha, &mut ideal);
        passes += 1;
        let settled = (next - alpha).abs() < 1e-9;
        alpha = next;
        if settled {
            break true;
        }
        if passes >= MAX_ROUNDS {
            break false;
        }
    };
    Solution {
        coefficients: *coefficients,
        delta: delta(&calibrated, &ideal),
        iterations: passes,
        converged,
        alpha,
        ideal,
    }
}

/// Runs the iteration on checked readings.
pub fn solve(readings: &[Reading], variant: Variant) -> Result<Solution, CalibrationError> {
    let count = readings.len();
    let g: Vec<Vector3<f64>> = readings.iter().map(|r| scaled(r.g)).collect();
    let m: Vec<Vector3<f64>> = readings.iter().map(|r| scaled(r.m)).collect();
    let basis: Vec<Matrix3<f64>> = g.iter().map(nonlinear_basis).collect();

    // Start: α from the raw pairs, identity matrices, offsets −mean.
    let (sin_sum, cos_sum) = g.iter().zip(&m).fold((0.0, 0.0), |(s, c), (g, m)| {
        (s + g.cross(m).norm(), c + g.dot(m))
    });
    let mut alpha = f64::atan2(sin_sum, cos_sum);
    let mut linear_g = g.clone();
    let mut g_moments = Moments::of(&linear_g, "G")?;
    let m_moments = Moments::of(&m, "M")?;
    let mut a_g = Matrix3::identity();
    let mut a_m = Matrix3::identity();
    let mut b_g = -g_moments.mean;
    let mut b_m = -m_moments.mean;
    let mut n = Vector3::zeros();

    let mut calibrated = vec![(Vector3::zeros(), Vector3::zeros()); count];
    let mut ideal = vec![(Vector3::zeros(), Vector3::zeros()); count];
    let mut rounds = 0;
    let converged = loop {
        for (i, c) in calibrated.iter_mut().enumerate() {
            *c = (a_g * linear_g[i] + b_g, a_m * m[i] + b_m);
        }
        alpha = ideal_pairs(&calibrated, alpha, &mut ideal);

        let (old_g, old_m) = (a_g, a_m);
        let g_targets: Vec<_> = ideal.iter().map(|p| p.0).collect();
        let m_targets: Vec<_> = ideal.iter().map(|p| p.1).collect();
        let g_target_mean = mean(&g_targets);
        let m_target_mean = mean(&m_targets);
        a_g = g_moments.fit(&linear_g, &g_targets, &g_target_mean);
        a_m = m_moments.fit(&m, &m_targets, &m_target_mean);
        let yz = 0.5 * (a_g[(1, 2)] + a_g[(2, 1)]);
        a_g[(1, 2)] = yz;
        a_g[(2, 1)] = yz;
        b_g = g_target_mean - a_g * g_moments.mean;
        b_m = m_target_mean - a_m * m_moments.mean;

        if variant == Variant::NonLinear {
            let mut normal = Matrix3::zeros();
            let mut rhs = Vector3::zeros();
            for i in 0..count {
                let p = a_g * basis[i];
                let q = g_targets[i] - a_g * g[i] - b_g;
                normal += p.transpose() * p;
                rhs += p.transpose() * q;
            }
            let solved = normal
                .try_inverse()
                .ok_or(CalibrationError::Degenerate { sensor: "G" })?
                * rhs;
            n = solved.map(|x| x.clamp(-NONLINEAR_LIMIT, NONLINEAR_LIMIT));
            for i in 0..count {
                linear_g[i] = g[i] + basis[i] * n;
            }
            g_moments = Moments::of(&linear_g, "G")?;
        }
        rounds += 1;
        let change = max_change(&a_g, &old_g).max(max_change(&a_m, &old_m));
        if change <= EPSILON {
            break true;
        }
        if rounds >= MAX_ROUNDS {
            break false;
        }
    };

    let delta = delta(&calibrated, &ideal);
    let sensor = |a: &Matrix3<f64>, b: &Vector3<f64>| SensorCoefficients {
        b: [b.x, b.y, b.z],
        a: [
            [a[(0, 0)], a[(0, 1)], a[(0, 2)]],
            [a[(1, 0)], a[(1, 1)], a[(1, 2)]],
            [a[(2, 0)], a[(2, 1)], a[(2, 2)]],
        ],
    };
    Ok(Solution {
        coefficients: Coefficients {
            g: sensor(&a_g, &b_g),
            m: sensor(&a_m, &b_m),
            nonlinear: (variant == Variant::NonLinear).then_some([n.x, n.y, n.z]),
        },
        delta,
        iterations: rounds,
        converged,
        alpha,
        ideal,
    })
}

fn mean(v: &[Vector3<f64>]) -> Vector3<f64> {
    v.iter().sum::<Vector3<f64>>() / v.len() as f64
}

/// Applies coefficients to a raw reading: the calibrated G and M (in the
/// algorithm's units, unit length for a perfect calibration).
pub fn apply(c: &Coefficients, reading: &Reading) -> (Vector3<f64>, Vector3<f64>) {
    let matrix = |s: &SensorCoefficients| Matrix3::from_fn(|r, k| s.a[r][k]);
    let offset = |s: &SensorCoefficients| Vector3::new(s.b[0], s.b[1], s.b[2]);
    let mut g = scaled(reading.g);
    if let Some(n) = c.nonlinear {
        g += nonlinear_basis(&g) * Vector3::new(n[0], n[1], n[2]);
    }
    let m = scaled(reading.m);
    (
        matrix(&c.g) * g + offset(&c.g),
        matrix(&c.m) * m + offset(&c.m),
    )
}
