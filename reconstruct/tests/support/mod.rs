//! Synthetic caves with known walls for the reconstruction's tests: an
//! implicit solid, stations inside it, splays cast from them (the first
//! wall each ray meets), their turtles (the convex hull of the unit
//! directions, by brute force, with the vertices put back at the
//! measured lengths), and points sampled on the true wall by other rays.
//! Nothing here calls the crate's code under test except its input types.
#![allow(dead_code)]

use glam::DVec3;
use reconstruct::{Input, SplayPoint, StationTurtle};

/// A small deterministic generator (SplitMix64).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A direction uniform on the sphere.
    pub fn direction(&mut self) -> DVec3 {
        let z = 2.0 * self.next_f64() - 1.0;
        let a = std::f64::consts::TAU * self.next_f64();
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * a.cos(), r * a.sin(), z)
    }
}

/// A solid by its inside test.
pub trait Solid {
    fn inside(&self, p: DVec3) -> bool;
}

/// The ellipsoid x²/a² + y²/b² + z²/c² < 1.
pub struct Ellipsoid(pub DVec3);

impl Solid for Ellipsoid {
    fn inside(&self, p: DVec3) -> bool {
        (p / self.0).length_squared() < 1.0
    }
}

/// A bent tube: every point within `radius` of a polyline.
pub struct Tube {
    pub path: Vec<DVec3>,
    pub radius: f64,
}

impl Solid for Tube {
    fn inside(&self, p: DVec3) -> bool {
        self.path.windows(2).any(|w| {
            let (a, b) = (w[0], w[1]);
            let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            (a + (b - a) * t).distance(p) < self.radius
        })
    }
}

/// Where the ray from `s` (inside) along unit `d` first leaves the solid.
pub fn cast(solid: &dyn Solid, s: DVec3, d: DVec3) -> DVec3 {
    assert!(solid.inside(s), "station {s} is outside");
    let step = 0.02;
    let mut t = 0.0;
    while solid.inside(s + d * (t + step)) {
        t += step;
        assert!(t < 1000.0, "no wall along {d}");
    }
    let (mut lo, mut hi) = (t, t + step);
    for _ in 0..50 {
        let m = 0.5 * (lo + hi);
        if solid.inside(s + d * m) {
            lo = m;
        } else {
            hi = m;
        }
    }
    s + d * (0.5 * (lo + hi))
}

/// The faces of the convex hull of unit directions (general position),
/// counter-clockwise seen from outside, by testing every triple.
pub fn hull(dirs: &[DVec3]) -> Vec<[u32; 3]> {
    let n = dirs.len();
    let mut faces = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let nrm = (dirs[j] - dirs[i]).cross(dirs[k] - dirs[i]);
                let (mut pos, mut neg) = (false, false);
                for (l, d) in dirs.iter().enumerate() {
                    if l == i || l == j || l == k {
                        continue;
                    }
                    let s = nrm.dot(*d - dirs[i]);
                    pos |= s > 0.0;
                    neg |= s < 0.0;
                    if pos && neg {
                        break;
                    }
                }
                if !pos {
                    faces.push([i as u32, j as u32, k as u32]);
                } else if !neg {
                    faces.push([i as u32, k as u32, j as u32]);
                }
            }
        }
    }
    // A closed triangulated sphere has 2n − 4 faces.
    assert_eq!(faces.len(), 2 * n - 4, "directions not in general position");
    faces
}

/// A synthetic survey: its input and the wall points for scoring.
pub struct Survey {
    pub input: Input,
    pub stations: Vec<DVec3>,
    pub wall: Vec<DVec3>,
}

/// Splays from each station (`per_station` random directions), the
/// turtles, and `wall_points` points on the true wall hit by other rays
/// from the stations.
pub fn survey(
    solid: &dyn Solid,
    stations: &[DVec3],
    per_station: usize,
    wall_points: usize,
    seed: u64,
) -> Survey {
    let mut rng = Rng::new(seed);
    let mut input = Input::default();
    for (si, &s) in stations.iter().enumerate() {
        let dirs: Vec<DVec3> = (0..per_station).map(|_| rng.direction()).collect();
        let points: Vec<DVec3> = dirs.iter().map(|&d| cast(solid, s, d)).collect();
        let triangles = hull(&dirs);
        for &p in &points {
            input.splays.push(SplayPoint {
                station: si,
                point: p,
            });
        }
        input.stations.push(StationTurtle {
            position: s,
            vertices: points,
            triangles,
        });
    }
    let mut wall = Vec::with_capacity(wall_points);
    for k in 0..wall_points {
        let s = stations[k % stations.len()];
        wall.push(cast(solid, s, rng.direction()));
    }
    Survey {
        input,
        stations: stations.to_vec(),
        wall,
    }
}

/// The `q`-quantile of `v` (sorted copy).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

/// The fraction of `v` at most `limit`.
pub fn share_within(v: &[f64], limit: f64) -> f64 {
    v.iter().filter(|&&d| d <= limit).count() as f64 / v.len() as f64
}

/// A geodesic sphere: the icosahedron's faces cut in four `levels` times,
/// the vertices pushed onto the unit sphere (a closed star-shaped
/// triangulation, counter-clockwise seen from outside).
pub fn icosphere(levels: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(f.len() * 4);
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<DVec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                v.len() as u32 - 1
            })
        };
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    (v, f)
}

/// A ball's turtle: the geodesic sphere of radius `r` around `c`.
pub fn ball_turtle(c: DVec3, r: f64, levels: usize) -> StationTurtle {
    let (v, f) = icosphere(levels);
    StationTurtle {
        position: c,
        vertices: v.iter().map(|d| c + *d * r).collect(),
        triangles: f,
    }
}
