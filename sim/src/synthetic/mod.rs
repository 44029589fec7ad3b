//! A procedural synthetic cave with known walls, and the shots a surveyor
//! would take in it, deterministic for a seed.
//!
//! What it does:
//!
//! - Builds a cave as an implicit surface: a meandering main tube (smooth 3D
//!   centreline, elliptical cross-section with semi-axes varying between
//!   1.5 m and 4 m, squeezed to a 3 m high crawl at the middle main-line
//!   station), a side passage branching off station `A3`, one chamber
//!   (ellipsoid) per 60 main-line stations and a rock pillar (vertical
//!   cylinder) standing in each chamber. [`SyntheticCave::wall_distance`] is
//!   the signed distance to the true wall, negative inside the cave, for
//!   scoring a reconstruction.
//! - Places survey stations on the centreline: `A0`, `A1`, … on the main
//!   line, `B1`, `B2`, … in the side passage (`B1` is surveyed from `A3`),
//!   3–8 m apart and in line of sight of their neighbours.
//! - Takes the shots in the order a PMLS surveyor takes them: at each
//!   station, each leg to a following station as three near-identical
//!   shots (the DistoX triple-shot convention; at a dead end, a backsight
//!   triple to the station it was reached from), then the splays, found by
//!   casting rays against the walls ([`SyntheticCave::ray_hit`], accurate to
//!   well under 1 mm) in directions spread evenly over the sphere. Good
//!   quality also aims a few splays past each neighbouring station, so each
//!   station's turtle reaches its neighbours (PMLS Condition 3).
//! - [`Quality::Bad`] breaks the on-site guidelines twice: at the crawl
//!   station the surveyor only shoots the near floor, so its splays are all
//!   shorter than its legs, and from the stations on either side nobody
//!   shot into the crawl (their splays all point away from it, none aimed
//!   past it), so its turtle and theirs share no volume (PMLS Condition 3
//!   fails there); two stations on, the upper hemisphere is left
//!   unsampled. The cave and the stations are the same as for Good
//!   with the same seed.
//! - Adds Gaussian reading noise (truncated at 3σ) and outliers (long shots
//!   through a water drop, 1.5–3× the true distance; short shots on the
//!   surveyor or a rope, 0.2–0.6 m). The shots do not mark outliers, as a
//!   device would not; [`SyntheticCave::outliers`] lists them for scoring.
//!   Legs and the splays aimed at neighbours are never outliers.
//!
//! What it does not do: no magnetic model (azimuths are true grid
//! azimuths, no declination, no calibration error), no packets or timing
//! (that is [`crate::device`]'s job), no surface reconstruction or turtles,
//! and no real cave's shape: [`CaveSpec::banyasz`] only matches the size of
//! the Bányász survey (stations, splays, passage length). Output is
//! deterministic for a spec on a given platform; floating-point library
//! differences between platforms may change the last digits.
//!
//! The parts: `rng` (the seeded random streams), `shape` (the distance
//! function, its grid and ray marching), `layout` (passages, stations,
//! chambers, pillars), `shot_plan` (the surveyor's shots, noise and
//! outliers) and `scan_walk` (the cave surveyed as a scan team does and
//! walked: [`SyntheticCave::scan_walk`], scans that sweep and rest on spots
//! of the wall, legs pressed between them). This module holds the spec, the cave's public types and
//! calls.

use glam::DVec3;
use thiserror::Error;

use crate::scenario::ScenarioShot;

mod layout;
mod rng;
mod scan_walk;
mod shape;
mod shot_plan;

use layout::Layout;
#[cfg(test)]
use rng::Rng;
pub use scan_walk::{ScanWalk, WalkedScans};
use shape::Geometry;
#[cfg(test)]
use shot_plan::random_direction;
pub use shot_plan::shot_direction;

/// Shots report distances strictly below this, in metres.
pub const MAX_RANGE_M: f64 = 100.0;

/// Vertex spacing of the passage centrelines, in metres.
const SEGMENT_M: f64 = 1.0;
/// Below this magnitude the accelerated wall distance is exact.
const FAST_BAND_M: f64 = 0.5;
/// Central-difference step for the wall distance's gradient, in metres.
const GRADIENT_STEP_M: f64 = 1e-5;
/// Smallest gradient length the wall distance divides by (the implicit
/// function's gradient is at least the smallest semi-axis ratio, 0.35, away
/// from primitive centres).
const MIN_GRADIENT: f64 = 0.35;
/// Sphere-tracing step as a fraction of the distance bound.
const STEP_SAFETY: f64 = 0.7;
/// Smallest ray-marching step; the wall is then found by bisection.
const MIN_STEP_M: f64 = 1e-4;
/// Bisection stops when the bracket is this short.
const HIT_TOLERANCE_M: f64 = 1e-7;
/// Ray-marching step limit (grazing rays take the most).
const MAX_STEPS: usize = 20_000;
/// Grid cell edge for the passage segments, in metres (grown for huge caves).
const CELL_M: f64 = 3.0;
/// At most this many grid cells.
const MAX_CELLS: usize = 4_000_000;
/// The crawl at the middle main-line station: vertical semi-axis there,
/// and the Gaussian width (along the centreline) of the squeeze.
const CRAWL_HALF_HEIGHT_M: f64 = 1.5;
const CRAWL_WIDTH_M: f64 = 8.0;
/// Station offset from the centreline, per axis, in metres.
const STATION_OFFSET_M: f64 = 0.2;
/// Leg arc spacing limits along the centreline, in metres.
const SPACING_MIN_M: f64 = 3.7;
const SPACING_MAX_M: f64 = 7.3;
/// Main-line stations per chamber.
const STATIONS_PER_CHAMBER: usize = 60;
/// Upper limits that keep memory and time bounded.
const MAX_STATIONS: usize = 10_000;
const MAX_SPLAYS: usize = 10_000;
/// Largest noise accepted, per reading.
const MAX_NOISE_DEG: f64 = 10.0;
const MAX_NOISE_M: f64 = 0.5;
/// Triple-shot leg repeatability: fraction of the reading noise, with caps
/// that keep the three shots within 0.05 m and 1.7° of each other.
const LEG_JITTER_FRACTION: f64 = 0.15;
const LEG_JITTER_MAX_DEG: f64 = 0.5;
const LEG_JITTER_MAX_M: f64 = 0.015;
/// Aimed splays per neighbouring station (Good quality), and their spread.
const AIMED_PER_NEIGHBOUR: usize = 2;
const AIM_JITTER_DEG: f64 = 1.5;
/// The short-splay station shoots below this inclination first.
const SHORT_CAP_DEG: f64 = -40.0;
/// Tries per splay direction before dropping it (the short station's last
/// try is straight down).
const SPLAY_TRIES: usize = 12;
/// The short-splay station's splays stay below this share of its shortest leg.
const SHORT_LIMIT_FRACTION: f64 = 0.9;

/// How well the surveyor followed the PMLS on-site guidelines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Quality {
    /// Every station is sampled in all directions and reaches its neighbours.
    #[default]
    Good,
    /// One station (the middle main-line one, `A{stations / 2}`, in a
    /// crawl; see [`SyntheticCave::short_station`]) has only short splays at
    /// the near floor, each shorter than 0.9 × its shortest leg, so its
    /// turtle never reaches the next station; the one after it (see
    /// [`SyntheticCave::unsampled_up_station`]) has no splay with positive
    /// inclination, even after noise.
    Bad,
}

/// Reading noise, one standard deviation each (Gaussian, truncated at 3σ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Azimuth error in degrees.
    pub azimuth_deg: f64,
    /// Inclination error in degrees.
    pub inclination_deg: f64,
    /// Distance error in metres.
    pub distance_m: f64,
}

impl Noise {
    /// Perfect readings: shots report the true geometry.
    pub const NONE: Noise = Noise {
        azimuth_deg: 0.0,
        inclination_deg: 0.0,
        distance_m: 0.0,
    };
}

impl Default for Noise {
    /// A calibrated DistoX: 1.5° azimuth, 0.5° inclination, 3 mm distance.
    fn default() -> Self {
        Noise {
            azimuth_deg: 1.5,
            inclination_deg: 0.5,
            distance_m: 0.003,
        }
    }
}

/// What synthetic cave to build. The same spec always gives the same cave.
#[derive(Debug, Clone, PartialEq)]
pub struct CaveSpec {
    /// PRNG seed. The cave's shape depends only on `seed`, `stations`,
    /// `side_stations` and `mean_leg_m`, so a Good and a Bad survey with the
    /// same seed are of the same cave.
    pub seed: u64,
    /// Main-line stations, `A0` … (at least 3).
    pub stations: usize,
    /// Side-passage stations, `B1` … (may be 0; the side passage is there
    /// anyway). Total stations are `stations + side_stations`.
    pub side_stations: usize,
    /// Splays per station.
    pub splays_per_station: usize,
    /// Survey quality.
    pub quality: Quality,
    /// Reading noise.
    pub noise: Noise,
    /// Share of splays that are outliers, 0 to 1.
    pub outlier_rate: f64,
    /// Mean leg length along the centreline in metres (3.7 to 7.3).
    pub mean_leg_m: f64,
}

impl Default for CaveSpec {
    /// 8 main-line stations and 2 in the side passage, 150 splays each,
    /// Good quality, default noise, 1% outliers, 5 m legs.
    fn default() -> Self {
        CaveSpec {
            seed: 1,
            stations: 8,
            side_stations: 2,
            splays_per_station: 150,
            quality: Quality::Good,
            noise: Noise::default(),
            outlier_rate: 0.01,
            mean_leg_m: 5.0,
        }
    }
}

impl CaveSpec {
    /// Roughly the size of the PMLS paper's Bányász Cave survey: 197
    /// stations (195 main-line, 2 side), about 810 m of passage, 310 splays
    /// per station (61,070 splays).
    pub fn banyasz() -> Self {
        CaveSpec {
            seed: 273,
            stations: 195,
            side_stations: 2,
            splays_per_station: 310,
            quality: Quality::Good,
            noise: Noise::default(),
            outlier_rate: 0.01,
            mean_leg_m: 4.1,
        }
    }

    /// Builds the cave and its shots; same as [`SyntheticCave::generate`].
    pub fn generate(&self) -> Result<SyntheticCave, SpecError> {
        SyntheticCave::generate(self)
    }

    fn validate(&self) -> Result<(), SpecError> {
        if self.stations < 3 || self.stations + self.side_stations > MAX_STATIONS {
            return Err(SpecError::Stations {
                main: self.stations,
                side: self.side_stations,
            });
        }
        if self.splays_per_station > MAX_SPLAYS {
            return Err(SpecError::Splays(self.splays_per_station));
        }
        if !(0.0..=1.0).contains(&self.outlier_rate) {
            return Err(SpecError::OutlierRate(self.outlier_rate));
        }
        let n = self.noise;
        let angle_ok = |v: f64| (0.0..=MAX_NOISE_DEG).contains(&v);
        if !angle_ok(n.azimuth_deg)
            || !angle_ok(n.inclination_deg)
            || !(0.0..=MAX_NOISE_M).contains(&n.distance_m)
        {
            return Err(SpecError::Noise(n));
        }
        if !(SPACING_MIN_M..=SPACING_MAX_M).contains(&self.mean_leg_m) {
            return Err(SpecError::MeanLeg(self.mean_leg_m));
        }
        Ok(())
    }
}

/// Why a [`CaveSpec`] cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpecError {
    /// Fewer than 3 main-line stations, or more than 10,000 in all.
    #[error(
        "need 3 to {MAX_STATIONS} stations with at least 3 on the main line, got {main} + {side}"
    )]
    Stations {
        /// Main-line stations asked for.
        main: usize,
        /// Side-passage stations asked for.
        side: usize,
    },
    /// More than 10,000 splays per station.
    #[error("at most {MAX_SPLAYS} splays per station, got {0}")]
    Splays(usize),
    /// Outlier rate outside 0..=1 (or NaN).
    #[error("outlier rate must be within 0 and 1, got {0}")]
    OutlierRate(f64),
    /// Negative, NaN or huge noise (over 10° or 0.5 m).
    #[error("noise must be within 0..=10 degrees and 0..=0.5 m, got {0:?}")]
    Noise(Noise),
    /// Mean leg outside 3.7..=7.3 m.
    #[error("mean leg must be within {SPACING_MIN_M} and {SPACING_MAX_M} m, got {0}")]
    MeanLeg(f64),
}

/// A survey station and where it really is.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueStation {
    /// Station name, `A0` … on the main line, `B1` … in the side passage.
    pub name: String,
    /// Position in metres: east, north, up.
    pub position: [f64; 3],
}

/// A chamber: an ellipsoid of open space on the main line.
#[derive(Debug, Clone, PartialEq)]
pub struct Chamber {
    /// Centre, east/north/up metres.
    pub centre: [f64; 3],
    /// Semi-axes in metres: along the passage (horizontal), across it
    /// (horizontal), vertical.
    pub semi_axes_m: [f64; 3],
}

/// A rock pillar: a vertical solid cylinder standing in a chamber, running
/// from below its floor to above its ceiling.
#[derive(Debug, Clone, PartialEq)]
pub struct Pillar {
    /// Centre of the axis, east/north/up metres.
    pub centre: [f64; 3],
    /// Radius in metres.
    pub radius_m: f64,
    /// Half of the cylinder's height in metres.
    pub half_height_m: f64,
}

/// A synthetic cave: the shots, and the truth to score them against.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticCave {
    /// The spec it was built from.
    pub spec: CaveSpec,
    /// All shots in the order taken: per station (main line, then side
    /// passage), its legs as triples, then its splays.
    pub shots: Vec<ScenarioShot>,
    /// Stations in survey order.
    pub stations: Vec<TrueStation>,
    /// Legs (from, to) in the order they were shot.
    pub legs: Vec<(String, String)>,
    /// Indices into `shots` of the outlier splays.
    pub outliers: Vec<usize>,
    /// Bad quality: the station whose splays are all short.
    pub short_station: Option<String>,
    /// Bad quality: the stations joined to the short one by legs, whose
    /// splays all point away from it.
    pub turned_away_stations: Vec<String>,
    /// Bad quality: the station with no splay of positive inclination.
    pub unsampled_up_station: Option<String>,
    /// Centreline length of the main line and the side passage, in metres.
    pub passage_length_m: f64,
    /// The chambers.
    pub chambers: Vec<Chamber>,
    /// The pillars (one per chamber, unless it would block a leg).
    pub pillars: Vec<Pillar>,
    geometry: Geometry,
}

impl SyntheticCave {
    /// Builds the cave described by `spec` and takes its shots.
    pub fn generate(spec: &CaveSpec) -> Result<SyntheticCave, SpecError> {
        spec.validate()?;
        let layout = Layout::build(spec);
        let mut cave = SyntheticCave {
            spec: spec.clone(),
            shots: Vec::new(),
            stations: layout.stations,
            legs: layout.legs,
            outliers: Vec::new(),
            turned_away_stations: Vec::new(),
            short_station: None,
            unsampled_up_station: None,
            passage_length_m: layout.passage_length_m,
            chambers: layout.chambers,
            pillars: layout.pillars,
            geometry: layout.geometry,
        };
        cave.take_shots();
        Ok(cave)
    }

    /// Signed distance in metres from `point` (east, north, up) to the true
    /// wall: negative in open cave, zero on the wall, positive in rock.
    ///
    /// It is the cave's implicit function divided by the length of its
    /// gradient, so near the wall (the range that matters for scoring) it is
    /// the Euclidean distance to first order: exact at the wall, within
    /// about 1% at 0.3 m and 6% at 1 m. Farther away it is only an estimate.
    /// Not finite input gives NaN.
    pub fn wall_distance(&self, point: [f64; 3]) -> f64 {
        let p = DVec3::from(point);
        let f = self.geometry.value(p);
        let h = GRADIENT_STEP_M;
        let diff = |axis: DVec3| {
            (self.geometry.value(p + axis * h) - self.geometry.value(p - axis * h)) / (2.0 * h)
        };
        let grad = DVec3::new(diff(DVec3::X), diff(DVec3::Y), diff(DVec3::Z));
        f / grad.length().max(MIN_GRADIENT)
    }

    /// Distance in metres along the ray from `origin` in direction `dir`
    /// (any length) to the first wall, within 1 µm. `None` if `origin` is
    /// not in open cave, `dir` is zero or not finite, or the wall is
    /// [`MAX_RANGE_M`] or more away.
    pub fn ray_hit(&self, origin: [f64; 3], dir: [f64; 3]) -> Option<f64> {
        let o = DVec3::from(origin);
        let d = DVec3::from(dir).try_normalize()?;
        if !o.is_finite() {
            return None;
        }
        self.geometry.ray_hit(o, d)
    }

    /// The station called `name`.
    pub fn station(&self, name: &str) -> Option<&TrueStation> {
        self.stations.iter().find(|s| s.name == name)
    }

    /// Where `shot` ends: its station's true position plus the shot's
    /// reported vector. `None` if its station is not in this cave.
    pub fn shot_endpoint(&self, shot: &ScenarioShot) -> Option<[f64; 3]> {
        let from = DVec3::from(self.station(&shot.from)?.position);
        let v = DVec3::from(shot_direction(shot.azimuth_deg, shot.inclination_deg));
        Some((from + v * shot.distance_m).to_array())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_matches_exact_near_the_wall() {
        let cave = SyntheticCave::generate(&CaveSpec {
            splays_per_station: 20,
            ..CaveSpec::default()
        })
        .unwrap();
        let g = &cave.geometry;
        let mut rng = Rng::new(5, 5);
        let mut near = 0;
        for st in &cave.stations {
            let o = DVec3::from(st.position);
            for _ in 0..400 {
                let p = o + random_direction(&mut rng, -1.0, 1.0) * rng.range(0.0, 12.0);
                let fast = g.fast(p);
                let exact = g.exact(p);
                if fast < FAST_BAND_M {
                    assert!((fast - exact).abs() < 1e-12, "{p:?}: {fast} vs {exact}");
                    near += 1;
                } else {
                    assert!(exact >= FAST_BAND_M - 1e-12, "{p:?}: {fast} vs {exact}");
                }
            }
        }
        assert!(near > 1000);
    }

    #[test]
    fn cave_function_is_safe_for_sphere_tracing() {
        // Sphere tracing steps 0.7 |F|: F must change by less than 1/0.7
        // per metre.
        let cave = SyntheticCave::generate(&CaveSpec {
            splays_per_station: 0,
            stations: 30,
            ..CaveSpec::default()
        })
        .unwrap();
        let g = &cave.geometry;
        let mut rng = Rng::new(9, 9);
        let mut worst: f64 = 0.0;
        for st in &cave.stations {
            let o = DVec3::from(st.position);
            for _ in 0..2000 {
                let p = o + random_direction(&mut rng, -1.0, 1.0) * rng.range(0.0, 8.0);
                let q = p + random_direction(&mut rng, -1.0, 1.0) * rng.range(1e-3, 0.2);
                let ratio = (g.value(p) - g.value(q)).abs() / p.distance(q);
                worst = worst.max(ratio);
            }
        }
        assert!(worst < 1.0 / STEP_SAFETY, "F changes {worst} per metre");
    }

    #[test]
    fn rng_streams_differ_and_repeat() {
        let a: Vec<u64> = (0..4).map(|_| Rng::new(1, 0).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(Rng::new(1, 0).next_u64(), Rng::new(1, 1).next_u64());
        assert_ne!(Rng::new(1, 0).next_u64(), Rng::new(2, 0).next_u64());
        let mut r = Rng::new(3, 0);
        let mean: f64 = (0..10_000).map(|_| r.gauss()).sum::<f64>() / 10_000.0;
        assert!(mean.abs() < 0.05);
    }
}
