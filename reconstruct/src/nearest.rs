//! Nearest-point queries over a fixed set of points: a k-d tree kept as a
//! permutation of the points (each subtree a slice split at its median
//! along its widest axis). Built in O(n log n), each query about
//! O(log n) for points spread as splay points are. No I/O.

use glam::DVec3;

/// Points fewer than this in a slice are searched one by one.
const LEAF: usize = 8;

/// A k-d tree of points.
#[derive(Debug, Clone)]
pub struct Nearest {
    /// The points, in tree order.
    points: Vec<DVec3>,
    /// Their indices in the caller's list.
    ids: Vec<u32>,
    /// Per point that splits its slice (the slice's median): its axis.
    axes: Vec<u8>,
}

impl Nearest {
    /// A tree of `points`.
    pub fn new(points: &[DVec3]) -> Nearest {
        let mut pairs: Vec<(DVec3, u32)> = points.iter().copied().zip(0u32..).collect();
        let mut axes = vec![0u8; pairs.len()];
        build(&mut pairs, &mut axes);
        Nearest {
            points: pairs.iter().map(|p| p.0).collect(),
            ids: pairs.iter().map(|p| p.1).collect(),
            axes,
        }
    }

    /// Whether the tree has no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The caller's index of the point nearest `q` and the squared
    /// distance (`None` for an empty tree). Ties go to either.
    pub fn nearest(&self, q: DVec3) -> Option<(u32, f64)> {
        if self.points.is_empty() {
            return None;
        }
        let mut best = (0usize, f64::INFINITY);
        self.search(0, self.points.len(), q, &mut best);
        Some((self.ids[best.0], best.1))
    }

    fn search(&self, lo: usize, hi: usize, q: DVec3, best: &mut (usize, f64)) {
        if hi - lo <= LEAF {
            for i in lo..hi {
                let d = self.points[i].distance_squared(q);
                if d < best.1 {
                    *best = (i, d);
                }
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let axis = self.axes[mid] as usize;
        let d = self.points[mid].distance_squared(q);
        if d < best.1 {
            *best = (mid, d);
        }
        let diff = q[axis] - self.points[mid][axis];
        let (near, far) = if diff <= 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(near.0, near.1, q, best);
        if diff * diff < best.1 {
            self.search(far.0, far.1, q, best);
        }
    }
}

fn build(pts: &mut [(DVec3, u32)], axes: &mut [u8]) {
    if pts.len() <= LEAF {
        return;
    }
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in pts.iter() {
        lo = lo.min(p.0);
        hi = hi.max(p.0);
    }
    let w = hi - lo;
    let axis = if w.x >= w.y && w.x >= w.z {
        0
    } else if w.y >= w.z {
        1
    } else {
        2
    };
    let mid = pts.len() / 2;
    axes[mid] = axis as u8;
    pts.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    let (left, rest) = pts.split_at_mut(mid);
    let (left_axes, rest_axes) = axes.split_at_mut(mid);
    build(left, left_axes);
    build(&mut rest[1..], &mut rest_axes[1..]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agrees_with_a_search_of_every_point() {
        // A deterministic scatter, clustered and spread.
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<DVec3> = (0..700)
            .map(|i| {
                let c = if i % 3 == 0 { 10.0 } else { 1.0 };
                DVec3::new(rnd(), rnd(), rnd()) * c
            })
            .collect();
        let tree = Nearest::new(&pts);
        for _ in 0..500 {
            let q = DVec3::new(rnd(), rnd(), rnd()) * 12.0 - 1.0;
            let (i, d) = tree.nearest(q).unwrap();
            let want = pts
                .iter()
                .map(|p| p.distance_squared(q))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(d, want);
            assert_eq!(pts[i as usize].distance_squared(q), want);
        }
        assert!(Nearest::new(&[]).nearest(DVec3::ZERO).is_none());
    }
}
