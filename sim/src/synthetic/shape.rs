//! The cave's shape as an implicit surface: passage centrelines (smooth
//! waves), tube segments with elliptical cross-sections, chambers
//! (ellipsoids) and pillars (columns), combined into one signed distance
//! function (negative inside the cave), a uniform grid that finds the
//! pieces near a point, and ray marching (sphere tracing) to the wall.
//!
//! It knows nothing of stations or shots: [`super::layout`] places those.

use glam::DVec3;

use super::rng::Rng;
use super::*;

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Wave {
    /// (amplitude, angular frequency, phase)
    pub(super) terms: Vec<(f64, f64, f64)>,
}

impl Wave {
    /// A sum of sines with the given amplitudes and wavelength ranges.
    pub(super) fn new(rng: &mut Rng, spec: &[(f64, f64, f64)]) -> Self {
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

    pub(super) fn at(&self, s: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(a, w, p)| a * (w * s + p).sin())
            .sum()
    }

    /// Integral from 0 to `s`.
    pub(super) fn integral(&self, s: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(a, w, p)| a / w * (p.cos() - (w * s + p).cos()))
            .sum()
    }
}

/// A passage centreline sampled every [`SEGMENT_M`], with its cross-section
/// semi-axes (horizontal, vertical) at each vertex.
pub(super) struct Path {
    pub(super) verts: Vec<DVec3>,
    pub(super) half_w: Vec<f64>,
    pub(super) half_h: Vec<f64>,
}

pub(super) struct PathShape {
    pub(super) curvature: &'static [(f64, f64, f64)],
    pub(super) pitch: &'static [(f64, f64, f64)],
    pub(super) width: (f64, f64),
    pub(super) height_max: f64,
}

pub(super) const MAIN_SHAPE: PathShape = PathShape {
    curvature: &[
        (0.035, 25.0, 45.0),
        (0.02, 60.0, 120.0),
        (0.006, 200.0, 400.0),
    ],
    pitch: &[(0.22, 50.0, 90.0), (0.12, 120.0, 250.0)],
    width: (1.5, 4.0),
    height_max: 4.0,
};

pub(super) const SIDE_SHAPE: PathShape = PathShape {
    curvature: &[(0.04, 20.0, 40.0), (0.02, 50.0, 90.0)],
    pitch: &[(0.15, 40.0, 80.0)],
    width: (1.5, 2.5),
    height_max: 3.0,
};

impl Path {
    /// A centreline from `start` with initial `heading` (radians clockwise
    /// from north), squeezed to a crawl around arc `crawl` if given.
    pub(super) fn build(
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

    pub(super) fn index(&self, s: f64) -> (usize, f64) {
        let last = self.verts.len().saturating_sub(2);
        let x = (s / SEGMENT_M).max(0.0);
        let k = (x.floor() as usize).min(last);
        (k, (x - k as f64).clamp(0.0, 1.0))
    }

    pub(super) fn point(&self, s: f64) -> DVec3 {
        let (k, f) = self.index(s);
        self.verts[k].lerp(self.verts[k + 1], f)
    }

    pub(super) fn tangent(&self, s: f64) -> DVec3 {
        let (k, _) = self.index(s);
        (self.verts[k + 1] - self.verts[k])
            .try_normalize()
            .unwrap_or(DVec3::Y)
    }

    pub(super) fn heading(&self, s: f64) -> f64 {
        let t = self.tangent(s);
        t.x.atan2(t.y)
    }

    pub(super) fn segments(&self) -> impl Iterator<Item = Segment> + '_ {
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
pub(super) fn cross_frame(t: DVec3) -> (DVec3, DVec3) {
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
pub(super) struct Segment {
    pub(super) p0: DVec3,
    pub(super) t: DVec3,
    pub(super) n: DVec3,
    pub(super) b: DVec3,
    pub(super) len: f64,
    pub(super) half_w: [f64; 2],
    pub(super) half_h: [f64; 2],
    pub(super) mid: DVec3,
    pub(super) bound_r2: f64,
}

impl Segment {
    pub(super) fn new(p0: DVec3, p1: DVec3, half_w: [f64; 2], half_h: [f64; 2]) -> Option<Segment> {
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

    pub(super) fn eval(&self, p: DVec3) -> f64 {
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

    pub(super) fn bound_radius(&self) -> f64 {
        self.bound_r2.sqrt()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Ellipsoid {
    pub(super) centre: DVec3,
    pub(super) axes: [DVec3; 3],
    pub(super) semi: [f64; 3],
}

impl Ellipsoid {
    pub(super) fn eval(&self, p: DVec3) -> f64 {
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
pub(super) struct Column {
    pub(super) centre: DVec3,
    pub(super) radius: f64,
    pub(super) half_height: f64,
}

impl Column {
    pub(super) fn eval(&self, p: DVec3) -> f64 {
        let d = p - self.centre;
        let radial = (d.x * d.x + d.y * d.y).sqrt() - self.radius;
        radial.max(d.z.abs() - self.half_height)
    }
}

/// Uniform grid over the passage segments, compressed rows.
#[derive(Clone, PartialEq)]
pub(super) struct Grid {
    pub(super) origin: DVec3,
    pub(super) cell: f64,
    pub(super) dims: [usize; 3],
    pub(super) start: Vec<u32>,
    pub(super) items: Vec<u32>,
}

impl Grid {
    pub(super) fn build(segments: &[Segment]) -> Grid {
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

    pub(super) fn coord(origin: DVec3, cell: f64, dims: [usize; 3], p: DVec3) -> [usize; 3] {
        let q = (p - origin) / cell;
        let c = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n - 1);
        [c(q.x, dims[0]), c(q.y, dims[1]), c(q.z, dims[2])]
    }

    pub(super) fn items_at(&self, p: DVec3) -> &[u32] {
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
pub(super) struct Geometry {
    pub(super) segments: Vec<Segment>,
    pub(super) chambers: Vec<Ellipsoid>,
    pub(super) columns: Vec<Column>,
    pub(super) grid: Grid,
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
    pub(super) fn exact(&self, p: DVec3) -> f64 {
        let mut open = f64::INFINITY;
        for s in &self.segments {
            open = open.min(s.eval(p));
        }
        self.finish(p, open)
    }

    /// F, through the grid when close enough to the wall.
    pub(super) fn value(&self, p: DVec3) -> f64 {
        let fast = self.fast(p);
        if fast < FAST_BAND_M {
            fast
        } else {
            self.exact(p)
        }
    }

    /// min(F, FAST_BAND_M): exact below the band, using the grid.
    pub(super) fn fast(&self, p: DVec3) -> f64 {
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

    pub(super) fn finish(&self, p: DVec3, mut open: f64) -> f64 {
        for c in &self.chambers {
            open = open.min(c.eval(p));
        }
        for c in &self.columns {
            open = open.max(-c.eval(p));
        }
        open
    }

    pub(super) fn ray_hit(&self, o: DVec3, d: DVec3) -> Option<f64> {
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
