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

use glam::{DQuat, DVec3};
use thiserror::Error;

use crate::scenario::ScenarioShot;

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
    Stations { main: usize, side: usize },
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

    fn take_shots(&mut self) {
        let quality = self.spec.quality;
        let mid = self.spec.stations / 2;
        let short_idx = (quality == Quality::Bad).then_some(mid);
        let up_idx = (quality == Quality::Bad).then_some(mid + 2);
        let name = |i: usize| self.stations.get(i).map(|s| s.name.clone());
        self.short_station = short_idx.and_then(name);
        self.unsampled_up_station = up_idx.and_then(name);
        let short_name = self.short_station.clone();
        self.turned_away_stations = match &short_name {
            Some(short) => {
                let mut v: Vec<String> = self
                    .legs
                    .iter()
                    .filter_map(|(f, t)| {
                        if f == short {
                            Some(t.clone())
                        } else if t == short {
                            Some(f.clone())
                        } else {
                            None
                        }
                    })
                    .collect();
                v.sort();
                v.dedup();
                v
            }
            None => Vec::new(),
        };
        let short_position = short_name
            .as_deref()
            .and_then(|n| self.station(n))
            .map(|s| DVec3::from(s.position));

        let mut shots = Vec::with_capacity(
            self.stations.len() * (self.spec.splays_per_station + 6) + self.legs.len() * 3,
        );
        let mut outliers = Vec::new();
        for (idx, station) in self.stations.iter().enumerate() {
            let mut rng = Rng::new(self.spec.seed, 1_000 + idx as u64);
            let origin = DVec3::from(station.position);
            let mut neighbours = Vec::new();
            // Where to aim past: the neighbouring stations, except the crawl
            // station of a bad survey (nobody shot into the crawl).
            let mut aim_at = Vec::new();
            for (from, to) in &self.legs {
                let other = if *from == station.name {
                    Some(to)
                } else if *to == station.name {
                    Some(from)
                } else {
                    None
                };
                if let Some(pos) = other.and_then(|n| self.station(n)) {
                    neighbours.push(DVec3::from(pos.position));
                    if short_name.as_deref() != Some(pos.name.as_str()) {
                        aim_at.push(DVec3::from(pos.position));
                    }
                }
            }
            // A station beside the crawl turns its back on it.
            let away = if self.turned_away_stations.contains(&station.name) {
                short_position.and_then(|p| (p - origin).try_normalize())
            } else {
                None
            };
            for (from, to) in &self.legs {
                if *from != station.name {
                    continue;
                }
                if let Some(target) = self.station(to) {
                    let v = DVec3::from(target.position) - origin;
                    push_leg(&mut shots, &mut rng, &self.spec.noise, from, to, v);
                }
            }
            // A dead end: the surveyor first shoots back to the station they
            // came from (a backsight), which says where they now stand.
            if !self.legs.iter().any(|(f, _)| *f == station.name)
                && let Some((back, _)) = self.legs.iter().find(|(_, t)| *t == station.name)
                && let Some(target) = self.station(back)
            {
                let v = DVec3::from(target.position) - origin;
                push_leg(
                    &mut shots,
                    &mut rng,
                    &self.spec.noise,
                    &station.name,
                    back,
                    v,
                );
            }
            let kind = if Some(idx) == short_idx {
                let shortest = neighbours
                    .iter()
                    .map(|n| n.distance(origin))
                    .fold(f64::INFINITY, f64::min);
                StationKind::Short {
                    limit_m: SHORT_LIMIT_FRACTION * shortest,
                }
            } else if Some(idx) == up_idx {
                StationKind::NoUp {
                    z_max: -(3.0 * self.spec.noise.inclination_deg + 0.5)
                        .to_radians()
                        .sin(),
                }
            } else {
                StationKind::Full
            };
            let splays = self.splays_at(&mut rng, origin, &aim_at, kind, away);
            for (true_d, dir, aimed) in splays {
                let mut d = true_d;
                let mut outlier = false;
                if rng.f64() < self.spec.outlier_rate && !aimed {
                    let long_first = !matches!(kind, StationKind::Short { .. }) && rng.f64() < 0.5;
                    let long = (true_d * rng.range(1.5, 3.0)).min(MAX_RANGE_M - 0.1);
                    let short = rng.range(0.2, 0.6);
                    if long_first && long > 1.2 * true_d {
                        d = long;
                        outlier = true;
                    } else if short < 0.7 * true_d {
                        d = short;
                        outlier = true;
                    }
                }
                if outlier {
                    outliers.push(shots.len());
                }
                let (az, inc) = noisy_angles(&mut rng, dir, &self.spec.noise);
                let dist =
                    (d + self.spec.noise.distance_m * rng.gauss()).clamp(0.01, MAX_RANGE_M - 0.01);
                let mut shot = ScenarioShot::splay(&station.name, dist, az, inc);
                shot.roll_deg = rng.range(0.0, 360.0);
                shots.push(shot);
            }
        }
        self.shots = shots;
        self.outliers = outliers;
    }

    /// The true (distance, direction, aimed at a neighbour) of each splay
    /// at one station. Aimed splays are never made outliers.
    fn splays_at(
        &self,
        rng: &mut Rng,
        origin: DVec3,
        neighbours: &[DVec3],
        kind: StationKind,
        away: Option<DVec3>,
    ) -> Vec<(f64, DVec3, bool)> {
        // No splay into the half of the sphere facing `away`'s direction.
        let allowed = |dir: DVec3| kind.allows(dir) && away.is_none_or(|a| dir.dot(a) < 0.0);
        let n = self.spec.splays_per_station;
        let g = &self.geometry;
        let mut out = Vec::with_capacity(n);
        // Splays aimed past the neighbouring stations.
        if !matches!(kind, StationKind::Short { .. }) {
            for nb in neighbours {
                let Some(aim) = (*nb - origin).try_normalize() else {
                    continue;
                };
                let reach = nb.distance(origin);
                if !allowed(aim) {
                    continue;
                }
                for _ in 0..AIMED_PER_NEIGHBOUR {
                    if out.len() >= n {
                        break;
                    }
                    let jittered = jitter(rng, aim, AIM_JITTER_DEG.to_radians());
                    let candidates = [jittered, aim];
                    for dir in candidates {
                        if !allowed(dir) {
                            continue;
                        }
                        if let Some(d) = g.ray_hit(origin, dir).filter(|d| *d > reach + 0.2) {
                            out.push((d, dir, true));
                            break;
                        }
                    }
                }
            }
        }
        let remaining = n.saturating_sub(out.len());
        let (z_lo, z_hi) = match kind {
            StationKind::Full => (-1.0, 1.0),
            StationKind::Short { .. } => (-1.0, SHORT_CAP_DEG.to_radians().sin()),
            StationKind::NoUp { z_max } => (-1.0, z_max),
        };
        let dirs = spread_directions(rng, remaining, z_lo, z_hi, kind == StationKind::Full);
        for first in dirs {
            // Turned away: a direction in the half facing the crawl is
            // drawn again in the other half.
            let redraw = |rng: &mut Rng, d: DVec3| {
                if allowed(d) {
                    return d;
                }
                (0..256)
                    .map(|_| random_direction(rng, z_lo, z_hi))
                    .find(|d| allowed(*d))
                    .unwrap_or(d)
            };
            let first = redraw(rng, first);
            let mut dir = first;
            for attempt in 1..=SPLAY_TRIES {
                let hit = g.ray_hit(origin, dir).filter(|d| *d < MAX_RANGE_M - 0.5);
                let ok = match (hit, kind) {
                    (Some(d), StationKind::Short { limit_m }) => d < limit_m,
                    (Some(_), _) => true,
                    (None, _) => false,
                };
                if let (true, Some(d)) = (ok, hit) {
                    out.push((d, dir, false));
                    break;
                }
                // Retry: the short station turns toward the crawl's floor
                // right below it (about 1.5 m down), the others draw a fresh
                // direction in their region.
                dir = match kind {
                    StationKind::Short { .. } => first
                        .lerp(DVec3::NEG_Z, attempt as f64 / SPLAY_TRIES as f64)
                        .try_normalize()
                        .unwrap_or(DVec3::NEG_Z),
                    _ => {
                        let d = random_direction(rng, z_lo, z_hi);
                        redraw(rng, d)
                    }
                };
            }
        }
        out
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum StationKind {
    Full,
    Short { limit_m: f64 },
    NoUp { z_max: f64 },
}

impl StationKind {
    fn allows(self, dir: DVec3) -> bool {
        match self {
            StationKind::NoUp { z_max } => dir.z <= z_max,
            _ => true,
        }
    }
}

/// A leg as three shots: one shared reading error plus a small per-shot
/// repeatability jitter.
fn push_leg(
    shots: &mut Vec<ScenarioShot>,
    rng: &mut Rng,
    noise: &Noise,
    from: &str,
    to: &str,
    v: DVec3,
) {
    let dist = v.length();
    let dir = v / dist.max(1e-12);
    let az_err = noise.azimuth_deg * rng.gauss();
    let inc_err = noise.inclination_deg * rng.gauss();
    let d_err = noise.distance_m * rng.gauss();
    let jit = |rng: &mut Rng, sigma: f64, cap: f64| {
        (sigma * LEG_JITTER_FRACTION * rng.gauss()).clamp(-cap, cap)
    };
    for _ in 0..3 {
        let az_j = jit(rng, noise.azimuth_deg, LEG_JITTER_MAX_DEG);
        let inc_j = jit(rng, noise.inclination_deg, LEG_JITTER_MAX_DEG);
        let d_j = (noise.distance_m * 0.5 * rng.gauss()).clamp(-LEG_JITTER_MAX_M, LEG_JITTER_MAX_M);
        let (az, inc) = reading(dir, az_err + az_j, inc_err + inc_j);
        shots.push(ScenarioShot {
            from: from.to_string(),
            to: Some(to.to_string()),
            distance_m: (dist + d_err + d_j).clamp(0.01, MAX_RANGE_M - 0.01),
            azimuth_deg: az,
            inclination_deg: inc,
            roll_deg: rng.range(0.0, 360.0),
            backsight: false,
        });
    }
}

/// Azimuth and inclination of `dir` with fresh reading noise.
fn noisy_angles(rng: &mut Rng, dir: DVec3, noise: &Noise) -> (f64, f64) {
    let az_e = noise.azimuth_deg * rng.gauss();
    let inc_e = noise.inclination_deg * rng.gauss();
    reading(dir, az_e, inc_e)
}

/// Azimuth (0..360, clockwise from north) and inclination (-90..=90) of
/// `dir`, with errors added and folded back into range.
fn reading(dir: DVec3, az_err: f64, inc_err: f64) -> (f64, f64) {
    let (mut az, mut inc) = angles(dir);
    az += az_err;
    inc += inc_err;
    if inc > 90.0 {
        inc = 180.0 - inc;
        az += 180.0;
    } else if inc < -90.0 {
        inc = -180.0 - inc;
        az += 180.0;
    }
    (wrap_azimuth(az), inc.clamp(-90.0, 90.0))
}

/// True azimuth and inclination of a unit vector, in degrees.
fn angles(dir: DVec3) -> (f64, f64) {
    let inc = dir.z.clamp(-1.0, 1.0).asin().to_degrees();
    let az = dir.x.atan2(dir.y).to_degrees();
    (wrap_azimuth(az), inc)
}

fn wrap_azimuth(az: f64) -> f64 {
    let a = az.rem_euclid(360.0);
    if a >= 360.0 || !a.is_finite() { 0.0 } else { a }
}

/// Unit vector (east, north, up) for an azimuth (degrees clockwise from
/// north) and an inclination (degrees, up positive).
pub fn shot_direction(azimuth_deg: f64, inclination_deg: f64) -> [f64; 3] {
    let (sa, ca) = azimuth_deg.to_radians().sin_cos();
    let (si, ci) = inclination_deg.to_radians().sin_cos();
    [ci * sa, ci * ca, si]
}

/// `n` directions spread evenly (a jittered Fibonacci lattice) over the
/// band of the sphere with `z_lo <= z <= z_hi`, turned by a random rotation
/// (any rotation if `rotate_freely`, else about the vertical only).
fn spread_directions(
    rng: &mut Rng,
    n: usize,
    z_lo: f64,
    z_hi: f64,
    rotate_freely: bool,
) -> Vec<DVec3> {
    if n == 0 {
        return Vec::new();
    }
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let area = 2.0 * std::f64::consts::PI * (z_hi - z_lo);
    let spacing = (area / n as f64).sqrt();
    let phi0 = rng.range(0.0, std::f64::consts::TAU);
    let rotation = if rotate_freely {
        random_rotation(rng)
    } else {
        DQuat::IDENTITY
    };
    (0..n)
        .map(|i| {
            let z = z_hi - (z_hi - z_lo) * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let (s, c) = (phi0 + golden * i as f64).sin_cos();
            let base = rotation * DVec3::new(r * c, r * s, z);
            let mut dir = jitter(rng, base, 0.35 * spacing);
            if dir.z > z_hi || dir.z < z_lo {
                dir = clamp_z(dir, z_lo, z_hi);
            }
            dir
        })
        .collect()
}

/// A random unit vector with `z_lo <= z <= z_hi` (uniform over the band).
fn random_direction(rng: &mut Rng, z_lo: f64, z_hi: f64) -> DVec3 {
    let z = rng.range(z_lo, z_hi);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = rng.range(0.0, std::f64::consts::TAU).sin_cos();
    DVec3::new(r * c, r * s, z)
}

fn clamp_z(dir: DVec3, z_lo: f64, z_hi: f64) -> DVec3 {
    let z = dir.z.clamp(z_lo, z_hi);
    let h = DVec3::new(dir.x, dir.y, 0.0)
        .try_normalize()
        .unwrap_or(DVec3::X);
    let r = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(h.x * r, h.y * r, z)
}

/// `dir` turned by a random angle of at most `max_rad` in a random sense.
fn jitter(rng: &mut Rng, dir: DVec3, max_rad: f64) -> DVec3 {
    let (u, v) = dir.any_orthonormal_pair();
    let (s, c) = rng.range(0.0, std::f64::consts::TAU).sin_cos();
    let angle = max_rad * rng.f64().sqrt();
    let off = (u * c + v * s) * angle.tan();
    (dir + off).try_normalize().unwrap_or(dir)
}

/// A uniformly random rotation (Shoemake's method).
fn random_rotation(rng: &mut Rng) -> DQuat {
    let (u1, u2, u3) = (rng.f64(), rng.f64(), rng.f64());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    DQuat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    )
    .normalize()
}

// ---------------------------------------------------------------------------
// PRNG: xoshiro256++ seeded through SplitMix64.

#[derive(Debug, Clone)]
struct Rng {
    s: [u64; 4],
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// Independent stream `stream` of seed `seed`.
    fn new(seed: u64, stream: u64) -> Self {
        let mut sm = seed ^ splitmix64(&mut stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let mut s = [0u64; 4];
        for w in &mut s {
            *w = splitmix64(&mut sm);
        }
        if s == [0; 4] {
            s[0] = 1;
        }
        Rng { s }
    }

    fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }

    /// Standard normal (Box–Muller), truncated to ±3.
    fn gauss(&mut self) -> f64 {
        let u1 = 1.0 - self.f64();
        let u2 = self.f64();
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()).clamp(-3.0, 3.0)
    }
}

// ---------------------------------------------------------------------------
// Smooth random functions of arc length.

#[derive(Debug, Clone, PartialEq)]
struct Wave {
    /// (amplitude, angular frequency, phase)
    terms: Vec<(f64, f64, f64)>,
}

impl Wave {
    /// A sum of sines with the given amplitudes and wavelength ranges.
    fn new(rng: &mut Rng, spec: &[(f64, f64, f64)]) -> Self {
        let terms = spec
            .iter()
            .map(|&(amp, lo, hi)| {
                let lambda = rng.range(lo, hi);
                (
                    amp,
                    std::f64::consts::TAU / lambda,
                    rng.range(0.0, std::f64::consts::TAU),
                )
            })
            .collect();
        Wave { terms }
    }

    fn at(&self, s: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(a, w, p)| a * (w * s + p).sin())
            .sum()
    }

    /// Integral from 0 to `s`.
    fn integral(&self, s: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(a, w, p)| a / w * (p.cos() - (w * s + p).cos()))
            .sum()
    }
}

/// A passage centreline sampled every [`SEGMENT_M`], with its cross-section
/// semi-axes (horizontal, vertical) at each vertex.
struct Path {
    verts: Vec<DVec3>,
    half_w: Vec<f64>,
    half_h: Vec<f64>,
}

struct PathShape {
    curvature: &'static [(f64, f64, f64)],
    pitch: &'static [(f64, f64, f64)],
    width: (f64, f64),
    height_max: f64,
}

const MAIN_SHAPE: PathShape = PathShape {
    curvature: &[
        (0.035, 25.0, 45.0),
        (0.02, 60.0, 120.0),
        (0.006, 200.0, 400.0),
    ],
    pitch: &[(0.22, 50.0, 90.0), (0.12, 120.0, 250.0)],
    width: (1.5, 4.0),
    height_max: 4.0,
};

const SIDE_SHAPE: PathShape = PathShape {
    curvature: &[(0.04, 20.0, 40.0), (0.02, 50.0, 90.0)],
    pitch: &[(0.15, 40.0, 80.0)],
    width: (1.5, 2.5),
    height_max: 3.0,
};

impl Path {
    /// A centreline from `start` with initial `heading` (radians clockwise
    /// from north), squeezed to a crawl around arc `crawl` if given.
    fn build(
        rng: &mut Rng,
        shape: &PathShape,
        start: DVec3,
        heading: f64,
        length: f64,
        crawl: Option<f64>,
    ) -> Path {
        let curvature = Wave::new(rng, shape.curvature);
        let pitch = Wave::new(rng, shape.pitch);
        let width = Wave::new(rng, &[(0.6, 40.0, 70.0), (0.4, 90.0, 160.0)]);
        let aspect = Wave::new(rng, &[(1.0, 30.0, 60.0)]);
        let (w_lo, w_hi) = shape.width;
        let count = (length / SEGMENT_M).ceil().max(1.0) as usize + 1;
        let mut verts = Vec::with_capacity(count);
        let mut half_w = Vec::with_capacity(count);
        let mut half_h = Vec::with_capacity(count);
        let mut p = start;
        for k in 0..count {
            let s = k as f64 * SEGMENT_M;
            let a = 0.5 * (w_lo + w_hi) + 0.5 * (w_hi - w_lo) * width.at(s).clamp(-1.0, 1.0);
            let mut b = (a * (0.95 + 0.3 * aspect.at(s))).clamp(1.5, shape.height_max);
            if let Some(c) = crawl {
                let w = (-((s - c) / CRAWL_WIDTH_M).powi(2)).exp();
                b -= (b - CRAWL_HALF_HEIGHT_M).max(0.0) * w;
            }
            verts.push(p);
            half_w.push(a);
            half_h.push(b);
            let sm = s + 0.5 * SEGMENT_M;
            let theta = heading + curvature.integral(sm);
            let psi = pitch.at(sm);
            let dir = DVec3::new(psi.cos() * theta.sin(), psi.cos() * theta.cos(), psi.sin());
            p += dir * SEGMENT_M;
        }
        Path {
            verts,
            half_w,
            half_h,
        }
    }

    fn index(&self, s: f64) -> (usize, f64) {
        let last = self.verts.len().saturating_sub(2);
        let x = (s / SEGMENT_M).max(0.0);
        let k = (x.floor() as usize).min(last);
        (k, (x - k as f64).clamp(0.0, 1.0))
    }

    fn point(&self, s: f64) -> DVec3 {
        let (k, f) = self.index(s);
        self.verts[k].lerp(self.verts[k + 1], f)
    }

    fn tangent(&self, s: f64) -> DVec3 {
        let (k, _) = self.index(s);
        (self.verts[k + 1] - self.verts[k])
            .try_normalize()
            .unwrap_or(DVec3::Y)
    }

    fn heading(&self, s: f64) -> f64 {
        let t = self.tangent(s);
        t.x.atan2(t.y)
    }

    fn segments(&self) -> impl Iterator<Item = Segment> + '_ {
        (0..self.verts.len() - 1).filter_map(|k| {
            Segment::new(
                self.verts[k],
                self.verts[k + 1],
                [self.half_w[k], self.half_w[k + 1]],
                [self.half_h[k], self.half_h[k + 1]],
            )
        })
    }
}

/// Horizontal-ish frame across a direction: (across, up-ish).
fn cross_frame(t: DVec3) -> (DVec3, DVec3) {
    let n = t.cross(DVec3::Z).try_normalize().unwrap_or(DVec3::X);
    let b = n.cross(t).normalize_or(DVec3::Z);
    (n, b)
}

// ---------------------------------------------------------------------------
// Geometry primitives. Each open-space primitive has a 1-Lipschitz-ish
// function that is negative inside it, zero on its surface and never
// exceeds the distance to it.

/// A piece of passage: an elliptic cylinder around a centreline segment
/// with semi-axes interpolated along it and ellipsoidal end caps.
#[derive(Debug, Clone, PartialEq)]
struct Segment {
    p0: DVec3,
    t: DVec3,
    n: DVec3,
    b: DVec3,
    len: f64,
    half_w: [f64; 2],
    half_h: [f64; 2],
    mid: DVec3,
    bound_r2: f64,
}

impl Segment {
    fn new(p0: DVec3, p1: DVec3, half_w: [f64; 2], half_h: [f64; 2]) -> Option<Segment> {
        let v = p1 - p0;
        let len = v.length();
        let t = v.try_normalize()?;
        let (n, b) = cross_frame(t);
        let a_max = half_w[0].max(half_w[1]).max(half_h[0]).max(half_h[1]);
        let m_min = half_w[0].min(half_w[1]).min(half_h[0]).min(half_h[1]);
        let bound = 0.5 * len + a_max * (1.0 + FAST_BAND_M / m_min) + 1e-6;
        Some(Segment {
            p0,
            t,
            n,
            b,
            len,
            half_w,
            half_h,
            mid: p0 + v * 0.5,
            bound_r2: bound * bound,
        })
    }

    fn eval(&self, p: DVec3) -> f64 {
        let d = p - self.p0;
        let along = d.dot(self.t);
        let f = (along / self.len).clamp(0.0, 1.0);
        let a = self.half_w[0] + (self.half_w[1] - self.half_w[0]) * f;
        let b = self.half_h[0] + (self.half_h[1] - self.half_h[0]) * f;
        let m = a.min(b);
        let x = d.dot(self.n) / a;
        let y = d.dot(self.b) / b;
        let z = (along - f * self.len) / m;
        m * ((x * x + y * y + z * z).sqrt() - 1.0)
    }

    fn bound_radius(&self) -> f64 {
        self.bound_r2.sqrt()
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Ellipsoid {
    centre: DVec3,
    axes: [DVec3; 3],
    semi: [f64; 3],
}

impl Ellipsoid {
    fn eval(&self, p: DVec3) -> f64 {
        let d = p - self.centre;
        let m = self.semi[0].min(self.semi[1]).min(self.semi[2]);
        let mut r2 = 0.0;
        for i in 0..3 {
            let c = d.dot(self.axes[i]) / self.semi[i];
            r2 += c * c;
        }
        m * (r2.sqrt() - 1.0)
    }
}

/// Solid rock: vertical capped cylinder. Positive outside it.
#[derive(Debug, Clone, PartialEq)]
struct Column {
    centre: DVec3,
    radius: f64,
    half_height: f64,
}

impl Column {
    fn eval(&self, p: DVec3) -> f64 {
        let d = p - self.centre;
        let radial = (d.x * d.x + d.y * d.y).sqrt() - self.radius;
        radial.max(d.z.abs() - self.half_height)
    }
}

/// Uniform grid over the passage segments, compressed rows.
#[derive(Clone, PartialEq)]
struct Grid {
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn build(segments: &[Segment]) -> Grid {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for s in segments {
            let r = DVec3::splat(s.bound_radius());
            lo = lo.min(s.mid - r);
            hi = hi.max(s.mid + r);
        }
        if segments.is_empty() {
            lo = DVec3::ZERO;
            hi = DVec3::ONE;
        }
        let extent = (hi - lo).max(DVec3::splat(1e-3));
        let mut cell = CELL_M;
        let dims = loop {
            let d = (extent / cell).ceil();
            let dims = [d.x as usize, d.y as usize, d.z as usize];
            if dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]) <= MAX_CELLS {
                break dims;
            }
            cell *= 1.5;
        };
        let total = dims[0] * dims[1] * dims[2];
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (i, s) in segments.iter().enumerate() {
            let r = DVec3::splat(s.bound_radius());
            let c0 = Self::coord(lo, cell, dims, s.mid - r);
            let c1 = Self::coord(lo, cell, dims, s.mid + r);
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        let idx = (z * dims[1] + y) * dims[0] + x;
                        pairs.push((idx as u32, i as u32));
                    }
                }
            }
        }
        pairs.sort_unstable();
        let mut start = vec![0u32; total + 1];
        for &(c, _) in &pairs {
            start[c as usize + 1] += 1;
        }
        for i in 0..total {
            start[i + 1] += start[i];
        }
        Grid {
            origin: lo,
            cell,
            dims,
            start,
            items: pairs.into_iter().map(|(_, s)| s).collect(),
        }
    }

    fn coord(origin: DVec3, cell: f64, dims: [usize; 3], p: DVec3) -> [usize; 3] {
        let q = (p - origin) / cell;
        let c = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n - 1);
        [c(q.x, dims[0]), c(q.y, dims[1]), c(q.z, dims[2])]
    }

    fn items_at(&self, p: DVec3) -> &[u32] {
        let q = (p - self.origin) / self.cell;
        if !(q.x >= 0.0 && q.y >= 0.0 && q.z >= 0.0) {
            return &[];
        }
        let (x, y, z) = (q.x as usize, q.y as usize, q.z as usize);
        if x >= self.dims[0] || y >= self.dims[1] || z >= self.dims[2] {
            return &[];
        }
        let idx = (z * self.dims[1] + y) * self.dims[0] + x;
        match (self.start.get(idx), self.start.get(idx + 1)) {
            (Some(&a), Some(&b)) => self.items.get(a as usize..b as usize).unwrap_or(&[]),
            _ => &[],
        }
    }
}

#[derive(Clone, PartialEq)]
struct Geometry {
    segments: Vec<Segment>,
    chambers: Vec<Ellipsoid>,
    columns: Vec<Column>,
    grid: Grid,
}

impl std::fmt::Debug for Geometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Geometry")
            .field("segments", &self.segments.len())
            .field("chambers", &self.chambers.len())
            .field("columns", &self.columns.len())
            .field("grid_dims", &self.grid.dims)
            .finish()
    }
}

impl Geometry {
    /// The cave function F over every primitive.
    fn exact(&self, p: DVec3) -> f64 {
        let mut open = f64::INFINITY;
        for s in &self.segments {
            open = open.min(s.eval(p));
        }
        self.finish(p, open)
    }

    /// F, through the grid when close enough to the wall.
    fn value(&self, p: DVec3) -> f64 {
        let fast = self.fast(p);
        if fast < FAST_BAND_M {
            fast
        } else {
            self.exact(p)
        }
    }

    /// min(F, FAST_BAND_M): exact below the band, using the grid.
    fn fast(&self, p: DVec3) -> f64 {
        let mut open = FAST_BAND_M;
        for &i in self.grid.items_at(p) {
            if let Some(s) = self.segments.get(i as usize)
                && (p - s.mid).length_squared() < s.bound_r2
            {
                open = open.min(s.eval(p));
            }
        }
        self.finish(p, open)
    }

    fn finish(&self, p: DVec3, mut open: f64) -> f64 {
        for c in &self.chambers {
            open = open.min(c.eval(p));
        }
        for c in &self.columns {
            open = open.max(-c.eval(p));
        }
        open
    }

    fn ray_hit(&self, o: DVec3, d: DVec3) -> Option<f64> {
        let mut g = self.fast(o);
        if g >= 0.0 {
            return None;
        }
        let mut t = 0.0;
        for _ in 0..MAX_STEPS {
            let next = (t + (STEP_SAFETY * -g).max(MIN_STEP_M)).min(MAX_RANGE_M);
            let g_next = self.fast(o + d * next);
            if g_next >= 0.0 {
                let (mut lo, mut hi) = (t, next);
                while hi - lo > HIT_TOLERANCE_M {
                    let mid = 0.5 * (lo + hi);
                    if self.fast(o + d * mid) >= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                let hit = 0.5 * (lo + hi);
                return (hit < MAX_RANGE_M).then_some(hit);
            }
            if next >= MAX_RANGE_M {
                return None;
            }
            t = next;
            g = g_next;
        }
        None
    }
}

// ---------------------------------------------------------------------------
// Layout: passages, stations, chambers, pillars.

struct Layout {
    stations: Vec<TrueStation>,
    legs: Vec<(String, String)>,
    passage_length_m: f64,
    chambers: Vec<Chamber>,
    pillars: Vec<Pillar>,
    geometry: Geometry,
}

impl Layout {
    fn build(spec: &CaveSpec) -> Layout {
        let mut rng = Rng::new(spec.seed, 0);
        let n = spec.stations;
        let half = (spec.mean_leg_m - SPACING_MIN_M)
            .min(SPACING_MAX_M - spec.mean_leg_m)
            .min(0.9);
        let spacing = |rng: &mut Rng| rng.range(spec.mean_leg_m - half, spec.mean_leg_m + half);

        // Main line.
        let mut arcs = Vec::with_capacity(n);
        let mut s = rng.range(3.0, 5.0);
        for _ in 0..n {
            arcs.push(s);
            s += spacing(&mut rng);
        }
        let main_len = arcs[n - 1] + rng.range(5.0, 8.0);
        let heading = rng.range(0.0, std::f64::consts::TAU);
        let main = Path::build(
            &mut rng,
            &MAIN_SHAPE,
            DVec3::ZERO,
            heading,
            main_len,
            Some(arcs[n / 2]),
        );

        // Side passage from A3 (or the last station of a short line).
        let branch_from = 3.min(n - 1);
        let side = if rng.f64() < 0.5 { -1.0 } else { 1.0 };
        let turn = side * rng.range(50f64, 100.0).to_radians();
        let mut side_arcs = Vec::with_capacity(spec.side_stations);
        let mut s = rng.range(5.0, 7.0);
        for _ in 0..spec.side_stations {
            side_arcs.push(s);
            s += spacing(&mut rng);
        }
        let side_len = side_arcs
            .last()
            .map_or(rng.range(8.0, 15.0), |last| last + rng.range(4.0, 7.0));
        let mut side_rng = Rng::new(spec.seed, 1);
        let branch_start = main.point(arcs[branch_from]);
        let branch = Path::build(
            &mut side_rng,
            &SIDE_SHAPE,
            branch_start,
            main.heading(arcs[branch_from]) + turn,
            side_len,
            None,
        );

        // Chambers between two main-line stations away from the branch,
        // each with a pillar on the side away from the side passage.
        let count = 1 + (n - 1) / STATIONS_PER_CHAMBER;
        let mut chambers = Vec::new();
        let mut ellipsoids = Vec::new();
        let mut columns = Vec::new();
        let mut used = Vec::new();
        for k in 0..count {
            let want = ((k as f64 + 0.75) / count as f64 * (n - 2) as f64).round() as usize;
            // Not at the branch, nor within a leg of the crawl.
            let mid = n / 2;
            let allowed = |c: usize| {
                c + 1 < n
                    && c + 1 != branch_from
                    && c != branch_from
                    && (c + 2 < mid || c > mid + 1)
                    && !used.contains(&c)
            };
            let Some(c) = (0..n)
                .flat_map(|d| [want.checked_add(d), want.checked_sub(d)])
                .flatten()
                .find(|&c| allowed(c))
            else {
                continue;
            };
            used.push(c);
            let s_mid = 0.5 * (arcs[c] + arcs[c + 1]);
            let centre = main.point(s_mid);
            let t = main.tangent(s_mid);
            let along = DVec3::new(t.x, t.y, 0.0)
                .try_normalize()
                .unwrap_or(DVec3::Y);
            let across = along.cross(DVec3::Z);
            let semi = [
                rng.range(6.0, 9.0),
                rng.range(5.5, 7.0),
                rng.range(3.5, 5.0),
            ];
            ellipsoids.push(Ellipsoid {
                centre,
                axes: [along, across, DVec3::Z],
                semi,
            });
            chambers.push(Chamber {
                centre: centre.to_array(),
                semi_axes_m: semi,
            });
            // `across` is to the right of the heading; the branch turned by
            // `turn` (positive = clockwise = right).
            let pillar_side = -side;
            let offset = rng.range(0.5, 0.6) * semi[1];
            columns.push(Column {
                centre: centre + across * (pillar_side * offset),
                radius: rng.range(0.5, 0.9),
                half_height: semi[2] + 3.0,
            });
        }

        let mut segments: Vec<Segment> = main.segments().collect();
        segments.extend(branch.segments());
        let passage_length_m = main_len.ceil() + side_len.ceil();

        let grid = Grid::build(&segments);
        let mut geometry = Geometry {
            segments,
            chambers: ellipsoids,
            columns,
            grid,
        };

        // Stations, with a small offset from the centreline.
        let mut stations = Vec::with_capacity(n + spec.side_stations);
        let mut place = |rng: &mut Rng, path: &Path, s: f64, name: String| {
            let (across, up) = cross_frame(path.tangent(s));
            let off = across * rng.range(-STATION_OFFSET_M, STATION_OFFSET_M)
                + up * rng.range(-STATION_OFFSET_M, 0.5 * STATION_OFFSET_M);
            stations.push(TrueStation {
                name,
                position: (path.point(s) + off).to_array(),
            });
        };
        for (i, &s) in arcs.iter().enumerate() {
            place(&mut rng, &main, s, format!("A{i}"));
        }
        for (i, &s) in side_arcs.iter().enumerate() {
            place(&mut side_rng, &branch, s, format!("B{}", i + 1));
        }
        let mut legs = Vec::with_capacity(stations.len());
        for i in 0..n - 1 {
            legs.push((format!("A{i}"), format!("A{}", i + 1)));
            if i == branch_from && spec.side_stations > 0 {
                legs.push((format!("A{i}"), "B1".to_string()));
            }
        }
        if branch_from == n - 1 && spec.side_stations > 0 {
            legs.push((format!("A{branch_from}"), "B1".to_string()));
        }
        for i in 1..spec.side_stations {
            legs.push((format!("B{i}"), format!("B{}", i + 1)));
        }

        // Drop any pillar that would come within 0.5 m of a leg.
        let position = |name: &str| {
            stations
                .iter()
                .find(|s| s.name == name)
                .map(|s| DVec3::from(s.position))
        };
        let blocks = |col: &Column| {
            legs.iter().any(|(a, b)| match (position(a), position(b)) {
                (Some(pa), Some(pb)) => {
                    let steps = (pa.distance(pb) / 0.1).ceil().max(1.0) as usize;
                    (0..=steps).any(|i| col.eval(pa.lerp(pb, i as f64 / steps as f64)) < 0.5)
                }
                _ => false,
            })
        };
        let keep: Vec<bool> = geometry.columns.iter().map(|c| !blocks(c)).collect();
        let columns: Vec<Column> = std::mem::take(&mut geometry.columns)
            .into_iter()
            .zip(&keep)
            .filter_map(|(c, &k)| k.then_some(c))
            .collect();
        let pillars = columns
            .iter()
            .map(|c| Pillar {
                centre: c.centre.to_array(),
                radius_m: c.radius,
                half_height_m: c.half_height,
            })
            .collect();

        geometry.columns = columns;
        Layout {
            stations,
            legs,
            passage_length_m,
            chambers,
            pillars,
            geometry,
        }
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
