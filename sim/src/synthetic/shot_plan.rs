//! The shots a surveyor takes in the synthetic cave, in PMLS order: at each
//! station its legs as triples (a backsight triple at a dead end), then the
//! splays cast against the walls in directions spread over the sphere, a
//! few aimed past each neighbour for Good quality, the guidelines broken
//! for Bad; with reading noise and outliers.
//!
//! It plans readings only: the walls are [`super::shape`]'s, the stations
//! [`super::layout`]'s; packets and timing are the device simulator's.

use glam::{DQuat, DVec3};

use super::rng::Rng;
use super::*;
use crate::scenario::ScenarioShot;

impl SyntheticCave {
    pub(super) fn take_shots(&mut self) {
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
    pub(super) fn splays_at(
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
pub(super) enum StationKind {
    Full,
    Short { limit_m: f64 },
    NoUp { z_max: f64 },
}

impl StationKind {
    pub(super) fn allows(self, dir: DVec3) -> bool {
        match self {
            StationKind::NoUp { z_max } => dir.z <= z_max,
            _ => true,
        }
    }
}

/// A leg as three shots: one shared reading error plus a small per-shot
/// repeatability jitter.
pub(super) fn push_leg(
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
pub(super) fn noisy_angles(rng: &mut Rng, dir: DVec3, noise: &Noise) -> (f64, f64) {
    let az_e = noise.azimuth_deg * rng.gauss();
    let inc_e = noise.inclination_deg * rng.gauss();
    reading(dir, az_e, inc_e)
}

/// Azimuth (0..360, clockwise from north) and inclination (-90..=90) of
/// `dir`, with errors added and folded back into range.
pub(super) fn reading(dir: DVec3, az_err: f64, inc_err: f64) -> (f64, f64) {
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
pub(super) fn angles(dir: DVec3) -> (f64, f64) {
    let inc = dir.z.clamp(-1.0, 1.0).asin().to_degrees();
    let az = dir.x.atan2(dir.y).to_degrees();
    (wrap_azimuth(az), inc)
}

pub(super) fn wrap_azimuth(az: f64) -> f64 {
    let a = az.rem_euclid(360.0);
    if a >= 360.0 || !a.is_finite() { 0.0 } else { a }
}

/// Unit vector (east, north, up) for an azimuth (degrees clockwise from
/// north) and an inclination (degrees, up positive): the same arithmetic,
/// operation for operation, as the logger's reading of a 1 m shot, so a
/// synthetic cave's walls and the shots aimed at them agree to the bit.
pub fn shot_direction(azimuth_deg: f64, inclination_deg: f64) -> [f64; 3] {
    let az = azimuth_deg.to_radians();
    let inc = inclination_deg.to_radians();
    let h = inc.cos();
    [h * az.sin(), h * az.cos(), inc.sin()]
}

/// `n` directions spread evenly (a jittered Fibonacci lattice) over the
/// band of the sphere with `z_lo <= z <= z_hi`, turned by a random rotation
/// (any rotation if `rotate_freely`, else about the vertical only).
pub(super) fn spread_directions(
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
pub(super) fn random_direction(rng: &mut Rng, z_lo: f64, z_hi: f64) -> DVec3 {
    let z = rng.range(z_lo, z_hi);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = rng.range(0.0, std::f64::consts::TAU).sin_cos();
    DVec3::new(r * c, r * s, z)
}

pub(super) fn clamp_z(dir: DVec3, z_lo: f64, z_hi: f64) -> DVec3 {
    let z = dir.z.clamp(z_lo, z_hi);
    let h = DVec3::new(dir.x, dir.y, 0.0)
        .try_normalize()
        .unwrap_or(DVec3::X);
    let r = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(h.x * r, h.y * r, z)
}

/// `dir` turned by a random angle of at most `max_rad` in a random sense.
pub(super) fn jitter(rng: &mut Rng, dir: DVec3, max_rad: f64) -> DVec3 {
    let (u, v) = dir.any_orthonormal_pair();
    let (s, c) = rng.range(0.0, std::f64::consts::TAU).sin_cos();
    let angle = max_rad * rng.f64().sqrt();
    let off = (u * c + v * s) * angle.tan();
    (dir + off).try_normalize().unwrap_or(dir)
}

/// A uniformly random rotation (Shoemake's method).
pub(super) fn random_rotation(rng: &mut Rng) -> DQuat {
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
