//! Judging a computed calibration: per-shot errors, group spreads,
//! direction coverage and a verdict a caver acts on.
//!
//! A reading's *direction* is where the laser (the device's x axis)
//! points in the frame the calibrated G and M set up (down, magnetic
//! north, east): the same azimuth and inclination the device would show.
//! * a shot's **error** is the angle between its direction and the mean
//!   direction of its group of four (the four rolls of one aim should
//!   agree), as TopoDroid shows it; its **fit error** is the angle
//!   between the directions of its calibrated and its ideal pair (see
//!   [`crate::solve`]), which for a shot PocketTopo does not group is
//!   small even when the shot was disturbed;
//! * a group's **spread** is its members' largest error, and names the
//!   member that is most off (a magnet, a lamp or steel near one shot
//!   shows here);
//! * **coverage** is the share of the sphere of sensor directions the
//!   session reached, for G and M apart: the share of 400 evenly spread
//!   directions that lie within [`COVERAGE_RADIUS_DEGREES`] of some
//!   reading's calibrated vector (in the device's own frame). Shots all
//!   aimed one way leave most of it empty even when delta is small.
//!
//! The thresholds are this module's constants; it computes nothing
//! about the device and stores nothing.

use crate::solve::{self, Solution};
use crate::{Coefficients, GROUP_SIZE, Reading};
use nalgebra::Vector3;

/// Delta at or below which a calibration is good (PocketTopo's advice).
pub const GOOD_DELTA: f64 = 0.5;
/// Delta above which a calibration is poor.
pub const POOR_DELTA: f64 = 1.0;
/// A group whose spread exceeds this (degrees) makes the calibration poor.
pub const POOR_GROUP_SPREAD_DEGREES: f64 = 2.0;
/// Coverage (percent, of G or of M) below which the calibration is poor.
pub const POOR_COVERAGE_PERCENT: f64 = 50.0;
/// How near (degrees) a reading must come to a direction to cover it.
pub const COVERAGE_RADIUS_DEGREES: f64 = 30.0;
const COVERAGE_POINTS: usize = 400;

/// One shot's error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotError {
    /// 0-based index of the reading in the session.
    pub index: usize,
    /// Angle from its group's mean direction, degrees.
    pub degrees: f64,
    /// Angle between the calibrated and ideal directions, degrees.
    pub fit_degrees: f64,
    /// Length of the calibrated G (1 for a perfect calibration).
    pub g_length: f64,
    /// Length of the calibrated M.
    pub m_length: f64,
}

/// One group of four's spread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupSpread {
    /// 0-based index of the group's first reading.
    pub first: usize,
    /// Largest angle of a member from the group's mean direction, degrees.
    pub degrees: f64,
    /// 0-based index of that member.
    pub worst: usize,
}

/// How good a calibration is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Delta at or below [`GOOD_DELTA`], and nothing else wrong.
    Good,
    /// Delta between [`GOOD_DELTA`] and [`POOR_DELTA`]: fit to survey, not
    /// the best the device can do.
    Usable,
    /// Recalibrate before surveying.
    Poor,
}

/// A computed calibration and what was found of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The coefficients, delta, rounds.
    pub solution: Solution,
    /// Each reading's error, in session order.
    pub shots: Vec<ShotError>,
    /// Each group of four's spread, in session order.
    pub groups: Vec<GroupSpread>,
    /// Percent of the sphere of G directions covered.
    pub g_coverage: f64,
    /// Percent of the sphere of M directions covered.
    pub m_coverage: f64,
    /// The angle between calibrated G and M, degrees.
    pub gm_angle_degrees: f64,
    /// The magnetic dip where the device was calibrated, degrees below the
    /// horizontal: 90° less the angle between G and M.
    pub dip_degrees: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// Why, in words: each thing that made it less than good.
    pub reasons: Vec<String>,
    /// The reasons besides the delta (each makes it poor whatever the
    /// delta): a group that disagrees, too little coverage, no settling.
    pub flaws: Vec<String>,
}

impl Calibration {
    /// One line a caver acts on.
    pub fn summary(&self) -> String {
        let d = self.solution.delta;
        match self.verdict {
            Verdict::Good => format!("good calibration: delta {d:.2}"),
            Verdict::Usable => format!(
                "usable calibration: delta {d:.2} ({}); recalibrate when you can",
                self.reasons.join("; ")
            ),
            Verdict::Poor => format!(
                "POOR calibration: delta {d:.2} ({}); recalibrate before surveying",
                self.reasons.join("; ")
            ),
        }
    }

    /// The largest shot error, degrees.
    pub fn worst_shot(&self) -> Option<&ShotError> {
        self.shots
            .iter()
            .max_by(|a, b| a.degrees.total_cmp(&b.degrees))
    }
}

/// Where the laser points for a G/M pair: (north, east, down) components
/// of the device's x axis in the frame G and M set up.
pub fn direction(g: &Vector3<f64>, m: &Vector3<f64>) -> Vector3<f64> {
    let down = g.normalize();
    let north = (m - down * m.dot(&down)).normalize();
    let east = down.cross(&north);
    Vector3::new(north.x, east.x, down.x)
}

fn angle_degrees(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    // atan2 of cross and dot: exact for small angles, unlike acos.
    a.cross(b).norm().atan2(a.dot(b)).to_degrees()
}

/// Evenly spread unit directions (a Fibonacci spiral).
fn sphere_points(count: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / count as f64;
            let r = (1.0 - z * z).sqrt();
            let t = golden * i as f64;
            Vector3::new(r * t.cos(), r * t.sin(), z)
        })
        .collect()
}

/// Percent of the sphere within [`COVERAGE_RADIUS_DEGREES`] of a vector.
pub fn coverage(vectors: &[Vector3<f64>]) -> f64 {
    let units: Vec<_> = vectors.iter().map(|v| v.normalize()).collect();
    let limit = COVERAGE_RADIUS_DEGREES.to_radians().cos();
    let points = sphere_points(COVERAGE_POINTS);
    let covered = points
        .iter()
        .filter(|p| units.iter().any(|u| u.dot(p) >= limit))
        .count();
    100.0 * covered as f64 / COVERAGE_POINTS as f64
}

/// Per-shot errors, group spreads, coverage and the verdict for
/// `solution` on `readings`.
pub fn judge(readings: &[Reading], solution: Solution) -> Calibration {
    let c: &Coefficients = &solution.coefficients;
    let calibrated: Vec<_> = readings.iter().map(|r| solve::apply(c, r)).collect();
    let directions: Vec<_> = calibrated.iter().map(|(g, m)| direction(g, m)).collect();
    let means: Vec<Vector3<f64>> = directions
        .chunks(GROUP_SIZE)
        .map(|group| group.iter().sum::<Vector3<f64>>().normalize())
        .collect();
    let shots: Vec<ShotError> = calibrated
        .iter()
        .zip(&solution.ideal)
        .enumerate()
        .map(|(index, ((g, m), (gi, mi)))| ShotError {
            index,
            degrees: angle_degrees(&directions[index], &means[index / GROUP_SIZE]),
            fit_degrees: angle_degrees(&directions[index], &direction(gi, mi)),
            g_length: g.norm(),
            m_length: m.norm(),
        })
        .collect();
    let groups: Vec<GroupSpread> = shots
        .chunks(GROUP_SIZE)
        .map(|group| {
            let worst = group
                .iter()
                .max_by(|a, b| a.degrees.total_cmp(&b.degrees))
                .map_or(group[0].index, |e| e.index);
            GroupSpread {
                first: group[0].index,
                degrees: shots[worst].degrees,
                worst,
            }
        })
        .collect();
    let g_coverage = coverage(&calibrated.iter().map(|p| p.0).collect::<Vec<_>>());
    let m_coverage = coverage(&calibrated.iter().map(|p| p.1).collect::<Vec<_>>());

    let mut verdict = Verdict::Good;
    let mut reasons = Vec::new();
    let mut worse = |v: Verdict, why: String| {
        if v == Verdict::Poor || verdict == Verdict::Good {
            verdict = v;
        }
        reasons.push(why);
    };
    let delta = solution.delta;
    // Everything past the delta's own verdict is a flaw of the session.
    let flaws_from = usize::from(delta > GOOD_DELTA);
    if delta > POOR_DELTA {
        worse(Verdict::Poor, format!("delta above {POOR_DELTA}"));
    } else if delta > GOOD_DELTA {
        worse(Verdict::Usable, format!("delta above {GOOD_DELTA}"));
    }
    if !solution.converged {
        worse(
            Verdict::Poor,
            format!("did not settle in {} rounds", solution.iterations),
        );
    }
    for g in &groups {
        if g.degrees > POOR_GROUP_SPREAD_DEGREES {
            worse(
                Verdict::Poor,
                format!(
                    "shots {}–{} disagree by {:.1}° (shot {} most): take them again away from steel and lamps",
                    g.first + 1,
                    g.first + GROUP_SIZE,
                    g.degrees,
                    g.worst + 1
                ),
            );
        }
    }
    for (name, cov) in [("G", g_coverage), ("M", m_coverage)] {
        if cov < POOR_COVERAGE_PERCENT {
            worse(
                Verdict::Poor,
                format!(
                    "{name} directions cover only {cov:.0}% of the sphere: shoot in more directions"
                ),
            );
        }
    }
    let flaws = reasons[flaws_from..].to_vec();
    let gm_angle_degrees = solution.alpha.to_degrees();
    Calibration {
        solution,
        shots,
        groups,
        g_coverage,
        m_coverage,
        gm_angle_degrees,
        dip_degrees: 90.0 - gm_angle_degrees,
        verdict,
        reasons,
        flaws,
    }
}
