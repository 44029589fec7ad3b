//! Queries on a closed mesh: whether a point is inside (the parity of the
//! faces a ray along +x crosses, with faces bucketed by their shadow on
//! the y–z plane) and how far a point is from the surface (faces bucketed
//! in a 3D grid, searched outward ring by ring). Ties on the ray (a ray
//! through an edge or a corner) are broken as if the point were moved by
//! an infinitesimal `(0, ε, ε²)`, computed from each edge in one fixed
//! direction, so the two faces of an edge never both count or both miss.
//! No I/O.

use glam::{DVec2, DVec3};

use crate::grid::FastMap;
use crate::mesh::Mesh;

/// A mesh ready for inside and distance queries.
#[derive(Debug, Clone)]
pub struct MeshQuery<'a> {
    mesh: &'a Mesh,
    cell: f64,
    columns: FastMap<[i32; 2], Vec<u32>>,
    cells: FastMap<[i32; 3], Vec<u32>>,
    lo: DVec3,
    hi: DVec3,
}

#[inline]
fn key(x: f64, c: f64) -> i32 {
    (x / c).floor() as i32
}

/// `(b − a) × (p − a)` in the plane, with the tie broken as for `p`
/// moved by `(ε, ε²)`; computed with `a`, `b` in a fixed order so that the
/// reversed edge gives exactly the opposite sign.
#[inline]
fn side(a: DVec2, b: DVec2, p: DVec2) -> i8 {
    let (a, b, flip) = if (a.x, a.y) < (b.x, b.y) {
        (a, b, 1)
    } else {
        (b, a, -1)
    };
    let u = b - a;
    let w = u.x * (p.y - a.y) - u.y * (p.x - a.x);
    let s = if w > 0.0 {
        1
    } else if w < 0.0 {
        -1
    } else if u.y != 0.0 {
        // + ε u.x·ε − u.y·ε: the ε term wins.
        if u.y > 0.0 { -1 } else { 1 }
    } else if u.x > 0.0 {
        1
    } else {
        -1
    };
    s * flip
}

/// The closest point to `p` on triangle `abc`.
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

impl<'a> MeshQuery<'a> {
    /// Buckets `mesh`'s faces (cells of about twice the mean edge).
    pub fn new(mesh: &'a Mesh) -> MeshQuery<'a> {
        let mut edge = 0.0;
        for t in &mesh.triangles {
            edge += mesh.vertices[t[0] as usize].distance(mesh.vertices[t[1] as usize]);
        }
        let cell = (2.0 * edge / mesh.triangles.len().max(1) as f64).max(1e-6);
        let mut columns: FastMap<[i32; 2], Vec<u32>> = FastMap::default();
        let mut cells: FastMap<[i32; 3], Vec<u32>> = FastMap::default();
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for (f, t) in mesh.triangles.iter().enumerate() {
            let p = t.map(|i| mesh.vertices[i as usize]);
            let (a, b) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
            lo = lo.min(a);
            hi = hi.max(b);
            for j in key(a.y, cell)..=key(b.y, cell) {
                for k in key(a.z, cell)..=key(b.z, cell) {
                    columns.entry([j, k]).or_default().push(f as u32);
                    for i in key(a.x, cell)..=key(b.x, cell) {
                        cells.entry([i, j, k]).or_default().push(f as u32);
                    }
                }
            }
        }
        MeshQuery {
            mesh,
            cell,
            columns,
            cells,
            lo,
            hi,
        }
    }

    /// Whether `p` is inside the closed mesh (a point on the surface is
    /// either).
    pub fn contains(&self, p: DVec3) -> bool {
        let Some(faces) = self
            .columns
            .get(&[key(p.y, self.cell), key(p.z, self.cell)])
        else {
            return false;
        };
        let q = DVec2::new(p.y, p.z);
        let mut crossings = 0u32;
        for &f in faces {
            let t = self.mesh.triangles[f as usize];
            let [a, b, c] = t.map(|i| self.mesh.vertices[i as usize]);
            let (a2, b2, c2) = (
                DVec2::new(a.y, a.z),
                DVec2::new(b.y, b.z),
                DVec2::new(c.y, c.z),
            );
            let area = (b2 - a2).perp_dot(c2 - a2);
            if area == 0.0 {
                continue;
            }
            let s = if area > 0.0 { 1 } else { -1 };
            if side(a2, b2, q) != s || side(b2, c2, q) != s || side(c2, a2, q) != s {
                continue;
            }
            // Where the line through p along x meets the face's plane.
            let n = (b - a).cross(c - a);
            let x = a.x - (n.y * (p.y - a.y) + n.z * (p.z - a.z)) / n.x;
            if x > p.x {
                crossings += 1;
            }
        }
        crossings % 2 == 1
    }

    /// The distance from `p` to the surface (m).
    pub fn distance(&self, p: DVec3) -> f64 {
        self.closest(p).map_or(f64::INFINITY, |c| c.0)
    }

    /// The closest point of the surface to `p`: its distance, the face it
    /// is on and the point (`None` for a mesh with no face).
    pub fn closest(&self, p: DVec3) -> Option<(f64, u32, DVec3)> {
        let c = self.cell;
        let at = [key(p.x, c), key(p.y, c), key(p.z, c)];
        // Rings nearer than the mesh's box hold nothing.
        let outside = (self.lo - p)
            .max(p - self.hi)
            .max(DVec3::ZERO)
            .max_element();
        let first = ((outside / c).floor() as i32 - 1).max(0);
        let span = ((self.hi - self.lo).max_element() / c) as i32 + 2;
        let mut best: Option<(f64, u32, DVec3)> = None;
        let test = |f: u32, best: &mut Option<(f64, u32, DVec3)>| {
            let t = self.mesh.triangles[f as usize];
            let [a, b, cc] = t.map(|i| self.mesh.vertices[i as usize]);
            let q = closest_on_triangle(p, a, b, cc);
            let d = q.distance(p);
            if best.is_none_or(|b| d < b.0) {
                *best = Some((d, f, q));
            }
        };
        if first > 0 && first + span > 64 {
            // Far away: every face.
            for f in 0..self.mesh.triangles.len() as u32 {
                test(f, &mut best);
            }
            return best;
        }
        for r in first..=first + span {
            for i in -r..=r {
                for j in -r..=r {
                    let edge = i.abs() == r || j.abs() == r;
                    let mut visit = |k: i32| {
                        if let Some(fs) = self.cells.get(&[at[0] + i, at[1] + j, at[2] + k]) {
                            for &f in fs {
                                test(f, &mut best);
                            }
                        }
                    };
                    if edge {
                        (-r..=r).for_each(&mut visit);
                    } else {
                        visit(-r);
                        if r != 0 {
                            visit(r);
                        }
                    }
                }
            }
            if best.is_some_and(|b| b.0 <= r as f64 * c) {
                return best;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube [0, 1]³ as 12 outward triangles.
    fn cube() -> Mesh {
        let vertices = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, (i >> 1 & 1) as f64, (i >> 2 & 1) as f64))
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut triangles = Vec::new();
        for q in quads {
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
        }
        Mesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn the_cube_contains_its_inside_even_on_rays_through_its_edges() {
        let m = cube();
        assert_eq!(m.check_closed(), Ok(()));
        assert!(m.volume() > 0.0);
        let q = MeshQuery::new(&m);
        // Rays through the faces' diagonals (y = z) and through edges
        // (y = 0.5 on the diagonal of a face split at y = z).
        for p in [
            DVec3::new(0.5, 0.5, 0.5),
            DVec3::new(0.2, 0.3, 0.3),
            DVec3::new(0.9, 0.0, 0.0),
            DVec3::new(0.5, 1.0, 0.5),
        ] {
            let inside = p.cmpgt(DVec3::ZERO).all() && p.cmplt(DVec3::ONE).all();
            if inside {
                assert!(q.contains(p), "{p}");
            }
        }
        for p in [
            DVec3::new(-0.5, 0.5, 0.5),
            DVec3::new(1.5, 0.3, 0.3),
            DVec3::new(-1.0, 0.5, 0.5),
            DVec3::new(0.5, 1.5, 0.5),
        ] {
            assert!(!q.contains(p), "{p}");
        }
    }

    #[test]
    fn distances_to_the_cube_are_to_its_nearest_face_edge_or_corner() {
        let m = cube();
        let q = MeshQuery::new(&m);
        assert!((q.distance(DVec3::new(0.5, 0.5, 0.5)) - 0.5).abs() < 1e-12);
        assert!((q.distance(DVec3::new(0.5, 0.5, 3.0)) - 2.0).abs() < 1e-12);
        assert!((q.distance(DVec3::new(2.0, 2.0, 0.5)) - 2f64.sqrt()).abs() < 1e-12);
        let far = q.distance(DVec3::new(-100.0, -100.0, -100.0));
        assert!((far - 3f64.sqrt() * 100.0).abs() < 1e-9);
    }
}
