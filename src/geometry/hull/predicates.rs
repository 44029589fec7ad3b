//! The exact geometric predicates the hull decides with: 3D and 2D
//! orientation with a floating-point filter of proven error bound, falling
//! back to exact expansion arithmetic (two-sum, two-product) when the
//! filter cannot decide; collinearity, projection axes, point-in-triangle
//! edge signs, and the face planes used for fast rejections.
//!
//! Pure functions of coordinates: no hull, no tolerances. Exact for inputs
//! in the range the hull admits (`{0} ∪ [2^-200, 2^200]`).

use std::cmp::Ordering;

use glam::DVec3;

// ---------------------------------------------------------------------------
// Exact predicates
// ---------------------------------------------------------------------------

/// Half a unit in the last place of 1.0 (`2^-53`).
pub(super) const EPS: f64 = f64::EPSILON * 0.5;

/// Error bound factor of the 3D orientation filter. Shewchuk proves
/// `(7 + 56ε)ε`; we use the slightly larger `8ε`.
pub(super) const O3D_BOUND: f64 = 8.0 * EPS;

/// Error bound factor of the 2D orientation filter. Shewchuk proves
/// `(3 + 16ε)ε`; we use `4ε`.
pub(super) const O2D_BOUND: f64 = 4.0 * EPS;

/// Exact arithmetic on floating-point expansions (sums of non-overlapping
/// `f64` components, stored in increasing order of magnitude), after
/// J. R. Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast
/// Robust Geometric Predicates" (1997). Written from the published
/// algorithms. Valid for IEEE 754 double precision with round-to-nearest-even
/// and no overflow or underflow, which the input range guarantees.
pub(super) mod expansion {
    /// `a + b` as the rounded sum and its exact error.
    #[inline(always)]
    pub(super) fn two_sum(a: f64, b: f64) -> (f64, f64) {
        let x = a + b;
        let bv = x - a;
        let av = x - bv;
        let br = b - bv;
        let ar = a - av;
        (x, ar + br)
    }

    /// `a + b` for `|a| >= |b|` (or `a == 0`).
    #[inline(always)]
    fn fast_two_sum(a: f64, b: f64) -> (f64, f64) {
        let x = a + b;
        let bv = x - a;
        (x, b - bv)
    }

    /// `a - b` as the rounded difference and its exact error.
    #[inline(always)]
    pub(super) fn two_diff(a: f64, b: f64) -> (f64, f64) {
        let x = a - b;
        let bv = a - x;
        let av = x + bv;
        let br = bv - b;
        let ar = a - av;
        (x, ar + br)
    }

    /// Dekker's splitter `2^27 + 1`.
    const SPLITTER: f64 = 134_217_729.0;

    /// Splits `a` into two halves of at most 26 significant bits each.
    #[inline(always)]
    fn split(a: f64) -> (f64, f64) {
        let c = SPLITTER * a;
        let abig = c - a;
        let hi = c - abig;
        (hi, a - hi)
    }

    /// `a * b` as the rounded product and its exact error, `b` pre-split.
    #[inline(always)]
    fn two_product_presplit(a: f64, b: f64, bhi: f64, blo: f64) -> (f64, f64) {
        let x = a * b;
        let (ahi, alo) = split(a);
        let err1 = x - ahi * bhi;
        let err2 = err1 - alo * bhi;
        let err3 = err2 - ahi * blo;
        (x, alo * blo - err3)
    }

    /// `a - b` as an expansion of one or two components.
    #[inline]
    pub(super) fn diff(a: f64, b: f64) -> ([f64; 2], usize) {
        let (x, y) = two_diff(a, b);
        if y == 0.0 { ([x, 0.0], 1) } else { ([y, x], 2) }
    }

    /// `h = e * b` with zero elimination; `h.len() >= 2 * e.len()`, `e` not
    /// empty. Returns the length of `h` (at least 1).
    pub(in crate::geometry::hull) fn scale(e: &[f64], b: f64, h: &mut [f64]) -> usize {
        let (bhi, blo) = split(b);
        let mut n = 0;
        let Some((&first, rest)) = e.split_first() else {
            h[0] = 0.0;
            return 1;
        };
        let (mut q, hh) = two_product_presplit(first, b, bhi, blo);
        if hh != 0.0 {
            h[n] = hh;
            n += 1;
        }
        for &enow in rest {
            let (p1, p0) = two_product_presplit(enow, b, bhi, blo);
            let (sum, hh) = two_sum(q, p0);
            if hh != 0.0 {
                h[n] = hh;
                n += 1;
            }
            let (q2, hh) = fast_two_sum(p1, sum);
            q = q2;
            if hh != 0.0 {
                h[n] = hh;
                n += 1;
            }
        }
        if q != 0.0 || n == 0 {
            h[n] = q;
            n += 1;
        }
        n
    }

    /// `h = e + f` with zero elimination (Shewchuk's Fast-Expansion-Sum:
    /// merge by magnitude, then a chain of two-sums);
    /// `h.len() >= e.len() + f.len()`. Returns the length of `h` (at least
    /// 1).
    pub(in crate::geometry::hull) fn sum(e: &[f64], f: &[f64], h: &mut [f64]) -> usize {
        let (mut i, mut j) = (0usize, 0usize);
        let total = e.len() + f.len();
        let next = |i: &mut usize, j: &mut usize| -> f64 {
            let take_e = match (e.get(*i), f.get(*j)) {
                (Some(a), Some(b)) => a.abs() <= b.abs(),
                (Some(_), None) => true,
                _ => false,
            };
            if take_e {
                *i += 1;
                e[*i - 1]
            } else {
                *j += 1;
                f.get(*j - 1).copied().unwrap_or(0.0)
            }
        };
        if total == 0 {
            h[0] = 0.0;
            return 1;
        }
        let mut q = next(&mut i, &mut j);
        let mut n = 0;
        for _ in 1..total {
            let g = next(&mut i, &mut j);
            let (qn, hh) = two_sum(q, g);
            q = qn;
            if hh != 0.0 {
                h[n] = hh;
                n += 1;
            }
        }
        if q != 0.0 || n == 0 {
            h[n] = q;
            n += 1;
        }
        n
    }

    /// `h = e * f`; `e.len() <= 32`, `f.len() <= 2`,
    /// `h.len() >= 2 * e.len() * f.len()`. Returns the length of `h`.
    pub(super) fn mul(e: &[f64], f: &[f64], h: &mut [f64]) -> usize {
        let Some((&f0, frest)) = f.split_first() else {
            h[0] = 0.0;
            return 1;
        };
        let mut n = scale(e, f0, h);
        for &fj in frest {
            let mut t = [0.0; 64];
            let tn = scale(e, fj, &mut t);
            let mut acc = [0.0; 128];
            let an = sum(&h[..n], &t[..tn], &mut acc);
            h[..an].copy_from_slice(&acc[..an]);
            n = an;
        }
        n
    }

    /// Negates every component.
    #[inline]
    pub(super) fn negate(e: &mut [f64]) {
        for x in e {
            *x = -*x;
        }
    }

    /// The sign of an expansion: that of its largest (last) component.
    #[inline]
    pub(super) fn sign(e: &[f64]) -> i32 {
        match e.last() {
            Some(&x) if x > 0.0 => 1,
            Some(&x) if x < 0.0 => -1,
            _ => 0,
        }
    }
}

/// Exact sign of `det[a-d; b-d; c-d]` (Shewchuk's convention).
#[cold]
pub(super) fn orient3d_exact_shewchuk(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> i32 {
    let mut all = [0.0; 192];
    let n = det3_expansion(a, b, c, d, &mut all);
    expansion::sign(&all[..n])
}

/// `det[a-d; b-d; c-d]` rounded to about one unit in the last place:
/// floating point when its error bound allows, else from the exact
/// expansion.
pub(super) fn det3_value(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let (adx, ady, adz) = (a.x - d.x, a.y - d.y, a.z - d.z);
    let (bdx, bdy, bdz) = (b.x - d.x, b.y - d.y, b.z - d.z);
    let (cdx, cdy, cdz) = (c.x - d.x, c.y - d.y, c.z - d.z);
    let (bdxcdy, cdxbdy) = (bdx * cdy, cdx * bdy);
    let (cdxady, adxcdy) = (cdx * ady, adx * cdy);
    let (adxbdy, bdxady) = (adx * bdy, bdx * ady);
    let det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
    let permanent = (bdxcdy.abs() + cdxbdy.abs()) * adz.abs()
        + (cdxady.abs() + adxcdy.abs()) * bdz.abs()
        + (adxbdy.abs() + bdxady.abs()) * cdz.abs();
    if O3D_BOUND * permanent <= 1e-15 * det.abs() {
        return det;
    }
    let mut all = [0.0; 192];
    let n = det3_expansion(a, b, c, d, &mut all);
    // Components are non-overlapping and increasing: summing from the
    // smallest loses at most a few units in the last place.
    all[..n].iter().sum()
}

/// The exact expansion of `det[a-d; b-d; c-d]` into `all`; returns its
/// length.
pub(super) fn det3_expansion(
    a: DVec3,
    b: DVec3,
    c: DVec3,
    d: DVec3,
    all: &mut [f64; 192],
) -> usize {
    use expansion::{diff, mul, negate, sum};
    let (adx, adxn) = diff(a.x, d.x);
    let (ady, adyn) = diff(a.y, d.y);
    let (adz, adzn) = diff(a.z, d.z);
    let (bdx, bdxn) = diff(b.x, d.x);
    let (bdy, bdyn) = diff(b.y, d.y);
    let (bdz, bdzn) = diff(b.z, d.z);
    let (cdx, cdxn) = diff(c.x, d.x);
    let (cdy, cdyn) = diff(c.y, d.y);
    let (cdz, cdzn) = diff(c.z, d.z);
    let (adx, ady, adz) = (&adx[..adxn], &ady[..adyn], &adz[..adzn]);
    let (bdx, bdy, bdz) = (&bdx[..bdxn], &bdy[..bdyn], &bdz[..bdzn]);
    let (cdx, cdy, cdz) = (&cdx[..cdxn], &cdy[..cdyn], &cdz[..cdzn]);

    // minor(p, q, r, s) = p*q - r*s, times t.
    let term = |p: &[f64], q: &[f64], r: &[f64], s: &[f64], t: &[f64], out: &mut [f64; 64]| {
        let mut l = [0.0; 8];
        let ln = mul(p, q, &mut l);
        let mut rr = [0.0; 8];
        let rn = mul(r, s, &mut rr);
        negate(&mut rr[..rn]);
        let mut m = [0.0; 16];
        let mn = sum(&l[..ln], &rr[..rn], &mut m);
        mul(&m[..mn], t, out)
    };
    let mut ta = [0.0; 64];
    let na = term(bdx, cdy, cdx, bdy, adz, &mut ta);
    let mut tb = [0.0; 64];
    let nb = term(cdx, ady, adx, cdy, bdz, &mut tb);
    let mut tc = [0.0; 64];
    let nc = term(adx, bdy, bdx, ady, cdz, &mut tc);
    let mut ab = [0.0; 128];
    let nab = sum(&ta[..na], &tb[..nb], &mut ab);
    sum(&ab[..nab], &tc[..nc], all)
}

/// Sign of the orientation of `d` relative to the plane through `a`, `b`,
/// `c`: `1` if `d` lies on the side the normal `(b-a)×(c-a)` points to, `-1`
/// on the other side, `0` if the four points are coplanar.
#[inline]
pub(super) fn orient(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> i32 {
    let adx = a.x - d.x;
    let bdx = b.x - d.x;
    let cdx = c.x - d.x;
    let ady = a.y - d.y;
    let bdy = b.y - d.y;
    let cdy = c.y - d.y;
    let adz = a.z - d.z;
    let bdz = b.z - d.z;
    let cdz = c.z - d.z;
    let bdxcdy = bdx * cdy;
    let cdxbdy = cdx * bdy;
    let cdxady = cdx * ady;
    let adxcdy = adx * cdy;
    let adxbdy = adx * bdy;
    let bdxady = bdx * ady;
    let det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
    let permanent = (bdxcdy.abs() + cdxbdy.abs()) * adz.abs()
        + (cdxady.abs() + adxcdy.abs()) * bdz.abs()
        + (adxbdy.abs() + bdxady.abs()) * cdz.abs();
    let bound = O3D_BOUND * permanent;
    // Shewchuk's determinant is positive when d is *below* the plane.
    if det > bound {
        -1
    } else if -det > bound {
        1
    } else {
        -orient3d_exact_shewchuk(a, b, c, d)
    }
}

/// Exact 3D orientation test.
///
/// Returns [`Ordering::Greater`] if `d` lies strictly on the side of the
/// plane through `a`, `b`, `c` that the normal `(b - a) × (c - a)` points to
/// (so for a face `a, b, c` counter-clockwise seen from outside, `Greater`
/// means `d` sees the face), [`Ordering::Less`] if strictly on the other
/// side, [`Ordering::Equal`] if the four points are exactly coplanar.
///
/// Exact for finite coordinates whose magnitudes are 0 or within
/// `[2^-200, 2^200]` (the range [`Hull`](super::Hull) stores); outside that range the
/// answer may be wrong (underflow, overflow) but the function never panics.
pub fn orient3d(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> Ordering {
    orient(a, b, c, d).cmp(&0)
}

/// Exact sign of `(a-c)×(b-c)` in 2D (Shewchuk's convention: positive when
/// `a, b, c` are counter-clockwise).
#[inline]
pub(super) fn orient2d(ax: f64, ay: f64, bx: f64, by: f64, cx: f64, cy: f64) -> i32 {
    let detleft = (ax - cx) * (by - cy);
    let detright = (ay - cy) * (bx - cx);
    let det = detleft - detright;
    let bound = O2D_BOUND * (detleft.abs() + detright.abs());
    if det > bound {
        1
    } else if -det > bound {
        -1
    } else {
        orient2d_exact(ax, ay, bx, by, cx, cy)
    }
}

#[cold]
pub(super) fn orient2d_exact(ax: f64, ay: f64, bx: f64, by: f64, cx: f64, cy: f64) -> i32 {
    use expansion::{diff, mul, negate, sign, sum};
    let (acx, acxn) = diff(ax, cx);
    let (acy, acyn) = diff(ay, cy);
    let (bcx, bcxn) = diff(bx, cx);
    let (bcy, bcyn) = diff(by, cy);
    let mut l = [0.0; 8];
    let ln = mul(&acx[..acxn], &bcy[..bcyn], &mut l);
    let mut r = [0.0; 8];
    let rn = mul(&acy[..acyn], &bcx[..bcxn], &mut r);
    negate(&mut r[..rn]);
    let mut s = [0.0; 16];
    let n = sum(&l[..ln], &r[..rn], &mut s);
    sign(&s[..n])
}

/// Coordinate `k` (0, 1, 2) of `p`.
#[inline(always)]
pub(super) fn coord(p: DVec3, k: usize) -> f64 {
    match k {
        0 => p.x,
        1 => p.y,
        _ => p.z,
    }
}

/// Exact 2D orientation of the projections of `a, b, c` that drop
/// coordinate `k`, using coordinates `(k+1, k+2) mod 3`: its sign is the
/// sign of component `k` of `(b-a)×(c-a)`.
#[inline]
pub(super) fn orient2d_axis(a: DVec3, b: DVec3, c: DVec3, k: usize) -> i32 {
    let (u, v) = ((k + 1) % 3, (k + 2) % 3);
    orient2d(
        coord(a, u),
        coord(a, v),
        coord(b, u),
        coord(b, v),
        coord(c, u),
        coord(c, v),
    )
}

/// Exactly: are `a, b, c` on one line (including coincident points)?
pub(super) fn collinear(a: DVec3, b: DVec3, c: DVec3) -> bool {
    (0..3).all(|k| orient2d_axis(a, b, c, k) == 0)
}

/// A projection axis in which the non-degenerate triangle `a, b, c` keeps a
/// non-zero area, with the sign of its 2D orientation there.
pub(super) fn projection_axis(a: DVec3, b: DVec3, c: DVec3) -> Option<(usize, i32)> {
    let n = (b - a).cross(c - a).abs();
    let first = if n.x >= n.y && n.x >= n.z {
        0
    } else if n.y >= n.z {
        1
    } else {
        2
    };
    for k in [first, (first + 1) % 3, (first + 2) % 3] {
        let s = orient2d_axis(a, b, c, k);
        if s != 0 {
            return Some((k, s));
        }
    }
    None
}

/// Where `p`, known to be coplanar with triangle `a, b, c`, lies relative to
/// its edges `(a,b)`, `(b,c)`, `(c,a)`: for each edge `1` strictly on the
/// triangle's side, `0` on the edge's line, `-1` outside. `None` if the
/// triangle is degenerate.
pub(super) fn edge_signs(a: DVec3, b: DVec3, c: DVec3, p: DVec3) -> Option<[i32; 3]> {
    let (k, s) = projection_axis(a, b, c)?;
    Some([
        s * orient2d_axis(a, b, p, k),
        s * orient2d_axis(b, c, p, k),
        s * orient2d_axis(c, a, p, k),
    ])
}

/// A face's plane in floating point: a vertex `a`, the rounded normal
/// `n = (b-a)×(c-a)` and the magnitudes of the products it is made of. Then
/// `n·(p-a)` is Shewchuk's determinant with the rows transposed (the same
/// operations on the same rounded differences), so his error bound applies
/// with `perm·|p-a|` as the permanent: a filter costing a dot product.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Plane {
    pub(super) a: DVec3,
    pub(super) n: DVec3,
    pub(super) perm: DVec3,
}

impl Plane {
    #[inline]
    pub(super) fn new(a: DVec3, b: DVec3, c: DVec3) -> Plane {
        let u = b - a;
        let v = c - a;
        let (yz, zy) = (u.y * v.z, u.z * v.y);
        let (zx, xz) = (u.z * v.x, u.x * v.z);
        let (xy, yx) = (u.x * v.y, u.y * v.x);
        Plane {
            a,
            n: DVec3::new(yz - zy, zx - xz, xy - yx),
            perm: DVec3::new(
                yz.abs() + zy.abs(),
                zx.abs() + xz.abs(),
                xy.abs() + yx.abs(),
            ),
        }
    }
}
