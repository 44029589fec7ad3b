//! The gaps in a turtle's sampling: its largest empty caps of directions,
//! kept up to date splay by splay.

use glam::DVec3;

use super::*;

impl Turtle {
    /// Gaps in the sampling: the largest empty spherical caps among the
    /// splay directions (no splay within the cap), largest first, as (solid
    /// angle in steradians, direction of the cap's centre); at most `max`,
    /// not overlapping. A cap holding the zero-shot direction is the wall,
    /// not a gap, and is left out.
    pub fn empty_caps(&self, max: usize) -> Vec<(f64, DVec3)> {
        if !self
            .splays
            .iter()
            .any(|(_, p)| self.hull.vertices()[*p] != DVec3::ZERO)
        {
            return Vec::new();
        }
        // The nearest splay's angle (as a cosine) for a fixed spread of
        // probe directions.
        let probes = cap_probes();
        let mut nearest: Vec<(f64, DVec3)> = self
            .cap_nearest()
            .iter()
            .zip(&probes.dirs)
            .map(|(&c, &p)| (c, p))
            .collect();
        let mut out = Vec::new();
        while out.len() < max {
            let Some(&(cos, centre)) = nearest.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
                break;
            };
            let cos = cos.clamp(-1.0, 1.0);
            if cos >= 0.9999 {
                break;
            }
            let sr = 2.0 * std::f64::consts::PI * (1.0 - cos);
            let wall = self.zero_shot.is_some_and(|z| z.dot(centre) >= cos);
            if !wall {
                out.push((sr, centre));
            }
            // Probes inside this cap cannot centre another.
            nearest.retain(|(_, p)| p.dot(centre) < cos);
        }
        out
    }

    /// Per probe of [`cap_probes`]: the cosine of the angle to the nearest
    /// splay direction (−1 with none), worked out once and then kept up to
    /// date splay by splay ([`Turtle::add_splay`]).
    fn cap_nearest(&self) -> &[f64] {
        self.cap_nearest.get_or_init(|| {
            let vertices = self.hull.vertices();
            let mut seen = vec![false; vertices.len()];
            let dirs = self.splays.iter().filter_map(|&(_, p)| {
                // Duplicates share one point: it counts once.
                let first = !std::mem::replace(&mut seen[p], true);
                first.then(|| vertices[p])
            });
            nearest_of(dirs)
        })
    }

    /// Works out what [`Turtle::empty_caps`] needs now rather than at its
    /// first call (a solid does, so that the first shot after a field is
    /// built costs what the others do).
    pub(in crate::geometry) fn prepare_caps(&self) {
        self.cap_nearest();
    }
}

/// The probe directions of [`Turtle::empty_caps`], made once: by
/// coordinate, so that the sweep of one new splay ([`nearest_with`]) runs
/// on whole lanes, and each probe's sweep order over the cells of
/// [`SweepCells`].
pub(super) struct CapProbes {
    dirs: Vec<DVec3>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// Per probe, every cell of [`SweepCells`], nearest first: probe `i`'s
    /// are `order[i * SWEEP_CELLS..(i + 1) * SWEEP_CELLS]`, and beside each
    /// in `bound` its [`SweepCells::bound`] for the probe, so no direction
    /// in it or in a cell after it has a larger cosine with the probe.
    order: Vec<u8>,
    bound: Vec<f32>,
}

pub(super) fn cap_probes() -> &'static CapProbes {
    static PROBES: std::sync::OnceLock<CapProbes> = std::sync::OnceLock::new();
    PROBES.get_or_init(|| {
        let dirs = sphere_directions(1500);
        let cells = SweepCells::new();
        let mut order = Vec::with_capacity(dirs.len() * SWEEP_CELLS);
        let mut bound = Vec::with_capacity(dirs.len() * SWEEP_CELLS);
        let mut by_cell: Vec<(f32, u8)> = Vec::with_capacity(SWEEP_CELLS);
        for &p in &dirs {
            by_cell.clear();
            by_cell.extend((0..SWEEP_CELLS).map(|c| (cells.bound(c, p), c as u8)));
            by_cell.sort_by(|a, b| b.0.total_cmp(&a.0));
            order.extend(by_cell.iter().map(|&(_, c)| c));
            bound.extend(by_cell.iter().map(|&(b, _)| b));
        }
        CapProbes {
            x: dirs.iter().map(|d| d.x).collect(),
            y: dirs.iter().map(|d| d.y).collect(),
            z: dirs.iter().map(|d| d.z).collect(),
            dirs,
            order,
            bound,
        }
    })
}

/// Cells per edge of a side of [`SweepCells`]' cube.
const SWEEP_SIDE: usize = 6;

/// Cells of [`SweepCells`].
const SWEEP_CELLS: usize = 6 * SWEEP_SIDE * SWEEP_SIDE;

/// A cube map of directions that sorts a turtle's splay directions for
/// the nearest-splay sweep: each cell a spherical quadrilateral (the
/// directions through one square of a side of the cube), with the
/// direction through the square's middle and the largest angle from it to
/// any direction in the cell.
pub(super) struct SweepCells {
    /// Per cell: the middle direction, and the cosine and sine of its
    /// angular radius (widened a little for rounding).
    middle: Vec<DVec3>,
    cos_radius: Vec<f64>,
    sin_radius: Vec<f64>,
}

impl SweepCells {
    fn new() -> SweepCells {
        let n = SWEEP_SIDE as f64;
        let mut cells = SweepCells {
            middle: Vec::with_capacity(SWEEP_CELLS),
            cos_radius: Vec::with_capacity(SWEEP_CELLS),
            sin_radius: Vec::with_capacity(SWEEP_CELLS),
        };
        for side in 0..6 {
            let (axis, u, v) = side_axes(side);
            // Through the side's point at (a, b) in [-1, 1]².
            let through = |a: f64, b: f64| (axis + u * a + v * b).normalize();
            for i in 0..SWEEP_SIDE {
                for j in 0..SWEEP_SIDE {
                    let (a0, a1) = (2.0 * i as f64 / n - 1.0, 2.0 * (i + 1) as f64 / n - 1.0);
                    let (b0, b1) = (2.0 * j as f64 / n - 1.0, 2.0 * (j + 1) as f64 / n - 1.0);
                    let middle = through((a0 + a1) / 2.0, (b0 + b1) / 2.0);
                    // The cell is the geodesic hull of its corners and lies
                    // in a cap smaller than a hemisphere, so no direction
                    // in it is farther from the middle than a corner.
                    let radius = [(a0, b0), (a0, b1), (a1, b0), (a1, b1)]
                        .into_iter()
                        .map(|(a, b)| middle.dot(through(a, b)).clamp(-1.0, 1.0).acos())
                        .fold(0.0, f64::max)
                        + 1e-6;
                    cells.middle.push(middle);
                    cells.cos_radius.push(radius.cos());
                    cells.sin_radius.push(radius.sin());
                }
            }
        }
        cells
    }

    /// The cell of direction `d` (not zero; any length).
    fn of(d: DVec3) -> usize {
        super::locator::cube_cell::<SWEEP_SIDE>(d)
    }

    /// At least the largest cosine of the angle between unit direction `p`
    /// and any unit direction in cell `c` (2 where `p` is within the
    /// cell's radius of its middle): the cosine of the angle to the middle
    /// less the radius, plus 1e-6, which is far more than the rounding of
    /// this and of a dot product of unit vectors.
    fn bound(&self, c: usize, p: DVec3) -> f32 {
        let cos = p.dot(self.middle[c]).clamp(-1.0, 1.0);
        if cos >= self.cos_radius[c] {
            return 2.0;
        }
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        // cos(angle − radius), the angle being larger than the radius; the
        // margin is also far more than an f32's rounding near 1.
        let b = cos * self.cos_radius[c] + sin * self.sin_radius[c] + 1e-6;
        b as f32
    }
}

/// Side `side` of the cube (+x, −x, +y, −y, +z, −z): its outward axis and
/// the two axes across it, in the order [`SweepCells::of`] reads them
/// ([`super::locator::cube_cell`]).
fn side_axes(side: usize) -> (DVec3, DVec3, DVec3) {
    let sign = if side.is_multiple_of(2) { 1.0 } else { -1.0 };
    match side / 2 {
        0 => (DVec3::X * sign, DVec3::Y, DVec3::Z),
        1 => (DVec3::Y * sign, DVec3::X, DVec3::Z),
        _ => (DVec3::Z * sign, DVec3::X, DVec3::Y),
    }
}

/// Every probe's nearest cosine to the splay directions `dirs` (−1 with
/// none; the station's own point, the zero vector, is no splay direction),
/// the same bit for bit as [`nearest_with`] taking them one by one: the
/// directions are sorted into the cells of [`SweepCells`], and each probe
/// sweeps the cells nearest first and stops at the first cell whose bound
/// is below the best so far (no direction in it or in a cell after it can
/// be nearer). The maximum over directions that include the nearest one
/// is the same value, and each dot product is [`nearest_with`]'s.
fn nearest_of(dirs: impl Iterator<Item = DVec3>) -> Vec<f64> {
    let probes = cap_probes();
    let dirs: Vec<(usize, DVec3)> = dirs
        .filter(|&d| d != DVec3::ZERO)
        .map(|d| (SweepCells::of(d), d))
        .collect();
    // The directions by cell: cell `c`'s are `start[c]..start[c + 1]`.
    let (by_cell, start) = crate::geometry::buckets::by_key(&dirs, SWEEP_CELLS, |&(c, _)| c);
    let sorted: Vec<DVec3> = by_cell.into_iter().map(|(_, d)| d).collect();
    let rows = probes.order.chunks_exact(SWEEP_CELLS);
    let bounds = probes.bound.chunks_exact(SWEEP_CELLS);
    probes
        .dirs
        .iter()
        .zip(rows.zip(bounds))
        .map(|(&p, (order, bound))| {
            let mut best = -1.0f64;
            for (&c, &b) in order.iter().zip(bound) {
                if f64::from(b) < best {
                    break;
                }
                let c = c as usize;
                for d in &sorted[start[c]..start[c + 1]] {
                    best = best.max(d.dot(p));
                }
            }
            best
        })
        .collect()
}

/// Takes splay direction `d` into every probe's nearest cosine (the
/// station's own point, the zero vector, is no splay direction). The dot
/// product is `DVec3::dot`'s, term by term in its order, and the maximum
/// `f64::max`, so the result is the same bit for bit in whatever order
/// the splays come.
pub(super) fn nearest_with(nearest: &mut [f64], d: DVec3) {
    if d == DVec3::ZERO {
        return;
    }
    let p = cap_probes();
    for (((n, x), y), z) in nearest.iter_mut().zip(&p.x).zip(&p.y).zip(&p.z) {
        *n = n.max((d.x * x) + (d.y * y) + (d.z * z));
    }
}

/// A fixed spread of unit directions (a Fibonacci sphere).
pub fn sphere_directions(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every probe's nearest cosine, one direction at a time over every
    /// probe.
    fn brute_force(dirs: &[DVec3]) -> Vec<f64> {
        let mut nearest = vec![-1.0; cap_probes().dirs.len()];
        for &d in dirs {
            nearest_with(&mut nearest, d);
        }
        nearest
    }

    #[test]
    fn the_cell_sweep_finds_what_every_probe_against_every_splay_finds() {
        let ball = sphere_directions(310);
        // A wall station's half, a tight bunch (the rest one big gap), a
        // few directions, directions on the cube map's edges and corners,
        // and none.
        let upper: Vec<DVec3> = ball.iter().copied().filter(|d| d.z > 0.05).collect();
        let bunch: Vec<DVec3> = sphere_directions(2000)
            .into_iter()
            .filter(|d| d.x > 0.97)
            .collect();
        let few = vec![DVec3::X, DVec3::new(0.0, 0.6, -0.8), -DVec3::Y];
        let edges: Vec<DVec3> = [
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(-1.0, 1.0, -1.0),
            DVec3::new(0.0, -1.0, 1.0),
            DVec3::new(1.0, 1.0 / 3.0, 0.0),
        ]
        .map(DVec3::normalize)
        .into();
        for dirs in [ball, upper, bunch, few, edges, Vec::new()] {
            let want = brute_force(&dirs);
            let got = nearest_of(dirs.iter().copied().chain([DVec3::ZERO]));
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(
                    g.to_bits(),
                    w.to_bits(),
                    "{} splays: {g} vs {w}",
                    dirs.len()
                );
            }
        }
    }

    #[test]
    fn splays_added_keep_the_nearest_cosines_of_a_turtle_built_with_them() {
        let dirs = sphere_directions(200);
        let lower: Vec<DVec3> = dirs.iter().copied().filter(|d| d.z < 0.3).collect();
        let upper: Vec<DVec3> = dirs
            .iter()
            .copied()
            .filter(|d| d.z >= 0.3)
            .take(5)
            .collect();
        let hedgehog = |v: &[DVec3]| Hedgehog {
            station: "1".into(),
            position: DVec3::ZERO,
            zero_shot: None,
            splays: v
                .iter()
                .enumerate()
                .map(|(i, d)| SplayVector {
                    shot: ShotRowId(i as i64),
                    vector: *d * 2.0,
                })
                .collect(),
        };
        let mut grown = Turtle::new(&hedgehog(&lower)).unwrap();
        grown.prepare_caps();
        for (k, d) in upper.iter().enumerate() {
            grown
                .add_splay(SplayVector {
                    shot: ShotRowId(1000 + k as i64),
                    vector: *d * 2.0,
                })
                .unwrap();
        }
        let all: Vec<DVec3> = lower.iter().chain(&upper).copied().collect();
        let built = Turtle::new(&hedgehog(&all)).unwrap();
        let (a, b) = (grown.cap_nearest(), built.cap_nearest());
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    #[test]
    fn every_direction_of_a_cell_is_within_its_bound() {
        let cells = SweepCells::new();
        let dirs = sphere_directions(20000);
        for p in sphere_directions(300) {
            for &d in &dirs {
                let c = SweepCells::of(d);
                assert!(p.dot(d) <= f64::from(cells.bound(c, p)), "{p} {d}");
            }
        }
    }
}
